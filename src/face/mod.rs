//! The face prior, "be-face" (DESIGN §4.4; the paper's §4.3, eqs. 6, 7, 10, 11): pull a face relief towards
//! the closest face of a 3-D face space while keeping its local detail.

pub mod deform;

pub use deform::{DeformOptions, DeformReport, deform_towards};

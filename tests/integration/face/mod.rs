//! The face space: the eos reader against eos' own exports, our format, alignment and projection.
//! Tests that need `../shared/data/sfm` (non-commercial data, never copied into the project) skip when it is absent.

mod align;
mod common;
mod eos_reader;
mod facespace;
mod format;
mod identity;
mod placement;
mod prior;
mod project;
mod pull;
mod smile_weights;

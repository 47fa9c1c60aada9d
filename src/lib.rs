//! hollowface: static objects that seem to move, by the hollow-face illusion.
#![deny(missing_docs)]

pub mod demo;
mod error;
pub mod gradient;
pub mod heatmap;
pub mod heightfield;
pub mod io;
pub mod math;
pub mod mesh;
pub mod relief;
pub mod solver;
pub mod weights;

pub use error::{Error, ErrorKind, Result, Warning};

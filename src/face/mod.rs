//! The face prior, "be-face" (DESIGN §4.4; the paper's §4.3, eqs. 6, 7, 10, 11): pull a face relief towards
//! the closest face of a 3-D face space while keeping its local detail.
//!
//! * [`eos`]: reader (and a small writer) for the eos/cereal binary format of the Surrey Face Model.
//! * [`space`]: the in-memory model [`FaceSpace`] (mean, orthonormal basis, eigenvalues, triangles,
//!   texture coordinates, expressions, landmarks) and its helpers.
//! * [`format`](mod@format): hollowface's own documented face-space format, easy to write from any PCA model.
//! * [`align`]: similarity transforms (Umeyama), ICP, the iBUG-68 landmark maps.
//! * [`place`]: the face space placed on any face surface without landmarks (a search, then the fit).
//! * [`project`]: regularised least-squares fits of the model's coefficients (eq. 6).
//! * [`deform`]: the Laplacian-coordinates pull towards the fitted face (eq. 7), on blocks of the face's own
//!   size (`blocks`: area-weighted means over blocks of any real width, and the way back).
//!
//! Everything here is pure: bytes or values in, values out.

pub mod align;
mod blocks;
pub mod deform;
pub mod eos;
pub mod error;
pub mod eyes;
pub mod fit2d;
pub mod format;
mod holes;
pub mod place;
pub mod prior;
pub mod project;
pub mod space;

pub use deform::{DeformOptions, DeformReport, deform_towards};
pub use error::FaceSpaceError;
pub use prior::{Alignment, FacePrior, PriorReport, apply_face_prior};
pub use space::{Blendshape, Expression, FaceSpace, PcaModel};

impl From<FaceSpaceError> for crate::Error {
    fn from(e: FaceSpaceError) -> Self {
        crate::Error::with_source(crate::ErrorKind::Parse, e.to_string(), e)
    }
}

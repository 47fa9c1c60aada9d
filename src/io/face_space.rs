//! Face-space files: the eos / Surrey binary format and hollowface's own (`hollowface-facespace 1`),
//! told apart by their first bytes; expression blendshapes from a separate eos file.

use crate::error::{Error, ErrorKind, Result};
use crate::face::eos::{read_blendshapes, read_morphable_model, write_morphable_model};
use crate::face::format::{MAGIC, read_facespace, write_facespace};
use crate::face::{Expression, FaceSpace};
use std::path::Path;

/// Decodes a face space from its bytes; `name` names the file in messages.
pub fn decode_face_space(bytes: &[u8], name: &str) -> Result<FaceSpace> {
    let ours = bytes.starts_with(MAGIC.as_bytes());
    let fs = if ours { read_facespace(bytes) } else { read_morphable_model(bytes) };
    let fs = fs.map_err(|e| {
        Error::new(
            ErrorKind::Parse,
            format!(
                "{name} is not a readable face space ({} format: {e}); hollowface reads eos/Surrey `.bin` model files and its own `{MAGIC}` files",
                if ours { "hollowface" } else { "eos" }
            ),
        )
    })?;
    fs.validate().map_err(|e| Error::new(ErrorKind::Parse, format!("{name}: {e}")))?;
    Ok(fs)
}

/// Reads a face space, and expression blendshapes into it when a file is given.
pub fn load_face_space(path: &Path, blendshapes: Option<&Path>) -> Result<FaceSpace> {
    let mut fs = decode_face_space(&crate::io::fs::read(path)?, &path.display().to_string())?;
    if let Some(b) = blendshapes {
        let shapes = read_blendshapes(&crate::io::fs::read(b)?).map_err(|e| {
            Error::new(
                ErrorKind::Parse,
                format!("{} is not a readable eos blendshapes file: {e}", b.display()),
            )
        })?;
        if let Some(bad) = shapes.iter().find(|s| s.deformation.len() != fs.mean.len()) {
            return Err(Error::new(
                ErrorKind::Parse,
                format!(
                    "{}: blendshape `{}` has {} values but the face space has {} vertices ({} values)",
                    b.display(),
                    bad.name,
                    bad.deformation.len(),
                    fs.vertex_count(),
                    fs.mean.len()
                ),
            ));
        }
        fs.expression = Some(Expression::Blendshapes(shapes));
    }
    Ok(fs)
}

/// Encodes a face space for a file name: eos binary for `.bin`, hollowface's own format otherwise.
pub fn encode_face_space(fs: &FaceSpace, file_name: &str) -> Result<Vec<u8>> {
    if file_name.ends_with(".bin") {
        write_morphable_model(fs)
            .map_err(|e| Error::new(ErrorKind::InvalidOptions, format!("{file_name}: {e}")))
    } else {
        Ok(write_facespace(fs))
    }
}

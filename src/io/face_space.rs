//! Face-space files: the eos / Surrey binary format and hollowface's own (`hollowface-facespace 1`),
//! told apart by their first bytes; expression blendshapes from a separate eos file.

use crate::error::{Error, ErrorKind, Result};
use crate::face::eos::{read_blendshapes, read_morphable_model, read_pca_model, write_morphable_model};
use crate::face::format::{MAGIC, read_facespace, write_facespace};
use crate::face::{Expression, FaceSpace};
use std::path::Path;

/// The formats a face-space file may be in, told by its first bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    /// hollowface's own: a text header whose first line is [`MAGIC`].
    Hollowface,
    /// eos / Surrey binary: a little-endian `u32` cereal class version, 1 to 4.
    Eos,
}

/// Tells the format from the first bytes: a text line starting `hollowface` is ours (whatever its version,
/// so that a damaged first line is reported as ours), a class version 1 to 4 is eos.
fn format_of(bytes: &[u8]) -> Option<Format> {
    let magic_word = MAGIC.split(' ').next().unwrap_or(MAGIC);
    if bytes.starts_with(b"hollowface") || bytes.starts_with(magic_word.as_bytes()) {
        return Some(Format::Hollowface);
    }
    let version = bytes.get(..4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
    version.filter(|v| (1..=4).contains(v)).map(|_| Format::Eos)
}

/// Decodes a face space from its bytes; `name` names the file in messages.
pub fn decode_face_space(bytes: &[u8], name: &str) -> Result<FaceSpace> {
    let formats = format!(
        "hollowface reads eos/Surrey `.bin` model files, bare eos PCA models (`save_pca_model`) and its own `{MAGIC}` files"
    );
    // A bare eos `PcaModel` (what eos' `save_pca_model` writes, no class version in front): a shape-only
    // face space. It is tried only when the bytes are not one of the two formats above, or (a model of
    // one vertex starts with 3) when the model reader fails, and must parse to the last byte.
    let format = format_of(bytes);
    let mut pca_error = None;
    if format != Some(Format::Hollowface) && (format.is_none() || read_morphable_model(bytes).is_err()) {
        match read_pca_model(bytes) {
            Ok(pca) => {
                let fs = FaceSpace::from_pca(pca);
                fs.validate().map_err(|e| Error::new(ErrorKind::Parse, format!("{name}: {e}")))?;
                return Ok(fs);
            }
            Err(e) => pca_error = Some(e),
        }
    }
    let Some(format) = format else {
        let shown: String = bytes.iter().take(16).map(|b| format!("{b:02x}")).collect::<Vec<_>>().join(" ");
        return Err(Error::new(
            ErrorKind::Parse,
            format!(
                "{name} is not a face space: it starts neither with `{MAGIC}` nor with an eos class version (1 to 4) but with the bytes {shown}, and it is not a bare eos PCA model either ({}); {formats}",
                pca_error.map_or_else(String::new, |e| e.to_string())
            ),
        ));
    };
    let fs = match format {
        Format::Hollowface => read_facespace(bytes),
        Format::Eos => read_morphable_model(bytes),
    };
    let fs = fs.map_err(|e| {
        let kind = if format == Format::Hollowface { "hollowface" } else { "eos" };
        Error::new(
            ErrorKind::Parse,
            format!("{name} is not a readable face space ({kind} format: {e}); {formats}"),
        )
    })?;
    fs.validate().map_err(|e| Error::new(ErrorKind::Parse, format!("{name}: {e}")))?;
    Ok(fs)
}

/// Reads a face space, and expression blendshapes into it when a file is given.
pub fn load_face_space(path: &Path, blendshapes: Option<&Path>) -> Result<FaceSpace> {
    let bytes = crate::io::fs::read_capped(path, crate::io::fs::FACE_SPACE_CAP)?;
    let mut fs = decode_face_space(&bytes, &path.display().to_string())?;
    drop(bytes);
    if let Some(b) = blendshapes {
        let bytes = crate::io::fs::read_capped(b, crate::io::fs::FACE_SPACE_CAP)?;
        let shapes = read_blendshapes(&bytes).map_err(|e| {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_are_told_by_their_first_bytes() {
        let err = decode_face_space(b"hollowface-facespace 2\nend\n", "f.hfs").unwrap_err().to_string();
        assert!(
            err.contains("f.hfs") && err.contains("hollowface format") && err.contains("line 1"),
            "{err}"
        );
        assert!(!err.contains("class version"), "{err}");
        let err = decode_face_space(&[9, 0, 0, 0, 1, 2], "g.bin").unwrap_err().to_string();
        assert!(err.contains("g.bin is not a face space") && err.contains("09 00 00 00"), "{err}");
        let err = decode_face_space(&[1, 0, 0, 0, 1, 2], "h.bin").unwrap_err().to_string();
        assert!(err.contains("eos format"), "{err}");
    }

    /// A small shape model: two triangles over four vertices, two components.
    fn shape() -> crate::face::PcaModel {
        let mut basis = nalgebra::DMatrix::zeros(12, 2);
        basis[(2, 0)] = 1.0;
        basis[(5, 1)] = 1.0;
        crate::face::PcaModel {
            mean: vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.5],
            orthonormal_basis: basis,
            eigenvalues: vec![4.0, 1.0],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        }
    }

    #[test]
    fn a_bare_eos_pca_model_is_a_shape_only_face_space() {
        let pca = shape();
        let bytes = crate::face::eos::write_pca_model(&pca);
        let fs = decode_face_space(&bytes, "shape.bin").unwrap();
        assert_eq!(fs.shape_model(), pca);
        assert!(fs.expression.is_none() && fs.colour.is_none());
        // Cut short, it is refused, naming the file.
        let err = decode_face_space(&bytes[..bytes.len() - 3], "cut.bin").unwrap_err().to_string();
        assert!(err.contains("cut.bin") && err.contains("bare eos PCA model"), "{err}");
    }

    #[test]
    fn non_finite_values_are_refused() {
        for (k, bad) in [(4, f32::NAN), (7, f32::INFINITY), (11, f32::NEG_INFINITY)] {
            let mut pca = shape();
            pca.mean[k] = bad as f64;
            let bytes = crate::face::eos::write_pca_model(&pca);
            let err = decode_face_space(&bytes, "bad.bin").unwrap_err().to_string();
            assert!(
                err.contains("bad.bin") && err.contains(&format!("mean[{k}]")) && err.contains("finite"),
                "{err}"
            );
            // In a full model (eos, class version 1) and in hollowface's format alike.
            let fs = FaceSpace::from_pca(pca.clone());
            // The writer refuses the value: patch it into a good file (class version, rows, columns, then
            // the mean's f32s).
            let mut eos =
                crate::face::eos::write_morphable_model_version(&FaceSpace::from_pca(shape()), 1).unwrap();
            eos[12 + 4 * k..16 + 4 * k].copy_from_slice(&bad.to_le_bytes());
            let err = decode_face_space(&eos, "bad1.bin").unwrap_err().to_string();
            assert!(err.contains("bad1.bin") && err.contains("finite"), "{err}");
            let err = decode_face_space(&write_facespace(&fs), "bad.hfs").unwrap_err().to_string();
            assert!(err.contains("bad.hfs") && err.contains("finite"), "{err}");
        }
        let mut pca = shape();
        pca.orthonormal_basis[(3, 1)] = f64::NAN;
        let err =
            decode_face_space(&crate::face::eos::write_pca_model(&pca), "b.bin").unwrap_err().to_string();
        assert!(err.contains("basis") && err.contains("finite"), "{err}");
    }
}

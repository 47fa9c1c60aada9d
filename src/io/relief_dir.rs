//! The relief folder: the exchange format between the relief command and every later command.
//!
//! A relief is stored as a few files named by a JSON sidecar, `relief.json`:
//! - `height.png`: 16-bit greyscale, `h = offset + scale · v / 65535` on masked cells (0 elsewhere), which
//!   reloads to within `scale / 131070`, less than 1/65535 of the depth range;
//! - `mask.png`: 8-bit greyscale, 255 inside the object;
//! - `weight.png`: 16-bit greyscale motion weight `w = v / 65535` (λ follows from w and the mode);
//! - `albedo.png`: RGB8 colour, when the source had colour.
//!
//! Encoding and decoding are pure (names and bytes); [`load_relief`] is the thin wrapper that reads a folder.

use crate::error::{Error, ErrorKind, Result};
use crate::heightfield::{Grid, HeightField};
use crate::io::image::{
    ImageLimits, RgbImage, decode_grey_with, decode_picture_with, encode_grey8, encode_grey16, encode_rgb8,
};
use crate::math::Real;
use crate::relief::{Relief, ReliefMode, lambda_field};
use serde::{Deserialize, Serialize};

/// The sidecar's file name.
pub const SIDECAR_NAME: &str = "relief.json";
/// The format tag in the sidecar.
pub const FORMAT: &str = "hollowface-relief";
/// The format version written.
pub const VERSION: u32 = 1;

/// How heights are stored in the 16-bit PNG.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeightEncoding {
    /// The PNG's file name.
    pub file: String,
    /// Height of sample value 0, in the relief's units.
    pub offset: Real,
    /// Height difference between sample values 0 and 65535.
    pub scale: Real,
}

/// The contents of `relief.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReliefSidecar {
    /// Always [`FORMAT`].
    pub format: String,
    /// The format version.
    pub version: u32,
    /// Length unit of the grid and heights: `"source"` (the mesh's own units) or `"mm"`.
    pub units: String,
    /// How λ follows from w.
    pub mode: ReliefMode,
    /// The grid.
    pub grid: Grid,
    /// The height map.
    pub height: HeightEncoding,
    /// The mask PNG's file name.
    pub mask: String,
    /// The weight PNG's file name.
    pub weight: String,
    /// The albedo PNG's file name, if there is colour.
    pub albedo: Option<String>,
    /// Where the relief came from (input files).
    pub source: serde_json::Value,
    /// The options it was made with.
    pub options: serde_json::Value,
}

fn quantize(value: Real, offset: Real, scale: Real) -> u16 {
    if scale > 0.0 { ((value - offset) / scale * 65535.0).round().clamp(0.0, 65535.0) as u16 } else { 0 }
}

/// Encodes a relief into `(file name, bytes)` pairs, the sidecar last.
pub fn encode_relief(
    relief: &Relief,
    units: &str,
    source: serde_json::Value,
    options: serde_json::Value,
) -> Result<Vec<(String, Vec<u8>)>> {
    let f = &relief.field;
    let g = f.grid;
    let (lo, hi) = f.height_range();
    let scale = hi - lo;
    let heights: Vec<u16> =
        f.height.iter().zip(&f.mask).map(|(&h, &m)| quantize(if m { h } else { 0.0 }, lo, scale)).collect();
    let mask: Vec<u8> = f.mask.iter().map(|&m| if m { 255 } else { 0 }).collect();
    let weight: Vec<u16> = f.weight.iter().map(|&w| quantize(w, 0.0, 1.0)).collect();
    let mut files = vec![
        ("height.png".to_string(), encode_grey16(g.width, g.height, &heights)?),
        ("mask.png".to_string(), encode_grey8(g.width, g.height, &mask)?),
        ("weight.png".to_string(), encode_grey16(g.width, g.height, &weight)?),
    ];
    if let Some(albedo) = &f.albedo {
        let pixels = albedo.iter().map(|c| c.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)).collect();
        files.push((
            "albedo.png".to_string(),
            encode_rgb8(&RgbImage { width: g.width, height: g.height, pixels })?,
        ));
    }
    let sidecar = ReliefSidecar {
        format: FORMAT.into(),
        version: VERSION,
        units: units.into(),
        mode: relief.mode,
        grid: g,
        height: HeightEncoding { file: "height.png".into(), offset: lo, scale },
        mask: "mask.png".into(),
        weight: "weight.png".into(),
        albedo: f.albedo.as_ref().map(|_| "albedo.png".to_string()),
        source,
        options,
    };
    let json = serde_json::to_vec_pretty(&sidecar)
        .map_err(|e| Error::with_source(ErrorKind::Internal, "cannot encode the sidecar", e))?;
    files.push((SIDECAR_NAME.to_string(), json));
    Ok(files)
}

/// The largest height, slope or right-hand side a relief may hold: the solvers work in `f32`.
const MAX_MAGNITUDE: Real = 1e30;

/// Checks the sidecar's grid and height encoding, naming the key that is wrong: the cells must be a
/// plausible count of a positive size, and the heights, slopes and the Poisson solve's right-hand side
/// (of the order of `scale / cell_size²`) finite with room to spare.
fn check_sidecar(sidecar: &ReliefSidecar) -> Result<()> {
    let g = sidecar.grid;
    let bad = |key: &str, value: String, why: &str| {
        Err(Error::new(
            ErrorKind::Parse,
            format!(
                "{SIDECAR_NAME}: `{key}` is {value}: {why} (was the sidecar edited? make the relief again with `hollowface relief`)"
            ),
        ))
    };
    if g.width == 0 || g.height == 0 || g.cell_count() > 1 << 28 {
        return bad("grid", format!("{} × {} cells", g.width, g.height), "a grid has 1 to 2^28 cells");
    }
    if !(g.cell_size.is_finite() && g.cell_size > 0.0) {
        return bad("grid.cell_size", g.cell_size.to_string(), "it must be a positive number");
    }
    if !(g.origin_x.is_finite() && g.origin_y.is_finite()) {
        return bad(
            "grid.origin_x",
            format!("{} (origin_y {})", g.origin_x, g.origin_y),
            "it must be finite",
        );
    }
    let (offset, scale) = (sidecar.height.offset, sidecar.height.scale);
    if !(-MAX_MAGNITUDE..=MAX_MAGNITUDE).contains(&offset) {
        return bad("height.offset", format!("{offset:e}"), "heights must be below 1e30");
    }
    let steepest = scale / (g.cell_size * g.cell_size.min(1.0));
    if !((0.0..=MAX_MAGNITUDE).contains(&scale) && steepest <= MAX_MAGNITUDE) {
        return bad(
            "height.scale",
            format!("{scale:e}"),
            "it must be at least 0, with heights and slopes (scale / grid.cell_size) below 1e30",
        );
    }
    Ok(())
}

/// Decodes a relief from its files; `read` returns the bytes of a file of the folder by name. Its pictures
/// are decoded within the limits of [`ImageLimits::from_env`].
pub fn decode_relief(read: &dyn Fn(&str) -> Result<Vec<u8>>) -> Result<(Relief, ReliefSidecar)> {
    decode_relief_with(read, &ImageLimits::from_env()?)
}

/// Decodes a relief from its files, its pictures within the given limits.
pub fn decode_relief_with(
    read: &dyn Fn(&str) -> Result<Vec<u8>>,
    limits: &ImageLimits,
) -> Result<(Relief, ReliefSidecar)> {
    let sidecar: ReliefSidecar = serde_json::from_slice(&read(SIDECAR_NAME)?).map_err(|e| {
        Error::with_source(ErrorKind::Parse, format!("{SIDECAR_NAME} is not a hollowface relief sidecar"), e)
    })?;
    if sidecar.format != FORMAT || sidecar.version > VERSION {
        return Err(Error::new(
            ErrorKind::Parse,
            format!(
                "{SIDECAR_NAME}: format `{}` version {} is not supported (this hollowface reads `{FORMAT}` up to version {VERSION})",
                sidecar.format, sidecar.version
            ),
        ));
    }
    check_sidecar(&sidecar)?;
    let g = sidecar.grid;
    let grey = |name: &str| -> Result<Vec<u16>> {
        let image = decode_grey_with(&read(name)?, limits).map_err(|e| e.context(name))?;
        if (image.width, image.height) != (g.width, g.height) {
            return Err(Error::new(
                ErrorKind::Parse,
                format!(
                    "{name} is {}×{} but the grid is {}×{}",
                    image.width, image.height, g.width, g.height
                ),
            ));
        }
        Ok(image.samples)
    };
    let mask: Vec<bool> = grey(&sidecar.mask)?.into_iter().map(|v| v >= 32768).collect();
    let enc = &sidecar.height;
    let height = grey(&enc.file)?
        .into_iter()
        .zip(&mask)
        .map(|(v, &m)| if m { enc.offset + enc.scale * v as Real / 65535.0 } else { 0.0 })
        .collect();
    let weight = grey(&sidecar.weight)?
        .into_iter()
        .zip(&mask)
        .map(|(v, &m)| if m { v as Real / 65535.0 } else { 0.0 })
        .collect();
    let albedo = match &sidecar.albedo {
        Some(name) => {
            let image = decode_picture_with(&read(name)?, limits).map_err(|e| e.context(name))?;
            if (image.width, image.height) != (g.width, g.height) {
                return Err(Error::new(ErrorKind::Parse, format!("{name} does not match the grid size")));
            }
            Some(image.pixels.iter().map(|p| p.map(|v| v as f32 / 255.0)).collect())
        }
        None => None,
    };
    let field = HeightField { grid: g, height, mask, weight, albedo };
    let lambda = lambda_field(&field, sidecar.mode);
    Ok((Relief { field, lambda, mode: sidecar.mode }, sidecar))
}

/// Reads a relief folder written by the relief command.
pub fn load_relief(dir: &std::path::Path) -> Result<(Relief, ReliefSidecar)> {
    if !dir.join(SIDECAR_NAME).is_file() {
        return Err(Error::new(
            ErrorKind::Io,
            format!(
                "{} is not a relief folder (it has no {SIDECAR_NAME}); make one with `hollowface relief`",
                dir.display()
            ),
        ));
    }
    let read = |name: &str| {
        let cap = if name == SIDECAR_NAME { crate::io::fs::TEXT_CAP } else { crate::io::fs::IMAGE_CAP };
        crate::io::fs::read_capped(&dir.join(name), cap)
    };
    decode_relief(&read).map_err(|e| if e.kind() == ErrorKind::Io { e } else { e.context(dir.display()) })
}

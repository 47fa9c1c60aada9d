//! Our own face-space file format: a short text header, then raw little-endian arrays.
//!
//! It is meant to be written by a few lines of Python from any PCA face model (BFM, FLAME,
//! a custom scan PCA, ...).
//!
//! # Layout
//!
//! ```text
//! hollowface-facespace 1                  <- magic line, exactly
//! # any comment line                      <- ignored (not kept on reading)
//! array mean f4 10344                     <- array NAME DTYPE DIM0 [DIM1 ...]
//! array basis f4 10344 63
//! array eigenvalues f4 63
//! array triangles u4 6736 3
//! array texcoords f8 3448 2               <- optional arrays follow the same rule
//! blendshape anger                        <- names of the blendshape rows, in order
//! landmark 33 chin                        <- landmark VERTEX NAME
//! end                                     <- last header line
//! <payload: the arrays in header order, each row-major (C order), little-endian, no padding>
//! ```
//!
//! Lines end with `\n`. The payload starts right after `end\n` and must end exactly with the
//! last array. Names in `blendshape`/`landmark` lines are the rest of the line, with `\\` and
//! `\n` escaped as `\\\\` and `\\n`.
//!
//! * dtypes: `f4`, `f8` for float arrays; `u4`, `i4`, `u8`, `i8` for index arrays.
//! * required: `mean` (`3N`, or `N 3`), `basis` (`3N M`, column k = unit-norm eigenvector k),
//!   `eigenvalues` (`M`, **variances**, > 0), `triangles` (`T 3`, 0-based).
//! * optional: `texcoords` (`U 2`; one per vertex, or indexed by `texture_triangles` `T 3`),
//!   `colour_mean`, `colour_basis`, `colour_eigenvalues` (+ optional `colour_triangles`),
//!   `expression_mean`, `expression_basis`, `expression_eigenvalues` (+ optional `expression_triangles`)
//!   (a PCA expression model) **or** `blendshapes` (`K 3N`, one offset per row, with K
//!   `blendshape` name lines).
//! * Vectors are vertex-major: `[x0 y0 z0 x1 y1 z1 ...]`.
//!
//! The writer stores a float array as `f4` when every value is exactly an f32, else `f8`,
//! so reading back is bit-exact.
//!
//! # Python writer
//!
//! ```python
//! import numpy as np
//! def write_facespace(path, mean, basis, eigenvalues, triangles, texcoords=None):
//!     # mean (3N,), basis (3N, M) orthonormal columns, eigenvalues (M,) variances.
//!     # BFM 2009: basis = shapePC, eigenvalues = shapeEV**2 (EV are standard deviations).
//!     # FLAME (shapedirs (N,3,K), columns scaled by sigma): R = shapedirs.reshape(-1, K);
//!     #   s = np.linalg.norm(R, axis=0); basis = R / s; eigenvalues = s**2;
//!     #   mean = v_template.reshape(-1); triangles = f.
//!     arrays = [("mean", np.asarray(mean, "<f4").reshape(-1)),
//!               ("basis", np.asarray(basis, "<f4")),
//!               ("eigenvalues", np.asarray(eigenvalues, "<f4").reshape(-1)),
//!               ("triangles", np.asarray(triangles, "<u4"))]
//!     if texcoords is not None:
//!         arrays.append(("texcoords", np.asarray(texcoords, "<f8")))
//!     head = "hollowface-facespace 1\n"
//!     for name, a in arrays:
//!         head += "array %s %s %s\n" % (name, a.dtype.str[1:], " ".join(map(str, a.shape)))
//!     with open(path, "wb") as f:
//!         f.write((head + "end\n").encode())
//!         for _, a in arrays:
//!             f.write(np.ascontiguousarray(a).tobytes())
//! ```
//! (Use `"<f8"` instead of `"<f4"` to keep double precision.)

use std::collections::BTreeMap;

use nalgebra::DMatrix;

use crate::face::error::FaceSpaceError;
use crate::face::space::{Blendshape, Expression, FaceSpace, PcaModel};

/// The first header line.
pub const MAGIC: &str = "hollowface-facespace 1";

#[derive(Clone, Copy, Debug, PartialEq)]
enum Dtype {
    F4,
    F8,
    U4,
    I4,
    U8,
    I8,
}

impl Dtype {
    fn parse(s: &str) -> Option<Dtype> {
        Some(match s {
            "f4" => Dtype::F4,
            "f8" => Dtype::F8,
            "u4" => Dtype::U4,
            "i4" => Dtype::I4,
            "u8" => Dtype::U8,
            "i8" => Dtype::I8,
            _ => return None,
        })
    }
    fn size(self) -> u64 {
        match self {
            Dtype::F4 | Dtype::U4 | Dtype::I4 => 4,
            _ => 8,
        }
    }
    fn is_float(self) -> bool {
        matches!(self, Dtype::F4 | Dtype::F8)
    }
}

const ARRAYS: &[&str] = &[
    "mean",
    "basis",
    "eigenvalues",
    "triangles",
    "texcoords",
    "texture_triangles",
    "colour_mean",
    "colour_basis",
    "colour_eigenvalues",
    "colour_triangles",
    "expression_mean",
    "expression_basis",
    "expression_eigenvalues",
    "expression_triangles",
    "blendshapes",
];

fn is_index_array(name: &str) -> bool {
    name.ends_with("triangles")
}

fn escape(s: &str) -> String {
    s.replace('\\', "\\\\").replace('\n', "\\n")
}

fn unescape(s: &str) -> Option<String> {
    let mut out = String::with_capacity(s.len());
    let mut it = s.chars();
    while let Some(c) = it.next() {
        if c == '\\' {
            match it.next()? {
                '\\' => out.push('\\'),
                'n' => out.push('\n'),
                _ => return None,
            }
        } else {
            out.push(c);
        }
    }
    Some(out)
}

struct Arr {
    name: &'static str,
    shape: Vec<usize>,
    data: ArrData,
}

enum ArrData {
    F(Vec<f64>),
    I(Vec<u32>),
}

fn float_arr(name: &'static str, shape: Vec<usize>, data: Vec<f64>) -> Arr {
    Arr { name, shape, data: ArrData::F(data) }
}

fn tri_arr(name: &'static str, t: &[[u32; 3]]) -> Arr {
    Arr { name, shape: vec![t.len(), 3], data: ArrData::I(t.iter().flatten().copied().collect()) }
}

/// Every value is exactly an f32 (NaNs are kept as f8 to keep their bits).
fn f32_exact(v: &[f64]) -> bool {
    v.iter().all(|x| (*x as f32) as f64 == *x)
}

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    m.transpose().as_slice().to_vec()
}

fn pca_arrays(out: &mut Vec<Arr>, p: &PcaModel, names: [&'static str; 4]) {
    out.push(float_arr(names[0], vec![p.mean.len()], p.mean.clone()));
    let b = &p.orthonormal_basis;
    out.push(float_arr(names[1], vec![b.nrows(), b.ncols()], row_major(b)));
    out.push(float_arr(names[2], vec![p.eigenvalues.len()], p.eigenvalues.clone()));
    if !p.triangles.is_empty() || names[3] == "triangles" {
        out.push(tri_arr(names[3], &p.triangles));
    }
}

/// Serialises a face space. Float arrays are `f4` when exactly representable, else `f8`.
pub fn write_facespace(fs: &FaceSpace) -> Vec<u8> {
    let mut arrs = Vec::new();
    pca_arrays(&mut arrs, &fs.shape_model(), ["mean", "basis", "eigenvalues", "triangles"]);
    if let Some(uv) = &fs.texcoords {
        arrs.push(float_arr("texcoords", vec![uv.len(), 2], uv.iter().flatten().copied().collect()));
    }
    if let Some(tt) = &fs.texture_triangles {
        arrs.push(tri_arr("texture_triangles", tt));
    }
    if let Some(c) = &fs.colour {
        pca_arrays(&mut arrs, c, ["colour_mean", "colour_basis", "colour_eigenvalues", "colour_triangles"]);
    }
    let mut head = format!("{MAGIC}\n");
    match &fs.expression {
        Some(Expression::Pca(p)) => pca_arrays(
            &mut arrs,
            p,
            ["expression_mean", "expression_basis", "expression_eigenvalues", "expression_triangles"],
        ),
        Some(Expression::Blendshapes(bs)) => {
            let d = bs.first().map_or(fs.mean.len(), |b| b.deformation.len());
            let data = bs.iter().flat_map(|b| b.deformation.iter().copied()).collect();
            arrs.push(float_arr("blendshapes", vec![bs.len(), d], data));
        }
        None => {}
    }
    for a in &arrs {
        let dt = match &a.data {
            ArrData::F(v) if f32_exact(v) => "f4",
            ArrData::F(_) => "f8",
            ArrData::I(_) => "u4",
        };
        let dims: Vec<String> = a.shape.iter().map(|d| d.to_string()).collect();
        head += &format!("array {} {dt} {}\n", a.name, dims.join(" "));
    }
    if let Some(Expression::Blendshapes(bs)) = &fs.expression {
        for b in bs {
            head += &format!("blendshape {}\n", escape(&b.name));
        }
    }
    if let Some(l) = &fs.landmarks {
        for (k, v) in l {
            head += &format!("landmark {v} {}\n", escape(k));
        }
    }
    head += "end\n";
    let mut out = head.into_bytes();
    for a in &arrs {
        match &a.data {
            ArrData::F(v) => {
                if f32_exact(v) {
                    v.iter().for_each(|x| out.extend_from_slice(&(*x as f32).to_le_bytes()));
                } else {
                    v.iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
                }
            }
            ArrData::I(v) => v.iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
        }
    }
    out
}

struct Decl {
    dtype: Dtype,
    shape: Vec<usize>,
    line: usize,
}

fn herr(line: usize, reason: impl Into<String>) -> FaceSpaceError {
    FaceSpaceError::Header { line, reason: reason.into() }
}

/// Parses a face space written by [`write_facespace`] or by the Python snippet above.
pub fn read_facespace(bytes: &[u8]) -> Result<FaceSpace, FaceSpaceError> {
    // ---- header
    let mut pos = 0usize;
    let mut lineno = 0usize;
    let mut order: Vec<(&'static str, Decl)> = Vec::new();
    let mut names: Vec<String> = Vec::new();
    let mut landmarks: BTreeMap<String, u32> = BTreeMap::new();
    let mut have_landmarks = false;
    loop {
        lineno += 1;
        let Some(nl) = bytes[pos..].iter().position(|&b| b == b'\n') else {
            if lineno == 1 && !bytes.starts_with(MAGIC.as_bytes()) {
                return Err(herr(1, "no header line: not a facespace file"));
            }
            return Err(herr(lineno, "header ends without an `end` line"));
        };
        if lineno == 1 && &bytes[..nl] != MAGIC.as_bytes() {
            let shown: String = String::from_utf8_lossy(&bytes[..nl.min(40)]).into_owned();
            return Err(herr(1, format!("expected {MAGIC:?}, found {shown:?}: not a facespace file")));
        }
        let line = std::str::from_utf8(&bytes[pos..pos + nl]).map_err(|_| herr(lineno, "not UTF-8 text"))?;
        pos += nl + 1;
        if lineno == 1 {
            continue;
        }
        if line == "end" {
            break;
        }
        if line.starts_with('#') || line.trim().is_empty() {
            continue;
        }
        let (kw, rest) = line.split_once(' ').unwrap_or((line, ""));
        match kw {
            "array" => {
                let mut it = rest.split_whitespace();
                let name = it.next().ok_or_else(|| herr(lineno, "array without a name"))?;
                let name = *ARRAYS
                    .iter()
                    .find(|n| **n == name)
                    .ok_or_else(|| herr(lineno, format!("unknown array {name:?}")))?;
                let dt = it.next().ok_or_else(|| herr(lineno, "array without a dtype"))?;
                let dtype = Dtype::parse(dt).ok_or_else(|| herr(lineno, format!("unknown dtype {dt:?}")))?;
                if dtype.is_float() == is_index_array(name) {
                    return Err(herr(lineno, format!("dtype {dt} not allowed for array {name}")));
                }
                let shape = it
                    .map(|s| s.parse::<usize>().map_err(|_| herr(lineno, format!("bad dimension {s:?}"))))
                    .collect::<Result<Vec<_>, _>>()?;
                if shape.is_empty() || shape.len() > 2 {
                    return Err(herr(lineno, format!("array {name} must have 1 or 2 dimensions")));
                }
                if order.iter().any(|(n, _)| *n == name) {
                    return Err(herr(lineno, format!("array {name} declared twice")));
                }
                order.push((name, Decl { dtype, shape, line: lineno }));
            }
            "blendshape" => {
                names.push(unescape(rest).ok_or_else(|| herr(lineno, "bad escape in name"))?);
            }
            "landmark" => {
                let (v, name) = rest.split_once(' ').ok_or_else(|| herr(lineno, "landmark VERTEX NAME"))?;
                let v: u32 = v.parse().map_err(|_| herr(lineno, format!("bad landmark vertex {v:?}")))?;
                let name = unescape(name).ok_or_else(|| herr(lineno, "bad escape in name"))?;
                if landmarks.insert(name.clone(), v).is_some() {
                    return Err(herr(lineno, format!("landmark {name:?} given twice")));
                }
                have_landmarks = true;
            }
            other => return Err(herr(lineno, format!("unknown header keyword {other:?}"))),
        }
    }
    for req in ["mean", "basis", "eigenvalues", "triangles"] {
        if !order.iter().any(|(n, _)| *n == req) {
            return Err(herr(lineno, format!("array {req} missing")));
        }
    }
    // ---- sizes, checked before anything is allocated
    let mut total: u64 = 0;
    for (name, d) in &order {
        let n = d.shape.iter().try_fold(d.dtype.size(), |a, &x| a.checked_mul(x as u64));
        total = n
            .and_then(|n| total.checked_add(n))
            .ok_or_else(|| herr(d.line, format!("array {name} is impossibly large")))?;
    }
    let have = (bytes.len() - pos) as u64;
    if total > have {
        // Name the first array that does not fit.
        let mut off = pos as u64;
        for (name, d) in &order {
            let n: u64 = d.shape.iter().map(|&x| x as u64).product::<u64>() * d.dtype.size();
            if off + n > bytes.len() as u64 {
                return Err(FaceSpaceError::Truncated {
                    offset: off as usize,
                    field: format!("array {name}"),
                    need: n,
                    have: bytes.len() as u64 - off,
                });
            }
            off += n;
        }
    }
    if total < have {
        return Err(FaceSpaceError::TrailingBytes {
            offset: pos + total as usize,
            extra: (have - total) as usize,
        });
    }
    // ---- payload
    let mut floats: BTreeMap<&str, (Vec<usize>, Vec<f64>, usize)> = BTreeMap::new();
    let mut ints: BTreeMap<&str, (Vec<usize>, Vec<u32>, usize)> = BTreeMap::new();
    for (name, d) in order {
        let n: usize = d.shape.iter().product();
        let raw = &bytes[pos..pos + n * d.dtype.size() as usize];
        let at = pos;
        pos += raw.len();
        match d.dtype {
            Dtype::F4 => {
                let v = raw
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64)
                    .collect();
                floats.insert(name, (d.shape, v, d.line));
            }
            Dtype::F8 => {
                let v = raw.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8"))).collect();
                floats.insert(name, (d.shape, v, d.line));
            }
            _ => {
                let mut v = Vec::with_capacity(n);
                for (i, c) in raw.chunks_exact(d.dtype.size() as usize).enumerate() {
                    let x: i128 = match d.dtype {
                        Dtype::U4 => u32::from_le_bytes(c.try_into().expect("4")) as i128,
                        Dtype::I4 => i32::from_le_bytes(c.try_into().expect("4")) as i128,
                        Dtype::U8 => u64::from_le_bytes(c.try_into().expect("8")) as i128,
                        _ => i64::from_le_bytes(c.try_into().expect("8")) as i128,
                    };
                    let x = u32::try_from(x).map_err(|_| FaceSpaceError::Invalid {
                        offset: at + i * c.len(),
                        field: format!("array {name}"),
                        reason: format!("index {x} out of range"),
                    })?;
                    v.push(x);
                }
                ints.insert(name, (d.shape, v, d.line));
            }
        }
    }
    // ---- assemble
    let take_vec = |floats: &mut BTreeMap<&str, (Vec<usize>, Vec<f64>, usize)>, name: &str, triple: bool| {
        let (shape, v, line) =
            floats.remove(name).ok_or_else(|| herr(lineno, format!("array {name} missing")))?;
        let ok = shape.len() == 1 || (triple && shape.len() == 2 && shape[1] == 3);
        if !ok {
            return Err(herr(line, format!("array {name} must be 1-D, is {shape:?}")));
        }
        Ok(v)
    };
    let take_mat =
        |floats: &mut BTreeMap<&str, (Vec<usize>, Vec<f64>, usize)>, name: &str, cols: Option<usize>| {
            let (shape, v, line) =
                floats.remove(name).ok_or_else(|| herr(lineno, format!("array {name} missing")))?;
            if shape.len() != 2 || cols.is_some_and(|c| c != shape[1]) {
                return Err(herr(line, format!("array {name} has shape {shape:?}")));
            }
            Ok((shape[0], shape[1], v))
        };
    let take_tris = |ints: &mut BTreeMap<&str, (Vec<usize>, Vec<u32>, usize)>, name: &str| {
        let Some((shape, v, line)) = ints.remove(name) else { return Ok(None) };
        if shape.len() != 2 || shape[1] != 3 {
            return Err(herr(line, format!("array {name} must be T × 3, is {shape:?}")));
        }
        Ok(Some(v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect::<Vec<_>>()))
    };
    let mut pca = |prefix: &str, tri: &str, floats: &mut BTreeMap<&str, (Vec<usize>, Vec<f64>, usize)>| {
        let mean = take_vec(floats, &format!("{prefix}mean"), true)?;
        let (r, c, b) = take_mat(floats, &format!("{prefix}basis"), None)?;
        if r != mean.len() {
            return Err(herr(lineno, format!("{prefix}basis has {r} rows, {prefix}mean has {}", mean.len())));
        }
        let eigenvalues = take_vec(floats, &format!("{prefix}eigenvalues"), false)?;
        let triangles = take_tris(&mut ints, tri)?.unwrap_or_default();
        Ok::<_, FaceSpaceError>(PcaModel {
            mean,
            orthonormal_basis: DMatrix::from_row_slice(r, c, &b),
            eigenvalues,
            triangles,
        })
    };
    let shape = pca("", "triangles", &mut floats)?;
    let colour = if floats.contains_key("colour_mean") {
        Some(pca("colour_", "colour_triangles", &mut floats)?)
    } else {
        None
    };
    let expr_pca = if floats.contains_key("expression_mean") {
        Some(pca("expression_", "expression_triangles", &mut floats)?)
    } else {
        None
    };
    let mut fs = FaceSpace::from_pca(shape);
    fs.colour = colour;
    if floats.contains_key("texcoords") {
        let (_, _, uv) = take_mat(&mut floats, "texcoords", Some(2))?;
        fs.texcoords = Some(uv.chunks_exact(2).map(|c| [c[0], c[1]]).collect());
    }
    fs.texture_triangles = take_tris(&mut ints, "texture_triangles")?;
    if floats.contains_key("blendshapes") {
        if expr_pca.is_some() {
            return Err(herr(lineno, "both a PCA expression model and blendshapes"));
        }
        let (k, d, v) = take_mat(&mut floats, "blendshapes", None)?;
        if names.len() != k {
            return Err(herr(lineno, format!("{k} blendshape rows but {} blendshape names", names.len())));
        }
        let bs = names
            .into_iter()
            .enumerate()
            .map(|(j, name)| Blendshape { name, deformation: v[j * d..(j + 1) * d].to_vec() })
            .collect();
        fs.expression = Some(Expression::Blendshapes(bs));
    } else if !names.is_empty() {
        return Err(herr(lineno, "blendshape names without a blendshapes array"));
    } else {
        fs.expression = expr_pca.map(Expression::Pca);
    }
    if have_landmarks {
        fs.landmarks = Some(landmarks);
    }
    if let Some((name, (_, _, line))) = floats.iter().next().map(|(k, v)| (*k, v.clone())) {
        return Err(herr(line, format!("array {name} given without the rest of its model")));
    }
    if let Some((name, (_, _, line))) = ints.iter().next().map(|(k, v)| (*k, v.clone())) {
        return Err(herr(line, format!("array {name} given without the rest of its model")));
    }
    fs.validate()?;
    Ok(fs)
}

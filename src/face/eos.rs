//! Reader (and writer) for the eos binary model format (cereal `BinaryOutputArchive`).
//!
//! Layout (all little-endian, no header, no padding; see `SPEC.md` §5 of the SFM data):
//!
//! * size tag: u64; `bool`: one byte 0/1; Eigen matrix: i32 rows, i32 cols, rows·cols f32 in
//!   column-major order; `std::optional<T>`: bool *nullopt* (1 = empty, nothing follows; 0 = a T
//!   follows); `std::variant<A,B>`: i32 index then the alternative; `std::string`: size tag + bytes.
//! * `PcaModel` = mean (D×1), orthonormal basis (D×M), eigenvalues (M×1), triangle list
//!   (size tag + n × 3 i32). The rescaled basis is not stored.
//! * `Blendshape` = string name, deformation (D×1). A blendshapes file is size tag + Blendshapes.
//! * `MorphableModel` = u32 class version (1–4), shape PcaModel, colour PcaModel, then
//!   v≥2: `optional<variant<PcaModel, vector<Blendshape>>>` expression model;
//!   v≥3: `optional<unordered_map<string,int>>` landmark definitions;
//!   all: texture coordinates (size tag + n × 2 f64);
//!   v≥4: texture triangle indices (size tag + n × 3 i32).
//!
//! Every size is checked against the bytes that remain **before** anything is allocated, and
//! every error names the field and its byte offset. Decoded values are `f64` copies of the stored
//! `f32`s, so the stored bits are kept exactly.

use std::collections::BTreeMap;

use nalgebra::DMatrix;

use crate::face::error::FaceSpaceError;
use crate::face::space::{Blendshape, Expression, FaceSpace, PcaModel};

/// One field's place in a file, recorded by the `*_layout` functions.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldSpan {
    /// Byte offset.
    pub offset: usize,
    /// Length in bytes.
    pub len: usize,
    /// The field's name.
    pub field: String,
}

/// Any of the three eos file kinds (they carry no header; see [`read_eos_any`]).
#[derive(Debug, Clone, PartialEq)]
pub enum EosFile {
    /// A morphable model of a class version.
    Model {
        /// The cereal class version (1 to 4).
        version: u32,
        /// The model.
        model: Box<FaceSpace>,
    },
    /// A bare PCA model.
    Pca(PcaModel),
    /// Expression blendshapes.
    Blendshapes(Vec<Blendshape>),
}

type R<T> = Result<T, FaceSpaceError>;

struct Cur<'a> {
    b: &'a [u8],
    p: usize,
    trace: Option<Vec<FieldSpan>>,
}

fn invalid(offset: usize, field: &str, reason: impl Into<String>) -> FaceSpaceError {
    FaceSpaceError::Invalid { offset, field: field.to_string(), reason: reason.into() }
}

impl<'a> Cur<'a> {
    fn new(b: &'a [u8], trace: bool) -> Self {
        Cur { b, p: 0, trace: trace.then(Vec::new) }
    }
    fn remaining(&self) -> u64 {
        (self.b.len() - self.p) as u64
    }
    fn take(&mut self, n: u64, field: &str) -> R<&'a [u8]> {
        let have = self.remaining();
        if n > have {
            return Err(FaceSpaceError::Truncated {
                offset: self.p,
                field: field.to_string(),
                need: n,
                have,
            });
        }
        let n = n as usize;
        let s = &self.b[self.p..self.p + n];
        if let Some(t) = &mut self.trace {
            t.push(FieldSpan { offset: self.p, len: n, field: field.to_string() });
        }
        self.p += n;
        Ok(s)
    }
    fn arr<const N: usize>(&mut self, field: &str) -> R<[u8; N]> {
        let s = self.take(N as u64, field)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }
    fn u32(&mut self, field: &str) -> R<u32> {
        Ok(u32::from_le_bytes(self.arr(field)?))
    }
    fn i32(&mut self, field: &str) -> R<i32> {
        Ok(i32::from_le_bytes(self.arr(field)?))
    }
    fn size_tag(&mut self, field: &str) -> R<(usize, u64)> {
        let at = self.p;
        Ok((at, u64::from_le_bytes(self.arr(field)?)))
    }
    /// cereal bool; for `optional` this is the *nullopt* flag.
    fn bool(&mut self, field: &str) -> R<bool> {
        let at = self.p;
        match self.arr::<1>(field)?[0] {
            0 => Ok(false),
            1 => Ok(true),
            x => Err(invalid(at, field, format!("bool byte is {x}, must be 0 or 1"))),
        }
    }
    /// `n` elements of `size` bytes each, bounds-checked without overflow.
    fn elems(&mut self, n: u64, size: u64, field: &str) -> R<&'a [u8]> {
        match n.checked_mul(size) {
            Some(total) => self.take(total, field),
            None => Err(FaceSpaceError::Truncated {
                offset: self.p,
                field: field.to_string(),
                need: u64::MAX,
                have: self.remaining(),
            }),
        }
    }
    fn string(&mut self, field: &str) -> R<String> {
        let (_, n) = self.size_tag(&format!("{field} length"))?;
        let at = self.p;
        let s = self.elems(n, 1, field)?;
        String::from_utf8(s.to_vec()).map_err(|_| invalid(at, field, "not valid UTF-8"))
    }
    /// Eigen matrix: (rows, cols, column-major data as f64, offset of the header).
    fn eigen(&mut self, field: &str) -> R<(usize, usize, Vec<f64>, usize)> {
        let at = self.p;
        let rows = self.i32(&format!("{field}.rows"))?;
        let cols = self.i32(&format!("{field}.cols"))?;
        if rows < 0 || cols < 0 {
            return Err(invalid(at, field, format!("negative matrix size {rows} × {cols}")));
        }
        let n = rows as u64 * cols as u64;
        let data = self.elems(n, 4, field)?;
        let v = data.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64).collect();
        Ok((rows as usize, cols as usize, v, at))
    }
    fn eigen_vector(&mut self, field: &str) -> R<(Vec<f64>, usize)> {
        let (rows, cols, v, at) = self.eigen(field)?;
        if cols != 1 && rows * cols != 0 {
            return Err(invalid(at, field, format!("a vector must have 1 column, has {rows} × {cols}")));
        }
        Ok((v, at))
    }
    /// size tag + n × [i32; 3], indices checked to be in `0..limit` (when given).
    fn triangles(&mut self, field: &str, limit: Option<usize>) -> R<Vec<[u32; 3]>> {
        let (_, n) = self.size_tag(&format!("{field} size tag"))?;
        let at = self.p;
        let data = self.elems(n, 12, field)?;
        let mut out = Vec::with_capacity(n as usize);
        for (t, c) in data.chunks_exact(12).enumerate() {
            let mut tri = [0u32; 3];
            for k in 0..3 {
                let v = i32::from_le_bytes([c[4 * k], c[4 * k + 1], c[4 * k + 2], c[4 * k + 3]]);
                let bad = v < 0 || limit.is_some_and(|l| v as usize >= l);
                if bad {
                    let lim = limit.map_or(String::new(), |l| format!(" (must be < {l})"));
                    return Err(invalid(
                        at + 12 * t + 4 * k,
                        &format!("{field}[{t}]"),
                        format!("index {v}{lim}"),
                    ));
                }
                tri[k] = v as u32;
            }
            out.push(tri);
        }
        Ok(out)
    }
    fn finish(&self) -> R<()> {
        if self.p != self.b.len() {
            return Err(FaceSpaceError::TrailingBytes { offset: self.p, extra: self.b.len() - self.p });
        }
        Ok(())
    }
}

fn pca(c: &mut Cur, what: &str) -> R<PcaModel> {
    let (mean, mean_at) = c.eigen_vector(&format!("{what}.mean"))?;
    if !mean.len().is_multiple_of(3) {
        return Err(invalid(
            mean_at,
            &format!("{what}.mean"),
            format!("length {} is not a multiple of 3", mean.len()),
        ));
    }
    let bf = format!("{what}.orthonormal_pca_basis");
    let (rows, cols, data, basis_at) = c.eigen(&bf)?;
    if rows != mean.len() && rows * cols != 0 {
        return Err(invalid(basis_at, &bf, format!("{rows} rows, the mean has {}", mean.len())));
    }
    let cols = if rows * cols == 0 { 0 } else { cols };
    let basis = if cols == 0 { DMatrix::zeros(mean.len(), 0) } else { DMatrix::from_vec(rows, cols, data) };
    let ef = format!("{what}.eigenvalues");
    let (eig, eig_at) = c.eigen_vector(&ef)?;
    if eig.len() != cols {
        return Err(invalid(eig_at, &ef, format!("{} eigenvalues for {cols} basis columns", eig.len())));
    }
    if let Some((k, v)) = eig.iter().enumerate().find(|(_, v)| !(v.is_finite() && **v > 0.0)) {
        return Err(invalid(
            eig_at + 8 + 4 * k,
            &ef,
            format!("eigenvalue {k} = {v} is not positive and finite"),
        ));
    }
    let triangles = c.triangles(&format!("{what}.triangle_list"), Some(mean.len() / 3))?;
    Ok(PcaModel { mean, orthonormal_basis: basis, eigenvalues: eig, triangles })
}

fn blendshapes(c: &mut Cur, what: &str, dim: Option<usize>) -> R<Vec<Blendshape>> {
    let (_, n) = c.size_tag(&format!("{what} size tag"))?;
    // Each blendshape takes at least 16 bytes (name size tag + rows + cols).
    if n > c.remaining() / 16 {
        return Err(FaceSpaceError::Truncated {
            offset: c.p,
            field: format!("{what} ({n} entries)"),
            need: n.saturating_mul(16),
            have: c.remaining(),
        });
    }
    let mut out = Vec::with_capacity(n as usize);
    let mut dim = dim;
    for j in 0..n as usize {
        let name = c.string(&format!("{what}[{j}].name"))?;
        let f = format!("{what}[{j}].deformation");
        let (deformation, at) = c.eigen_vector(&f)?;
        match dim {
            Some(d) if d != deformation.len() => {
                return Err(invalid(at, &f, format!("length {}, expected {d}", deformation.len())));
            }
            None if !deformation.len().is_multiple_of(3) => {
                return Err(invalid(at, &f, format!("length {} is not a multiple of 3", deformation.len())));
            }
            _ => dim = Some(deformation.len()),
        }
        out.push(Blendshape { name, deformation });
    }
    Ok(out)
}

fn model(c: &mut Cur) -> R<(u32, FaceSpace)> {
    let version = c.u32("MorphableModel class version")?;
    if !(1..=4).contains(&version) {
        return Err(invalid(0, "MorphableModel class version", format!("{version}, eos reads 1 to 4")));
    }
    let shape = pca(c, "shape")?;
    let d = shape.dim();
    let n = d / 3;
    let colour_at = c.p;
    let colour = pca(c, "color")?;
    if colour.dim() != 0 && colour.dim() != d {
        return Err(invalid(
            colour_at,
            "color.mean",
            format!("dimension {} ≠ shape dimension {d}", colour.dim()),
        ));
    }
    let colour = (colour.dim() != 0).then_some(colour);
    let mut expression = None;
    if version >= 2 && !c.bool("expression_model nullopt flag")? {
        let at = c.p;
        match c.i32("expression_model variant index")? {
            0 => {
                let p = pca(c, "expression_pca")?;
                if p.dim() != d {
                    return Err(invalid(
                        at + 4,
                        "expression_pca.mean",
                        format!("dimension {} ≠ {d}", p.dim()),
                    ));
                }
                expression = Some(Expression::Pca(p));
            }
            1 => {
                expression = Some(Expression::Blendshapes(blendshapes(c, "expression_blendshapes", Some(d))?))
            }
            i => return Err(invalid(at, "expression_model variant index", format!("{i}, must be 0 or 1"))),
        }
    }
    let mut landmarks = None;
    if version >= 3 && !c.bool("landmark_definitions nullopt flag")? {
        let (_, count) = c.size_tag("landmark_definitions size tag")?;
        // Each entry takes at least 12 bytes (key size tag + value).
        if count > c.remaining() / 12 {
            return Err(FaceSpaceError::Truncated {
                offset: c.p,
                field: format!("landmark_definitions ({count} entries)"),
                need: count.saturating_mul(12),
                have: c.remaining(),
            });
        }
        let mut map = BTreeMap::new();
        for j in 0..count {
            let key_at = c.p;
            let key = c.string(&format!("landmark_definitions[{j}].key"))?;
            let at = c.p;
            let f = format!("landmark_definitions[{j}].value");
            let v = c.i32(&f)?;
            if v < 0 || v as usize >= n {
                return Err(invalid(at, &f, format!("vertex {v} for {key:?}, must be < {n}")));
            }
            if map.insert(key.clone(), v as u32).is_some() {
                return Err(invalid(key_at, &f, format!("duplicate landmark {key:?}")));
            }
        }
        landmarks = Some(map);
    }
    let (uv_at, uv_n) = c.size_tag("texture_coordinates size tag")?;
    let data = c.elems(uv_n, 16, "texture_coordinates")?;
    let f = |b: &[u8]| f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]);
    let uv: Vec<[f64; 2]> = data.chunks_exact(16).map(|q| [f(&q[..8]), f(&q[8..])]).collect();
    let mut texture_triangles = None;
    if version >= 4 {
        let tt_at = c.p;
        let tt = c.triangles("texture_triangle_indices", (!uv.is_empty()).then_some(uv.len()))?;
        if !tt.is_empty() {
            if uv.is_empty() {
                return Err(invalid(
                    tt_at,
                    "texture_triangle_indices",
                    "present without texture coordinates",
                ));
            }
            if tt.len() != shape.triangles.len() {
                let r = format!("{} entries for {} triangles", tt.len(), shape.triangles.len());
                return Err(invalid(tt_at, "texture_triangle_indices", r));
            }
            texture_triangles = Some(tt);
        }
    }
    if texture_triangles.is_none() && !uv.is_empty() && uv.len() != n {
        return Err(invalid(uv_at, "texture_coordinates", format!("{} entries for {n} vertices", uv.len())));
    }
    c.finish()?;
    let mut fs = FaceSpace::from_pca(shape);
    fs.colour = colour;
    fs.expression = expression;
    fs.landmarks = landmarks;
    fs.texcoords = (!uv.is_empty()).then_some(uv);
    fs.texture_triangles = texture_triangles;
    fs.validate()?;
    Ok((version, fs))
}

/// Reads an eos `MorphableModel` file (class versions 1 to 4).
pub fn read_morphable_model(bytes: &[u8]) -> Result<FaceSpace, FaceSpaceError> {
    Ok(model(&mut Cur::new(bytes, false))?.1)
}

/// Reads an eos `MorphableModel` file and returns its class version too.
pub fn read_morphable_model_versioned(bytes: &[u8]) -> Result<(u32, FaceSpace), FaceSpaceError> {
    model(&mut Cur::new(bytes, false))
}

/// Reads an eos blendshapes file (`save_blendshapes`: a bare `vector<Blendshape>`).
pub fn read_blendshapes(bytes: &[u8]) -> Result<Vec<Blendshape>, FaceSpaceError> {
    let mut c = Cur::new(bytes, false);
    let b = blendshapes(&mut c, "blendshapes", None)?;
    c.finish()?;
    Ok(b)
}

/// Reads an eos PCA model file (`save_pca_model`: a bare `PcaModel`).
pub fn read_pca_model(bytes: &[u8]) -> Result<PcaModel, FaceSpaceError> {
    let mut c = Cur::new(bytes, false);
    let p = pca(&mut c, "pca")?;
    c.finish()?;
    p.validate("pca")?;
    Ok(p)
}

fn err_offset(e: &FaceSpaceError) -> usize {
    match e {
        FaceSpaceError::Truncated { offset, .. }
        | FaceSpaceError::Invalid { offset, .. }
        | FaceSpaceError::TrailingBytes { offset, .. } => *offset,
        _ => usize::MAX,
    }
}

/// Reads any of the three eos file kinds. They have no header, so each reader is tried; the
/// one that parses the whole file wins. On failure the error that got furthest is returned.
pub fn read_eos_any(bytes: &[u8]) -> Result<EosFile, FaceSpaceError> {
    let e1 = match read_morphable_model_versioned(bytes) {
        Ok((version, model)) => return Ok(EosFile::Model { version, model: Box::new(model) }),
        Err(e) => e,
    };
    let e2 = match read_blendshapes(bytes) {
        Ok(b) => return Ok(EosFile::Blendshapes(b)),
        Err(e) => e,
    };
    let e3 = match read_pca_model(bytes) {
        Ok(p) => return Ok(EosFile::Pca(p)),
        Err(e) => e,
    };
    Err([e1, e2, e3].into_iter().max_by_key(err_offset).expect("three errors"))
}

fn layout<T>(bytes: &[u8], f: impl FnOnce(&mut Cur) -> R<T>) -> R<Vec<FieldSpan>> {
    let mut c = Cur::new(bytes, true);
    f(&mut c)?;
    c.finish()?;
    Ok(c.trace.unwrap_or_default())
}

/// Field-by-field layout of a model file (offset, length, name), e.g. for an `inspect` command.
pub fn morphable_model_layout(bytes: &[u8]) -> Result<Vec<FieldSpan>, FaceSpaceError> {
    layout(bytes, model)
}

/// Field-by-field layout of a blendshapes file.
pub fn blendshapes_layout(bytes: &[u8]) -> Result<Vec<FieldSpan>, FaceSpaceError> {
    layout(bytes, |c| blendshapes(c, "blendshapes", None))
}

/// Field-by-field layout of a PCA model file.
pub fn pca_model_layout(bytes: &[u8]) -> Result<Vec<FieldSpan>, FaceSpaceError> {
    layout(bytes, |c| pca(c, "pca"))
}

// ---------------------------------------------------------------- writer

fn put_size(o: &mut Vec<u8>, n: usize) {
    o.extend_from_slice(&(n as u64).to_le_bytes());
}

fn put_eigen(o: &mut Vec<u8>, rows: usize, cols: usize, colmajor: &[f64]) {
    o.extend_from_slice(&(rows as i32).to_le_bytes());
    o.extend_from_slice(&(cols as i32).to_le_bytes());
    for &v in colmajor {
        o.extend_from_slice(&(v as f32).to_le_bytes());
    }
}

fn put_tris(o: &mut Vec<u8>, t: &[[u32; 3]]) {
    put_size(o, t.len());
    for tri in t {
        for &i in tri {
            o.extend_from_slice(&(i as i32).to_le_bytes());
        }
    }
}

fn put_pca(o: &mut Vec<u8>, p: Option<&PcaModel>) {
    match p {
        None => {
            put_eigen(o, 0, 1, &[]);
            put_eigen(o, 0, 0, &[]);
            put_eigen(o, 0, 1, &[]);
            put_tris(o, &[]);
        }
        Some(p) => {
            put_eigen(o, p.mean.len(), 1, &p.mean);
            let b = &p.orthonormal_basis;
            put_eigen(o, b.nrows(), b.ncols(), b.as_slice());
            put_eigen(o, p.eigenvalues.len(), 1, &p.eigenvalues);
            put_tris(o, &p.triangles);
        }
    }
}

fn put_blendshapes(o: &mut Vec<u8>, bs: &[Blendshape]) {
    put_size(o, bs.len());
    for b in bs {
        put_size(o, b.name.len());
        o.extend_from_slice(b.name.as_bytes());
        put_eigen(o, b.deformation.len(), 1, &b.deformation);
    }
}

/// Writes a `MorphableModel` of class version 4 (what current eos writes). Floating-point
/// arrays are rounded to f32 (exact for data read from eos); texture coordinates stay f64.
/// Landmarks are written in name order.
pub fn write_morphable_model(fs: &FaceSpace) -> Result<Vec<u8>, FaceSpaceError> {
    write_morphable_model_version(fs, 4)
}

/// Writes a `MorphableModel` of the given class version (1–4); an error if the model holds
/// something that version cannot store (v1: expression model, v<3: landmarks, v<4: texture
/// triangle indices).
pub fn write_morphable_model_version(fs: &FaceSpace, version: u32) -> Result<Vec<u8>, FaceSpaceError> {
    fs.validate()?;
    let lacks =
        |what: &str| Err(crate::face::error::arg_err(format!("class version {version} cannot store {what}")));
    if !(1..=4).contains(&version) {
        return lacks("anything (eos reads versions 1 to 4)");
    }
    if version < 2 && fs.expression.is_some() {
        return lacks("an expression model");
    }
    if version < 3 && fs.landmarks.is_some() {
        return lacks("landmark definitions");
    }
    if version < 4 && fs.texture_triangles.is_some() {
        return lacks("texture triangle indices");
    }
    let mut o = Vec::with_capacity(16 + 4 * fs.mean.len() * (2 + fs.num_components()));
    o.extend_from_slice(&version.to_le_bytes());
    put_pca(&mut o, Some(&fs.shape_model()));
    put_pca(&mut o, fs.colour.as_ref());
    match &fs.expression {
        _ if version < 2 => {}
        None => o.push(1),
        Some(Expression::Pca(p)) => {
            o.push(0);
            o.extend_from_slice(&0i32.to_le_bytes());
            put_pca(&mut o, Some(p));
        }
        Some(Expression::Blendshapes(b)) => {
            o.push(0);
            o.extend_from_slice(&1i32.to_le_bytes());
            put_blendshapes(&mut o, b);
        }
    }
    match &fs.landmarks {
        _ if version < 3 => {}
        None => o.push(1),
        Some(m) => {
            o.push(0);
            put_size(&mut o, m.len());
            for (k, v) in m {
                put_size(&mut o, k.len());
                o.extend_from_slice(k.as_bytes());
                o.extend_from_slice(&(*v as i32).to_le_bytes());
            }
        }
    }
    let uv = fs.texcoords.as_deref().unwrap_or(&[]);
    put_size(&mut o, uv.len());
    for t in uv {
        o.extend_from_slice(&t[0].to_le_bytes());
        o.extend_from_slice(&t[1].to_le_bytes());
    }
    if version >= 4 {
        put_tris(&mut o, fs.texture_triangles.as_deref().unwrap_or(&[]));
    }
    Ok(o)
}

/// Writes a blendshapes file (f32).
pub fn write_blendshapes(bs: &[Blendshape]) -> Vec<u8> {
    let mut o = Vec::new();
    put_blendshapes(&mut o, bs);
    o
}

/// Writes a bare PCA model file (f32).
pub fn write_pca_model(p: &PcaModel) -> Vec<u8> {
    let mut o = Vec::new();
    put_pca(&mut o, Some(p));
    o
}

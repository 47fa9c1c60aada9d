//! The in-memory face space: a PCA shape model plus optional colour model, expression model,
//! landmark definitions and texture coordinates.
//!
//! Conventions (as in eos): every shape vector is vertex-major `[x0 y0 z0 x1 y1 z1 ...]`, so its
//! length is `3N`; the basis is `3N × M` with unit-norm, mutually orthogonal columns; the
//! eigenvalues are the PCA **variances** (model units², mm² for the Surrey Face Model). Shape
//! coefficients `α` are standard-normal: a face is `μ + U·(√λ ∘ α)`.
//!
//! Values are held as `f64`. A reader of `f32` data (eos) converts exactly, so `x as f32` gives
//! back the stored bits.

use std::collections::BTreeMap;

use nalgebra::DMatrix;

use crate::face::error::{FaceSpaceError, arg_err, model_err};

/// A PCA model (eos `PcaModel`): mean, orthonormal basis, variances and a triangle list.
#[derive(Debug, Clone, PartialEq)]
pub struct PcaModel {
    /// Mean, length `D` (`3N` for a shape or RGB colour model).
    pub mean: Vec<f64>,
    /// `D × M`, unit-norm orthogonal columns (column `k` = eigenvector `k`).
    pub orthonormal_basis: DMatrix<f64>,
    /// `M` variances.
    pub eigenvalues: Vec<f64>,
    /// 0-based vertex indices (may be empty, e.g. for a colour or expression model).
    pub triangles: Vec<[u32; 3]>,
}

/// One expression blendshape: an additive offset of length `3N`.
#[derive(Debug, Clone, PartialEq)]
pub struct Blendshape {
    /// Its name (`happiness`, `sadness`, …).
    pub name: String,
    /// Offsets of every vertex, `x0 y0 z0 x1 …` (length `3N`).
    pub deformation: Vec<f64>,
}

/// An expression model (eos `ExpressionModel = variant<PcaModel, Blendshapes>`).
#[derive(Debug, Clone, PartialEq)]
pub enum Expression {
    /// PCA expression model; its sample (mean included, as in eos) is added to the shape.
    Pca(PcaModel),
    /// Blendshapes; `Σ β_j b_j` is added to the shape (weights unnormalised, 1 = full expression).
    Blendshapes(Vec<Blendshape>),
}

/// A face space: PCA shape model and optional extras.
#[derive(Debug, Clone, PartialEq)]
pub struct FaceSpace {
    /// Mean shape, `3N`, vertex-major.
    pub mean: Vec<f64>,
    /// `3N × M` orthonormal basis.
    pub orthonormal_basis: DMatrix<f64>,
    /// `M` variances (> 0).
    pub eigenvalues: Vec<f64>,
    /// Mesh triangles, 0-based vertex indices.
    pub triangles: Vec<[u32; 3]>,
    /// Per-vertex colour PCA model (eos `color_model`); `None` when empty.
    pub colour: Option<PcaModel>,
    /// Expression model; `None` when absent.
    pub expression: Option<Expression>,
    /// Named landmark → vertex index (eos `landmark_definitions`).
    pub landmarks: Option<BTreeMap<String, u32>>,
    /// Texture coordinates (u, v) as stored by eos (v down). One per vertex, or indexed by
    /// `texture_triangles` when that is present.
    pub texcoords: Option<Vec<[f64; 2]>>,
    /// Per-triangle uv indices (eos v4 `texture_triangle_indices`); same length as `triangles`.
    pub texture_triangles: Option<Vec<[u32; 3]>>,
}

fn check_pca(
    what: &str,
    mean: &[f64],
    basis: &DMatrix<f64>,
    eig: &[f64],
    tris: &[[u32; 3]],
) -> Result<(), FaceSpaceError> {
    let d = mean.len();
    if !d.is_multiple_of(3) {
        return Err(model_err(format!("{what}.mean length {d} is not a multiple of 3")));
    }
    if basis.nrows() != d {
        return Err(model_err(format!("{what}.basis has {} rows, mean has {d}", basis.nrows())));
    }
    if basis.ncols() != eig.len() {
        return Err(model_err(format!(
            "{what}.basis has {} columns but there are {} eigenvalues",
            basis.ncols(),
            eig.len()
        )));
    }
    if let Some((k, v)) = eig.iter().enumerate().find(|(_, v)| !(v.is_finite() && **v > 0.0)) {
        return Err(model_err(format!("{what}.eigenvalues[{k}] = {v} is not a positive finite number")));
    }
    check_finite(&format!("{what}.mean"), mean)?;
    check_finite(&format!("{what}.basis"), basis.as_slice())?;
    check_tris(&format!("{what}.triangles"), tris, d / 3)
}

/// Refuses a NaN or infinite value, naming the array, the value's place and (for `3N` arrays) its vertex.
fn check_finite(what: &str, values: &[f64]) -> Result<(), FaceSpaceError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(k) => Err(model_err(format!(
            "{what}[{k}] = {} is not a finite number (vertex {}): the file is damaged or was written from \
             an array with missing values",
            values[k],
            k / 3
        ))),
    }
}

pub(crate) fn check_tris(what: &str, tris: &[[u32; 3]], n: usize) -> Result<(), FaceSpaceError> {
    for (t, tri) in tris.iter().enumerate() {
        if let Some(i) = tri.iter().find(|&&i| i as usize >= n) {
            return Err(model_err(format!("{what}[{t}] index {i} ≥ vertex count {n}")));
        }
    }
    Ok(())
}

/// `μ + U (√λ ∘ α)`, missing trailing coefficients count as 0.
fn sample(
    mean: &[f64],
    basis: &DMatrix<f64>,
    eig: &[f64],
    a: &[f64],
    what: &str,
) -> Result<Vec<f64>, FaceSpaceError> {
    if a.len() > eig.len() {
        return Err(arg_err(format!("{} {what} coefficients given, the model has {}", a.len(), eig.len())));
    }
    let mut out = mean.to_vec();
    for (k, (&ak, &lk)) in a.iter().zip(eig).enumerate() {
        if ak == 0.0 {
            continue;
        }
        let w = ak * lk.sqrt();
        for (o, &u) in out.iter_mut().zip(basis.column(k).iter()) {
            *o += w * u;
        }
    }
    Ok(out)
}

fn rescaled(basis: &DMatrix<f64>, eig: &[f64]) -> DMatrix<f64> {
    let mut r = basis.clone();
    for (k, &l) in eig.iter().enumerate() {
        r.column_mut(k).scale_mut(l.sqrt());
    }
    r
}

impl PcaModel {
    /// Data dimension `D`.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }
    /// Number of components `M`.
    pub fn num_components(&self) -> usize {
        self.eigenvalues.len()
    }
    /// Checks the dimensions, eigenvalues and triangle indices.
    pub fn validate(&self, what: &str) -> Result<(), FaceSpaceError> {
        check_pca(what, &self.mean, &self.orthonormal_basis, &self.eigenvalues, &self.triangles)
    }
    /// `U · diag(√λ)`.
    pub fn rescaled_basis(&self) -> DMatrix<f64> {
        rescaled(&self.orthonormal_basis, &self.eigenvalues)
    }
    /// `μ + U (√λ ∘ α)` (eos `PcaModel::draw_sample`); missing trailing coefficients are 0.
    pub fn sample(&self, coeffs: &[f64]) -> Result<Vec<f64>, FaceSpaceError> {
        sample(&self.mean, &self.orthonormal_basis, &self.eigenvalues, coeffs, "PCA")
    }
}

impl FaceSpace {
    /// A face space with only a shape model.
    pub fn from_pca(shape: PcaModel) -> FaceSpace {
        FaceSpace {
            mean: shape.mean,
            orthonormal_basis: shape.orthonormal_basis,
            eigenvalues: shape.eigenvalues,
            triangles: shape.triangles,
            colour: None,
            expression: None,
            landmarks: None,
            texcoords: None,
            texture_triangles: None,
        }
    }

    /// The shape part as a [`PcaModel`] (cloned).
    pub fn shape_model(&self) -> PcaModel {
        PcaModel {
            mean: self.mean.clone(),
            orthonormal_basis: self.orthonormal_basis.clone(),
            eigenvalues: self.eigenvalues.clone(),
            triangles: self.triangles.clone(),
        }
    }

    /// Number of vertices `N` (`mean.len() / 3`).
    pub fn vertex_count(&self) -> usize {
        self.mean.len() / 3
    }

    /// Number of shape components `M`.
    pub fn num_components(&self) -> usize {
        self.eigenvalues.len()
    }

    /// Number of expression coefficients (PCA components or blendshapes); 0 without a model.
    pub fn num_expression_coefficients(&self) -> usize {
        match &self.expression {
            None => 0,
            Some(Expression::Pca(p)) => p.num_components(),
            Some(Expression::Blendshapes(b)) => b.len(),
        }
    }

    /// Standard deviations `√λ`.
    pub fn std_devs(&self) -> Vec<f64> {
        self.eigenvalues.iter().map(|l| l.sqrt()).collect()
    }

    /// Rescaled basis `R = U · diag(√λ)` (`3N × M`), computed in f64.
    pub fn rescaled_basis(&self) -> DMatrix<f64> {
        rescaled(&self.orthonormal_basis, &self.eigenvalues)
    }

    /// `max |UᵀU − I|` of the basis: how far it is from orthonormal (readers do not require
    /// it; the SFM basis gives 4.1e−9 in f64 arithmetic; SPEC.md quotes 2.4e−7 from f32 arithmetic). A converter may warn above ~1e−4.
    pub fn orthonormality_error(&self) -> f64 {
        let g = self.orthonormal_basis.tr_mul(&self.orthonormal_basis);
        let m = g.nrows();
        (0..m)
            .flat_map(|i| (0..m).map(move |j| (i, j)))
            .map(|(i, j)| (g[(i, j)] - f64::from(i == j)).abs())
            .fold(0.0, f64::max)
    }

    /// The mean as vertices.
    pub fn mean_vertices(&self) -> Vec<[f64; 3]> {
        to_vertices(&self.mean)
    }

    /// Checks every dimension and index: basis/mean/eigenvalue sizes, eigenvalues > 0,
    /// triangle indices < N, colour and expression sizes, landmark indices, uv counts.
    pub fn validate(&self) -> Result<(), FaceSpaceError> {
        check_pca("shape", &self.mean, &self.orthonormal_basis, &self.eigenvalues, &self.triangles)?;
        let d = self.mean.len();
        let n = d / 3;
        if let Some(c) = &self.colour {
            c.validate("colour")?;
        }
        match &self.expression {
            None => {}
            Some(Expression::Pca(p)) => {
                p.validate("expression")?;
                if p.dim() != d {
                    return Err(model_err(format!(
                        "expression model dimension {} ≠ shape dimension {d}",
                        p.dim()
                    )));
                }
            }
            Some(Expression::Blendshapes(bs)) => {
                for (j, b) in bs.iter().enumerate() {
                    check_finite(&format!("blendshape {j} ({})", b.name), &b.deformation)?;
                    if b.deformation.len() != d {
                        return Err(model_err(format!(
                            "blendshape {j} ({}) has length {}, shape dimension is {d}",
                            b.name,
                            b.deformation.len()
                        )));
                    }
                }
            }
        }
        if let Some(l) = &self.landmarks
            && let Some((name, v)) = l.iter().find(|(_, v)| **v as usize >= n)
        {
            return Err(model_err(format!("landmark {name:?} vertex {v} ≥ vertex count {n}")));
        }
        match (&self.texcoords, &self.texture_triangles) {
            (Some(uv), Some(tt)) => {
                if tt.len() != self.triangles.len() {
                    return Err(model_err(format!(
                        "{} texture triangles for {} triangles",
                        tt.len(),
                        self.triangles.len()
                    )));
                }
                check_tris("texture_triangles", tt, uv.len())?;
            }
            (Some(uv), None) => {
                if uv.len() != n {
                    return Err(model_err(format!("{} texture coordinates for {n} vertices", uv.len())));
                }
            }
            (None, Some(_)) => return Err(model_err("texture triangles without texture coordinates")),
            (None, None) => {}
        }
        Ok(())
    }

    /// Shape instance as a flat `3N` vector: `μ + U(√λ ∘ α) + E(β)`, with `E` the expression
    /// model (PCA: its own sample, mean included, as eos does; blendshapes: `Σ β_j b_j`).
    /// Missing trailing coefficients count as 0; too many is an error.
    pub fn instance_flat(&self, coeffs: &[f64], expr_coeffs: &[f64]) -> Result<Vec<f64>, FaceSpaceError> {
        let mut out = sample(&self.mean, &self.orthonormal_basis, &self.eigenvalues, coeffs, "shape")?;
        match &self.expression {
            None if !expr_coeffs.is_empty() => {
                return Err(arg_err("expression coefficients given but the model has no expression model"));
            }
            None => {}
            Some(Expression::Pca(p)) => {
                let e = p.sample(expr_coeffs)?;
                out.iter_mut().zip(&e).for_each(|(o, e)| *o += e);
            }
            Some(Expression::Blendshapes(bs)) => {
                if expr_coeffs.len() > bs.len() {
                    return Err(arg_err(format!(
                        "{} expression coefficients given, the model has {} blendshapes",
                        expr_coeffs.len(),
                        bs.len()
                    )));
                }
                for (b, &w) in bs.iter().zip(expr_coeffs) {
                    out.iter_mut().zip(&b.deformation).for_each(|(o, d)| *o += w * d);
                }
            }
        }
        Ok(out)
    }

    /// Shape instance as vertices; see [`FaceSpace::instance_flat`].
    pub fn instance(&self, coeffs: &[f64], expr_coeffs: &[f64]) -> Result<Vec<[f64; 3]>, FaceSpaceError> {
        Ok(to_vertices(&self.instance_flat(coeffs, expr_coeffs)?))
    }

    /// Projection of a full shape (`3N`, vertex-major) onto the model, no prior:
    /// `α = Uᵀ(x − μ) / √λ` (eos `PcaModel::project`).
    pub fn project_shape(&self, x: &[f64]) -> Result<Vec<f64>, FaceSpaceError> {
        if x.len() != self.mean.len() {
            return Err(arg_err(format!("shape length {} ≠ model dimension {}", x.len(), self.mean.len())));
        }
        Ok((0..self.num_components())
            .map(|k| {
                let c = self.orthonormal_basis.column(k);
                let dot: f64 = x.iter().zip(&self.mean).zip(c.iter()).map(|((x, m), u)| (x - m) * u).sum();
                dot / self.eigenvalues[k].sqrt()
            })
            .collect())
    }
}

/// Flat `[x0 y0 z0 ...]` to vertices (a trailing partial vertex is dropped).
pub fn to_vertices(flat: &[f64]) -> Vec<[f64; 3]> {
    flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

/// Wavefront OBJ text of a mesh, as eos `write_obj` lays it out: `v x y z`, then, when
/// `texcoords` is given, `vt u (1 − v)` (eos v points down, OBJ up) and `f a/a b/b c/c`
/// (uv index = vertex index), else `f a b c`; indices 1-based. Numbers are written with
/// Rust's shortest round-trip formatting of the f64 value.
pub fn write_obj(vertices: &[[f64; 3]], texcoords: Option<&[[f64; 2]]>, triangles: &[[u32; 3]]) -> String {
    use std::fmt::Write;
    let mut s = String::with_capacity(vertices.len() * 40 + triangles.len() * 30);
    for v in vertices {
        let _ = writeln!(s, "v {} {} {}", v[0], v[1], v[2]);
    }
    if let Some(uv) = texcoords {
        for t in uv {
            let _ = writeln!(s, "vt {} {}", t[0], 1.0 - t[1]);
        }
    }
    for t in triangles {
        let (a, b, c) = (t[0] + 1, t[1] + 1, t[2] + 1);
        if texcoords.is_some() {
            let _ = writeln!(s, "f {a}/{a} {b}/{b} {c}/{c}");
        } else {
            let _ = writeln!(s, "f {a} {b} {c}");
        }
    }
    s
}

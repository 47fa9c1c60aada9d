//! Coefficients of the closest face: regularised linear least squares with the PCA prior.
//!
//! # Regularisation
//!
//! Coefficients are the standard-normal shape coefficients `α` of [`FaceSpace`]
//! (face = `μ + U(√λ ∘ α) + E(β)`; `E` the fixed expression part). Every fit minimises
//!
//! ```text
//!     Σᵢ |T(vᵢ(α)) − targetᵢ|²  +  η · Σⱼ αⱼ²          (= η Σⱼ kⱼ²/λⱼ with k = √λ ∘ α)
//! ```
//!
//! where the data term is measured in the **target frame** (after the similarity `T`), over
//! full xyz for point targets ([`fit_points`], [`fit_face_space_points`]) or over heights for a
//! height field ([`fit_face_space`]). This is the MAP estimate under `α ~ N(0, I)` and i.i.d.
//! Gaussian residuals of variance `η` (target units²). Default `η = 1` (1 mm² for a model in
//! mm). The normal equations `(AᵀA + ηI) α = Aᵀb` are solved by Cholesky.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rayon::prelude::*;

use crate::face::align::{Similarity, umeyama};
use crate::face::error::{FaceSpaceError, arg_err};
use crate::face::space::FaceSpace;

/// Settings of the fits.
#[derive(Debug, Clone)]
pub struct FitOptions {
    /// Prior weight `η` (assumed residual variance, target units²). Default 1.0.
    pub eta: f64,
    /// Fit only the first K components (default: all).
    pub num_coefficients: Option<usize>,
    /// Fixed expression coefficients added to every instance (default none).
    pub expression: Vec<f64>,
    /// Fixed shape coefficients (standard-normal) added to every instance: the fitted α are on top of
    /// them and the prior `η|α|²` acts on the fitted part only. With `num_coefficients: Some(0)` the
    /// fit keeps this face and fits only the pose (and the [`Trend`]). Default none.
    pub shape: Vec<f64>,
    /// Alternations of alignment and fit (default 8).
    pub iterations: usize,
    /// Re-estimate the similarity between fits (default true).
    pub realign: bool,
    /// Alignment estimates scale (default true).
    pub with_scale: bool,
    /// Vertices that may be used (default: all).
    pub vertex_mask: Option<Vec<bool>>,
    /// Heights: a vertex is used only where its normal, in the target frame, has z > this
    /// (faces the height field's viewer). Default 0.2.
    pub min_normal_z: f64,
    /// Heights: drop vertices whose |height residual| exceeds `trim ·` the median |residual|
    /// (0 = keep all). Default 4.
    pub trim: f64,
    /// Heights: minimum residual threshold for the trimming (target units). Default 0.5.
    pub trim_floor: f64,
    /// Heights: step of the central differences for the height field's slope (target units).
    /// Default 0.5.
    pub gradient_step: f64,
    /// Stop when the RMS changes by less than this fraction (heights: or when no coefficient
    /// moves by more than 1e-6). Default 1e-9.
    pub tolerance: f64,
    /// Heights: the range the similarity's scale is kept in (each step's scale clamped to it, about the
    /// samples' centre). Default none.
    pub scale_range: Option<[f64; 2]>,
    /// Heights: also fit a smooth bend of the height field that no face explains, a [`Trend`] (the
    /// heights of a relief's perceived surface are the source's bent by its flattened outline). Default
    /// false.
    pub trend: bool,
    /// Heights with `trend`: the highest degree of its polynomial, 2 (a quadratic bend) or more; a higher
    /// degree follows more of a bend but also more of a face's own shape, so it suits a fit whose shape is
    /// known. Default 2.
    pub trend_degree: i32,
}

/// A smooth bend of a height field, `Σ τₖ φₖ(u, v)` with `φ` the monomials `uᵃ vᵇ` of degree 2 to
/// `degree` (`u², uv, v²`, then `u³, u²v, …`), `u = (x − cx) / L`, `v = (y − cy) / L` (the constant and
/// linear parts are the pose's).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Trend {
    /// `(cx, cy)`.
    pub centre: [f64; 2],
    /// `L`.
    pub length: f64,
    /// The highest degree (2: a quadratic bend).
    pub degree: i32,
    /// `τ`, one per monomial.
    pub coefficients: Vec<f64>,
}

/// The exponents `(a, b)` of the trend's monomials of degree 2 to `degree`, in order.
fn trend_exponents(degree: i32) -> impl Iterator<Item = (i32, i32)> {
    (2..=degree).flat_map(|d| (0..=d).map(move |b| (d - b, b)))
}

impl Trend {
    fn uv(&self, x: f64, y: f64) -> (f64, f64) {
        ((x - self.centre[0]) / self.length, (y - self.centre[1]) / self.length)
    }
    /// `φ(u, v)` at `(x, y)`.
    pub fn basis(&self, x: f64, y: f64) -> Vec<f64> {
        let (u, v) = self.uv(x, y);
        trend_exponents(self.degree).map(|(a, b)| u.powi(a) * v.powi(b)).collect()
    }
    /// The bend at `(x, y)`.
    pub fn at(&self, x: f64, y: f64) -> f64 {
        self.basis(x, y).iter().zip(&self.coefficients).map(|(f, t)| f * t).sum()
    }
    /// Its slope at `(x, y)`.
    fn slope(&self, x: f64, y: f64) -> [f64; 2] {
        let (u, v) = self.uv(x, y);
        let p = |e: i32, t: f64| if e == 0 { 0.0 } else { f64::from(e) * t.powi(e - 1) };
        trend_exponents(self.degree).zip(&self.coefficients).fold([0.0; 2], |[gx, gy], ((a, b), t)| {
            [gx + t * p(a, u) * v.powi(b) / self.length, gy + t * u.powi(a) * p(b, v) / self.length]
        })
    }
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            eta: 1.0,
            num_coefficients: None,
            expression: Vec::new(),
            shape: Vec::new(),
            iterations: 8,
            realign: true,
            with_scale: true,
            vertex_mask: None,
            min_normal_z: 0.2,
            trim: 4.0,
            trim_floor: 0.5,
            gradient_step: 0.5,
            tolerance: 1e-9,
            scale_range: None,
            trend: false,
            trend_degree: 2,
        }
    }
}

/// Outcome of an alternating fit.
#[derive(Debug, Clone)]
pub struct FitResult {
    /// Standard-normal shape coefficients α (length K).
    pub coefficients: Vec<f64>,
    /// Model → target similarity.
    pub transform: Similarity,
    /// RMS residual (target units) at the start (α = 0, initial transform) and at the end.
    pub rms_before: f64,
    /// RMS residual at the end.
    pub rms_after: f64,
    /// Alternations done.
    pub iterations: usize,
    /// Vertices used in the last fit.
    pub vertices_used: usize,
    /// Heights with [`FitOptions::trend`]: the bend of the height field fitted with the face (the face
    /// explains `h − trend`).
    pub trend: Option<Trend>,
}

struct Ctx<'a> {
    fs: &'a FaceSpace,
    r: DMatrix<f64>, // 3N × K rescaled basis
    base: Vec<f64>,  // μ + E(β)
    k: usize,
}

impl<'a> Ctx<'a> {
    fn new(fs: &'a FaceSpace, o: &FitOptions) -> Result<Self, FaceSpaceError> {
        let m = fs.num_components();
        let k = o.num_coefficients.unwrap_or(m);
        if k > m {
            return Err(arg_err(format!("{k} coefficients requested, the model has {m}")));
        }
        if !(o.eta >= 0.0 && o.eta.is_finite()) {
            return Err(arg_err("eta must be finite and ≥ 0"));
        }
        if let Some(mask) = &o.vertex_mask
            && mask.len() != fs.vertex_count()
        {
            return Err(arg_err(format!(
                "vertex mask has {} entries for {} vertices",
                mask.len(),
                fs.vertex_count()
            )));
        }
        if o.shape.iter().any(|a| !a.is_finite()) {
            return Err(arg_err("fixed shape coefficients must be finite"));
        }
        let base = fs.instance_flat(&o.shape, &o.expression)?;
        let full = fs.rescaled_basis();
        let r = if k == m { full } else { full.columns(0, k).into_owned() };
        Ok(Ctx { fs, r, base, k })
    }
    fn vertex(&self, i: usize, a: &[f64]) -> Vector3<f64> {
        let mut v = Vector3::new(self.base[3 * i], self.base[3 * i + 1], self.base[3 * i + 2]);
        for (j, &aj) in a.iter().enumerate() {
            v += Vector3::new(self.r[(3 * i, j)], self.r[(3 * i + 1, j)], self.r[(3 * i + 2, j)]) * aj;
        }
        v
    }
    /// Every vertex of the instance α: `base + R α`, one matrix–vector product.
    fn vertices(&self, a: &[f64]) -> Vec<[f64; 3]> {
        let mut flat = DVector::from_column_slice(&self.base);
        if !a.is_empty() {
            flat.gemv(1.0, &self.r.columns(0, a.len()), &DVector::from_column_slice(a), 1.0);
        }
        flat.as_slice().chunks_exact(3).map(|v| [v[0], v[1], v[2]]).collect()
    }
    /// Rows 3i..3i+3 of R, first K columns, as a 3 × K matrix.
    fn block(&self, i: usize) -> DMatrix<f64> {
        self.r.rows(3 * i, 3).into_owned()
    }
}

fn solve(mut ata: DMatrix<f64>, atb: DVector<f64>, eta: f64) -> Result<Vec<f64>, FaceSpaceError> {
    for j in 0..ata.nrows() {
        ata[(j, j)] += eta;
    }
    let ch = ata.cholesky().ok_or_else(|| arg_err("least-squares system is singular (use eta > 0)"))?;
    Ok(ch.solve(&atb).iter().copied().collect())
}

fn check_targets(fs: &FaceSpace, targets: &[(usize, [f64; 3])]) -> Result<(), FaceSpaceError> {
    if let Some((i, _)) = targets.iter().find(|(i, _)| *i >= fs.vertex_count()) {
        return Err(arg_err(format!("target vertex {i} ≥ vertex count {}", fs.vertex_count())));
    }
    if targets.iter().any(|(_, p)| p.iter().any(|x| !x.is_finite())) {
        return Err(arg_err("target points must be finite"));
    }
    Ok(())
}

fn fit_points_ctx(
    c: &Ctx,
    targets: &[(usize, [f64; 3])],
    t: &Similarity,
    eta: f64,
) -> Result<Vec<f64>, FaceSpaceError> {
    // |T(v) − x|² = s² |v − T⁻¹x|², so in the model frame the prior weight is η / s².
    let inv = t.inverse();
    let mut ata = DMatrix::zeros(c.k, c.k);
    let mut atb = DVector::zeros(c.k);
    for &(i, x) in targets {
        let y = Vector3::from(inv.apply(x));
        let b = y - Vector3::new(c.base[3 * i], c.base[3 * i + 1], c.base[3 * i + 2]);
        let a = c.block(i);
        ata += a.transpose() * &a;
        atb += a.transpose() * DVector::from_column_slice(b.as_slice());
    }
    solve(ata, atb, eta / (t.scale * t.scale))
}

/// Regularised fit of α to 3-D target points in correspondence (`(vertex, point)`), with the
/// model mapped by the fixed similarity `transform` (use [`Similarity::identity`] for targets
/// in the model frame). Ignores the alternation settings of `opts`.
pub fn fit_points(
    fs: &FaceSpace,
    targets: &[(usize, [f64; 3])],
    transform: &Similarity,
    opts: &FitOptions,
) -> Result<Vec<f64>, FaceSpaceError> {
    check_targets(fs, targets)?;
    let c = Ctx::new(fs, opts)?;
    fit_points_ctx(&c, targets, transform, opts.eta)
}

fn rms_points(c: &Ctx, targets: &[(usize, [f64; 3])], t: &Similarity, a: &[f64]) -> f64 {
    let s: f64 = targets
        .iter()
        .map(|&(i, x)| (Vector3::from(t.apply(c.vertex(i, a).into())) - Vector3::from(x)).norm_squared())
        .sum();
    (s / targets.len().max(1) as f64).sqrt()
}

/// Pose-parameter derivatives of a transformed point `p` (about the centre `c`): rotation ω
/// (3), translation (3), then scale (1) when `with_scale`.
fn pose_columns(p: &Vector3<f64>, c: &Vector3<f64>, with_scale: bool) -> Vec<Vector3<f64>> {
    let q = p - c;
    let mut cols = vec![
        Vector3::new(0.0, -q.z, q.y),
        Vector3::new(q.z, 0.0, -q.x),
        Vector3::new(-q.y, q.x, 0.0),
        Vector3::x(),
        Vector3::y(),
        Vector3::z(),
    ];
    if with_scale {
        cols.push(q);
    }
    cols
}

/// Accumulates one Gauss–Newton step of `min |r + J δ|² + η |α + δα|²` over (α, pose).
struct Normal {
    k: usize,
    np: usize,
    ata: DMatrix<f64>,
    atb: DVector<f64>,
}

impl Normal {
    fn new(k: usize, np: usize) -> Self {
        Normal { k, np, ata: DMatrix::zeros(k + np, k + np), atb: DVector::zeros(k + np) }
    }
    /// Adds the rows of a Jacobian `j` (one per residual) and their residuals `r`:
    /// `AᵀA += jᵀj`, `Aᵀb −= jᵀr`, by matrix products (the blocked product of the explicit
    /// transpose is several times faster than one of column dot products). The two halves of the rows
    /// are multiplied in parallel, and added in a fixed order.
    fn add_rows(&mut self, j: &DMatrix<f64>, r: &DVector<f64>) {
        let jt = j.transpose();
        let half = j.nrows() / 2;
        let product = |start: usize, len: usize| {
            let mut part = DMatrix::zeros(jt.nrows(), jt.nrows());
            part.gemm(1.0, &jt.columns(start, len), &j.rows(start, len), 0.0);
            part
        };
        let (first, second) = rayon::join(|| product(0, half), || product(half, j.nrows() - half));
        self.ata += first;
        self.ata += second;
        self.atb.gemv(-1.0, &jt, r, 1.0);
    }
    fn add(&mut self, row: &[f64], r: f64) {
        let n = self.k + self.np;
        for a in 0..n {
            if row[a] == 0.0 {
                continue;
            }
            self.atb[a] -= row[a] * r;
            for b in a..n {
                self.ata[(a, b)] += row[a] * row[b];
            }
        }
    }
    /// Solves; returns (δα, δpose).
    fn solve(mut self, alpha: &[f64], eta: f64) -> Result<(Vec<f64>, Vec<f64>), FaceSpaceError> {
        let n = self.k + self.np;
        for a in 0..n {
            for b in 0..a {
                self.ata[(a, b)] = self.ata[(b, a)];
            }
        }
        for (j, &aj) in alpha.iter().enumerate() {
            self.ata[(j, j)] += eta;
            self.atb[j] -= eta * aj;
        }
        let pose_trace: f64 = (self.k..n).map(|j| self.ata[(j, j)]).sum::<f64>() / self.np.max(1) as f64;
        for j in self.k..n {
            self.ata[(j, j)] += 1e-12 * pose_trace;
        }
        let d = self
            .ata
            .cholesky()
            .ok_or_else(|| arg_err("least-squares system is singular (use eta > 0)"))?
            .solve(&self.atb);
        Ok((d.rows(0, self.k).iter().copied().collect(), d.rows(self.k, self.np).iter().copied().collect()))
    }
}

/// The pose update `p ↦ (1 + ds) Rot(ω) (p − c) + c + dt`, applied after `t`.
fn update_pose(t: &Similarity, d: &[f64], c: &Vector3<f64>) -> Similarity {
    if d.is_empty() {
        return *t;
    }
    let rot = nalgebra::Rotation3::new(Vector3::new(d[0], d[1], d[2])).into_inner();
    let ds = if d.len() > 6 { 1.0 + d[6] } else { 1.0 };
    let dt = Vector3::new(d[3], d[4], d[5]);
    Similarity { scale: ds, rotation: rot, translation: c + dt - rot * c * ds }.compose(t)
}

/// Fit to 3-D points in correspondence with an unknown pose: Umeyama alignment of the mean
/// onto the targets, then joint Gauss–Newton steps on (α, similarity) for the regularised
/// objective of the module doc, `opts.iterations` times or until the RMS settles. With
/// `realign = false` the pose stays at the Umeyama start.
pub fn fit_face_space_points(
    fs: &FaceSpace,
    targets: &[(usize, [f64; 3])],
    opts: &FitOptions,
) -> Result<FitResult, FaceSpaceError> {
    check_targets(fs, targets)?;
    let c = Ctx::new(fs, opts)?;
    let targets: Vec<(usize, [f64; 3])> = match &opts.vertex_mask {
        Some(m) => targets.iter().copied().filter(|(i, _)| m[*i]).collect(),
        None => targets.to_vec(),
    };
    let dst: Vec<[f64; 3]> = targets.iter().map(|t| t.1).collect();
    let src: Vec<[f64; 3]> = targets.iter().map(|&(i, _)| c.vertex(i, &[]).into()).collect();
    let mut t = umeyama(&src, &dst, None, opts.with_scale)?;
    let mut a = vec![0.0; c.k];
    let rms_before = rms_points(&c, &targets, &t, &a);
    let mut rms = rms_before;
    let mut iterations = 0;
    let np = if !opts.realign {
        0
    } else if opts.with_scale {
        7
    } else {
        6
    };
    for _ in 0..opts.iterations.max(1) {
        iterations += 1;
        let ps: Vec<Vector3<f64>> =
            targets.iter().map(|&(i, _)| Vector3::from(t.apply(c.vertex(i, &a).into()))).collect();
        let centre = ps.iter().sum::<Vector3<f64>>() / ps.len().max(1) as f64;
        let sr: Matrix3<f64> = t.rotation * t.scale;
        let mut ne = Normal::new(c.k, np);
        let mut row = vec![0.0; c.k + np];
        for ((&(i, x), p), _) in targets.iter().zip(&ps).zip(0..) {
            let ja = sr * c.block(i); // 3 × K
            let pc = if np > 0 { pose_columns(p, &centre, opts.with_scale) } else { Vec::new() };
            for d in 0..3 {
                for j in 0..c.k {
                    row[j] = ja[(d, j)];
                }
                for (j, col) in pc.iter().enumerate() {
                    row[c.k + j] = col[d];
                }
                ne.add(&row, p[d] - x[d]);
            }
        }
        let (da, dp) = ne.solve(&a, opts.eta)?;
        a.iter_mut().zip(&da).for_each(|(a, d)| *a += d);
        t = update_pose(&t, &dp, &centre);
        let r = rms_points(&c, &targets, &t, &a);
        let done = (rms - r).abs() <= opts.tolerance * r.max(f64::MIN_POSITIVE);
        rms = r;
        if done {
            break;
        }
    }
    Ok(FitResult {
        coefficients: a,
        transform: t,
        rms_before,
        rms_after: rms,
        iterations,
        vertices_used: targets.len(),
        trend: None,
    })
}

/// Area-weighted vertex normals (unnormalised sums of triangle normals).
pub fn vertex_normals(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> Vec<[f64; 3]> {
    let mut n = vec![Vector3::zeros(); vertices.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| Vector3::from(vertices[i as usize]));
        let f = (b - a).cross(&(c - a));
        for &i in t {
            n[i as usize] += f;
        }
    }
    n.into_iter().map(|v| v.try_normalize(0.0).unwrap_or_default().into()).collect()
}

struct Sample {
    i: usize,
    p: Vector3<f64>, // transformed vertex
    h: f64,          // the height, less the trend
    g: [f64; 2],     // its slope
}

fn sample_heights<F: Fn(f64, f64) -> Option<f64> + Sync>(
    c: &Ctx,
    height: &F,
    t: &Similarity,
    a: &[f64],
    o: &FitOptions,
    trim: bool,
    trend: Option<&Trend>,
) -> Vec<Sample> {
    let verts = c.vertices(a);
    let normals = vertex_normals(&verts, &c.fs.triangles);
    let e = o.gradient_step;
    let sample = |(i, v): (usize, &[f64; 3])| -> Option<Sample> {
        if o.vertex_mask.as_ref().is_some_and(|m| !m[i]) {
            return None;
        }
        let nz = (t.rotation * Vector3::from(normals[i])).z;
        if nz <= o.min_normal_z {
            return None;
        }
        let p = Vector3::from(t.apply(*v));
        let h = height(p.x, p.y).filter(|h| h.is_finite())?;
        let d = |dx: f64, dy: f64| {
            let f = height(p.x + dx, p.y + dy).filter(|h| h.is_finite());
            let b = height(p.x - dx, p.y - dy).filter(|h| h.is_finite());
            match (f, b) {
                (Some(f), Some(b)) => Some((f - b) / (2.0 * e)),
                (Some(f), None) => Some((f - h) / e),
                (None, Some(b)) => Some((h - b) / e),
                (None, None) => None,
            }
        };
        let (bend, slope) = trend.map_or((0.0, [0.0; 2]), |t| (t.at(p.x, p.y), t.slope(p.x, p.y)));
        Some(Sample { i, p, h: h - bend, g: [d(e, 0.0)? - slope[0], d(0.0, e)? - slope[1]] })
    };
    // Vertices in parallel, kept in their order.
    let mut out: Vec<Sample> = verts.par_iter().enumerate().filter_map(sample).collect();
    if trim && o.trim > 0.0 && out.len() > 8 {
        let mut r: Vec<f64> = out.iter().map(|s| (s.h - s.p.z).abs()).collect();
        let m = r.len() / 2;
        r.select_nth_unstable_by(m, f64::total_cmp);
        let lim = (o.trim * r[m]).max(o.trim_floor);
        out.retain(|s| (s.h - s.p.z).abs() <= lim);
    }
    out
}

fn rms_heights(s: &[Sample]) -> f64 {
    (s.iter().map(|s| (s.h - s.p.z).powi(2)).sum::<f64>() / s.len().max(1) as f64).sqrt()
}

/// One joint Gauss–Newton step on (α, pose) for the height residuals `r = z − h(x, y)`.
fn heights_step(
    c: &Ctx,
    s: &[Sample],
    t: &Similarity,
    a: &[f64],
    o: &FitOptions,
    trend: Option<&Trend>,
) -> Result<(Vec<f64>, Similarity, Vec<f64>), FaceSpaceError> {
    let n_pose = if !o.realign {
        0
    } else if o.with_scale {
        7
    } else {
        6
    };
    let np = n_pose + trend.map_or(0, |t| t.coefficients.len());
    let centre = s.iter().fold(Vector3::zeros(), |acc, s| acc + s.p) / s.len().max(1) as f64;
    let sr: Matrix3<f64> = t.rotation * t.scale;
    let mut ne = Normal::new(c.k, np);
    // d(z − h(x, y))/dp = (−gx, −gy, 1): moving a vertex sideways on a slope changes r too.
    let w: Vec<Vector3<f64>> =
        s.iter().map(|smp| (sr.row(2) - sr.row(0) * smp.g[0] - sr.row(1) * smp.g[1]).transpose()).collect();
    // The Jacobian, one row per sample, filled column by column (each basis column is contiguous).
    let mut jac = DMatrix::zeros(s.len(), c.k + np);
    if !s.is_empty() {
        jac.as_mut_slice().par_chunks_mut(s.len()).take(c.k).enumerate().for_each(|(j, column)| {
            let basis = c.r.column(j);
            for ((v, smp), w) in column.iter_mut().zip(s).zip(&w) {
                let i = 3 * smp.i;
                *v = w.x * basis[i] + w.y * basis[i + 1] + w.z * basis[i + 2];
            }
        });
    }
    if np > 0 {
        for (n, smp) in s.iter().enumerate() {
            let (gx, gy) = (smp.g[0], smp.g[1]);
            if n_pose > 0 {
                for (k, col) in pose_columns(&smp.p, &centre, o.with_scale).iter().enumerate() {
                    jac[(n, c.k + k)] = col.z - gx * col.x - gy * col.y;
                }
            }
            if let Some(t) = trend {
                for (k, f) in t.basis(smp.p.x, smp.p.y).into_iter().enumerate() {
                    jac[(n, c.k + n_pose + k)] = f;
                }
            }
        }
    }
    let res = DVector::from_iterator(s.len(), s.iter().map(|smp| smp.p.z - smp.h));
    ne.add_rows(&jac, &res);
    let (da, dp) = ne.solve(a, o.eta)?;
    let a2 = a.iter().zip(&da).map(|(a, d)| a + d).collect();
    let dt = if trend.is_some() { dp[n_pose..].to_vec() } else { Vec::new() };
    Ok((a2, update_pose(t, &dp[..n_pose], &centre), dt))
}

/// A similarity with its scale clamped to a range, about the centre of the samples (their placed points
/// stay where they were, up to the change of scale).
fn clamp_scale(t: Similarity, s: &[Sample], range: Option<[f64; 2]>) -> Similarity {
    let Some([lo, hi]) = range else { return t };
    let clamped = t.scale.clamp(lo, hi);
    if clamped == t.scale || s.is_empty() {
        return t;
    }
    let centre = s.iter().fold(Vector3::zeros(), |acc, s| acc + s.p) / s.len() as f64;
    let f = clamped / t.scale;
    Similarity { scale: clamped, rotation: t.rotation, translation: centre + (t.translation - centre) * f }
}

/// Fits α (and re-fits the alignment) to a height field `height(x, y)` (in the target frame;
/// `None` outside its footprint), starting from the model → target similarity `initial`.
///
/// Each iteration re-selects the vertices, samples the heights under them and takes one joint
/// Gauss–Newton step on α and (if `realign`) the similarity, for the regularised objective
/// `Σ (zᵢ − h(xᵢ, yᵢ))² + η|α|²` over the transformed vertices: the z components of the
/// model vertices against the heights under their (x, y). The Jacobian includes the height
/// slope (`∂r/∂θ = ∂z/∂θ − ∇h · ∂(x, y)/∂θ`): with (x, y) frozen, steep regions (nose, cheek
/// sides) make the z-only iteration diverge. Used vertices: in `vertex_mask`, inside the footprint, normal z
/// above `min_normal_z`, and (after trimming) residual within `trim ·` median.
pub fn fit_face_space<F: Fn(f64, f64) -> Option<f64> + Sync>(
    fs: &FaceSpace,
    height: F,
    initial: &Similarity,
    opts: &FitOptions,
) -> Result<FitResult, FaceSpaceError> {
    let c = Ctx::new(fs, opts)?;
    if opts.gradient_step.is_nan() || opts.gradient_step <= 0.0 {
        return Err(arg_err("gradient_step must be > 0"));
    }
    if opts.trend && !(2..=8).contains(&opts.trend_degree) {
        return Err(arg_err("trend_degree must be 2 to 8"));
    }
    let mut a = vec![0.0; c.k];
    let mut t = *initial;
    let first = sample_heights(&c, &height, &t, &a, opts, false, None);
    if first.len() < 8 {
        return Err(arg_err(format!("only {} model vertices fall on the height field", first.len())));
    }
    let mut trend = opts.trend.then(|| {
        let n = first.len() as f64;
        let centre = first.iter().fold([0.0; 2], |c, s| [c[0] + s.p.x / n, c[1] + s.p.y / n]);
        let r2 =
            first.iter().map(|s| (s.p.x - centre[0]).powi(2) + (s.p.y - centre[1]).powi(2)).sum::<f64>() / n;
        let coefficients = vec![0.0; trend_exponents(opts.trend_degree).count()];
        Trend { centre, length: r2.sqrt().max(f64::MIN_POSITIVE), degree: opts.trend_degree, coefficients }
    });
    let rms_before = rms_heights(&first);
    let mut rms = rms_before;
    let mut iterations = 0;
    let mut used = first.len();
    let mut s = sample_heights(&c, &height, &t, &a, opts, true, trend.as_ref());
    for _ in 0..opts.iterations.max(1) {
        iterations += 1;
        if s.len() < 8 {
            return Err(arg_err(format!("only {} usable vertices left", s.len())));
        }
        let (a2, t2, dt) = heights_step(&c, &s, &t, &a, opts, trend.as_ref())?;
        if let Some(tr) = &mut trend {
            tr.coefficients.iter_mut().zip(dt).for_each(|(c, d)| *c += d);
        }
        let t2 = clamp_scale(t2, &s, opts.scale_range);
        // With no coefficients (a pose-only fit) the step is the pose's: the RMS decides.
        let step =
            a.iter().zip(&a2).map(|(x, y)| (x - y).abs()).fold(if c.k == 0 { 1.0 } else { 0.0 }, f64::max);
        (a, t) = (a2, t2);
        // These samples also start the next iteration.
        s = sample_heights(&c, &height, &t, &a, opts, true, trend.as_ref());
        used = s.len();
        let r = rms_heights(&s);
        // The trimmed vertex set can flicker between iterations: also stop on a tiny step.
        let done = (rms - r).abs() <= opts.tolerance * r.max(f64::MIN_POSITIVE) || step < 1e-6;
        rms = r;
        if done {
            break;
        }
    }
    Ok(FitResult {
        coefficients: a,
        transform: t,
        rms_before,
        rms_after: rms,
        iterations,
        vertices_used: used,
        trend,
    })
}

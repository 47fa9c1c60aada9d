//! Fitting a face space to the 68 iBUG landmarks of a picture (the approach of eos; Aldrian & Smith,
//! "Inverse rendering of faces with a 3D morphable model", 2013; Huber et al., VISAPP 2016).
//!
//! # Conventions
//!
//! * **Model frame** (as the Surrey Face Model): millimetres, +x = the subject's left, +y = up,
//!   +z = out of the face (the face looks along +z).
//! * **Camera frame** (OpenGL style, as eos): +x = image right, +y = image *up*, +z = towards the
//!   viewer; the camera looks along −z of its frame. [`ScaledOrthographic::rotation`] maps model to
//!   camera, `q = R p`; `R = I` is a frontal view (the face looks straight at the camera).
//! * **Image**: pixels, origin at the top-left corner, **y down** (as the `.pts` files):
//!   `u = s·q.x + tx`, `v = ty − s·q.y` ([`project`]). So `(tx, ty)` is where the model origin
//!   (about the nose tip) lands, and the y flip lives in the projection, not in `R`.
//! * **Landmarks**: `points[k]` is iBUG-68 landmark number `k + 1` (1-based iBUG/dlib order).
//!
//! # Algorithm
//!
//! 1. Correspondences: every iBUG number mapped by the [`LandmarkMap`] gives a fixed vertex; the
//!    jaw landmarks (the map's contour lists, 1–8 and 10–17 when the map has none) are instead
//!    matched on each iteration to the nearest *projected* model outline vertex, of the side that
//!    faces the camera (yaw ≥ −7.5°: right side; yaw ≤ 7.5°: left; both when frontal), as eos'
//!    `get_contour_correspondences` does. Numbers without a vertex (61 and 65, the inner mouth
//!    corners, in `ibug_to_sfm.txt`) are skipped.
//! 2. Camera: affine camera by linear least squares on normalised points (Hartley & Zisserman,
//!    Alg. 7.2: 2-D points to centroid 0 / mean distance √2, 3-D points to centroid 0 / mean distance
//!    √3), then the closest scaled-orthographic camera (SVD `M = U Σ Vᵀ` of the 2×3 part: rows
//!    `U Vᵀ`, scale `(σ₁ + σ₂)/2`, third row = cross product of the first two, so `det R = +1`),
//!    the least-squares translation for that `s, R`, and a few damped Gauss–Newton steps on the
//!    reprojection error of `(s, R, t)` (the affine optimum is not the scaled-orthographic one once
//!    the data is noisy).
//! 3. Shape (camera fixed): the projected landmark positions are linear in the coefficients, and
//!    ```text
//!    E(α, β) = Σ_i |x_i − x̂_i(α, β)|²  +  λ_shape · Σ_k α_k²  +  λ_expression · Σ_j β_j²     [px²]
//!    ```
//!    is minimised exactly (α in standard deviations, so `λ_shape` is the MAP weight of a landmark
//!    noise variance of `λ_shape` px² against the `N(0, I)` prior). Identity and expression are
//!    solved *jointly*; blendshape weights are constrained `β ≥ 0` (active-set NNLS, as eos' NNLS
//!    blendshape fit); a PCA expression model's coefficients are free, prior `λ_expression |β|²`.
//! 4. Steps 1–3 alternate `iterations` times (stopping early when the cost no longer changes). When the
//!    jaw is matched to the outline, the alternation is run a second time after a first pass of steps 2–3
//!    on the fixed correspondences alone, and the run with the lower cost is kept: the nearest outline
//!    vertices are only the right ones once the face is close (an open mouth's chin matched on the mean's
//!    closed one is a fixed point 4 px off on a noise-free synthetic picture of surprise).
//!
//! The fitted face is `space.instance(&fit.shape, &fit.expression)`.
//!
//! # Defaults and what they trade
//!
//! All 63 components, `λ_shape = λ_expression = 0.3 px²`, 5 iterations. 2-D landmarks constrain
//! depth poorly: a weaker prior or more components lower the reprojection error (the Mona Lisa
//! test: 3.6 % of the inter-ocular distance with 20 components, 2.8 % with 63 at 0.3 px²) but
//! identify the coefficients less well (a synthetic face of 10 known coefficients: 3.5 % error
//! fitting 20, 17 % fitting 63). eos' own prior (λ = 3 with σ² = 3 px², i.e. about 9 px² here)
//! is stronger. `λ` is in pixels², so the same value is relatively weaker for a larger face.

use std::collections::HashMap;

use nalgebra::{
    DMatrix, DVector, Matrix2x1, Matrix2x3, Matrix3, Rotation3, SMatrix, SVector, Vector2, Vector3,
};

use crate::face::align::LandmarkMap;
use crate::face::error::FaceSpaceError;
use crate::face::space::{Expression, FaceSpace};

/// Number of iBUG landmarks a fit expects.
pub const IBUG_LANDMARKS: usize = 68;

/// eos' `frontal_range_threshold`: within ±7.5° of yaw both outlines are matched.
pub const FRONTAL_RANGE_DEG: f64 = 7.5;

fn err(s: impl Into<String>) -> FaceSpaceError {
    FaceSpaceError::Argument(s.into())
}

/// Settings of [`fit_landmarks`].
#[derive(Debug, Clone, PartialEq)]
pub struct LandmarkFitOptions {
    /// Leading shape components fitted (default 63, all of the Surrey model's, as eos; a larger
    /// number is clamped to the model's count).
    pub shape_coefficients: usize,
    /// Fit the expression model too, when the space has one (default true; ignored without one).
    pub fit_expressions: bool,
    /// Camera/shape alternations, at most (default 5, as eos).
    pub iterations: usize,
    /// `λ_shape` in px² (default 0.3): weight of `Σ α_k²` against the squared pixel residuals.
    pub lambda_shape: f64,
    /// `λ_expression` in px² (default 0.3): weight of `Σ β_j²`.
    pub lambda_expression: f64,
    /// Match the jaw landmarks to the model outline (default true; needs `contours`).
    pub use_contours: bool,
}

impl Default for LandmarkFitOptions {
    fn default() -> Self {
        LandmarkFitOptions {
            shape_coefficients: 63,
            fit_expressions: true,
            iterations: 5,
            lambda_shape: 0.3,
            lambda_expression: 0.3,
            use_contours: true,
        }
    }
}

/// A scaled-orthographic (weak-perspective) camera: `u = s·(R p).x + tx`, `v = ty − s·(R p).y`
/// (image y down; see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaledOrthographic {
    /// Pixels per model unit (px/mm).
    pub scale: f64,
    /// Model → camera rotation (camera frame: x right, y up, z towards the viewer).
    pub rotation: Matrix3<f64>,
    /// Image x of the model origin, px.
    pub tx: f64,
    /// Image y (down) of the model origin, px.
    pub ty: f64,
}

impl ScaledOrthographic {
    /// `R = Rz(roll) · Rx(pitch) · Ry(yaw)` (angles in degrees, about the camera axes).
    /// Positive yaw turns the face to the viewer's right (the subject's left, eos' sign), positive
    /// pitch turns it down, positive roll turns it counter-clockwise as seen in the picture.
    pub fn from_euler_deg(yaw: f64, pitch: f64, roll: f64, scale: f64, tx: f64, ty: f64) -> Self {
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), roll.to_radians())
            * Rotation3::from_axis_angle(&Vector3::x_axis(), pitch.to_radians())
            * Rotation3::from_axis_angle(&Vector3::y_axis(), yaw.to_radians());
        ScaledOrthographic { scale, rotation: *r.matrix(), tx, ty }
    }

    /// `(yaw, pitch, roll)` in degrees, the inverse of [`ScaledOrthographic::from_euler_deg`].
    pub fn euler_deg(&self) -> (f64, f64, f64) {
        let r = &self.rotation;
        let pitch = r[(2, 1)].clamp(-1.0, 1.0).asin();
        let yaw = (-r[(2, 0)]).atan2(r[(2, 2)]);
        let roll = (-r[(0, 1)]).atan2(r[(1, 1)]);
        (yaw.to_degrees(), pitch.to_degrees(), roll.to_degrees())
    }

    /// The direction the camera looks along, in model coordinates (`−Rᵀ e_z`).
    pub fn view_direction(&self) -> [f64; 3] {
        let d = -self.rotation.row(2).transpose();
        [d.x, d.y, d.z]
    }

    /// Image position of a model point (same as [`project`]).
    pub fn project(&self, p: [f64; 3]) -> [f64; 2] {
        project(self, p)
    }
}

/// Image position (px, y down) of a model point: `[s·(R p).x + tx, ty − s·(R p).y]`.
pub fn project(camera: &ScaledOrthographic, p: [f64; 3]) -> [f64; 2] {
    let q = camera.rotation * Vector3::from(p);
    [camera.scale * q.x + camera.tx, camera.ty - camera.scale * q.y]
}

/// Result of [`fit_landmarks`].
#[derive(Debug, Clone, PartialEq)]
pub struct LandmarkFit {
    /// The fitted camera.
    pub camera: ScaledOrthographic,
    /// Shape coefficients α in standard deviations (`shape_coefficients` of them).
    pub shape: Vec<f64>,
    /// Expression coefficients (blendshape weights ≥ 0, or PCA coefficients in standard deviations);
    /// empty when expressions were not fitted.
    pub expression: Vec<f64>,
    /// RMS landmark reprojection error over the used landmarks, px.
    pub reprojection_rms_px: f64,
    /// Mean landmark reprojection error over the used landmarks, px.
    pub reprojection_mean_px: f64,
    /// Per iBUG landmark (68, index k = number k + 1): reprojection error in px, NaN when unused.
    pub per_landmark_px: Vec<f64>,
    /// Per iBUG landmark: the vertex it was matched to in the final iteration (`None`: unused).
    pub landmark_vertices: Vec<Option<u32>>,
    /// Camera/shape alternations done.
    pub iterations: usize,
    /// Landmarks used in the final iteration.
    pub used_landmarks: usize,
}

/// Internal camera in the y-up image frame: `x' = s R₂ p + t` with `x' = (u, −v)`.
#[derive(Debug, Clone, Copy)]
struct Cam {
    s: f64,
    r: Matrix3<f64>,
    t: Vector2<f64>,
}

impl Cam {
    fn apply(&self, p: &Vector3<f64>) -> Vector2<f64> {
        let q = self.r * p;
        Vector2::new(q.x, q.y) * self.s + self.t
    }
    fn public(&self) -> ScaledOrthographic {
        ScaledOrthographic { scale: self.s, rotation: self.r, tx: self.t.x, ty: -self.t.y }
    }
    fn yaw_deg(&self) -> f64 {
        (-self.r[(2, 0)]).atan2(self.r[(2, 2)]).to_degrees()
    }
    fn cost(&self, x: &[Vector2<f64>], p: &[Vector3<f64>]) -> f64 {
        x.iter().zip(p).map(|(x, p)| (x - self.apply(p)).norm_squared()).sum()
    }
}

fn centroid_and_spread<const D: usize>(v: &[SVector<f64, D>]) -> (SVector<f64, D>, f64) {
    let n = v.len() as f64;
    let c = v.iter().fold(SVector::<f64, D>::zeros(), |a, b| a + b) / n;
    let d = v.iter().map(|p| (p - c).norm()).sum::<f64>() / n;
    (c, d)
}

/// Affine camera by normalised linear least squares, then the closest scaled-orthographic camera
/// and a Gauss–Newton refinement. `x` in the y-up frame.
fn estimate_camera(x: &[Vector2<f64>], p: &[Vector3<f64>]) -> Result<Cam, FaceSpaceError> {
    let n = x.len();
    if n < 4 {
        return Err(err(format!(
            "degenerate configuration: {n} correspondences, the camera needs at least 4"
        )));
    }
    let (c2, d2) = centroid_and_spread(x);
    let (c3, d3) = centroid_and_spread(p);
    if !(d2 > 0.0 && d2.is_finite()) {
        return Err(err("degenerate configuration: all image landmarks coincide"));
    }
    if !(d3 > 0.0 && d3.is_finite()) {
        return Err(err("degenerate configuration: all model landmark vertices coincide"));
    }
    let (k2, k3) = (2f64.sqrt() / d2, 3f64.sqrt() / d3);
    let mut a = DMatrix::zeros(n, 4);
    let mut b = DMatrix::zeros(n, 2);
    for i in 0..n {
        let q = (p[i] - c3) * k3;
        let y = (x[i] - c2) * k2;
        a.row_mut(i).copy_from_slice(&[q.x, q.y, q.z, 1.0]);
        b[(i, 0)] = y.x;
        b[(i, 1)] = y.y;
    }
    let svd = a.svd(true, true);
    let (smax, smin) = (svd.singular_values.max(), svd.singular_values.min());
    if smin.is_nan() || smin <= 1e-6 * smax {
        return Err(err(
            "degenerate configuration: the model landmark vertices are (nearly) coplanar, no affine camera",
        ));
    }
    let sol = svd.solve(&b, 0.0).map_err(|e| err(format!("affine camera solve failed: {e}")))?; // 4 × 2
    // Denormalise: x = c2 + (m̃ k3 (p − c3) + t̃) / k2.
    let mut m = Matrix2x3::zeros();
    for r in 0..2 {
        for c in 0..3 {
            m[(r, c)] = sol[(c, r)] * k3 / k2;
        }
    }
    let msvd = m.svd(true, true);
    let (u, vt) = (msvd.u.expect("u"), msvd.v_t.expect("v_t"));
    let sv = msvd.singular_values;
    if !sv.iter().all(|s| s.is_finite()) || sv.min() <= 1e-9 * sv.max() {
        return Err(err("degenerate configuration: the affine camera has rank < 2"));
    }
    let r2 = u * vt; // 2 × 3, orthonormal rows
    let r0 = Vector3::new(r2[(0, 0)], r2[(0, 1)], r2[(0, 2)]);
    let r1 = Vector3::new(r2[(1, 0)], r2[(1, 1)], r2[(1, 2)]);
    let rz = r0.cross(&r1);
    let r = Matrix3::from_rows(&[r0.transpose(), r1.transpose(), rz.transpose()]);
    let s = 0.5 * (sv[0] + sv[1]);
    let mut cam = Cam { s, r, t: Vector2::zeros() };
    cam.t = best_translation(&cam, x, p);
    refine_camera(&mut cam, x, p);
    Ok(cam)
}

fn best_translation(cam: &Cam, x: &[Vector2<f64>], p: &[Vector3<f64>]) -> Vector2<f64> {
    let n = x.len() as f64;
    x.iter()
        .zip(p)
        .map(|(x, p)| {
            let q = cam.r * p;
            x - Vector2::new(q.x, q.y) * cam.s
        })
        .fold(Vector2::zeros(), |a, b| a + b)
        / n
}

/// Levenberg–Marquardt on `(s, ω, t)` with `R ← exp([ω]×) R`.
fn refine_camera(cam: &mut Cam, x: &[Vector2<f64>], p: &[Vector3<f64>]) {
    let mut cost = cam.cost(x, p);
    let mut mu = 1e-6;
    for _ in 0..20 {
        let mut jtj = SMatrix::<f64, 6, 6>::zeros();
        let mut jtr = SVector::<f64, 6>::zeros();
        for (xi, pi) in x.iter().zip(p) {
            let q = cam.r * pi;
            let res = xi - (Vector2::new(q.x, q.y) * cam.s + cam.t);
            let s = cam.s;
            let ju = SVector::<f64, 6>::from([q.x, 0.0, s * q.z, -s * q.y, 1.0, 0.0]);
            let jv = SVector::<f64, 6>::from([q.y, -s * q.z, 0.0, s * q.x, 0.0, 1.0]);
            jtj += ju * ju.transpose() + jv * jv.transpose();
            jtr += ju * res.x + jv * res.y;
        }
        let mut improved = false;
        for _ in 0..8 {
            let mut h = jtj;
            for k in 0..6 {
                h[(k, k)] += mu * jtj[(k, k)].max(1e-12);
            }
            let Some(d) = h.cholesky().map(|c| c.solve(&jtr)) else {
                mu *= 10.0;
                continue;
            };
            let r = Rotation3::new(Vector3::new(d[1], d[2], d[3])).matrix() * cam.r;
            let trial = Cam { s: cam.s + d[0], r, t: cam.t + Vector2::new(d[4], d[5]) };
            let c = trial.cost(x, p);
            if c < cost && trial.s > 0.0 {
                let rel = (cost - c) / cost.max(f64::MIN_POSITIVE);
                *cam = trial;
                cost = c;
                mu = (mu * 0.3).max(1e-12);
                improved = rel > 1e-14;
                break;
            }
            mu *= 10.0;
        }
        if !improved {
            break;
        }
    }
    cam.r = nearest_rotation(&cam.r);
}

/// The rotation nearest to `r` (the exponential updates keep the camera's R a rotation only up to rounding).
fn nearest_rotation(r: &Matrix3<f64>) -> Matrix3<f64> {
    let svd = r.svd(true, true);
    svd.u.expect("u") * svd.v_t.expect("v_t")
}

/// The full cost: squared pixel residuals plus the priors.
struct Problem<'a> {
    rows: &'a Rows,
    x: Vec<Vector2<f64>>,
    js: Vec<usize>,
    lambda_shape: f64,
    lambda_expr: f64,
    nonneg: bool,
}

impl Problem<'_> {
    fn cost(&self, cam: &Cam, a: &DVector<f64>, b: &DVector<f64>) -> f64 {
        let data: f64 = self
            .js
            .iter()
            .zip(&self.x)
            .map(|(&j, x)| (x - cam.apply(&self.rows.position_local(j, a, b))).norm_squared())
            .sum();
        data + self.lambda_shape * a.norm_squared() + self.lambda_expr * b.norm_squared()
    }

    /// Joint Levenberg–Marquardt on `(s, ω, t, α, β)` (`R ← exp([ω]×) R`), blendshape weights
    /// projected onto `β ≥ 0` (a weight at 0 whose gradient points below 0 is held).
    fn refine(&self, cam: &mut Cam, a: &mut DVector<f64>, b: &mut DVector<f64>, max_steps: usize) {
        let (k, ne) = (a.len(), b.len());
        let nu = 6 + k + ne;
        let mut cost = self.cost(cam, a, b);
        let mut mu = 1e-4;
        for _ in 0..max_steps {
            let mut jtj = DMatrix::<f64>::zeros(nu, nu);
            let mut jtr = DVector::<f64>::zeros(nu);
            let sr = cam.r.fixed_rows::<2>(0) * cam.s;
            let mut jac = DMatrix::<f64>::zeros(2, nu);
            for (&j, xi) in self.js.iter().zip(&self.x) {
                let p = self.rows.position_local(j, a, b);
                let q = cam.r * p;
                let res = xi - (Vector2::new(q.x, q.y) * cam.s + cam.t);
                let s = cam.s;
                jac.fill(0.0);
                jac.view_mut((0, 0), (1, 6)).copy_from_slice(&[q.x, 0.0, s * q.z, -s * q.y, 1.0, 0.0]);
                jac.view_mut((1, 0), (1, 6)).copy_from_slice(&[q.y, -s * q.z, 0.0, s * q.x, 0.0, 1.0]);
                jac.view_mut((0, 6), (2, k)).copy_from(&(sr * self.rows.shape.fixed_rows::<3>(3 * j)));
                if ne > 0 {
                    jac.view_mut((0, 6 + k), (2, ne))
                        .copy_from(&(sr * self.rows.expr.fixed_rows::<3>(3 * j)));
                }
                jtj += jac.tr_mul(&jac);
                jtr += jac.tr_mul(&Matrix2x1::new(res.x, res.y));
            }
            for c in 0..k {
                jtj[(6 + c, 6 + c)] += self.lambda_shape;
                jtr[6 + c] -= self.lambda_shape * a[c];
            }
            for c in 0..ne {
                jtj[(6 + k + c, 6 + k + c)] += self.lambda_expr;
                jtr[6 + k + c] -= self.lambda_expr * b[c];
            }
            // Weights held at the bound.
            let held: Vec<bool> =
                (0..nu).map(|i| self.nonneg && i >= 6 + k && b[i - 6 - k] <= 0.0 && jtr[i] <= 0.0).collect();
            let free: Vec<usize> = (0..nu).filter(|&i| !held[i]).collect();
            let mut improved = false;
            for _ in 0..10 {
                let m = free.len();
                let h = DMatrix::from_fn(m, m, |p, q| {
                    let v = jtj[(free[p], free[q])];
                    if p == q { v + mu * v.max(1e-9) } else { v }
                });
                let g = DVector::from_fn(m, |p, _| jtr[free[p]]);
                let Some(dd) = h.cholesky().map(|c| c.solve(&g)) else {
                    mu *= 10.0;
                    continue;
                };
                let mut d = DVector::zeros(nu);
                for (p, &i) in free.iter().enumerate() {
                    d[i] = dd[p];
                }
                let r = Rotation3::new(Vector3::new(d[1], d[2], d[3])).matrix() * cam.r;
                let trial = Cam { s: cam.s + d[0], r, t: cam.t + Vector2::new(d[4], d[5]) };
                let ta = &*a + d.rows(6, k);
                let mut tb = &*b + d.rows(6 + k, ne);
                if self.nonneg {
                    tb.iter_mut().for_each(|v| *v = v.max(0.0));
                }
                let c = self.cost(&trial, &ta, &tb);
                if c < cost && trial.s > 0.0 {
                    let rel = (cost - c) / cost.max(f64::MIN_POSITIVE);
                    (*cam, *a, *b, cost) = (trial, ta, tb, c);
                    mu = (mu * 0.3).max(1e-12);
                    improved = rel > 1e-13;
                    break;
                }
                mu *= 10.0;
            }
            if !improved {
                break;
            }
        }
        cam.r = nearest_rotation(&cam.r);
    }
}

/// Model rows for the vertices that can take part: position = base + shape·α + expr·β.
struct Rows {
    index: HashMap<u32, usize>,
    base: Vec<Vector3<f64>>,
    shape: DMatrix<f64>, // 3·nv × K, rescaled (σ-weighted)
    expr: DMatrix<f64>,  // 3·nv × E
}

impl Rows {
    fn new(space: &FaceSpace, verts: &[u32], k: usize, fit_expr: bool) -> Rows {
        let mut index = HashMap::new();
        let mut list = Vec::new();
        for &v in verts {
            index.entry(v).or_insert_with(|| {
                list.push(v);
                list.len() - 1
            });
        }
        let nv = list.len();
        let sd = space.std_devs();
        let mut base = Vec::with_capacity(nv);
        let mut shape = DMatrix::zeros(3 * nv, k);
        let pca_expr = match &space.expression {
            Some(Expression::Pca(p)) => Some(p),
            _ => None,
        };
        let ne = if fit_expr { space.num_expression_coefficients() } else { 0 };
        let mut expr = DMatrix::zeros(3 * nv, ne);
        for (j, &v) in list.iter().enumerate() {
            let v = v as usize;
            let mut b = Vector3::new(space.mean[3 * v], space.mean[3 * v + 1], space.mean[3 * v + 2]);
            if let Some(p) = pca_expr {
                b += Vector3::new(p.mean[3 * v], p.mean[3 * v + 1], p.mean[3 * v + 2]);
            }
            base.push(b);
            for d in 0..3 {
                for c in 0..k {
                    shape[(3 * j + d, c)] = space.orthonormal_basis[(3 * v + d, c)] * sd[c];
                }
                match &space.expression {
                    Some(Expression::Blendshapes(bs)) => {
                        for (c, b) in bs.iter().enumerate().take(ne) {
                            expr[(3 * j + d, c)] = b.deformation[3 * v + d];
                        }
                    }
                    Some(Expression::Pca(p)) => {
                        for c in 0..ne {
                            expr[(3 * j + d, c)] =
                                p.orthonormal_basis[(3 * v + d, c)] * p.eigenvalues[c].sqrt();
                        }
                    }
                    None => {}
                }
            }
        }
        Rows { index, base, shape, expr }
    }

    fn position(&self, v: u32, alpha: &DVector<f64>, beta: &DVector<f64>) -> Vector3<f64> {
        self.position_local(self.index[&v], alpha, beta)
    }

    fn position_local(&self, j: usize, alpha: &DVector<f64>, beta: &DVector<f64>) -> Vector3<f64> {
        let mut p = self.base[j];
        for d in 0..3 {
            p[d] += self.shape.row(3 * j + d).dot(&alpha.transpose());
            if !beta.is_empty() {
                p[d] += self.expr.row(3 * j + d).dot(&beta.transpose());
            }
        }
        p
    }
}

/// `min ½ xᵀHx − gᵀx` subject to `x_j ≥ 0` for `j ≥ n_free` (H symmetric positive definite):
/// Lawson–Hanson active set with the first `n_free` variables always passive.
fn solve_qp_nonneg(
    h: &DMatrix<f64>,
    g: &DVector<f64>,
    n_free: usize,
) -> Result<DVector<f64>, FaceSpaceError> {
    let n = g.len();
    let solve_on = |passive: &[bool]| -> Result<DVector<f64>, FaceSpaceError> {
        let idx: Vec<usize> = (0..n).filter(|&i| passive[i]).collect();
        let m = idx.len();
        let mut z = DVector::zeros(n);
        if m == 0 {
            return Ok(z);
        }
        let hs = DMatrix::from_fn(m, m, |a, b| h[(idx[a], idx[b])]);
        let gs = DVector::from_fn(m, |a, _| g[idx[a]]);
        let sol = match hs.clone().cholesky() {
            Some(c) => c.solve(&gs),
            None => hs
                .svd(true, true)
                .solve(&gs, 1e-12)
                .map_err(|e| err(format!("degenerate configuration: shape system is singular ({e})")))?,
        };
        for (a, &i) in idx.iter().enumerate() {
            z[i] = sol[a];
        }
        Ok(z)
    };
    let mut passive: Vec<bool> = (0..n).map(|i| i < n_free).collect();
    let mut x = solve_on(&passive)?;
    if n_free == n {
        return Ok(x);
    }
    let tol = 1e-12 * (1.0 + g.amax());
    for _ in 0..(3 * n + 10) {
        let w = g - h * &x;
        let Some(j) =
            (n_free..n).filter(|&j| !passive[j] && w[j] > tol).max_by(|&a, &b| w[a].total_cmp(&w[b]))
        else {
            break;
        };
        passive[j] = true;
        for _ in 0..(3 * n + 10) {
            let z = solve_on(&passive)?;
            let bad: Vec<usize> = (n_free..n).filter(|&i| passive[i] && z[i] <= 0.0).collect();
            if bad.is_empty() {
                x = z;
                break;
            }
            let step =
                bad.iter().map(|&i| x[i] / (x[i] - z[i])).fold(f64::INFINITY, f64::min).clamp(0.0, 1.0);
            x += (z - &x) * step;
            for i in n_free..n {
                if passive[i] && x[i] <= 1e-15 {
                    passive[i] = false;
                    x[i] = 0.0;
                }
            }
        }
    }
    Ok(x)
}

/// One correspondence: iBUG index (0-based) and vertex.
type Corr = (usize, u32);

/// Where one run of [`fit_landmarks`]' alternation ended.
struct Run {
    cam: Cam,
    alpha: DVector<f64>,
    beta: DVector<f64>,
    corr: Vec<Corr>,
    done: usize,
    cost: f64,
}

/// Shape and expression coefficients with the camera fixed, `x' − t − s R₂ base = s R₂ (S α + B β)`:
/// regularised least squares, blendshape weights (`nonneg`) kept ≥ 0.
fn solve_coefficients(
    rows: &Rows,
    corr: &[Corr],
    x: &[Vector2<f64>],
    cam: &Cam,
    k: usize,
    options: &LandmarkFitOptions,
    nonneg: bool,
) -> Result<(DVector<f64>, DVector<f64>), FaceSpaceError> {
    let (n, ne) = (corr.len(), rows.expr.ncols());
    let nu = k + ne;
    let mut a = DMatrix::zeros(2 * n, nu);
    let mut b = DVector::zeros(2 * n);
    let sr = cam.r.fixed_rows::<2>(0) * cam.s; // 2 × 3
    for (i, &(_, v)) in corr.iter().enumerate() {
        let j = rows.index[&v];
        let rhs = x[i] - cam.t - sr * rows.base[j];
        b[2 * i] = rhs.x;
        b[2 * i + 1] = rhs.y;
        a.view_mut((2 * i, 0), (2, k)).copy_from(&(sr * rows.shape.fixed_rows::<3>(3 * j)));
        if ne > 0 {
            a.view_mut((2 * i, k), (2, ne)).copy_from(&(sr * rows.expr.fixed_rows::<3>(3 * j)));
        }
    }
    let mut h = a.tr_mul(&a);
    for c in 0..nu {
        h[(c, c)] += if c < k { options.lambda_shape } else { options.lambda_expression };
    }
    let sol = solve_qp_nonneg(&h, &a.tr_mul(&b), if nonneg { k } else { nu })?;
    Ok((sol.rows(0, k).into_owned(), sol.rows(k, ne).into_owned()))
}

/// Fits camera, shape and (optionally) expression coefficients to 68 iBUG landmarks.
///
/// * `map`: iBUG number → vertex, and the contour landmark numbers (`ibug_to_sfm.txt`).
/// * `contours`: the model's right / left outline vertices (`sfm_model_contours.json`); used when
///   `options.use_contours`.
/// * `points`: 68 image points `[x, y]` in pixels, y down; `points[k]` is iBUG number `k + 1`.
///
/// Errors: not 68 points, a non-finite point, vertices out of range, bad options, or a degenerate
/// configuration (too few or coplanar correspondences, coincident image points).
pub fn fit_landmarks(
    space: &FaceSpace,
    map: &LandmarkMap,
    contours: Option<(&[u32], &[u32])>,
    points: &[[f64; 2]],
    options: &LandmarkFitOptions,
) -> Result<LandmarkFit, FaceSpaceError> {
    if points.len() != IBUG_LANDMARKS {
        return Err(err(format!(
            "{} landmark points given, the iBUG scheme has {IBUG_LANDMARKS} (index k = landmark k + 1)",
            points.len()
        )));
    }
    if let Some(k) = points.iter().position(|p| !(p[0].is_finite() && p[1].is_finite())) {
        return Err(err(format!("landmark {} (index {k}) is not finite: {:?}", k + 1, points[k])));
    }
    let nvert = space.vertex_count();
    if space.mean.len() != 3 * nvert || space.orthonormal_basis.nrows() != space.mean.len() {
        return Err(err("face space dimensions are inconsistent (validate it first)"));
    }
    let m = space.num_components();
    let k = options.shape_coefficients.min(m);
    if options.iterations == 0 {
        return Err(err("iterations must be at least 1"));
    }
    for (name, l) in
        [("lambda_shape", options.lambda_shape), ("lambda_expression", options.lambda_expression)]
    {
        if !(l.is_finite() && l >= 0.0) {
            return Err(err(format!("{name} = {l} must be finite and ≥ 0")));
        }
    }
    let fit_expr = options.fit_expressions && space.num_expression_coefficients() > 0;
    if fit_expr {
        let d = space.mean.len();
        let ok = match &space.expression {
            Some(Expression::Blendshapes(bs)) => bs.iter().all(|b| b.deformation.len() == d),
            Some(Expression::Pca(p)) => p.mean.len() == d && p.orthonormal_basis.nrows() == d,
            None => true,
        };
        if !ok {
            return Err(err("expression model dimension ≠ shape dimension"));
        }
    }
    let nonneg = matches!(space.expression, Some(Expression::Blendshapes(_)));

    // Contour landmarks (0-based iBUG index), right and left.
    let use_contours = options.use_contours && contours.is_some();
    let (mut right_lm, mut left_lm) = (map.right_contour.clone(), map.left_contour.clone());
    if right_lm.is_empty() && left_lm.is_empty() {
        right_lm = (1..=8).collect();
        left_lm = (10..=17).collect();
    }
    let is_contour = |ib: u32| use_contours && (right_lm.contains(&ib) || left_lm.contains(&ib));
    let mut fixed: Vec<Corr> = Vec::new();
    for &(ib, v) in &map.mappings {
        if !(1..=IBUG_LANDMARKS as u32).contains(&ib) || is_contour(ib) {
            continue;
        }
        if v as usize >= nvert {
            return Err(err(format!("landmark {ib} maps to vertex {v}, the model has {nvert} vertices")));
        }
        fixed.push((ib as usize - 1, v));
    }
    let (cr, cl): (&[u32], &[u32]) = if use_contours { contours.unwrap_or((&[], &[])) } else { (&[], &[]) };
    if let Some(v) = cr.iter().chain(cl).find(|&&v| v as usize >= nvert) {
        return Err(err(format!("model contour vertex {v} ≥ vertex count {nvert}")));
    }
    let mut all_verts: Vec<u32> = fixed.iter().map(|c| c.1).collect();
    all_verts.extend_from_slice(cr);
    all_verts.extend_from_slice(cl);
    let rows = Rows::new(space, &all_verts, k, fit_expr);
    let ne = rows.expr.ncols();
    // y-up image frame.
    let xs: Vec<Vector2<f64>> = points.iter().map(|p| Vector2::new(p[0], -p[1])).collect();

    let gather =
        |corr: &[Corr], a: &DVector<f64>, b: &DVector<f64>| -> (Vec<Vector2<f64>>, Vec<Vector3<f64>>) {
            (corr.iter().map(|c| xs[c.0]).collect(), corr.iter().map(|c| rows.position(c.1, a, b)).collect())
        };
    let contour_corr = |cam: &Cam, a: &DVector<f64>, b: &DVector<f64>| -> Vec<Corr> {
        if !use_contours {
            return Vec::new();
        }
        let yaw = cam.yaw_deg();
        let mut lms: Vec<u32> = Vec::new();
        let mut cand: Vec<u32> = Vec::new();
        if yaw >= -FRONTAL_RANGE_DEG {
            lms.extend(&right_lm);
            cand.extend_from_slice(cr);
        }
        if yaw <= FRONTAL_RANGE_DEG {
            lms.extend(&left_lm);
            cand.extend_from_slice(cl);
        }
        if cand.is_empty() {
            return Vec::new();
        }
        let proj: Vec<Vector2<f64>> = cand.iter().map(|&v| cam.apply(&rows.position(v, a, b))).collect();
        lms.iter()
            .filter(|&&ib| (1..=IBUG_LANDMARKS as u32).contains(&ib))
            .map(|&ib| {
                let x = xs[ib as usize - 1];
                let best = (0..cand.len())
                    .min_by(|&i, &j| (proj[i] - x).norm_squared().total_cmp(&(proj[j] - x).norm_squared()))
                    .expect("non-empty");
                (ib as usize - 1, cand[best])
            })
            .collect()
    };

    // One run of the alternation, optionally after a first pass on the fixed correspondences alone.
    let alternate = |first_pass: bool| -> Result<Run, FaceSpaceError> {
        let (mut alpha, mut beta) = (DVector::zeros(k), DVector::zeros(ne));
        let (x0, p0) = gather(&fixed, &alpha, &beta);
        let mut cam = estimate_camera(&x0, &p0)?;
        let (mut corr, mut cost, mut done) = (fixed.clone(), f64::INFINITY, 0);
        for round in 0..options.iterations + usize::from(first_pass) {
            corr = fixed.clone();
            if !(first_pass && round == 0) {
                done += 1;
                corr.extend(contour_corr(&cam, &alpha, &beta));
            }
            let (x, p) = gather(&corr, &alpha, &beta);
            cam = estimate_camera(&x, &p)?;
            (alpha, beta) = solve_coefficients(&rows, &corr, &x, &cam, k, options, nonneg)?;
            let js = corr.iter().map(|c| rows.index[&c.1]).collect();
            let (lambda_shape, lambda_expr) = (options.lambda_shape, options.lambda_expression);
            let problem = Problem { rows: &rows, x, js, lambda_shape, lambda_expr, nonneg };
            problem.refine(&mut cam, &mut alpha, &mut beta, 50);
            let last = std::mem::replace(&mut cost, problem.cost(&cam, &alpha, &beta));
            if !cost.is_finite() {
                return Err(err("degenerate configuration: the fit diverged (non-finite cost)"));
            }
            if done > 0 && (last - cost).abs() <= 1e-10 * cost.max(1e-300) {
                break;
            }
        }
        Ok(Run { cam, alpha, beta, corr, done, cost })
    };
    // With the jaw matched to the outline, the alternation is also run after a first pass without it,
    // and the lower cost kept: the outline vertices nearest the jaw landmarks are only the right ones once
    // the face is close (on noise-free synthetic pictures of fear, disgust and surprise, whose open mouth
    // was matched on the mean's closed one, the plain run stopped 4 px off), while on the Mona Lisa the
    // plain run ends lower.
    let mut run = alternate(false)?;
    if use_contours {
        let other = alternate(true)?;
        if other.cost < run.cost {
            run = other;
        }
    }
    let Run { cam, alpha, beta, corr, done, .. } = run;

    let mut per = vec![f64::NAN; IBUG_LANDMARKS];
    let mut verts = vec![None; IBUG_LANDMARKS];
    let (mut sum, mut sum2) = (0.0, 0.0);
    for &(lm, v) in &corr {
        let e = (xs[lm] - cam.apply(&rows.position(v, &alpha, &beta))).norm();
        per[lm] = e;
        verts[lm] = Some(v);
        sum += e;
        sum2 += e * e;
    }
    let n = corr.len() as f64;
    Ok(LandmarkFit {
        camera: cam.public(),
        shape: alpha.iter().copied().collect(),
        expression: beta.iter().copied().collect(),
        reprojection_rms_px: (sum2 / n).sqrt(),
        reprojection_mean_px: sum / n,
        per_landmark_px: per,
        landmark_vertices: verts,
        iterations: done,
        used_landmarks: corr.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face::align::{parse_landmark_map, parse_model_contours};
    use crate::face::eos::{read_blendshapes, read_morphable_model};
    use std::path::PathBuf;
    use std::time::Instant;

    /// `$SFM_DIR`, else `sfm/` of the shared data (`$HOLLOWFACE_SHARED_DATA`, `../shared/data`,
    /// `/work/shared/data`); `None` with a printed reason when absent (non-commercial data, never copied).
    fn shared() -> Option<PathBuf> {
        let mut c: Vec<PathBuf> = Vec::new();
        if let Some(d) = std::env::var_os("HOLLOWFACE_SHARED_DATA") {
            c.push(PathBuf::from(d));
        }
        c.push(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data"));
        c.push(PathBuf::from("/work/shared/data"));
        c.into_iter().find(|d| d.join("sfm/sfm_shape_3448.bin").is_file())
    }

    struct Sfm {
        space: FaceSpace,
        map: LandmarkMap,
        right: Vec<u32>,
        left: Vec<u32>,
        dir: PathBuf,
    }

    fn sfm() -> Option<Sfm> {
        let Some(dir) = shared() else {
            println!("SKIP: Surrey Face Model data not found (set HOLLOWFACE_SHARED_DATA)");
            return None;
        };
        let s = dir.join("sfm");
        let mut space = read_morphable_model(&std::fs::read(s.join("sfm_shape_3448.bin")).unwrap()).unwrap();
        let bs =
            read_blendshapes(&std::fs::read(s.join("expression_blendshapes_3448.bin")).unwrap()).unwrap();
        space.expression = Some(Expression::Blendshapes(bs));
        let map = parse_landmark_map(&std::fs::read_to_string(s.join("ibug_to_sfm.txt")).unwrap()).unwrap();
        let (right, left) =
            parse_model_contours(&std::fs::read_to_string(s.join("sfm_model_contours.json")).unwrap())
                .unwrap();
        Some(Sfm { space, map, right, left, dir })
    }

    fn rot_angle_deg(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
        let m = a * b.transpose();
        ((m.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees()
    }

    /// Tiny deterministic Gaussian noise (xorshift + Box–Muller).
    fn gauss(state: &mut u64) -> f64 {
        let mut u = || {
            *state ^= *state << 13;
            *state ^= *state >> 7;
            *state ^= *state << 17;
            ((*state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let (a, b) = (u(), u());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }

    /// The 68 image points of a known face and camera. Jaw landmarks 1–8 / 10–17 are projections of
    /// model outline vertices (the map has none), 61 and 65 (unmapped) are far-off junk that must be
    /// ignored.
    fn synthetic(d: &Sfm, alpha: &[f64], cam: &ScaledOrthographic) -> Vec<[f64; 2]> {
        synthetic_expressing(d, alpha, &[], cam)
    }

    /// [`synthetic`] of the face with the expression weights `beta`.
    fn synthetic_expressing(d: &Sfm, alpha: &[f64], beta: &[f64], cam: &ScaledOrthographic) -> Vec<[f64; 2]> {
        let v = d.space.instance(alpha, beta).unwrap();
        let mut pts = vec![[5000.0, -5000.0]; 68];
        for &(ib, vx) in &d.map.mappings {
            pts[ib as usize - 1] = project(cam, v[vx as usize]);
        }
        let pick = [3usize, 5, 7, 9, 11, 12, 13, 15];
        for (j, &c) in pick.iter().enumerate() {
            pts[j] = project(cam, v[d.right[c] as usize]); // iBUG 1..8, top to chin
            pts[16 - j] = project(cam, v[d.left[c] as usize]); // iBUG 17..10
        }
        pts
    }

    /// The synthetic face has ten non-zero coefficients: fit twenty (with all 63 the 2-D data cannot
    /// tell them apart as well; see the report).
    fn synthetic_options() -> LandmarkFitOptions {
        LandmarkFitOptions { shape_coefficients: 20, ..Default::default() }
    }

    fn true_alpha() -> Vec<f64> {
        vec![1.2, -0.8, 0.5, -1.4, 0.9, 0.3, -0.6, 1.1, -1.0, 0.7]
    }

    fn report(label: &str, fit: &LandmarkFit, truth: &[f64], cam: &ScaledOrthographic) -> (f64, f64, f64) {
        let diff: f64 = (0..10).map(|i| (fit.shape[i] - truth[i]).powi(2)).sum::<f64>().sqrt();
        let norm: f64 = truth.iter().map(|a| a * a).sum::<f64>().sqrt();
        let rel = diff / norm;
        let ds = (fit.camera.scale / cam.scale - 1.0).abs();
        let ang = rot_angle_deg(&fit.camera.rotation, &cam.rotation);
        println!(
            "{label}: scale {:.5} (true {:.5}, rel err {:.3} %), rotation err {:.4}°, euler fit {:?} true {:?}",
            fit.camera.scale,
            cam.scale,
            100.0 * ds,
            ang,
            fit.camera.euler_deg(),
            cam.euler_deg()
        );
        println!(
            "{label}: t = ({:.3}, {:.3}) true ({:.3}, {:.3}); α rel err (first 10, vector) {:.3} %; rms {:.4} px mean {:.4} px, {} landmarks, {} iterations, expr {:?}",
            fit.camera.tx,
            fit.camera.ty,
            cam.tx,
            cam.ty,
            100.0 * rel,
            fit.reprojection_rms_px,
            fit.reprojection_mean_px,
            fit.used_landmarks,
            fit.iterations,
            fit.expression.iter().map(|e| (e * 1000.0).round() / 1000.0).collect::<Vec<_>>()
        );
        for (i, (&t, &f)) in truth.iter().zip(&fit.shape).enumerate() {
            println!("  α{i}: true {t:+.3} fit {f:+.4} rel err {:.2} %", 100.0 * (f - t).abs() / t.abs());
        }
        (ds, ang, rel)
    }

    #[test]
    fn synthetic_portrait_is_recovered() {
        let Some(d) = sfm() else { return };
        let truth = true_alpha();
        let cam = ScaledOrthographic::from_euler_deg(15.0, 5.0, 3.0, 3.0, 260.0, 390.0);
        let pts = synthetic(&d, &truth, &cam);
        let opts = synthetic_options();
        let t0 = Instant::now();
        let fit = fit_landmarks(&d.space, &d.map, Some((&d.right, &d.left)), &pts, &opts).unwrap();
        println!("fit took {:?}", t0.elapsed());
        let (ds, ang, rel) = report("noise-free", &fit, &truth, &cam);
        assert!(ds < 0.01, "scale error {ds}");
        assert!(ang < 1.0, "rotation error {ang}°");
        assert!(rel <= 0.10, "coefficient error {rel}");
        assert!(fit.reprojection_rms_px < 1.0, "rms {}", fit.reprojection_rms_px);
        // Junk at the unmapped 61/65 and the hidden (left) jaw side was not used.
        assert!(fit.per_landmark_px[60].is_nan() && fit.per_landmark_px[64].is_nan());
        assert!(fit.per_landmark_px[9..17].iter().all(|e| e.is_nan()), "left jaw used at yaw 15°");
        assert!(fit.per_landmark_px[0..8].iter().all(|e| e.is_finite()), "right jaw unused");
        // The right jaw landmarks were matched to the outline vertices they came from.
        let pick = [3usize, 5, 7, 9, 11, 12, 13, 15];
        for (j, &c) in pick.iter().enumerate() {
            assert_eq!(fit.landmark_vertices[j], Some(d.right[c]), "jaw landmark {}", j + 1);
        }
    }

    /// The picture's own expression, fitted jointly with the identity: each of the six blendshapes at
    /// weight 1 on the ten-coefficient face, and one at 0.5, comes back as the largest weight, within 0.25.
    #[test]
    fn the_pictures_expression_is_recovered() {
        let Some(d) = sfm() else { return };
        let Some(Expression::Blendshapes(shapes)) = &d.space.expression else { panic!("blendshapes") };
        let cam = ScaledOrthographic::from_euler_deg(10.0, 5.0, 3.0, 3.0, 260.0, 390.0);
        let cases = (0..shapes.len()).map(|k| (k, 1.0)).chain([(0, 0.5)]);
        let mut wrong = Vec::new();
        for (k, weight) in cases {
            let mut beta = vec![0.0; shapes.len()];
            beta[k] = weight;
            let pts = synthetic_expressing(&d, &true_alpha(), &beta, &cam);
            let fit = fit_landmarks(&d.space, &d.map, Some((&d.right, &d.left)), &pts, &synthetic_options())
                .unwrap();
            let got: Vec<String> = fit.expression.iter().map(|e| format!("{e:.3}")).collect();
            println!("{} {weight}: fitted {got:?}, rms {:.3} px", shapes[k].name, fit.reprojection_rms_px);
            let others = fit.expression.iter().enumerate().filter(|&(j, _)| j != k).map(|(_, e)| *e);
            if (fit.expression[k] - weight).abs() >= 0.25 || others.fold(0.0f64, f64::max) >= 0.25 {
                wrong.push(format!("{} {weight}: fitted {got:?}", shapes[k].name));
            }
        }
        assert!(wrong.is_empty(), "{wrong:?}");
    }

    #[test]
    fn synthetic_portrait_with_noise() {
        let Some(d) = sfm() else { return };
        let truth = true_alpha();
        let cam = ScaledOrthographic::from_euler_deg(15.0, 5.0, 3.0, 3.0, 260.0, 390.0);
        let mut pts = synthetic(&d, &truth, &cam);
        let mut st = 0x9E37_79B9_7F4A_7C15u64;
        for p in &mut pts {
            p[0] += 0.3 * gauss(&mut st);
            p[1] += 0.3 * gauss(&mut st);
        }
        let fit =
            fit_landmarks(&d.space, &d.map, Some((&d.right, &d.left)), &pts, &synthetic_options()).unwrap();
        let (ds, ang, rel) = report("noise 0.3 px", &fit, &truth, &cam);
        assert!(ds < 0.01, "scale error {ds}");
        assert!(ang < 1.0, "rotation error {ang}°");
        assert!(rel <= 0.15, "coefficient error {rel}");
        assert!(fit.reprojection_rms_px < 1.0, "rms {}", fit.reprojection_rms_px);
    }

    fn read_pts(text: &str) -> Vec<[f64; 2]> {
        let body = &text[text.find('{').unwrap() + 1..text.rfind('}').unwrap()];
        body.lines()
            .filter(|l| !l.trim().is_empty())
            .map(|l| {
                let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
                [v[0], v[1]]
            })
            .collect()
    }

    #[test]
    fn mona_lisa_fits_within_three_percent_of_the_interocular_distance() {
        let Some(d) = sfm() else { return };
        let path = d.dir.join("portrait").join("monalisa.pts");
        let Ok(text) = std::fs::read_to_string(&path) else {
            println!("SKIP: {} not found", path.display());
            return;
        };
        let pts = read_pts(&text);
        assert_eq!(pts.len(), 68);
        let centre = |r: std::ops::Range<usize>| {
            let n = r.len() as f64;
            let s = r.fold([0.0, 0.0], |a, i| [a[0] + pts[i][0], a[1] + pts[i][1]]);
            [s[0] / n, s[1] / n]
        };
        let (re, le) = (centre(36..42), centre(42..48));
        let iod = ((re[0] - le[0]).powi(2) + (re[1] - le[1]).powi(2)).sqrt();
        let t0 = Instant::now();
        let fit =
            fit_landmarks(&d.space, &d.map, Some((&d.right, &d.left)), &pts, &LandmarkFitOptions::default())
                .unwrap();
        let dt = t0.elapsed();
        println!(
            "Mona Lisa: {} landmarks, mean {:.3} px ({:.2} % of IOD {:.2} px), rms {:.3} px, max {:.3} px, {} iterations, {:?}",
            fit.used_landmarks,
            fit.reprojection_mean_px,
            100.0 * fit.reprojection_mean_px / iod,
            iod,
            fit.reprojection_rms_px,
            fit.per_landmark_px.iter().filter(|e| e.is_finite()).fold(0.0f64, |a, &b| a.max(b)),
            fit.iterations,
            dt
        );
        println!(
            "Mona Lisa camera: scale {:.4} px/mm, (yaw, pitch, roll) {:?}, t ({:.1}, {:.1}); α[..5] {:?}; |α| {:.2}, max |α_k| {:.2}; expression {:?}",
            fit.camera.scale,
            fit.camera.euler_deg(),
            fit.camera.tx,
            fit.camera.ty,
            &fit.shape[..5].iter().map(|a| (a * 100.0).round() / 100.0).collect::<Vec<_>>(),
            fit.shape.iter().map(|a| a * a).sum::<f64>().sqrt(),
            fit.shape.iter().fold(0.0f64, |m, a| m.max(a.abs())),
            fit.expression
        );
        let worst: Vec<(usize, f64)> = {
            let mut w: Vec<(usize, f64)> = fit
                .per_landmark_px
                .iter()
                .enumerate()
                .filter(|e| e.1.is_finite())
                .map(|(i, &e)| (i + 1, e))
                .collect();
            w.sort_by(|a, b| b.1.total_cmp(&a.1));
            w.truncate(6);
            w
        };
        println!("Mona Lisa worst landmarks (iBUG, px): {worst:?}");
        assert!(
            fit.reprojection_mean_px <= 0.03 * iod,
            "mean {} px > 3 % of {iod}",
            fit.reprojection_mean_px
        );
    }

    #[test]
    fn bad_input_is_refused_clearly() {
        // A tiny synthetic space: 70 vertices on a bumpy surface, 3 components.
        let n = 70;
        let mut mean = Vec::new();
        for i in 0..n {
            let (x, y) = ((i % 10) as f64 * 10.0 - 45.0, (i / 10) as f64 * 10.0 - 30.0);
            mean.extend_from_slice(&[x, y, -(x * x + y * y) / 100.0]);
        }
        let mut basis = DMatrix::zeros(3 * n, 3);
        for c in 0..3 {
            for i in 0..n {
                basis[(3 * i + c, c)] = 1.0 / (n as f64).sqrt();
            }
        }
        let space = FaceSpace::from_pca(crate::face::space::PcaModel {
            mean,
            orthonormal_basis: basis,
            eigenvalues: vec![4.0, 2.0, 1.0],
            triangles: vec![],
        });
        let map = LandmarkMap { mappings: (1..=68).map(|i| (i, i - 1)).collect(), ..Default::default() };
        let cam = ScaledOrthographic::from_euler_deg(10.0, 0.0, 0.0, 2.0, 100.0, 100.0);
        let v = space.mean_vertices();
        let good: Vec<[f64; 2]> = (0..68).map(|i| project(&cam, v[i])).collect();
        let opts = LandmarkFitOptions { shape_coefficients: 3, ..Default::default() };
        let fit = fit_landmarks(&space, &map, None, &good, &opts).unwrap();
        assert!(fit.reprojection_rms_px < 1e-6, "{}", fit.reprojection_rms_px);
        assert!(rot_angle_deg(&fit.camera.rotation, &cam.rotation) < 1e-4);

        let e = fit_landmarks(&space, &map, None, &good[..67], &opts).unwrap_err();
        println!("67 points: {e}");
        assert!(e.to_string().contains("67 landmark points") && e.to_string().contains("68"), "{e}");
        let mut nan = good.clone();
        nan[30][1] = f64::NAN;
        let e = fit_landmarks(&space, &map, None, &nan, &opts).unwrap_err();
        println!("NaN: {e}");
        assert!(e.to_string().contains("landmark 31") && e.to_string().contains("not finite"), "{e}");
        let mut inf = good.clone();
        inf[0][0] = f64::INFINITY;
        assert!(
            fit_landmarks(&space, &map, None, &inf, &opts).unwrap_err().to_string().contains("landmark 1 ")
        );
        let e = fit_landmarks(&space, &map, None, &[[1.0, 2.0]; 68], &opts).unwrap_err();
        println!("coincident: {e}");
        assert!(e.to_string().contains("degenerate configuration"), "{e}");
        // Coplanar model vertices (a flat model): no affine camera.
        let mut flat = space.clone();
        for i in 0..n {
            flat.mean[3 * i + 2] = 0.0;
        }
        let e = fit_landmarks(&flat, &map, None, &good, &opts).unwrap_err();
        println!("coplanar: {e}");
        assert!(e.to_string().contains("coplanar"), "{e}");
        let few = LandmarkMap { mappings: vec![(1, 0), (2, 1), (3, 2)], ..Default::default() };
        let e = fit_landmarks(&space, &few, None, &good, &opts).unwrap_err();
        assert!(e.to_string().contains("at least 4"), "{e}");
        let all = fit_landmarks(&space, &map, None, &good, &LandmarkFitOptions::default()).unwrap();
        assert_eq!(all.shape.len(), 3, "63 coefficients clamp to the model's 3");
        let e =
            fit_landmarks(&space, &map, None, &good, &LandmarkFitOptions { iterations: 0, ..opts.clone() })
                .unwrap_err();
        assert!(e.to_string().contains("iterations"), "{e}");
        let e = fit_landmarks(
            &space,
            &map,
            None,
            &good,
            &LandmarkFitOptions { lambda_shape: -1.0, ..opts.clone() },
        )
        .unwrap_err();
        assert!(e.to_string().contains("lambda_shape"), "{e}");
        let bad_map = LandmarkMap { mappings: vec![(1, 999)], ..Default::default() };
        assert!(
            fit_landmarks(&space, &bad_map, None, &good, &opts)
                .unwrap_err()
                .to_string()
                .contains("vertex 999")
        );
    }

    #[test]
    fn euler_round_trip_and_projection_convention() {
        let c = ScaledOrthographic::from_euler_deg(15.0, 5.0, 3.0, 3.0, 10.0, 20.0);
        let (y, p, r) = c.euler_deg();
        assert!((y - 15.0).abs() < 1e-9 && (p - 5.0).abs() < 1e-9 && (r - 3.0).abs() < 1e-9);
        assert!((c.rotation.determinant() - 1.0).abs() < 1e-12);
        // Frontal: +y (up in the model) goes up in the picture (smaller image y).
        let f = ScaledOrthographic::from_euler_deg(0.0, 0.0, 0.0, 2.0, 100.0, 50.0);
        assert_eq!(project(&f, [0.0, 10.0, 0.0]), [100.0, 30.0]);
        assert_eq!(project(&f, [10.0, 0.0, 5.0]), [120.0, 50.0]);
        assert_eq!(f.view_direction(), [0.0, 0.0, -1.0]);
        // Positive yaw: the nose (+z) moves to the viewer's right.
        let yv = ScaledOrthographic::from_euler_deg(20.0, 0.0, 0.0, 1.0, 0.0, 0.0);
        assert!(project(&yv, [0.0, 0.0, 10.0])[0] > 0.0);
    }

    #[test]
    fn nonneg_qp_matches_brute_force() {
        // H = AᵀA + I for a fixed A; compare with enumeration of the active sets.
        let a = DMatrix::from_fn(9, 5, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0 + 0.1 * (i as f64));
        let h = a.tr_mul(&a) + DMatrix::identity(5, 5);
        let g = DVector::from_vec(vec![3.0, -40.0, 25.0, -7.0, 60.0]);
        let x = solve_qp_nonneg(&h, &g, 2).unwrap();
        let f = |x: &DVector<f64>| 0.5 * x.dot(&(&h * x)) - g.dot(x);
        let mut best = f64::INFINITY;
        for mask in 0..8u32 {
            let idx: Vec<usize> = (0..5).filter(|&i| i < 2 || mask & (1 << (i - 2)) != 0).collect();
            let hs = DMatrix::from_fn(idx.len(), idx.len(), |p, q| h[(idx[p], idx[q])]);
            let gs = DVector::from_fn(idx.len(), |p, _| g[idx[p]]);
            let z = hs.cholesky().unwrap().solve(&gs);
            if (2..idx.len()).all(|p| z[p] >= 0.0) {
                let mut full = DVector::zeros(5);
                for (p, &i) in idx.iter().enumerate() {
                    full[i] = z[p];
                }
                best = best.min(f(&full));
            }
        }
        assert!(x.rows(2, 3).iter().all(|&v| v >= 0.0), "{x}");
        assert!((f(&x) - best).abs() <= 1e-9 * best.abs().max(1.0), "{} vs {best}", f(&x));
    }
}

//! The self-moving relief: λ from the motion weights, edited gradients, Poisson integration
//! (DESIGN §4.3; the paper's eqs. 3, 4, 5 and 9).
//!
//! Tong, Liu, Zhou and Pan, *Mona Lisa alive*: a part with bas-relief factor λ seems to rotate by `r / λ`
//! when the view turns by `r`. Objects use `λ = 1 − 2w` (eq. 3: still parts stay convex, moving parts
//! become hollow and turn against the viewer); flat prints use `λ = −w` (eq. 9: still parts are planar).
//! The gradients `g' = λ g` are integrated in the least-squares sense (Pérez, Gangnet and Blake, *Poisson
//! image editing*, 2003) with `h' = 0` outside the mask.

use crate::error::{Error, ErrorKind, Result};
use crate::face::{FacePrior, PriorReport, apply_face_prior};
use crate::gradient::{
    GradientOptions, GradientReport, divergence, flattened_edges, gradients, scale_by_lambda,
    signed_gradients,
};
use crate::heightfield::HeightField;
use crate::math::Real;
use crate::solver::{PoissonOptions, PoissonReport, PoissonSolver};

/// How λ follows from the weight.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReliefMode {
    /// `λ = 1 − 2w` (eq. 3): a 3-D object whose moving parts are hollow.
    Object,
    /// `λ = −w` (eq. 9): a flat print where only the moving parts leave the plane.
    Flat,
}

impl ReliefMode {
    /// λ for a weight.
    pub fn lambda(self, w: Real) -> Real {
        match self {
            ReliefMode::Object => 1.0 - 2.0 * w,
            ReliefMode::Flat => -w,
        }
    }

    /// The mode's name as used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            ReliefMode::Object => "object",
            ReliefMode::Flat => "flat",
        }
    }
}

/// Options of [`make_relief`].
#[non_exhaustive]
#[derive(Clone, Debug)]
pub struct ReliefOptions {
    /// How λ follows from the weight. Default value: [`ReliefMode::Object`].
    pub mode: ReliefMode,
    /// Gradient options (the discontinuity threshold).
    pub gradient: GradientOptions,
    /// Solver options (relative residual tolerance 1e-8 by default).
    pub solver: PoissonOptions,
    /// Flat mode only: weights at or below this count as 0 (their cells stay exactly planar), weights above
    /// are remapped to `(w − t) / (1 − t)` so λ stays continuous. Default value:
    /// [`ReliefOptions::DEFAULT_WEIGHT_THRESHOLD`].
    pub weight_threshold: Real,
    /// The face prior (eqs. 6, 7, 10, 11); `None` (the default, and the paper's choice for anything but a
    /// face) or α = 0 gives exactly the relief without it.
    pub prior: Option<FacePrior>,
}

impl ReliefOptions {
    /// Default flat-mode weight threshold: noise below 1 % of the largest motion is no motion.
    pub const DEFAULT_WEIGHT_THRESHOLD: Real = 0.01;

    /// Sets the flat-mode weight threshold.
    pub fn with_weight_threshold(mut self, threshold: Real) -> Self {
        self.weight_threshold = threshold;
        self
    }

    /// Sets the mode.
    pub fn with_mode(mut self, mode: ReliefMode) -> Self {
        self.mode = mode;
        self
    }

    /// Sets the solver's relative residual tolerance.
    pub fn with_tolerance(mut self, tolerance: Real) -> Self {
        self.solver.tolerance = tolerance;
        self
    }
}

impl Default for ReliefOptions {
    fn default() -> Self {
        ReliefOptions {
            mode: ReliefMode::Object,
            gradient: GradientOptions::default(),
            solver: PoissonOptions::default(),
            weight_threshold: Self::DEFAULT_WEIGHT_THRESHOLD,
            prior: None,
        }
    }
}

/// A relief: the integrated height field `h'` and the λ of each cell.
#[derive(Clone, Debug, PartialEq)]
pub struct Relief {
    /// The relief's heights, mask, weights and albedo (heights may be negative: hollow parts).
    pub field: HeightField,
    /// λ per cell (0 outside the mask).
    pub lambda: Vec<Real>,
    /// How λ was chosen.
    pub mode: ReliefMode,
}

impl Relief {
    /// The cells whose heights are unknowns of the Poisson integration: the mask for objects; for flat
    /// prints only the moving cells (`w > 0`), so that every still cell is exactly 0 (on the plane).
    pub fn solve_mask(&self) -> Vec<bool> {
        solve_mask(&self.field, self.mode)
    }
}

fn solve_mask(field: &HeightField, mode: ReliefMode) -> Vec<bool> {
    match mode {
        ReliefMode::Object => field.mask.clone(),
        ReliefMode::Flat => field.mask.iter().zip(&field.weight).map(|(&m, &w)| m && w > 0.0).collect(),
    }
}

/// A grey Lambert shading of a height field, lit from the upper left (the painter's convention), for
/// flat prints of sources without colour: the flat parts of such a print carry their shape as paint.
/// Cells outside the mask are white (the paper).
pub fn painted_shading(field: &HeightField) -> Vec<[f32; 3]> {
    let g = &field.grid;
    let light = crate::math::Vec3::new(-0.45, 0.55, 0.7).normalize();
    let h = |i: usize, j: usize, fallback: Real| {
        let k = g.index(i, j);
        if field.mask[k] { field.height[k] } else { fallback }
    };
    let mut out = vec![[1.0f32; 3]; g.cell_count()];
    for i in 0..g.height {
        for j in 0..g.width {
            let k = g.index(i, j);
            if !field.mask[k] {
                continue;
            }
            let c = field.height[k];
            // One-sided differences where a neighbour is outside; occlusion jumps are clamped.
            let (l, r) = (h(i, j.saturating_sub(1), c), h(i, (j + 1).min(g.width - 1), c));
            let (u, d) = (h(i.saturating_sub(1), j, c), h((i + 1).min(g.height - 1), j, c));
            let limit = GradientOptions::DEFAULT_DISCONTINUITY_SLOPE;
            let gx = ((r - l) / (2.0 * g.cell_size)).clamp(-limit, limit);
            let gy = ((u - d) / (2.0 * g.cell_size)).clamp(-limit, limit);
            let n = crate::math::Vec3::new(-gx, -gy, 1.0).normalize();
            let v = (0.25 + 0.7 * n.dot(&light).max(0.0)) as f32;
            out[k] = [v; 3];
        }
    }
    out
}
/// What [`make_relief`] measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ReliefReport {
    /// The mode.
    pub mode: ReliefMode,
    /// Smallest and largest λ over the mask.
    pub lambda_range: [Real; 2],
    /// Lowest and highest relief height, in world units.
    pub height_range: [Real; 2],
    /// Height range of the relief (max − min).
    pub depth: Real,
    /// Largest slope between neighbouring masked cells of the relief.
    pub max_slope: Real,
    /// What the gradient step removed.
    pub gradient: GradientReport,
    /// Iterations and residual of the Poisson solve.
    pub solver: PoissonReport,
    /// The face prior, when one was applied.
    pub prior: Option<PriorReport>,
}

/// Relative residual of the perceived surface Ŝ of eq. 10 (the face prior's input).
///
/// Ŝ feeds the fit, the pull and, through its gradients, the final solve. Its solver error is smooth: on the
/// Surrey smile example at 1024², a tolerance of 1e-3 (4 iterations after the full-multigrid start, 10 for
/// 1e-7) moves the final relief from the one with Ŝ solved to 1e-7 by 1.6e-5 of its depth (RMS), 7.2e-4 at
/// most; 5e-3 (3 iterations) would move it by 4.0e-4 (RMS), 1.8e-3 at most.
const PERCEIVED_TOLERANCE: Real = 1e-3;

/// Where |λ| is below this, eq. 11's sign is blended (`gradient::signed_gradients`): the prior's
/// correction to the perceived surface's gradients fades out towards λ = 0 instead of flipping its sign
/// there, which left a crease along every λ = 0 curve (a ledge across both cheeks on the Surrey surprise
/// example, a blob by the mouth corner on the smile).
const SIGN_BAND: Real = 0.5;

/// λ per cell for a mode (0 outside the mask).
pub fn lambda_field(field: &HeightField, mode: ReliefMode) -> Vec<Real> {
    field.weight.iter().zip(&field.mask).map(|(&w, &m)| if m { mode.lambda(w) } else { 0.0 }).collect()
}

/// Builds the relief of a height field: `g = ∇h` without jumps, `g' = λ g`, then eq. 5.
///
/// The solver is passed in so that its buffers can be reused across calls. This keeps the field and
/// works on a copy; [`make_relief_owned`] takes the field and needs less memory.
pub fn make_relief(
    field: &HeightField,
    options: &ReliefOptions,
    solver: &mut PoissonSolver,
) -> Result<(Relief, ReliefReport)> {
    make_relief_owned(field.clone(), options, solver)
}

/// [`make_relief`] on a field it takes: the relief reuses the field's buffers (its heights become the
/// solution), the gradients are dropped once the divergence is formed and λ is formed again after the
/// solve, so that the solve's peak holds no more per-cell arrays than it needs.
pub fn make_relief_owned(
    mut field: HeightField,
    options: &ReliefOptions,
    solver: &mut PoissonSolver,
) -> Result<(Relief, ReliefReport)> {
    if !field.is_consistent() {
        return Err(Error::new(ErrorKind::Internal, "height field arrays do not match the grid"));
    }
    let grid = field.grid;
    let t = options.weight_threshold;
    if options.mode == ReliefMode::Flat {
        if !(t.is_finite() && (0.0..1.0).contains(&t)) {
            return Err(Error::new(
                ErrorKind::InvalidOptions,
                format!("the weight threshold {t} must be at least 0 and below 1"),
            ));
        }
        if field.albedo.is_none() {
            field.albedo = Some(painted_shading(&field));
        }
        field.weight.iter_mut().for_each(|w| *w = if *w > t { (*w - t) / (1.0 - t) } else { 0.0 });
    }
    let (mut g, gradient_report) = gradients(&field, &options.gradient);
    let prior = options.prior.as_ref().filter(|p| p.alpha > 0.0);
    // The face prior fades its pull out only where the fitted face ends across an edge the relief keeps.
    let flattened = prior.map(|_| flattened_edges(&field, &options.gradient));
    let unknown = solve_mask(&field, options.mode);
    let mut integrate = |b: Vec<Real>, h: &mut Vec<Real>, tolerance: Real| {
        let o = PoissonOptions { tolerance: tolerance.max(options.solver.tolerance), ..options.solver };
        let solve = solver.solve(grid.width, grid.height, &unknown, None, &b, h, &o);
        solve.map_err(|e| Error::with_source(ErrorKind::Solver, "the Poisson integration failed", e))
    };
    // The source heights are not needed once the gradients are formed: their buffer holds the solution.
    let mut h = std::mem::take(&mut field.height);
    h.fill(0.0);
    let mut prior_report = None;
    let solver_report = match prior {
        None => {
            scale_by_lambda(&grid, &mut g, &lambda_field(&field, options.mode));
            let b = divergence(&grid, &unknown, &g);
            drop(g);
            integrate(b, &mut h, 0.0)?
        }
        Some(prior) => {
            let lambda = lambda_field(&field, options.mode);
            // Eq. 10: the perceived surface Ŝ from |λ| g, with the source's concavity.
            let magnitude: Vec<Real> = lambda.iter().map(|l| l.abs()).collect();
            let mut g_abs = g;
            scale_by_lambda(&grid, &mut g_abs, &magnitude);
            let mut s_hat = vec![0.0; grid.cell_count()];
            integrate(divergence(&grid, &unknown, &g_abs), &mut s_hat, PERCEIVED_TOLERANCE)?;
            // Eqs. 6 and 7: pulled towards the closest face.
            let mut inner = PoissonSolver::new();
            let (pulled, report) =
                apply_face_prior(&grid, &field.mask, &s_hat, prior, flattened.as_deref(), &mut inner)?;
            prior_report = Some(report);
            // Eq. 11: g' = (λ / |λ|) ∇Ŝ, its sign blended over |λ| < SIGN_BAND, then eq. 5 as usual.
            // Edges the source flattened (silhouette, occlusion) are 0 in |λ| g and stay flat.
            let g_face = signed_gradients(&grid, &field.mask, &pulled, &g_abs, &lambda, None, SIGN_BAND);
            drop((g_abs, pulled, s_hat));
            integrate(divergence(&grid, &unknown, &g_face), &mut h, 0.0)?
        }
    };
    for (v, &m) in h.iter_mut().zip(&unknown) {
        if !m {
            *v = 0.0;
        }
    }
    drop(unknown);
    field.height = h;
    let relief_field = field;
    let field = &relief_field;
    let lambda = lambda_field(field, options.mode);
    let (lo, hi) = relief_field.height_range();
    let lambda_range = lambda
        .iter()
        .zip(&field.mask)
        .filter(|(_, m)| **m)
        .fold([Real::INFINITY, Real::NEG_INFINITY], |r, (&l, _)| [r[0].min(l), r[1].max(l)]);
    let report = ReliefReport {
        mode: options.mode,
        lambda_range: if lambda_range[0] <= lambda_range[1] { lambda_range } else { [0.0, 0.0] },
        height_range: [lo, hi],
        depth: hi - lo,
        max_slope: relief_field.max_slope(),
        gradient: gradient_report,
        solver: solver_report,
        prior: prior_report,
    };
    Ok((Relief { field: relief_field, lambda, mode: options.mode }, report))
}

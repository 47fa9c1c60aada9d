//! The self-moving relief: λ from the motion weights, edited gradients, Poisson integration
//! (DESIGN §4.3; the paper's eqs. 3, 4, 5 and 9).
//!
//! Tong, Liu, Zhou and Pan, *Mona Lisa alive*: a part with bas-relief factor λ seems to rotate by `r / λ`
//! when the view turns by `r`. Objects use `λ = 1 − 2w` (eq. 3: still parts stay convex, moving parts
//! become hollow and turn against the viewer); flat prints use `λ = −w` (eq. 9: still parts are planar).
//! The gradients `g' = λ g` are integrated in the least-squares sense (Pérez, Gangnet and Blake, *Poisson
//! image editing*, 2003) with `h' = 0` outside the mask.

use crate::error::{Error, ErrorKind, Result};
use crate::gradient::{GradientOptions, GradientReport, divergence, gradients, scale_by_lambda};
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
}

impl ReliefOptions {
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
}

/// λ per cell for a mode (0 outside the mask).
pub fn lambda_field(field: &HeightField, mode: ReliefMode) -> Vec<Real> {
    field.weight.iter().zip(&field.mask).map(|(&w, &m)| if m { mode.lambda(w) } else { 0.0 }).collect()
}

/// Builds the relief of a height field: `g = ∇h` without jumps, `g' = λ g`, then eq. 5.
///
/// The solver is passed in so that its buffers can be reused across calls.
pub fn make_relief(
    field: &HeightField,
    options: &ReliefOptions,
    solver: &mut PoissonSolver,
) -> Result<(Relief, ReliefReport)> {
    if !field.is_consistent() {
        return Err(Error::new(ErrorKind::Internal, "height field arrays do not match the grid"));
    }
    let grid = field.grid;
    let lambda = lambda_field(field, options.mode);
    let (mut g, gradient_report) = gradients(field, &options.gradient);
    scale_by_lambda(&grid, &mut g, &lambda);
    let b = divergence(&grid, &field.mask, &g);
    let mut h = vec![0.0; grid.cell_count()];
    let solve = solver.solve(grid.width, grid.height, &field.mask, None, &b, &mut h, &options.solver);
    let solver_report =
        solve.map_err(|e| Error::with_source(ErrorKind::Solver, "the Poisson integration failed", e))?;
    for (v, &m) in h.iter_mut().zip(&field.mask) {
        if !m {
            *v = 0.0;
        }
    }
    let relief_field = HeightField { height: h, ..field.clone() };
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
    };
    Ok((Relief { field: relief_field, lambda, mode: options.mode }, report))
}

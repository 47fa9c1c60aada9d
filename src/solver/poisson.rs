//! Masked screened Poisson solver: conjugate gradients preconditioned by one multigrid
//! V-cycle per iteration.
//!
//! Based on:
//! - P. Pérez, M. Gangnet, A. Blake, "Poisson image editing", *ACM SIGGRAPH* 2003
//!   (the masked 5-point Poisson system with Dirichlet values outside the region).
//! - T. Weyrich, J. Deng, C. Barnes, S. Rusinkiewicz, A. Finkelstein, "Digital bas-relief
//!   from 3D scenes", *ACM SIGGRAPH* 2007 (integrating attenuated gradients into a relief).
//! - M. R. Hestenes, E. Stiefel, "Methods of conjugate gradients for solving linear
//!   systems", *J. Res. Nat. Bur. Standards* 49 (1952).
//! - Y. Notay, "Flexible conjugate gradients", *SIAM J. Sci. Comput.* 22 (2000) 1444–1460,
//!   and G. H. Golub, Q. Ye, "Inexact preconditioned conjugate gradient method with
//!   inner-outer iteration", *SIAM J. Sci. Comput.* 21 (1999) 1305–1320
//!   (the Polak–Ribière β that tolerates an inexact, here `f32`, preconditioner).
//! - O. Tatebe, "The multigrid preconditioned conjugate gradient method", 1993.
//!
//! The unknowns are the masked cells of a row-major `width × height` grid (row 0 at the
//! top). For a masked cell `c` the equation is
//! `Σ_{n ∈ 4-neighbours of c} (x_c − x_n) + screen_c · x_c = b_c`,
//! with `x_n = 0` for neighbours outside the mask or the grid.
//! The solver works on the bounding box of the mask, padded by one ring of zero cells.

use rayon::prelude::*;

use super::multigrid::{Hierarchy, Shape, Transfer, reset};

/// Errors of the Poisson solver.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SolverError {
    /// `width × height` does not fit in `usize`.
    ///
    /// How to fix: use a smaller grid.
    #[error("grid of {width} x {height} cells is too large")]
    GridTooLarge {
        /// Requested width in cells.
        width: usize,
        /// Requested height in cells.
        height: usize,
    },
    /// A slice does not have one value per grid cell.
    ///
    /// How to fix: pass slices of exactly `width × height` values, row-major.
    #[error("{what} has {got} values but the grid has {expected} cells")]
    SizeMismatch {
        /// Which argument is wrong: `"mask"`, `"screen"`, `"b"`, `"x"` or `"y"`.
        what: &'static str,
        /// Number of grid cells.
        expected: usize,
        /// Length of the slice.
        got: usize,
    },
    /// An input value on a masked cell is NaN or infinite.
    ///
    /// How to fix: clean the input; values outside the mask are ignored.
    #[error("{what} is not finite at cell {cell}")]
    NonFinite {
        /// Which argument holds the value: `"b"`, `"x"` or `"screen"`.
        what: &'static str,
        /// Row-major index of the cell.
        cell: usize,
    },
    /// A screening weight on a masked cell is negative, which would make the system
    /// indefinite.
    ///
    /// How to fix: pass weights `≥ 0`.
    #[error("screen weight {value} at cell {cell} is negative")]
    NegativeScreen {
        /// Row-major index of the cell.
        cell: usize,
        /// The offending weight.
        value: f64,
    },
    /// An option is out of its documented range.
    ///
    /// How to fix: see the documentation of the named `PoissonOptions` field.
    #[error("option {name} is invalid: {reason}")]
    InvalidOption {
        /// Name of the field.
        name: &'static str,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// The tolerance was not reached within `max_iterations`.
    ///
    /// The last iterate, which has the smallest energy-norm error of all iterates, is left
    /// in `x`. How to fix: raise `max_iterations` or loosen `tolerance`.
    #[error(
        "conjugate gradients did not converge in {iterations} iterations \
         (relative residual {relative_residual:e})"
    )]
    NotConverged {
        /// Iterations performed.
        iterations: usize,
        /// Relative residual `‖b − A x‖₂ / ‖b‖₂` of the iterate left in `x`.
        relative_residual: f64,
    },
    /// A bug in the solver, not in the input.
    ///
    /// How to fix: please file an issue with the input that triggers it.
    #[error("internal solver error: {reason}; please file an issue")]
    Internal {
        /// What went wrong.
        reason: &'static str,
    },
}

/// Options of [`PoissonSolver::solve`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct PoissonOptions {
    /// Target relative residual `‖b − A x‖₂ / ‖b‖₂` (unitless, relative, `≥ 0`).
    ///
    /// The norms run over the masked cells. Default value: [`PoissonOptions::DEFAULT_TOLERANCE`].
    pub tolerance: f64,
    /// Maximum number of conjugate gradient iterations (one V-cycle each).
    ///
    /// Default value: [`PoissonOptions::DEFAULT_MAX_ITERATIONS`].
    pub max_iterations: usize,
    /// Red-black Gauss–Seidel sweeps before and after each coarse-grid correction
    /// (the ν of a V(ν, ν) cycle, `≥ 1`).
    ///
    /// Default value: [`PoissonOptions::DEFAULT_SMOOTHING_SWEEPS`].
    pub smoothing_sweeps: usize,
    /// Grid transfer operators of the multigrid preconditioner.
    ///
    /// Default value: [`PoissonOptions::DEFAULT_TRANSFER`].
    pub transfer: Transfer,
    /// Whether a zero initial guess (`x = 0` on every masked cell) is replaced by a full
    /// multigrid (nested iteration) approximation before conjugate gradients start.
    ///
    /// It costs about one extra V-cycle and saves several iterations; a non-zero initial
    /// guess is always used as given. Default value: [`PoissonOptions::DEFAULT_FULL_MULTIGRID`].
    pub full_multigrid: bool,
}

impl PoissonOptions {
    /// Default of [`PoissonOptions::tolerance`]: `1e-8`.
    pub const DEFAULT_TOLERANCE: f64 = 1e-8;
    /// Default of [`PoissonOptions::max_iterations`]: 500.
    pub const DEFAULT_MAX_ITERATIONS: usize = 500;
    /// Default of [`PoissonOptions::smoothing_sweeps`]: 1, a V(1, 1) cycle.
    pub const DEFAULT_SMOOTHING_SWEEPS: usize = 1;
    /// Default of [`PoissonOptions::transfer`]: [`Transfer::Constant`].
    pub const DEFAULT_TRANSFER: Transfer = Transfer::Constant;
    /// Default of [`PoissonOptions::full_multigrid`]: `true`.
    pub const DEFAULT_FULL_MULTIGRID: bool = true;

    /// Returns the default options.
    pub const fn new() -> Self {
        Self {
            tolerance: Self::DEFAULT_TOLERANCE,
            max_iterations: Self::DEFAULT_MAX_ITERATIONS,
            smoothing_sweeps: Self::DEFAULT_SMOOTHING_SWEEPS,
            transfer: Self::DEFAULT_TRANSFER,
            full_multigrid: Self::DEFAULT_FULL_MULTIGRID,
        }
    }

    /// Returns these options with [`PoissonOptions::tolerance`] set to `tolerance`.
    pub const fn with_tolerance(mut self, tolerance: f64) -> Self {
        self.tolerance = tolerance;
        self
    }

    /// Returns these options with [`PoissonOptions::max_iterations`] set to `max_iterations`.
    pub const fn with_max_iterations(mut self, max_iterations: usize) -> Self {
        self.max_iterations = max_iterations;
        self
    }

    /// Returns these options with [`PoissonOptions::smoothing_sweeps`] set to `sweeps`.
    pub const fn with_smoothing_sweeps(mut self, sweeps: usize) -> Self {
        self.smoothing_sweeps = sweeps;
        self
    }

    /// Returns these options with [`PoissonOptions::transfer`] set to `transfer`.
    pub const fn with_transfer(mut self, transfer: Transfer) -> Self {
        self.transfer = transfer;
        self
    }

    /// Returns these options with [`PoissonOptions::full_multigrid`] set to `enabled`.
    pub const fn with_full_multigrid(mut self, enabled: bool) -> Self {
        self.full_multigrid = enabled;
        self
    }

    /// Checks every field against its documented range.
    fn validate(&self) -> Result<(), SolverError> {
        if !(self.tolerance >= 0.0 && self.tolerance.is_finite()) {
            return Err(SolverError::InvalidOption {
                name: "tolerance",
                reason: "must be finite and not negative",
            });
        }
        if self.smoothing_sweeps == 0 {
            return Err(SolverError::InvalidOption {
                name: "smoothing_sweeps",
                reason: "must be at least 1",
            });
        }
        Ok(())
    }
}

impl Default for PoissonOptions {
    fn default() -> Self {
        Self::new()
    }
}

/// What [`PoissonSolver::solve`] measured.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[non_exhaustive]
pub struct PoissonReport {
    /// Conjugate gradient iterations performed (one V-cycle each).
    pub iterations: usize,
    /// Relative residual `‖b − A x‖₂ / ‖b‖₂` of the returned `x`, recomputed from `x`
    /// (zero when `b` is zero on the mask).
    pub relative_residual: f64,
    /// Number of masked cells.
    pub unknown_count: usize,
    /// Number of multigrid levels, the finest included (zero for an empty mask).
    pub level_count: usize,
    /// Whether the tolerance was reached.
    pub converged: bool,
}

/// A reusable masked Poisson solver.
///
/// It keeps its multigrid hierarchy and vectors between calls, so solving many systems
/// of similar size allocates only once, and solving the same system (same mask and
/// screening) for another right-hand side reuses the hierarchy without setting it up again.
#[derive(Default)]
pub struct PoissonSolver {
    /// Multigrid preconditioner.
    hierarchy: Hierarchy,
    /// Diagonal `4 + screen` on unknowns, zero elsewhere (padded bounding-box grid); kept only for a
    /// screened system. Without screening the diagonal is 4 on the unknowns, which the finest level's
    /// inverse diagonal marks, and it is built in `q` for the set-up (`q` is rewritten before its use).
    diag: Vec<f64>,
    /// Whether the current system has a screening term.
    screened: bool,
    /// Iterate.
    x: Vec<f64>,
    /// Residual.
    r: Vec<f64>,
    /// Search direction.
    p: Vec<f64>,
    /// `A p`.
    q: Vec<f64>,
    /// Per-row partial sums of the reductions, summed in order for reproducible results.
    partials: Vec<[f64; 2]>,
    /// Whether the initial guess is zero on every masked cell.
    zero_guess: bool,
    /// What the hierarchy was last set up for, `None` when it is not set up.
    setup: Option<SetupKey>,
}

/// The settings a multigrid hierarchy is built from, besides the diagonal: a solve whose
/// settings and diagonal (the same mask and screening, placed the same way in its bounding
/// box) equal the last set-up's reuses the hierarchy as it is.
#[derive(Clone, Copy, Debug, PartialEq)]
struct SetupKey {
    /// Padded local grid.
    shape: Shape,
    /// Number of unknowns.
    unknown_count: usize,
    /// Grid transfer operators.
    transfer: Transfer,
    /// Smoothing sweeps.
    sweeps: usize,
}

/// Placement of the padded bounding-box grid inside the user's grid.
#[derive(Clone, Copy, Debug)]
struct Frame {
    /// Width of the user's grid.
    width: usize,
    /// First row of the bounding box.
    row0: usize,
    /// First column of the bounding box.
    col0: usize,
    /// Height of the bounding box.
    box_height: usize,
    /// Width of the bounding box.
    box_width: usize,
    /// Padded local grid.
    shape: Shape,
}

impl Frame {
    /// Returns the user-grid index of local row `i` (1-based), column 1.
    fn global_row_start(&self, i: usize) -> usize {
        (self.row0 + i - 1) * self.width + self.col0
    }
}

/// Per-row facts gathered in the validation scan.
#[derive(Clone)]
struct RowScan {
    /// First masked column, or `usize::MAX`.
    first: usize,
    /// Last masked column.
    last: usize,
    /// Masked cells in the row.
    count: usize,
    /// Sum of `b²` over the masked cells of the row.
    b_squared: f64,
    /// First invalid input in the row.
    error: Option<SolverError>,
}

impl PoissonSolver {
    /// Returns a solver with no buffers allocated yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Frees the iteration's four buffers of the grid's size (the iterate, residual, search direction and
    /// its image), which every solve fills anew, and keeps the multigrid set-up that a solve of the same
    /// system reuses: for a caller that holds the solver while it does other work with large buffers.
    pub fn release_work_buffers(&mut self) {
        for v in [&mut self.x, &mut self.r, &mut self.p, &mut self.q] {
            *v = Vec::new();
        }
    }

    /// Solves `A x = b` on the masked cells of a `width × height` grid.
    ///
    /// All slices are row-major with one value per cell (row 0 at the top).
    /// `mask` marks the unknowns; `screen`, when given, holds the screening weight
    /// (`≥ 0`, in units of the unit-spaced Laplacian) of every masked cell; `b` is the
    /// right-hand side, of which only the masked cells are read.
    /// On input `x` holds the initial guess (only masked cells are read); on output it
    /// holds the solution, exactly `0.0` outside the mask.
    /// An empty mask, or `b` zero on the mask, gives `x = 0` after 0 iterations.
    ///
    /// # Errors
    /// [`SolverError::SizeMismatch`] or [`SolverError::GridTooLarge`] for slices of the
    /// wrong size, [`SolverError::NonFinite`] for NaN or infinite inputs on masked cells,
    /// [`SolverError::NegativeScreen`], [`SolverError::InvalidOption`], and
    /// [`SolverError::NotConverged`] when the tolerance is not reached within
    /// `max_iterations` (the last iterate is then left in `x`).
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        width: usize,
        height: usize,
        mask: &[bool],
        screen: Option<&[f64]>,
        b: &[f64],
        x: &mut [f64],
        options: &PoissonOptions,
    ) -> Result<PoissonReport, SolverError> {
        options.validate()?;
        let cells = check_sizes(width, height, mask, screen, b, x.len(), "x")?;
        let scan = scan_rows(width, height, mask, screen, b, x);
        let mut first = usize::MAX;
        let mut last = 0;
        let mut row0 = usize::MAX;
        let mut row1 = 0;
        let mut unknown_count = 0;
        let mut b_squared = 0.0;
        for (i, row) in scan.iter().enumerate() {
            if let Some(error) = &row.error {
                return Err(error.clone());
            }
            if row.count > 0 {
                first = first.min(row.first);
                last = last.max(row.last);
                row0 = row0.min(i);
                row1 = i;
                unknown_count += row.count;
                b_squared += row.b_squared;
            }
        }
        debug_assert!(cells >= unknown_count);
        if unknown_count == 0 || b_squared == 0.0 {
            x.fill(0.0);
            return Ok(PoissonReport {
                iterations: 0,
                relative_residual: 0.0,
                unknown_count,
                level_count: 0,
                converged: true,
            });
        }
        let b_norm = b_squared.sqrt();
        let box_width = last - first + 1;
        let box_height = row1 - row0 + 1;
        let frame = Frame {
            width,
            row0,
            col0: first,
            box_height,
            box_width,
            shape: Shape::new(box_width, box_height),
        };
        self.screened = screen.is_some();
        self.load(&frame, mask, screen, x);
        let key = SetupKey {
            shape: frame.shape,
            unknown_count,
            transfer: options.transfer,
            sweeps: options.smoothing_sweeps,
        };
        // The set-up (coarsening and the coarsest factor) depends on nothing else, so a solve of
        // the same system with another right-hand side skips it. The hierarchy is only the
        // preconditioner: one built from a diagonal equal to this one in `f32` (its finest
        // level's own copy, so no copy is kept here) serves as well as a new one.
        let diag = if self.screened { &self.diag } else { &self.q };
        if self.setup != Some(key) || !self.hierarchy.built_from(diag) {
            self.setup = None;
            self.hierarchy
                .setup(frame.shape, diag, unknown_count, options.transfer, options.smoothing_sweeps)
                .map_err(|reason| SolverError::Internal { reason })?;
            self.setup = Some(key);
        }
        // Without screening `q` held the diagonal for the set-up; with it, `q` is new here.
        reset(&mut self.q, frame.shape.len());
        let result = self.iterate(&frame, b, b_norm, options);
        self.store(&frame, mask, x);
        let (iterations, relative_residual, converged) = result?;
        if !converged {
            return Err(SolverError::NotConverged { iterations, relative_residual });
        }
        Ok(PoissonReport {
            iterations,
            relative_residual,
            unknown_count,
            level_count: self.hierarchy.level_count(),
            converged,
        })
    }

    /// Fills the local diagonal (in `q` without screening) and the local initial guess.
    fn load(&mut self, frame: &Frame, mask: &[bool], screen: Option<&[f64]>, x: &[f64]) {
        let shape = frame.shape;
        let n = shape.len();
        if screen.is_none() {
            self.diag = Vec::new();
        }
        let diag = if screen.is_some() { &mut self.diag } else { &mut self.q };
        reset(diag, n);
        for v in [&mut self.x, &mut self.r, &mut self.p] {
            reset(v, n);
        }
        self.partials.clear();
        self.partials.resize(shape.rows, [0.0; 2]);
        let s = shape.stride;
        let f = |i: usize, (d_row, x_row): (&mut [f64], &mut [f64])| -> bool {
            if i == 0 || i > frame.box_height {
                return false;
            }
            let g = frame.global_row_start(i);
            let mut nonzero = false;
            for j in 1..=frame.box_width {
                let gk = g + j - 1;
                if mask[gk] {
                    d_row[j] = 4.0 + screen.map_or(0.0, |s| s[gk]);
                    x_row[j] = x[gk];
                    nonzero |= x[gk] != 0.0;
                }
            }
            nonzero
        };
        let diag = if screen.is_some() { &mut self.diag } else { &mut self.q };
        let rows = diag.par_chunks_mut(s).zip(self.x.par_chunks_mut(s));
        let nonzero = rows
            .with_min_len(shape.task_rows())
            .enumerate()
            .map(|(i, r)| f(i, r))
            .reduce(|| false, |a, b| a | b);
        self.zero_guess = !nonzero;
    }

    /// Writes the local solution into the user's `x`, zero outside the mask.
    fn store(&self, frame: &Frame, mask: &[bool], x: &mut [f64]) {
        let s = frame.shape.stride;
        let local = &self.x;
        x.par_chunks_mut(frame.width).with_min_len(frame.shape.task_rows()).enumerate().for_each(
            |(gi, row)| {
                row.fill(0.0);
                if gi < frame.row0 || gi >= frame.row0 + frame.box_height {
                    return;
                }
                let i = gi - frame.row0 + 1;
                let mrow = &mask[gi * frame.width..(gi + 1) * frame.width];
                for j in 1..=frame.box_width {
                    let gj = frame.col0 + j - 1;
                    if mrow[gj] {
                        row[gj] = local[i * s + j];
                    }
                }
            },
        );
    }

    /// Sets `r = b − A x` (and the finest multigrid buffers from it) and returns `‖r‖²`.
    fn true_residual(&mut self, frame: &Frame, b: &[f64]) -> f64 {
        let shape = frame.shape;
        let s = shape.stride;
        let n = frame.box_width;
        let (diag, x, screened) = (&self.diag, &self.x, self.screened);
        let (fine, inv_diag) = self.hierarchy.fine_buffers_and_inverse();
        self.r
            .par_chunks_mut(s)
            .zip(fine.rhs.par_chunks_mut(s))
            .zip(self.partials.par_iter_mut())
            .with_min_len(shape.task_rows())
            .enumerate()
            .for_each(|(i, ((r_row, rhs_row), partial))| {
                partial[0] = 0.0;
                if i == 0 || i > frame.box_height {
                    return;
                }
                let g = frame.global_row_start(i);
                let base = i * s;
                let b = &b[g..g + n];
                let rows = StencilRows::new(x, base, s, n);
                let r = &mut r_row[1..1 + n];
                partial[0] = if screened {
                    residual_row::<true, f64>(&diag[base + 1..base + 1 + n], b, rows, r)
                } else {
                    residual_row::<false, f32>(&inv_diag[base + 1..base + 1 + n], b, rows, r)
                };
                fill_fine_row(r_row, rhs_row);
            });
        self.partials.iter().map(|p| p[0]).sum()
    }

    /// Runs preconditioned conjugate gradients; returns (iterations, relative residual,
    /// converged).
    fn iterate(
        &mut self,
        frame: &Frame,
        b: &[f64],
        b_norm: f64,
        options: &PoissonOptions,
    ) -> Result<(usize, f64, bool), SolverError> {
        let shape = frame.shape;
        let s = shape.stride;
        let n = shape.width;
        let task_rows = shape.task_rows();
        let target = options.tolerance * b_norm;
        let mut rr = self.true_residual(frame, b);
        if rr.sqrt() <= target {
            return Ok((0, rr.sqrt() / b_norm, true));
        }
        if options.full_multigrid && self.zero_guess {
            // The residual of x = 0 is b, which `true_residual` put in the finest
            // right-hand side.
            self.hierarchy.full_multigrid();
            let (sol, _) = self.hierarchy.fine_view();
            self.x.par_chunks_mut(s).zip(sol.par_chunks(s)).with_min_len(task_rows).for_each(
                |(x_row, z_row)| {
                    for (x, &z) in x_row.iter_mut().zip(z_row) {
                        *x = f64::from(z);
                    }
                },
            );
            rr = self.true_residual(frame, b);
            if rr.sqrt() <= target {
                return Ok((0, rr.sqrt() / b_norm, true));
            }
        }
        let mut restart = true;
        let mut rz_old = 0.0;
        let mut alpha_old = 0.0;
        let mut iterations = 0;
        while iterations < options.max_iterations {
            iterations += 1;
            self.hierarchy.vcycle();
            let z = self.hierarchy.fine_solution();

            // Reductions (z, r) and (z, q_old).
            let (r, q) = (&self.r, &self.q);
            self.partials.par_iter_mut().with_min_len(task_rows).enumerate().for_each(|(i, partial)| {
                *partial = [0.0; 2];
                if i == 0 || i + 1 == shape.rows {
                    return;
                }
                let range = i * s + 1..i * s + 1 + n;
                let (z, r, q) = (&z[range.clone()], &r[range.clone()], &q[range]);
                let (mut zr, mut zq) = (0.0, 0.0);
                for m in 0..n {
                    let zm = f64::from(z[m]);
                    zr += zm * r[m];
                    zq += zm * q[m];
                }
                *partial = [zr, zq];
            });
            let (rz, zq) = self.partials.iter().fold((0.0, 0.0), |(a, b), p| (a + p[0], b + p[1]));
            if !(rz > 0.0 && rz.is_finite()) {
                return Err(SolverError::Internal { reason: "the preconditioner is not positive definite" });
            }
            // Flexible (Polak–Ribière) β = (z, r − r_old) / (z_old, r_old), with
            // r − r_old = −α_old q_old, clipped at zero.
            let beta = if restart { 0.0 } else { (-alpha_old * zq / rz_old).max(0.0) };
            restart = false;
            rz_old = rz;

            // p = z + β p, q = A p = A z + β q, and (p, q).
            let diag = &self.diag;
            let screened = self.screened;
            let (z, inv_diag) = self.hierarchy.fine_view();
            self.p
                .par_chunks_mut(s)
                .zip(self.q.par_chunks_mut(s))
                .zip(self.partials.par_iter_mut())
                .with_min_len(task_rows)
                .enumerate()
                .for_each(|(i, ((p_row, q_row), partial))| {
                    partial[0] = 0.0;
                    if i == 0 || i + 1 == shape.rows {
                        return;
                    }
                    let base = i * s;
                    let rows = StencilRows::new(z, base, s, n);
                    let d = if screened { &diag[base + 1..base + 1 + n] } else { &[][..] };
                    let inv = &inv_diag[base + 1..base + 1 + n];
                    let (p, q) = (&mut p_row[1..1 + n], &mut q_row[1..1 + n]);
                    partial[0] = if screened {
                        direction_row::<true>(d, inv, rows, p, q, beta)
                    } else {
                        direction_row::<false>(d, inv, rows, p, q, beta)
                    };
                });
            let pq: f64 = self.partials.iter().map(|p| p[0]).sum();
            if !(pq > 0.0 && pq.is_finite()) {
                return Err(SolverError::Internal { reason: "conjugate gradients broke down" });
            }
            let alpha = rz / pq;
            alpha_old = alpha;

            // x += α p, r −= α q, (r, r), and the next V-cycle's input.
            let (p, q) = (&self.p, &self.q);
            let fine = self.hierarchy.fine_buffers();
            self.x
                .par_chunks_mut(s)
                .zip(self.r.par_chunks_mut(s))
                .zip(fine.rhs.par_chunks_mut(s))
                .zip(self.partials.par_iter_mut())
                .with_min_len(task_rows)
                .enumerate()
                .for_each(|(i, (((x_row, r_row), rhs_row), partial))| {
                    partial[0] = 0.0;
                    if i == 0 || i + 1 == shape.rows {
                        return;
                    }
                    let base = i * s;
                    let (p, q) = (&p[base + 1..base + 1 + n], &q[base + 1..base + 1 + n]);
                    let x = &mut x_row[1..1 + n];
                    let r = &mut r_row[1..1 + n];
                    let mut sum = 0.0;
                    for m in 0..n {
                        x[m] += alpha * p[m];
                        let rk = r[m] - alpha * q[m];
                        r[m] = rk;
                        sum += rk * rk;
                    }
                    partial[0] = sum;
                    fill_fine_row(r_row, rhs_row);
                });
            rr = self.partials.iter().map(|p| p[0]).sum();
            if rr.sqrt() <= target {
                // Confirm with the true residual, which the recurrence may drift from.
                rr = self.true_residual(frame, b);
                if rr.sqrt() <= target {
                    return Ok((iterations, rr.sqrt() / b_norm, true));
                }
                restart = true;
            }
        }
        let rr = self.true_residual(frame, b);
        Ok((iterations, rr.sqrt() / b_norm, false))
    }
}

/// The five stencil rows of one grid row: centre, left, right, up and down, each
/// `n` cells long starting at column 1.
#[derive(Clone, Copy)]
struct StencilRows<'a, T> {
    /// Centre values.
    c: &'a [T],
    /// Left neighbours.
    l: &'a [T],
    /// Right neighbours.
    r: &'a [T],
    /// Upper neighbours.
    u: &'a [T],
    /// Lower neighbours.
    d: &'a [T],
}

impl<'a, T> StencilRows<'a, T> {
    /// Slices the stencil rows of the interior row starting at `base` (column 0).
    fn new(v: &'a [T], base: usize, s: usize, n: usize) -> Self {
        Self {
            c: &v[base + 1..base + 1 + n],
            l: &v[base..base + n],
            r: &v[base + 2..base + 2 + n],
            u: &v[base - s + 1..base - s + 1 + n],
            d: &v[base + s + 1..base + s + 1 + n],
        }
    }
}

/// Writes `r = b − A x` on one row (0 off the unknowns) and returns the row's `(r, r)`.
///
/// `d` is the diagonal with screening; without it, `d` is the finest level's inverse diagonal,
/// non-zero on the unknowns, whose diagonal is 4.
#[inline(always)]
fn residual_row<const SCREENED: bool, D: Copy + Into<f64>>(
    d: &[D],
    b: &[f64],
    x: StencilRows<'_, f64>,
    r: &mut [f64],
) -> f64 {
    let n = r.len();
    let (d, b, c, l, rt, u, dn) = (&d[..n], &b[..n], &x.c[..n], &x.l[..n], &x.r[..n], &x.u[..n], &x.d[..n]);
    let mut sum = 0.0;
    for m in 0..n {
        let dm: f64 = d[m].into();
        let v = if SCREENED {
            if dm > 0.0 { b[m] - (dm * c[m] - (l[m] + rt[m] + u[m] + dn[m])) } else { 0.0 }
        } else if dm != 0.0 {
            b[m] - (4.0 * c[m] - (l[m] + rt[m] + u[m] + dn[m]))
        } else {
            0.0
        };
        r[m] = v;
        sum += v * v;
    }
    sum
}

/// Updates `p = z + β p` and `q = A z + β q` on one row and returns the row's `(p, q)`.
///
/// Without screening the diagonal is 4 on every unknown, and the unknowns are read from
/// the non-zero entries of `inv`, which saves reading the `f64` diagonal.
#[inline(always)]
fn direction_row<const SCREENED: bool>(
    d: &[f64],
    inv: &[f32],
    z: StencilRows<'_, f32>,
    p: &mut [f64],
    q: &mut [f64],
    beta: f64,
) -> f64 {
    let n = p.len();
    let (c, l, r, u, dn) = (&z.c[..n], &z.l[..n], &z.r[..n], &z.u[..n], &z.d[..n]);
    let (inv, q) = (&inv[..n], &mut q[..n]);
    let d = if SCREENED { &d[..n] } else { &d[..0] };
    let mut pq = 0.0;
    for m in 0..n {
        let cm = f64::from(c[m]);
        let sum = f64::from(l[m]) + f64::from(r[m]) + f64::from(u[m]) + f64::from(dn[m]);
        let az = if SCREENED {
            if d[m] > 0.0 { d[m] * cm - sum } else { 0.0 }
        } else if inv[m] != 0.0 {
            4.0 * cm - sum
        } else {
            0.0
        };
        let pk = cm + beta * p[m];
        let qk = az + beta * q[m];
        p[m] = pk;
        q[m] = qk;
        pq += pk * qk;
    }
    pq
}

/// Copies a residual row into the finest multigrid right-hand side (`f32`).
#[inline(always)]
fn fill_fine_row(r: &[f64], rhs: &mut [f32]) {
    for (o, &v) in rhs[..r.len()].iter_mut().zip(r) {
        *o = v as f32;
    }
}

/// Checks the lengths of the input slices and returns the cell count.
fn check_sizes(
    width: usize,
    height: usize,
    mask: &[bool],
    screen: Option<&[f64]>,
    b: &[f64],
    x_len: usize,
    x_name: &'static str,
) -> Result<usize, SolverError> {
    let cells = width.checked_mul(height).ok_or(SolverError::GridTooLarge { width, height })?;
    let lengths = [
        ("mask", mask.len()),
        ("screen", screen.map_or(cells, <[f64]>::len)),
        ("b", b.len()),
        (x_name, x_len),
    ];
    for (what, got) in lengths {
        if got != cells {
            return Err(SolverError::SizeMismatch { what, expected: cells, got });
        }
    }
    Ok(cells)
}

/// Scans every row for its masked extent and count, `Σ b²`, and invalid inputs.
fn scan_rows(
    width: usize,
    height: usize,
    mask: &[bool],
    screen: Option<&[f64]>,
    b: &[f64],
    x: &[f64],
) -> Vec<RowScan> {
    let task_rows = (1usize << 13).div_ceil(width.max(1));
    (0..height)
        .into_par_iter()
        .with_min_len(task_rows)
        .map(|i| {
            let mut scan = RowScan { first: usize::MAX, last: 0, count: 0, b_squared: 0.0, error: None };
            for j in 0..width {
                let k = i * width + j;
                if !mask[k] {
                    continue;
                }
                scan.first = scan.first.min(j);
                scan.last = j;
                scan.count += 1;
                let error = if !b[k].is_finite() {
                    Some(SolverError::NonFinite { what: "b", cell: k })
                } else if !x[k].is_finite() {
                    Some(SolverError::NonFinite { what: "x", cell: k })
                } else {
                    match screen.map(|s| s[k]) {
                        Some(v) if !v.is_finite() => Some(SolverError::NonFinite { what: "screen", cell: k }),
                        Some(v) if v < 0.0 => Some(SolverError::NegativeScreen { cell: k, value: v }),
                        _ => None,
                    }
                };
                if error.is_some() {
                    scan.error = error;
                    return scan;
                }
                scan.b_squared += b[k] * b[k];
            }
            scan
        })
        .collect()
}

/// Computes `y = A x` on the masked cells and `y = 0` outside the mask.
///
/// This is the operator [`PoissonSolver::solve`] inverts, exposed for the tests of other
/// modules. It returns an error instead of writing `y` when a slice does not have
/// `width × height` values. Values of `x` outside the mask are treated as zero.
pub fn try_apply_operator(
    width: usize,
    height: usize,
    mask: &[bool],
    screen: Option<&[f64]>,
    x: &[f64],
    y: &mut [f64],
) -> Result<(), SolverError> {
    check_sizes(width, height, mask, screen, x, y.len(), "y")?;
    let value = |k: usize| if mask[k] { x[k] } else { 0.0 };
    for i in 0..height {
        for j in 0..width {
            let k = i * width + j;
            if !mask[k] {
                y[k] = 0.0;
                continue;
            }
            let mut v = (4.0 + screen.map_or(0.0, |s| s[k])) * x[k];
            if j > 0 {
                v -= value(k - 1);
            }
            if j + 1 < width {
                v -= value(k + 1);
            }
            if i > 0 {
                v -= value(k - width);
            }
            if i + 1 < height {
                v -= value(k + width);
            }
            y[k] = v;
        }
    }
    Ok(())
}

/// Computes `y = A x` on the masked cells and `y = 0` outside the mask.
///
/// This is the operator [`PoissonSolver::solve`] inverts, exposed for the tests of other
/// modules: `(A x)_c = Σ_n (x_c − x_n) + screen_c x_c` over the 4-neighbours `n` of a
/// masked cell `c`, with `x_n = 0` outside the mask or the grid. Values of `x` outside
/// the mask are treated as zero. It does not panic: when a slice does not have
/// `width × height` values, every value of `y` is set to NaN
/// (use [`try_apply_operator`] to get the error instead).
pub fn apply_operator(
    width: usize,
    height: usize,
    mask: &[bool],
    screen: Option<&[f64]>,
    x: &[f64],
    y: &mut [f64],
) {
    if try_apply_operator(width, height, mask, screen, x, y).is_err() {
        y.fill(f64::NAN);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A test problem: grid size, mask, optional screen and the exact solution.
    #[derive(Clone)]
    struct Case {
        /// Grid width.
        width: usize,
        /// Grid height.
        height: usize,
        /// Unknown cells.
        mask: Vec<bool>,
        /// Optional screening weights.
        screen: Option<Vec<f64>>,
        /// Exact solution (zero outside the mask).
        x_true: Vec<f64>,
    }

    /// Every option variant a case is run under.
    fn variants() -> Vec<PoissonOptions> {
        let mut out = Vec::new();
        for transfer in [Transfer::Constant, Transfer::Bilinear] {
            for sweeps in [1, 2] {
                for full_multigrid in [true, false] {
                    out.push(
                        PoissonOptions::new()
                            .with_transfer(transfer)
                            .with_smoothing_sweeps(sweeps)
                            .with_full_multigrid(full_multigrid)
                            .with_tolerance(1e-11),
                    );
                }
            }
        }
        out
    }

    /// Deterministic pseudo-random numbers in [0, 1).
    fn rng(seed: u64) -> impl FnMut() -> f64 {
        let mut state = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
        move || {
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// Builds a case from a mask function, with a smooth plus noisy exact solution.
    fn case(width: usize, height: usize, mask: impl Fn(usize, usize) -> bool) -> Case {
        let mut next = rng((width * 31 + height) as u64);
        let mut m = vec![false; width * height];
        let mut x_true = vec![0.0; width * height];
        for i in 0..height {
            for j in 0..width {
                let k = i * width + j;
                if mask(i, j) {
                    m[k] = true;
                    x_true[k] = (0.1 * j as f64).sin() * (0.07 * i as f64).cos() + 0.2 * next();
                }
            }
        }
        Case { width, height, mask: m, screen: None, x_true }
    }

    /// The right-hand side `A x_true`.
    fn rhs(c: &Case) -> Vec<f64> {
        let mut b = vec![0.0; c.width * c.height];
        apply_operator(c.width, c.height, &c.mask, c.screen.as_deref(), &c.x_true, &mut b);
        b
    }

    /// Solves a case and checks the invariants: the residual recomputed with
    /// `apply_operator` meets the tolerance, `x` is exactly zero outside the mask, and `x`
    /// is close to `x_true`. Returns the solution and report.
    fn check_with(
        c: &Case,
        options: &PoissonOptions,
        solver: &mut PoissonSolver,
    ) -> (Vec<f64>, PoissonReport) {
        let b = rhs(c);
        let mut x = vec![f64::NAN; c.width * c.height];
        for (k, v) in x.iter_mut().enumerate() {
            if c.mask[k] {
                *v = 0.0;
            }
        }
        let report = solver
            .solve(c.width, c.height, &c.mask, c.screen.as_deref(), &b, &mut x, options)
            .expect("solve");
        assert!(report.converged);
        for (k, &v) in x.iter().enumerate() {
            if !c.mask[k] {
                assert_eq!(v.to_bits(), 0.0f64.to_bits(), "cell {k} outside the mask");
            }
        }
        let mut ax = vec![0.0; x.len()];
        apply_operator(c.width, c.height, &c.mask, c.screen.as_deref(), &x, &mut ax);
        let b_norm = b.iter().map(|v| v * v).sum::<f64>().sqrt();
        let r_norm = b.iter().zip(&ax).map(|(b, a)| (b - a) * (b - a)).sum::<f64>().sqrt();
        if b_norm > 0.0 {
            let rel = r_norm / b_norm;
            assert!(rel <= options.tolerance, "residual {rel} > {}", options.tolerance);
            assert!((rel - report.relative_residual).abs() <= 1e-3 * options.tolerance + 1e-15);
        }
        let scale = c.x_true.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
        let err = x.iter().zip(&c.x_true).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(err <= 1e-6 * scale, "max error {err} (scale {scale})");
        (x, report)
    }

    /// Runs [`check_with`] under every option variant with a fresh solver.
    fn check(c: &Case) -> Vec<PoissonReport> {
        variants().iter().map(|o| check_with(c, o, &mut PoissonSolver::new()).1).collect()
    }

    /// A filled ellipse: the benchmark shape, big enough for several levels.
    #[test]
    fn ellipse_recovers_known_solution() {
        let c = case(150, 130, |i, j| {
            let (x, y) = ((j as f64 - 75.0) / 70.0, (i as f64 - 65.0) / 55.0);
            x * x + y * y < 1.0
        });
        for r in check(&c) {
            assert!(r.level_count >= 4);
            assert!(r.iterations < 40, "{r:?}");
        }
    }

    /// A solve after the work buffers were freed gives the same bits, and the set-up is kept.
    #[test]
    fn released_buffers_change_no_solution() {
        let c = case(90, 70, |i, j| (i + 2 * j) % 13 != 0);
        let mut solver = PoissonSolver::new();
        let (first, _) = check_with(&c, &PoissonOptions::default(), &mut solver);
        solver.release_work_buffers();
        assert!(solver.x.capacity() + solver.r.capacity() + solver.p.capacity() + solver.q.capacity() == 0);
        assert!(solver.setup.is_some());
        let (again, _) = check_with(&c, &PoissonOptions::default(), &mut solver);
        assert!(first.iter().zip(&again).all(|(a, b)| a.to_bits() == b.to_bits()));
    }

    /// The default tolerance is met with a zero initial guess.
    #[test]
    fn default_tolerance_is_met() {
        let c = case(90, 90, |i, j| (i + j) % 17 != 0);
        check_with(&c, &PoissonOptions::default(), &mut PoissonSolver::new());
    }

    /// A mask that touches all four grid borders, including the corners.
    #[test]
    fn mask_touching_border() {
        check(&case(64, 40, |i, j| !(i == 20 && j > 5 && j < 60)));
    }

    /// Several disconnected components of different sizes.
    #[test]
    fn disconnected_components() {
        check(&case(80, 60, |i, j| {
            (i < 10 && j < 10) || (i > 20 && i < 50 && j > 30 && j < 70) || (i == 55 && j == 5) || (j == 75)
        }));
    }

    /// A nasty mask: blobs, one-cell strips, diagonal lines and a lattice of holes.
    #[test]
    fn nasty_mask_stays_robust() {
        let mut next = rng(7);
        let discs: Vec<(f64, f64, f64)> =
            (0..12).map(|_| (next() * 160.0, next() * 160.0, 4.0 + 12.0 * next())).collect();
        let c = case(160, 160, |i, j| {
            let blob = discs.iter().any(|&(ci, cj, r)| {
                let (di, dj) = (i as f64 - ci, j as f64 - cj);
                di * di + dj * dj < r * r
            });
            let strip = i % 23 == 4 || (i + j) % 41 == 0 || j % 31 < 2;
            let hole = (i / 3 + j / 3) % 2 == 0 && i % 3 == 1 && j % 3 == 1;
            (blob || strip) && !hole
        });
        for r in check(&c) {
            assert!(r.iterations < 40, "{r:?}");
        }
    }

    /// A checkerboard: no two unknowns are neighbours, so A is diagonal.
    #[test]
    fn checkerboard_mask() {
        check(&case(33, 31, |i, j| (i + j) % 2 == 0));
    }

    /// The screened operator, with moderate and large weights.
    #[test]
    fn screened_operator() {
        for scale in [0.5, 1e3] {
            let mut c = case(100, 70, |i, j| i > 3 && j > 2 && (i * j) % 13 != 1);
            let mut next = rng(3);
            c.screen = Some((0..c.mask.len()).map(|_| scale * next()).collect());
            for r in check(&c) {
                assert!(r.iterations < 40, "{r:?}");
            }
        }
    }

    /// Mirroring the mask and `b` left to right mirrors `x`.
    #[test]
    fn mirror_symmetry() {
        // An odd bounding-box width, so the 2×2 blocks of the two problems differ.
        let c = case(75, 50, |i, j| {
            let (x, y) = (j as f64 - 40.0, i as f64 - 25.0);
            x * x / 900.0 + y * y / 400.0 < 1.0 && j != 40
        });
        let mirror = |v: &[f64]| -> Vec<f64> {
            (0..v.len()).map(|k| v[(k / c.width) * c.width + c.width - 1 - k % c.width]).collect()
        };
        let mask_m: Vec<bool> =
            (0..c.mask.len()).map(|k| c.mask[(k / c.width) * c.width + c.width - 1 - k % c.width]).collect();
        let b = rhs(&c);
        let b_m = mirror(&b);
        let options = PoissonOptions::new().with_tolerance(1e-13);
        let mut solver = PoissonSolver::new();
        let mut x = vec![0.0; b.len()];
        solver.solve(c.width, c.height, &c.mask, None, &b, &mut x, &options).unwrap();
        let mut x_m = vec![0.0; b.len()];
        solver.solve(c.width, c.height, &mask_m, None, &b_m, &mut x_m, &options).unwrap();
        let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = mirror(&x).iter().zip(&x_m).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(diff <= 1e-9 * scale, "mirror difference {diff}");
    }

    /// One solver reused on two grid sizes gives the results of fresh solvers.
    #[test]
    fn reuse_on_two_sizes() {
        let big = case(120, 100, |i, j| (i * 3 + j * 5) % 29 != 0);
        let small = case(17, 9, |i, j| i != 4 || j == 8);
        let options = PoissonOptions::default();
        let mut solver = PoissonSolver::new();
        let (a1, _) = check_with(&big, &options, &mut solver);
        let (b1, _) = check_with(&small, &options, &mut solver);
        let (a2, _) = check_with(&big, &options, &mut solver);
        let (a0, _) = check_with(&big, &options, &mut PoissonSolver::new());
        let (b0, _) = check_with(&small, &options, &mut PoissonSolver::new());
        assert_eq!(a1, a0);
        assert_eq!(a2, a0);
        assert_eq!(b1, b0);
    }

    /// Solving the same system again (another right-hand side) reuses the hierarchy, and
    /// a change of mask, screening or options in between sets it up again: every result
    /// is the fresh solver's, bit for bit.
    #[test]
    fn reuse_of_the_same_system() {
        let c = case(130, 110, |i, j| {
            let (x, y) = ((j as f64 - 65.0) / 60.0, (i as f64 - 55.0) / 50.0);
            x * x + y * y < 1.0
        });
        let mut other = case(130, 110, |i, j| {
            let (x, y) = ((j as f64 - 65.0) / 60.0, (i as f64 - 55.0) / 50.0);
            x * x + y * y < 1.0
        });
        let mut next = rng(11);
        other.x_true.iter_mut().zip(&other.mask).for_each(|(v, &m)| *v = if m { next() } else { 0.0 });
        let mut screened = c.clone();
        screened.screen = Some(vec![0.3; c.mask.len()]);
        let mut shifted = c.clone();
        shifted.mask[c.width * 55 + 65] = false;
        shifted.x_true[c.width * 55 + 65] = 0.0;
        let options = PoissonOptions::default();
        let bilinear = options.with_transfer(Transfer::Bilinear);
        let mut solver = PoissonSolver::new();
        for (case, o) in [
            (&c, &options),
            (&other, &options),
            (&c, &options),
            (&screened, &options),
            (&c, &options),
            (&shifted, &options),
            (&c, &bilinear),
            (&other, &options),
        ] {
            let (reused, r1) = check_with(case, o, &mut solver);
            let (fresh, r0) = check_with(case, o, &mut PoissonSolver::new());
            assert_eq!(reused, fresh);
            assert_eq!(r1, r0);
        }
    }

    /// A non-zero initial guess is used and the result still meets the tolerance.
    #[test]
    fn initial_guess() {
        let c = case(50, 50, |i, j| i > 0 && j > 0 && i < 49 && j < 49);
        let b = rhs(&c);
        let mut x: Vec<f64> = c.x_true.iter().map(|v| v * 0.999 + 1e-3).collect();
        let report = PoissonSolver::new()
            .solve(50, 50, &c.mask, None, &b, &mut x, &PoissonOptions::default())
            .unwrap();
        assert!(report.relative_residual <= 1e-8);
        assert!(x[0] == 0.0);
    }

    /// Tiny and degenerate grids: 0 × n, n × 0, 1 × 1, 1 × n, n × 1, a single cell.
    #[test]
    fn degenerate_grids() {
        for (w, h) in [(0, 0), (0, 5), (5, 0)] {
            let mut x = vec![];
            let r =
                PoissonSolver::new().solve(w, h, &[], None, &[], &mut x, &PoissonOptions::default()).unwrap();
            assert_eq!((r.iterations, r.unknown_count, r.relative_residual), (0, 0, 0.0));
        }
        check(&case(1, 1, |_, _| true));
        check(&case(1, 300, |i, _| i % 50 != 0));
        check(&case(300, 1, |_, j| j % 7 != 3));
        check(&case(2, 2, |i, j| i == j));
        // A single unknown cell in a larger grid: x = b / 4.
        let mut mask = vec![false; 25];
        mask[12] = true;
        let mut b = vec![0.0; 25];
        b[12] = 2.0;
        let mut x = vec![5.0; 25];
        let r =
            PoissonSolver::new().solve(5, 5, &mask, None, &b, &mut x, &PoissonOptions::default()).unwrap();
        assert!(r.converged && (x[12] - 0.5).abs() < 1e-12);
        assert!(x.iter().enumerate().all(|(k, &v)| k == 12 || v == 0.0));
    }

    /// An empty mask and a zero right-hand side give x = 0 in 0 iterations.
    #[test]
    fn empty_mask_and_zero_rhs() {
        let mut x = vec![3.0; 12];
        let r = PoissonSolver::new()
            .solve(4, 3, &[false; 12], None, &[1.0; 12], &mut x, &PoissonOptions::default())
            .unwrap();
        assert_eq!((r.iterations, r.relative_residual, r.unknown_count, r.level_count), (0, 0.0, 0, 0));
        assert!(x.iter().all(|&v| v == 0.0));
        let mut x = vec![3.0; 12];
        let r = PoissonSolver::new()
            .solve(4, 3, &[true; 12], None, &[0.0; 12], &mut x, &PoissonOptions::default())
            .unwrap();
        assert_eq!((r.iterations, r.relative_residual, r.unknown_count), (0, 0.0, 12));
        assert!(x.iter().all(|&v| v == 0.0));
    }

    /// Invalid inputs are errors that name the offending argument and cell.
    #[test]
    fn invalid_inputs() {
        let o = PoissonOptions::default();
        let mut s = PoissonSolver::new();
        let mask = [true; 6];
        let mut x = vec![0.0; 6];
        let mut b = vec![1.0; 6];
        assert_eq!(
            s.solve(3, 2, &mask[..5], None, &b, &mut x, &o),
            Err(SolverError::SizeMismatch { what: "mask", expected: 6, got: 5 })
        );
        assert_eq!(
            s.solve(3, 2, &mask, Some(&[0.0; 2]), &b, &mut x, &o),
            Err(SolverError::SizeMismatch { what: "screen", expected: 6, got: 2 })
        );
        assert_eq!(
            s.solve(3, 2, &mask, None, &b, &mut x[..4], &o),
            Err(SolverError::SizeMismatch { what: "x", expected: 6, got: 4 })
        );
        assert_eq!(
            s.solve(usize::MAX, 2, &mask, None, &b, &mut x, &o),
            Err(SolverError::GridTooLarge { width: usize::MAX, height: 2 })
        );
        b[4] = f64::NAN;
        assert_eq!(
            s.solve(3, 2, &mask, None, &b, &mut x, &o),
            Err(SolverError::NonFinite { what: "b", cell: 4 })
        );
        // Non-finite values outside the mask are ignored.
        let mut m2 = mask;
        m2[4] = false;
        assert!(s.solve(3, 2, &m2, None, &b, &mut x, &o).is_ok());
        b[4] = 1.0;
        x[1] = f64::INFINITY;
        assert_eq!(
            s.solve(3, 2, &mask, None, &b, &mut x, &o),
            Err(SolverError::NonFinite { what: "x", cell: 1 })
        );
        x[1] = 0.0;
        let screen = [0.0, 0.0, -1.0, 0.0, 0.0, 0.0];
        assert_eq!(
            s.solve(3, 2, &mask, Some(&screen), &b, &mut x, &o),
            Err(SolverError::NegativeScreen { cell: 2, value: -1.0 })
        );
        let bad = PoissonOptions::new().with_tolerance(f64::NAN);
        assert!(matches!(
            s.solve(3, 2, &mask, None, &b, &mut x, &bad),
            Err(SolverError::InvalidOption { name: "tolerance", .. })
        ));
        let bad = PoissonOptions::new().with_smoothing_sweeps(0);
        assert!(matches!(
            s.solve(3, 2, &mask, None, &b, &mut x, &bad),
            Err(SolverError::InvalidOption { name: "smoothing_sweeps", .. })
        ));
        let msg = SolverError::NonFinite { what: "b", cell: 4 }.to_string();
        assert_eq!(msg, "b is not finite at cell 4");
    }

    /// Too few iterations is an error, and the last iterate is left in `x`.
    #[test]
    fn not_converged_keeps_iterate() {
        let c = case(200, 200, |i, j| (i as f64 - 100.0).hypot(j as f64 - 100.0) < 90.0);
        let b = rhs(&c);
        let mut x = vec![0.0; b.len()];
        let o = PoissonOptions::new().with_max_iterations(2).with_tolerance(1e-14);
        let err = PoissonSolver::new().solve(200, 200, &c.mask, None, &b, &mut x, &o).unwrap_err();
        let SolverError::NotConverged { iterations, relative_residual } = err else {
            panic!("unexpected {err:?}");
        };
        assert_eq!(iterations, 2);
        assert!(relative_residual > 1e-14 && relative_residual < 0.5);
        assert!(x.iter().any(|&v| v != 0.0));
        // Zero iterations allowed: the initial residual decides.
        let o = PoissonOptions::new().with_max_iterations(0);
        assert!(PoissonSolver::new().solve(200, 200, &c.mask, None, &b, &mut x, &o).is_err());
    }

    /// `apply_operator` matches the definition on a 3 × 2 grid and does not panic on bad
    /// sizes.
    #[test]
    fn operator_definition() {
        let mask = [true, true, false, true, false, true];
        let x = [1.0, 2.0, 100.0, 3.0, 100.0, 4.0];
        let mut y = [0.0; 6];
        apply_operator(3, 2, &mask, Some(&[0.5; 6]), &x, &mut y);
        assert_eq!(y, [4.5 * 1.0 - 2.0 - 3.0, 4.5 * 2.0 - 1.0, 0.0, 4.5 * 3.0 - 1.0, 0.0, 4.5 * 4.0]);
        let mut y = [0.0; 5];
        apply_operator(3, 2, &mask, None, &x, &mut y);
        assert!(y.iter().all(|v| v.is_nan()));
        assert!(try_apply_operator(3, 2, &mask, None, &x, &mut y).is_err());
    }
}

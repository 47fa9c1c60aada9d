//! Masked screened Poisson solver (DESIGN.md §4.3, eq. 5).
//!
//! It solves the 5-point system `A x = b` on the masked cells of a grid, with
//! homogeneous Dirichlet values outside the mask and an optional per-cell screening
//! term, by conjugate gradients preconditioned with one geometric multigrid V-cycle per
//! iteration. The cost grows linearly with the number of cells of the mask's bounding box.
//!
//! ```
//! use hollowface::solver::{PoissonOptions, PoissonSolver, apply_operator};
//!
//! // A 3 × 3 grid whose centre row is the unknown region.
//! let (width, height) = (3, 3);
//! let mask = [false, false, false, true, true, true, false, false, false];
//! let x_true = [0.0, 0.0, 0.0, 1.0, 2.0, 1.0, 0.0, 0.0, 0.0];
//! let mut b = [0.0; 9];
//! apply_operator(width, height, &mask, None, &x_true, &mut b);
//!
//! let mut x = [0.0; 9];
//! let report = PoissonSolver::new()
//!     .solve(width, height, &mask, None, &b, &mut x, &PoissonOptions::default())
//!     .unwrap();
//! assert!(report.converged && report.relative_residual <= 1e-8);
//! assert!((x[4] - 2.0).abs() < 1e-7);
//! ```

mod multigrid;
mod poisson;

pub use multigrid::Transfer;
pub use poisson::{
    PoissonOptions, PoissonReport, PoissonSolver, SolverError, apply_operator, try_apply_operator,
};

//! hollowface: static objects that seem to move, by the hollow-face illusion.
//!
//! Given a character mesh and a few example poses of a short animation, hollowface makes a static relief
//! whose parts seem to move as the viewer walks past it, by the method of Tong, Liu, Zhou and Pan,
//! *Mona Lisa alive: create self-moving objects using hollow-face illusion*.
//!
//! # Pipeline
//!
//! The stages are pure functions from values to values, each with an `Options` struct and a `Report`:
//!
//! 1. [`io::obj`] reads OBJ files into a validated [`mesh::Mesh`]; an [`mesh::Animation`] is the rest mesh
//!    plus poses with the same vertices.
//! 2. [`weights::solve_weights`] finds a motion weight `w ∈ [0, 1]` per vertex from the still body and a few
//!    rigid parts, one rigid motion per part and pose (eq. 2 per part; displacement where no rigid part
//!    explains a region). Tolerance: the relative residual of the unexplained displacement, per pose and
//!    per vertex, with a warning when it is high.
//! 3. [`heightfield::rasterize`] projects the mesh orthographically onto a grid (the viewer on +Z), with w and
//!    the albedo per cell. The resolution (cells along the longer side) sets the detail and the cost.
//! 4. [`relief::make_relief`] sets λ from w (eq. 3 for objects, eq. 9 for flat prints), removes silhouette
//!    and occlusion jumps from the gradients, scales them by λ and integrates them with the multigrid
//!    [`solver::PoissonSolver`] (eq. 5), `h' = 0` outside the mask. Tolerance: the relative residual of the
//!    Poisson system (1e-8 by default).
//! 5. [`io::relief_dir`] stores the relief as PNG height map, mask, weights and albedo with a JSON sidecar,
//!    the exchange format of every later command.
//!
//! # Example
//!
//! ```
//! use hollowface::heightfield::{RasterOptions, rasterize};
//! use hollowface::relief::{ReliefOptions, make_relief};
//! use hollowface::solver::PoissonSolver;
//! use hollowface::weights::{WeightsOptions, solve_weights};
//!
//! // The built-in bunny and its three head-turn poses.
//! let animation = hollowface::demo::bunny_animation()?;
//! let weights = solve_weights(&animation, &WeightsOptions::default())?;
//! assert!((weights.report.poses[2].angle_degrees - 30.0).abs() < 1.0);
//!
//! let raster = RasterOptions::default().with_resolution(128);
//! let (field, _, _) = rasterize(animation.rest(), &weights.values, &raster)?;
//! let (relief, report) = make_relief(&field, &ReliefOptions::default(), &mut PoissonSolver::new())?;
//! assert!(report.solver.relative_residual <= 1e-8);
//! // The still body stays convex (λ = 1), the turning head becomes hollow (λ = −1).
//! assert!(report.lambda_range[0] < -0.9 && report.lambda_range[1] > 0.9);
//! assert_eq!(relief.field.grid.width, 128);
//! # Ok::<(), hollowface::Error>(())
//! ```
//!
//! # Conventions
//!
//! Right-handed, Y up, the viewer on +Z looking along −Z. Grids are row-major with row 0 at the top. Lengths
//! are in the mesh's own units until a relief is fitted to a printer profile, then in millimetres.
#![deny(missing_docs)]

pub mod animation;
pub mod blur;
pub mod budget;
pub mod compress;
pub mod demo;
pub mod detail;
mod error;
pub mod face;
pub mod flat;
pub mod gradient;
pub mod heatmap;
pub mod heightfield;
pub mod io;
pub mod math;
pub mod mesh;
pub mod palette;
pub mod papercraft;
pub mod portrait;
pub mod preview;
pub mod print;
pub mod profile;
pub mod relief;
pub mod render;
pub mod simplify;
pub mod solid;
pub mod solver;
pub mod weights;

pub use error::{Error, ErrorKind, Result, Warning};

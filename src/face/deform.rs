//! Eq. 7 of the paper: deform a surface towards a face while keeping its Laplacian detail,
//! `min |L h − L ĥ|² + α |h − h_F|²` over the face's footprint (h = ĥ outside it).
//!
//! **Normalisation.** Eq. 7 as written depends on the units, the grid's resolution and the face's size.
//! With the unit-spaced 5-point Laplacian `L` on the footprint we weight the distance term by `ν²`, `ν` a
//! spatial scale (an eigenvalue of L): a difference of exactly that scale is pulled `α / (1 + α)` of the way
//! (17 % for α = 0.2), smoother parts of it more and finer parts (detail: noses, lips, creases) less. The
//! weighting is free of units. [`deform_towards`] takes for ν the Rayleigh quotient `eᵀ L e / eᵀ e` of the
//! difference `e = h_F − ĥ` itself. The face prior does not: that makes the pull's strength depend on e's
//! spectrum (a picture's noisy difference, or one that jumps at the footprint's edge, is pulled otherwise
//! than a smooth one, and on the Surrey faces ν ranged over 0.39–0.67 of a block), and a third of the
//! distance to the face was left on eos' reference mesh and the Mona Lisa. It measures and solves on blocks
//! of a fixed size relative to the face (`deform_on_blocks`: blocks of any real width, so that the face
//! covers the same blocks on any grid; measured on whole cells the difference's jump at the footprint's
//! edge weighs more on finer cells), fades towards the seams over a width measured on the cells, and ties ν
//! to the face alone: `ν = 22 ν_F`, with `ν_F = 1ᵀ L 1 / 1ᵀ 1` the Rayleigh quotient of the footprint's own
//! indicator (its outline over its area, about 0.05 of a block for a face 128 blocks across), the same for
//! any difference on the same face. At α = 0.2 the distance to the fitted face falls by 40.7 % on eos'
//! `sfm_reference.obj` (256²), 59 % on a front crop of the mean, 46 % on the mean with shuffled vertices
//! and 42.2 % on the Mona Lisa at 512 (relative Laplacian change 0.95). On the Surrey smile example the
//! relative Laplacian change (on the blocks) is 0.400 at 256² and 0.373 at 2048², and the distance falls
//! by 32.8 % and 29.1 % over the footprint. Most of what is left lies within two blocks of the seams,
//! where the face ends inside the surface and the pull fades out: there the difference is Ŝ's rim at the
//! face's outline, finer than a block and steeper on finer cells, which eq. 7 keeps (with the seams at
//! the edges the relief flattens only, before the steep edges it keeps were seams too: 50 % and 57 % of
//! the distance away from the seams, 2.2 and 2.7 mm RMS left within them). (Before the raster covered the pinholes of the mesh's lips, Ŝ was pinned to the plane in
//! them, pits up to 11 mm deep at 2048², and the pull's figures moved with the resolution by 25 %.) The
//! crease along λ = 0 is 0.84–1.10 times the plain relief's largest second difference.
//!
//! **Solve.** With `d = h − ĥ` (0 outside the footprint) and `β = α ν²`, the normal equations are
//! `(L² + β) d = β e`. They are
//! solved by flexible conjugate gradients preconditioned with `(L + √β)⁻²`, which is spectrally within a
//! factor 2 of the inverse (`(μ² + β) / (μ + √β)² ∈ [½, 1]` for every eigenvalue μ of L); each application
//! is two screened Poisson solves by the multigrid solver. A handful of outer iterations suffice. Because
//! only smooth differences move, `d` is smooth: on a fine grid it is solved on a coarser one (at most
//! [`DeformOptions::max_resolution`] cells along the longer side, block averages in, bilinear `d` out).

use rayon::prelude::*;

use super::blocks::Blocks;
use crate::error::{Error, ErrorKind, Result};
use crate::math::Real;
use crate::solver::{PoissonOptions, PoissonSolver};

/// Options of [`deform_towards`].
#[non_exhaustive]
#[derive(Clone, Debug)]
pub struct DeformOptions {
    /// The pull α (the paper's range is [0.1, 0.3]); 0 leaves the surface unchanged. Default value:
    /// [`DeformOptions::DEFAULT_ALPHA`].
    pub alpha: Real,
    /// Relative residual of the outer solve. Default value: 1e-6.
    pub tolerance: Real,
    /// Most outer iterations. Default value: 50.
    pub max_iterations: usize,
    /// Finer grids solve for the (smooth) displacement on a grid this many cells along its longer side.
    /// Default value: 128.
    pub max_resolution: usize,
}

impl DeformOptions {
    /// The middle of the paper's range.
    pub const DEFAULT_ALPHA: Real = 0.2;

    /// Options with a pull α.
    pub fn with_alpha(alpha: Real) -> DeformOptions {
        DeformOptions { alpha, ..DeformOptions::default() }
    }
}

impl Default for DeformOptions {
    fn default() -> Self {
        DeformOptions { alpha: Self::DEFAULT_ALPHA, tolerance: 1e-6, max_iterations: 50, max_resolution: 128 }
    }
}

/// What [`deform_towards`] measured.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct DeformReport {
    /// The pull α.
    pub alpha: Real,
    /// Cells of the footprint.
    pub footprint_cells: usize,
    /// RMS distance to the face over the footprint before the deformation.
    pub distance_before: Real,
    /// RMS distance to the face after it.
    pub distance_after: Real,
    /// RMS of the Laplacian of the surface over the footprint, before (its detail); on the blocks the pull
    /// was solved on, when it was solved on the face's own grid (the face prior).
    pub laplacian_rms: Real,
    /// RMS change of the Laplacian, `|L h − L ĥ|`, over the footprint (on the blocks, likewise).
    pub laplacian_change_rms: Real,
    /// The change relative to the detail: `laplacian_change_rms / laplacian_rms`.
    pub relative_laplacian_change: Real,
    /// Outer iterations.
    pub iterations: usize,
    /// Cells along the longer side of the grid the displacement was solved on.
    pub solve_resolution: usize,
    /// Final relative residual of the normal equations.
    pub relative_residual: Real,
}

/// Eq. 7 on a grid coarsened by whole blocks: block means of the surface and the face on the footprint in,
/// the displacement bilinearly interpolated back to every footprint cell.
#[allow(clippy::too_many_arguments)]
fn deform_coarse(
    width: usize,
    height: usize,
    surface: &[Real],
    face: &[Real],
    footprint: &[bool],
    options: &DeformOptions,
    solver: &mut PoissonSolver,
    nu: Real,
    measured: bool,
) -> Result<(Vec<Real>, DeformReport)> {
    let f = width.max(height).div_ceil(options.max_resolution.max(8));
    let blocks = Blocks::new(width, height, f as Real);
    let (cw, ch) = (blocks.cw, blocks.ch);
    let (means, covered) = blocks.means(footprint, [surface, face]);
    let coarse_mask: Vec<bool> = covered.iter().map(|&a| a >= 0.5).collect();
    let cs: Vec<Real> = means.iter().map(|m| m[0]).collect();
    let cf: Vec<Real> = means.iter().map(|m| m[1]).collect();
    let coarse_options = DeformOptions { max_resolution: usize::MAX, ..options.clone() };
    // The unit-spaced Laplacian of cells f times larger is f² times the fine one.
    let coarse_nu = nu * (f * f) as Real;
    let (moved, coarse_report) =
        deform_at(cw, ch, &cs, &cf, &coarse_mask, &coarse_options, solver, Some(coarse_nu), true)?;
    let d: Vec<Real> = (0..cw * ch).map(|k| if coarse_mask[k] { moved[k] - cs[k] } else { 0.0 }).collect();
    let mut out = surface.to_vec();
    blocks.bilinear_add(&d, footprint, &mut out);
    let figures = if measured {
        measure(width, height, surface, face, &out, footprint, options.alpha)
    } else {
        DeformReport::default()
    };
    let report = DeformReport {
        iterations: coarse_report.iterations,
        solve_resolution: coarse_report.solve_resolution,
        relative_residual: coarse_report.relative_residual,
        ..figures
    };
    Ok((out, report))
}

/// The pull on the face's own grid: blocks `scale` cells wide (any real scale, so a face spans the same
/// number of blocks on any grid; area-weighted means of the surface and the face on the footprint in), the
/// scale ν measured there (from the footprint), the displacement solved there and faded out towards the
/// `seam` cells (a smoothstep of the distance to them over `fade` blocks, measured on the cells and averaged
/// over each block, so the fade has the same width on any grid), then brought back to every footprint cell
/// by a cubic B-spline (C², so eq. 11 sees no kinks of the interpolation) and faded to exactly 0 on the seam
/// cells over the spline's reach of two blocks. On any resolution of the same face
/// the blocks see the same surface, so ν, the solve and the fade are the same; the Laplacian figures of the
/// report are measured on the blocks too (the displacement leaves detail finer than a block as it is).
#[allow(clippy::too_many_arguments)]
pub(crate) fn deform_on_blocks(
    width: usize,
    height: usize,
    surface: &[Real],
    face: &[Real],
    footprint: &[bool],
    seam: &[bool],
    options: &DeformOptions,
    face_blocks: FaceBlocks,
    solver: &mut PoissonSolver,
) -> Result<(Vec<Real>, DeformReport)> {
    let n = width * height;
    if surface.len() != n || face.len() != n || footprint.len() != n || seam.len() != n {
        return Err(Error::new(ErrorKind::Internal, "deformation grids do not match"));
    }
    let blocks = Blocks::new(width, height, face_blocks.scale);
    let (cw, ch) = (blocks.cw, blocks.ch);
    // The fade: a smoothstep of the Chebyshev distance to the seam cells, over `fade` blocks, measured on
    // the cells (the same width on any grid) and averaged over the blocks with the surface and the face.
    let fade_cells = face_blocks.fade.max(1.0) * blocks.scale;
    let cap = fade_cells.ceil().min((u16::MAX - 1) as Real) as u16;
    let ramp: Vec<Real> = seam_distance(width, height, seam, cap)
        .par_iter()
        .map(|&d| {
            let t = (Real::from(d) / fade_cells).clamp(0.0, 1.0);
            t * t * (3.0 - 2.0 * t)
        })
        .collect();
    let (means, covered) = blocks.means(footprint, [surface, face, &ramp]);
    drop(ramp);
    let coarse_mask: Vec<bool> = covered.iter().map(|&a| a >= 0.5).collect();
    let cs: Vec<Real> = means.iter().map(|m| m[0]).collect();
    let cf: Vec<Real> = means.iter().map(|m| m[1]).collect();
    let weight: Vec<Real> = means.iter().map(|m| m[2]).collect();
    // ν from the face's own footprint on the blocks: the same for any difference, on any resolution.
    let nu = FOOTPRINT_SCALE_FACTOR * footprint_scale(cw, ch, &coarse_mask);
    let coarse_options = DeformOptions { max_resolution: usize::MAX, ..options.clone() };
    let (moved, coarse_report) =
        deform_at(cw, ch, &cs, &cf, &coarse_mask, &coarse_options, solver, Some(nu), false)?;
    let d: Vec<Real> =
        (0..cw * ch).map(|k| if coarse_mask[k] { weight[k] * (moved[k] - cs[k]) } else { 0.0 }).collect();
    let mut out = surface.to_vec();
    if blocks.scale == 1.0 {
        out.par_iter_mut().zip(&d).zip(footprint).for_each(|((v, &d), &m)| {
            if m {
                *v += d;
            }
        });
    } else {
        blocks.bspline_add(&d, footprint, &mut out);
        // The spline reaches two blocks out: over the last two blocks' width towards the seam cells, where
        // the faded displacement is already small, a fade on the cells makes every seam cell keep its height.
        fade_towards(width, height, surface, &mut out, seam, (2.0 * blocks.scale).ceil() as usize);
    }
    // The detail and its change at the blocks' scale (interior blocks, the 5-point stencil): the same on
    // every resolution; finer detail is not touched by the displacement, a C² spline of the blocks.
    let (moved_means, _) = blocks.means(footprint, [&out]);
    let co: Vec<Real> = moved_means.iter().map(|m| m[0]).collect();
    let [detail, change] = block_laplacians(cw, ch, &cs, &co, &coarse_mask);
    let report = DeformReport {
        iterations: coarse_report.iterations,
        solve_resolution: cw.max(ch),
        relative_residual: coarse_report.relative_residual,
        laplacian_rms: detail,
        laplacian_change_rms: change,
        relative_laplacian_change: if detail > 0.0 { change / detail } else { 0.0 },
        ..measure(width, height, surface, face, &out, footprint, options.alpha)
    };
    Ok((out, report))
}

/// The face prior's ν in units of the footprint's own scale ([`footprint_scale`]): the smallest whole
/// factor that takes the distance to the fitted face down by 40 % at α = 0.2 on the faces of issue 20's
/// items 1 and 2 (now eos' reference mesh 40.7 %, the Mona Lisa 42.2 %; when it was chosen, on whole-cell
/// blocks, 21 left the reference mesh at 40.0 %).
pub(crate) const FOOTPRINT_SCALE_FACTOR: Real = 22.0;

/// The Rayleigh quotient `1ᵀ L 1 / 1ᵀ 1` of the footprint's indicator: the footprint's edges to cells off it
/// per footprint cell, its outline over its area, about 5 / size for a round footprint `size` cells across.
fn footprint_scale(width: usize, height: usize, footprint: &[bool]) -> Real {
    let (zeros, ones) = (vec![0.0; width * height], vec![1.0; width * height]);
    difference_scale(width, height, &zeros, &ones, footprint)
}

/// The RMS of the 5-point Laplacian of `before` and of `after − before` over the blocks whose four
/// neighbours are in the mask, in units of one block.
fn block_laplacians(cw: usize, ch: usize, before: &[Real], after: &[Real], mask: &[bool]) -> [Real; 2] {
    let sums = row_sums::<3>(ch, |i| {
        let mut acc = [0.0; 3];
        if i == 0 || i + 1 >= ch {
            return acc;
        }
        for j in 1..cw.saturating_sub(1) {
            let c = i * cw + j;
            if !(mask[c] && mask[c - 1] && mask[c + 1] && mask[c - cw] && mask[c + cw]) {
                continue;
            }
            acc[0] += 1.0;
            acc[1] += stencil(cw, ch, i, j, |n| before[n], |_| true).powi(2);
            acc[2] += stencil(cw, ch, i, j, |n| after[n] - before[n], |_| true).powi(2);
        }
        acc
    });
    let rms = |v: Real| (v / sums[0].max(1.0)).sqrt();
    [rms(sums[1]), rms(sums[2])]
}

/// How the pull is solved on a face: blocks `scale` cells wide, the fade `fade` blocks wide.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct FaceBlocks {
    /// Cells per block side, 1 or more (1: the grid itself).
    pub scale: Real,
    /// The fade's width towards the seam, in blocks.
    pub fade: Real,
}

/// The figures of a deformation `surface → out` on the footprint: distances to the face before and after,
/// the surface's detail (its Laplacian, with its real neighbours) and how much the Laplacian changed.
pub(crate) fn measure(
    width: usize,
    height: usize,
    surface: &[Real],
    face: &[Real],
    out: &[Real],
    footprint: &[bool],
    alpha: Real,
) -> DeformReport {
    // One pass: [cells, |F − ĥ|², |F − h|², |L ĥ|² (all neighbours), |L (h − ĥ)|² (footprint neighbours)].
    let sums = row_sums::<5>(height, |i| {
        let mut acc = [0.0; 5];
        for j in 0..width {
            let c = i * width + j;
            if !footprint[c] {
                continue;
            }
            acc[0] += 1.0;
            acc[1] += (face[c] - surface[c]).powi(2);
            acc[2] += (face[c] - out[c]).powi(2);
            acc[3] += stencil(width, height, i, j, |n| surface[n], |_| true).powi(2);
            acc[4] += stencil(width, height, i, j, |n| out[n] - surface[n], |n| footprint[n]).powi(2);
        }
        acc
    });
    let cells = sums[0] as usize;
    let rms = |sum: Real| (sum / cells.max(1) as Real).sqrt();
    let (detail, change) = (rms(sums[3]), rms(sums[4]));
    DeformReport {
        alpha,
        footprint_cells: cells,
        distance_before: rms(sums[1]),
        distance_after: rms(sums[2]),
        laplacian_rms: detail,
        laplacian_change_rms: change,
        relative_laplacian_change: if detail > 0.0 { change / detail } else { 0.0 },
        ..DeformReport::default()
    }
}

/// Per-row sums of `K` figures, rows in parallel, added up in row order (the same result on any number of
/// threads).
fn row_sums<const K: usize>(height: usize, row: impl Fn(usize) -> [Real; K] + Sync) -> [Real; K] {
    let rows: Vec<[Real; K]> = (0..height).into_par_iter().map(&row).collect();
    rows.iter().fold([0.0; K], |mut total, r| {
        total.iter_mut().zip(r).for_each(|(t, v)| *t += v);
        total
    })
}

/// Fades the displacement `out − surface` to zero towards the `seam` cells (the fading reaches full strength
/// `cells` cells away, by a smoothstep of the Chebyshev distance): where the footprint ends inside the
/// surface, the pull would otherwise stop with a step, which eq. 11 turns into a ledge across the relief.
pub(crate) fn fade_towards(
    width: usize,
    height: usize,
    surface: &[Real],
    out: &mut [Real],
    seam: &[bool],
    cells: usize,
) {
    let cap = cells.clamp(1, u16::MAX as usize - 1) as u16;
    let d = seam_distance(width, height, seam, cap);
    out.par_iter_mut().zip(&d).enumerate().for_each(|(c, (v, &d))| {
        if d < cap {
            let t = Real::from(d) / Real::from(cap);
            *v = surface[c] + t * t * (3.0 - 2.0 * t) * (*v - surface[c]);
        }
    });
}

/// The Chebyshev distance from every cell to the nearest `seam` cell, capped at `cap`. Exact and separable:
/// the distance along each row first, then the smallest `max(|Δrow|, distance along that row)` over the
/// rows closer than `cap`; rows in parallel.
fn seam_distance(width: usize, height: usize, seam: &[bool], cap: u16) -> Vec<u16> {
    if width == 0 || height == 0 {
        return Vec::new();
    }
    let step = |last: u16, s: bool| if s { 0 } else { last.saturating_add(1).min(cap) };
    let mut along = vec![cap; width * height];
    along.par_chunks_mut(width).zip(seam.par_chunks(width)).for_each(|(row, s)| {
        let mut last = cap;
        for (d, &s) in row.iter_mut().zip(s) {
            last = step(last, s);
            *d = last;
        }
        let mut last = cap;
        for (d, &s) in row.iter_mut().zip(s).rev() {
            last = step(last, s);
            *d = (*d).min(last);
        }
    });
    let reach = cap as usize - 1;
    let mut d = vec![cap; width * height];
    d.par_chunks_mut(width).enumerate().for_each(|(i, row)| {
        for other in i.saturating_sub(reach)..=(i + reach).min(height - 1) {
            let rows_apart = other.abs_diff(i) as u16;
            for (d, &a) in row.iter_mut().zip(&along[other * width..(other + 1) * width]) {
                *d = (*d).min(a.max(rows_apart));
            }
        }
    });
    d
}

/// The unit-spaced positive Laplacian at cell `(i, j)`, `4 x_c − Σ x_n` over the 4-neighbours `n` in the grid
/// for which `inside(n)`.
#[inline(always)]
fn stencil(
    width: usize,
    height: usize,
    i: usize,
    j: usize,
    x: impl Fn(usize) -> Real,
    inside: impl Fn(usize) -> bool,
) -> Real {
    let c = i * width + j;
    let mut v = 4.0 * x(c);
    if j > 0 && inside(c - 1) {
        v -= x(c - 1);
    }
    if j + 1 < width && inside(c + 1) {
        v -= x(c + 1);
    }
    if i > 0 && inside(c - width) {
        v -= x(c - width);
    }
    if i + 1 < height && inside(c + width) {
        v -= x(c + width);
    }
    v
}

/// The unit-spaced positive Laplacian `(L x)_c = 4 x_c − Σ x_n` on the footprint, with `x = 0` outside.
fn laplacian(width: usize, height: usize, mask: &[bool], x: &[Real], out: &mut [Real]) {
    for i in 0..height {
        for j in 0..width {
            let c = i * width + j;
            out[c] = if mask[c] { stencil(width, height, i, j, |n| x[n], |n| mask[n]) } else { 0.0 };
        }
    }
}

fn dot(mask: &[bool], a: &[Real], b: &[Real]) -> Real {
    a.iter().zip(b).zip(mask).filter(|(_, m)| **m).map(|((x, y), _)| x * y).sum()
}

/// Deforms `surface` towards `face` on the `footprint` (eq. 7); returns the new surface (equal to
/// `surface` outside the footprint) and the figures. All grids are `width × height`, row-major.
pub fn deform_towards(
    width: usize,
    height: usize,
    surface: &[Real],
    face: &[Real],
    footprint: &[bool],
    options: &DeformOptions,
    solver: &mut PoissonSolver,
) -> Result<(Vec<Real>, DeformReport)> {
    deform_at(width, height, surface, face, footprint, options, solver, None, true)
}

/// The scale ν = eᵀ L e / eᵀ e of the difference on the footprint (0 when there is none).
fn difference_scale(
    width: usize,
    height: usize,
    surface: &[Real],
    face: &[Real],
    footprint: &[bool],
) -> Real {
    let e = |c: usize| face[c] - surface[c];
    let [ele, ee] = row_sums::<2>(height, |i| {
        let mut acc = [0.0; 2];
        for j in 0..width {
            let c = i * width + j;
            if footprint[c] {
                acc[0] += e(c) * stencil(width, height, i, j, e, |n| footprint[n]);
                acc[1] += e(c) * e(c);
            }
        }
        acc
    });
    if ee > 0.0 { ele / ee } else { 0.0 }
}

/// [`deform_towards`] with the difference's scale ν given (measured on a finer grid) or measured here. A caller
/// that changes the result and measures it itself passes `measured = false`: on a coarsened solve the figures
/// of the report other than the solve's (iterations, resolution, residual) are then left at 0.
#[allow(clippy::too_many_arguments)]
pub(crate) fn deform_at(
    width: usize,
    height: usize,
    surface: &[Real],
    face: &[Real],
    footprint: &[bool],
    options: &DeformOptions,
    solver: &mut PoissonSolver,
    scale: Option<Real>,
    measured: bool,
) -> Result<(Vec<Real>, DeformReport)> {
    let n = width * height;
    if surface.len() != n || face.len() != n || footprint.len() != n {
        return Err(Error::new(ErrorKind::Internal, "deformation grids do not match"));
    }
    let alpha = options.alpha;
    if !(alpha.is_finite() && alpha >= 0.0) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!("the face pull α = {alpha} must be 0 or more"),
        ));
    }
    let longer = width.max(height);
    if alpha > 0.0 && longer > options.max_resolution.max(8) {
        // ν is measured here, where the difference has all its detail.
        let nu = difference_scale(width, height, surface, face, footprint);
        return deform_coarse(width, height, surface, face, footprint, options, solver, nu, measured);
    }
    let cells = footprint.iter().filter(|&&m| m).count();
    let e: Vec<Real> = (0..n).map(|c| if footprint[c] { face[c] - surface[c] } else { 0.0 }).collect();
    let mut scratch = vec![0.0; n];
    let report = DeformReport {
        solve_resolution: longer,
        ..measure(width, height, surface, face, surface, footprint, alpha)
    };
    if alpha == 0.0 || cells == 0 || dot(footprint, &e, &e) == 0.0 {
        return Ok((surface.to_vec(), report));
    }
    let nu = scale.unwrap_or_else(|| difference_scale(width, height, surface, face, footprint));
    let beta = alpha * nu.powi(2);
    let root = beta.sqrt();
    let screen: Vec<Real> = footprint.iter().map(|&m| if m { root } else { 0.0 }).collect();
    // The preconditioner only needs to be close to (L + √β)⁻²: flexible CG takes the same 7 outer
    // iterations on the Surrey smile with inner solves to 1e-2 as with 1e-5, in half the time.
    let inner = PoissonOptions { tolerance: 1e-2, ..PoissonOptions::default() };
    let mut tmp = vec![0.0; n];
    // z = (L + √β)⁻² r.
    let mut precondition = |r: &[Real], z: &mut [Real], tmp: &mut Vec<Real>| -> Result<()> {
        tmp.iter_mut().for_each(|v| *v = 0.0);
        solver.solve(width, height, footprint, Some(&screen), r, tmp, &inner).map_err(|e| {
            Error::with_source(ErrorKind::Solver, "the face deformation's inner solve failed", e)
        })?;
        z.iter_mut().for_each(|v| *v = 0.0);
        solver.solve(width, height, footprint, Some(&screen), tmp, z, &inner).map_err(|e| {
            Error::with_source(ErrorKind::Solver, "the face deformation's inner solve failed", e)
        })?;
        Ok(())
    };
    let apply = |x: &[Real], out: &mut [Real], scratch: &mut [Real]| {
        laplacian(width, height, footprint, x, scratch);
        laplacian(width, height, footprint, scratch, out);
        for c in 0..n {
            out[c] = if footprint[c] { out[c] + beta * x[c] } else { 0.0 };
        }
    };
    let b: Vec<Real> = e.iter().map(|v| beta * v).collect();
    let b_norm = dot(footprint, &b, &b).sqrt();
    // Start from the preconditioner's answer, which is within a factor 2 of the solution.
    let mut d = vec![0.0; n];
    precondition(&b, &mut d, &mut tmp)?;
    let mut ad = vec![0.0; n];
    apply(&d, &mut ad, &mut scratch);
    let mut r: Vec<Real> = (0..n).map(|c| b[c] - ad[c]).collect();
    let mut z = vec![0.0; n];
    precondition(&r, &mut z, &mut tmp)?;
    let mut p = z.clone();
    let mut rz = dot(footprint, &r, &z);
    let mut z_old = z.clone();
    let mut iterations = 0;
    let mut residual = dot(footprint, &r, &r).sqrt() / b_norm;
    let mut ap = vec![0.0; n];
    while residual > options.tolerance && iterations < options.max_iterations {
        apply(&p, &mut ap, &mut scratch);
        let pap = dot(footprint, &p, &ap);
        if pap <= 0.0 {
            break;
        }
        let step = rz / pap;
        for c in 0..n {
            d[c] += step * p[c];
            r[c] -= step * ap[c];
        }
        iterations += 1;
        residual = dot(footprint, &r, &r).sqrt() / b_norm;
        if residual <= options.tolerance {
            break;
        }
        z_old.copy_from_slice(&z);
        precondition(&r, &mut z, &mut tmp)?;
        // Flexible (Polak–Ribière) update: the inner solves are not exact.
        let rz_new = dot(footprint, &r, &z);
        let dz: Vec<Real> = (0..n).map(|c| z[c] - z_old[c]).collect();
        let gamma = (dot(footprint, &r, &dz) / rz).max(0.0);
        rz = rz_new;
        for c in 0..n {
            p[c] = z[c] + gamma * p[c];
        }
    }
    let out: Vec<Real> = (0..n).map(|c| if footprint[c] { surface[c] + d[c] } else { surface[c] }).collect();
    let report = DeformReport {
        iterations,
        relative_residual: residual,
        solve_resolution: longer,
        ..measure(width, height, surface, face, &out, footprint, alpha)
    };
    Ok((out, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 96 × 80 surface: a smooth bump plus fine ripples (the detail), a smooth face of another shape, and
    /// an elliptic footprint.
    fn case() -> (usize, usize, Vec<Real>, Vec<Real>, Vec<bool>) {
        let (w, h) = (96, 80);
        let mut s = vec![0.0; w * h];
        let mut f = vec![0.0; w * h];
        let mut m = vec![false; w * h];
        for i in 0..h {
            for j in 0..w {
                let (x, y) = ((j as Real - 48.0) / 40.0, (i as Real - 40.0) / 32.0);
                let c = i * w + j;
                m[c] = x * x + y * y < 1.0;
                let r2 = x * x + y * y;
                s[c] =
                    10.0 * (1.0 - r2).max(0.0) + 0.5 * ((j as Real) * 1.3).sin() * ((i as Real) * 1.1).cos();
                f[c] = 14.0 * (1.0 - r2).max(0.0).powf(1.5) + 3.0 * x;
            }
        }
        (w, h, s, f, m)
    }

    #[test]
    fn alpha_zero_leaves_the_surface_exactly() {
        let (w, h, s, f, m) = case();
        let (out, report) =
            deform_towards(w, h, &s, &f, &m, &DeformOptions::with_alpha(0.0), &mut PoissonSolver::new())
                .unwrap();
        assert_eq!(out, s);
        assert_eq!(report.distance_after, report.distance_before);
    }

    #[test]
    fn the_pull_is_visible_not_dominating_and_keeps_the_detail() {
        let (w, h, s, f, m) = case();
        let mut previous = None;
        for alpha in [0.1, 0.2, 0.3] {
            let (out, r) = deform_towards(
                w,
                h,
                &s,
                &f,
                &m,
                &DeformOptions::with_alpha(alpha),
                &mut PoissonSolver::new(),
            )
            .unwrap();
            assert!(r.relative_residual <= 1e-6, "{r:?}");
            assert!(r.iterations < 30, "{r:?}");
            let pull = 1.0 - r.distance_after / r.distance_before;
            // Visible but not dominating: at least the α / (1 + α) of a difference at its own scale, far
            // from becoming the face.
            assert!(pull > alpha / (1.0 + alpha) && pull < 0.8, "α = {alpha}: pull {pull}");
            // The detail (the ripples' Laplacian) changes by a bounded fraction.
            assert!(r.relative_laplacian_change < 0.5, "{r:?}");
            if let Some(p) = previous {
                assert!(pull > p, "a larger α pulls more");
            }
            previous = Some(pull);
            // Outside the footprint nothing moves.
            assert!((0..w * h).filter(|&c| !m[c]).all(|c| out[c] == s[c]));
        }
    }

    #[test]
    fn a_coarse_solve_gives_the_fine_answer() {
        // 384 × 320: the default solves on 192 × 160 blocks of 2 × 2.
        let (w, h) = (384, 320);
        let (mut s, mut f, mut m) = (vec![0.0; w * h], vec![0.0; w * h], vec![false; w * h]);
        for i in 0..h {
            for j in 0..w {
                let (x, y) = ((j as Real - 192.0) / 160.0, (i as Real - 160.0) / 128.0);
                let c = i * w + j;
                let r2 = x * x + y * y;
                m[c] = r2 < 1.0;
                s[c] = 40.0 * (1.0 - r2).max(0.0) + 0.5 * ((j as Real) * 0.9).sin();
                f[c] = 50.0 * (1.0 - r2).max(0.0).powf(1.5) + 6.0 * x;
            }
        }
        let mut o = DeformOptions::with_alpha(0.2);
        o.max_resolution = 192;
        let (coarse, rc) = deform_towards(w, h, &s, &f, &m, &o, &mut PoissonSolver::new()).unwrap();
        o.max_resolution = usize::MAX;
        let (fine, rf) = deform_towards(w, h, &s, &f, &m, &o, &mut PoissonSolver::new()).unwrap();
        assert_eq!((rc.solve_resolution, rf.solve_resolution), (192, 384));
        let rms = |v: &dyn Fn(usize) -> Real| {
            let (sum, n) = (0..w * h).filter(|&c| m[c]).fold((0.0, 0), |(a, n), c| (a + v(c).powi(2), n + 1));
            (sum / n as Real).sqrt()
        };
        let moved = rms(&|c| fine[c] - s[c]);
        let apart = rms(&|c| fine[c] - coarse[c]);
        assert!(moved > 0.5, "the pull moves the surface ({moved})");
        assert!(apart < 0.05 * moved, "coarse and fine differ by {apart} of {moved}");
        assert!((rc.distance_after - rf.distance_after).abs() < 0.02 * rf.distance_before, "{rc:?} {rf:?}");
    }

    /// The smooth case at `k` times the cells: a surface with ripples, a face of another shape, an elliptic
    /// footprint whose top quarter is a seam (surface the face does not cover).
    fn blocks_case(k: Real) -> (usize, usize, Vec<Real>, Vec<Real>, Vec<bool>, Vec<bool>) {
        let (w, h) = ((96.0 * k).round() as usize, (80.0 * k).round() as usize);
        let (mut s, mut f, mut m, mut seam) =
            (vec![0.0; w * h], vec![0.0; w * h], vec![false; w * h], vec![false; w * h]);
        for i in 0..h {
            for j in 0..w {
                let (x, y) = ((j as Real + 0.5) / k - 48.0, (i as Real + 0.5) / k - 40.0);
                let (x, y) = (x / 40.0, y / 32.0);
                let c = i * w + j;
                let r2 = x * x + y * y;
                let inside = r2 < 1.0;
                m[c] = inside && y > -0.5;
                seam[c] = inside && y <= -0.5;
                s[c] = 10.0 * (1.0 - r2).max(0.0) + 0.5 * (x * 30.0).sin() * (y * 25.0).cos();
                f[c] = 14.0 * (1.0 - r2).max(0.0).powf(1.5) + 3.0 * x;
            }
        }
        (w, h, s, f, m, seam)
    }

    #[test]
    fn the_pull_on_blocks_is_the_same_at_any_resolution_and_keeps_the_seam() {
        let mut figures = Vec::new();
        // Whole and fractional cells per block.
        for k in [2.0, 2.5, 4.0] {
            let (w, h, s, f, m, seam) = blocks_case(k);
            let blocks = FaceBlocks { scale: k, fade: 4.0 };
            let options = DeformOptions::with_alpha(0.2);
            let (out, r) =
                deform_on_blocks(w, h, &s, &f, &m, &seam, &options, blocks, &mut PoissonSolver::new())
                    .unwrap();
            // Off the footprint, seam included, every height is exactly the surface's.
            assert!((0..w * h).filter(|&c| !m[c]).all(|c| out[c] == s[c]), "k = {k}");
            assert_eq!(r.solve_resolution, 96, "k = {k}");
            let pull = 1.0 - r.distance_after / r.distance_before;
            // ν from the footprint: this difference, smooth over the whole footprint, is pulled 81 %.
            assert!(pull > 0.2 && pull < 0.9, "k = {k}: {r:?}");
            figures.push((pull, r.relative_laplacian_change));
        }
        let (p2, l2) = figures[0];
        for &(p, l) in &figures[1..] {
            assert!((p / p2 - 1.0).abs() < 0.05, "{figures:?}");
            assert!((l / l2 - 1.0).abs() < 0.1, "{figures:?}");
        }
    }

    #[test]
    fn the_pull_fades_out_towards_a_seam() {
        // A uniform displacement of 1 on a 40 × 10 strip whose first column is the seam.
        let (w, h) = (40, 10);
        let surface = vec![0.0; w * h];
        let mut out = vec![1.0; w * h];
        let seam: Vec<bool> = (0..w * h).map(|c| c % w == 0).collect();
        fade_towards(w, h, &surface, &mut out, &seam, 8);
        for i in 0..h {
            let row = &out[i * w..(i + 1) * w];
            assert_eq!(row[0], 0.0, "nothing moves on the seam");
            assert!(row.windows(2).all(|p| p[0] <= p[1]), "the fade rises monotonically: {row:?}");
            assert!((row[4] - 0.5).abs() < 1e-12, "half way at half the distance: {}", row[4]);
            assert!(row[8..].iter().all(|&v| v == 1.0), "untouched from the fade's width on");
        }
    }

    #[test]
    fn the_seam_distance_is_the_chebyshev_distance() {
        let (w, h) = (23, 17);
        let seam: Vec<bool> = (0..w * h).map(|c| (c * 7919) % 61 == 0 || c == 5 * w + 9).collect();
        for cap in [1u16, 3, 6, 40] {
            let d = seam_distance(w, h, &seam, cap);
            for (c, &dc) in d.iter().enumerate() {
                let brute = (0..w * h)
                    .filter(|&s| seam[s])
                    .map(|s| ((s / w).abs_diff(c / w)).max((s % w).abs_diff(c % w)))
                    .min()
                    .map_or(cap, |v| v.min(cap as usize) as u16);
                assert_eq!(dc, brute, "cell {c}, cap {cap}");
            }
        }
        assert!(seam_distance(w, h, &vec![false; w * h], 5).iter().all(|&v| v == 5));
        assert!(seam_distance(0, 4, &[], 3).is_empty());
    }

    #[test]
    fn the_normal_equations_hold() {
        // Solve by dense Gauss–Seidel on a tiny grid and compare.
        let (w, h) = (9, 7);
        let n = w * h;
        let m: Vec<bool> = (0..n).map(|c| c % w > 0 && c % w < w - 1 && c / w > 0 && c / w < h - 1).collect();
        let s: Vec<Real> = (0..n).map(|c| ((c * 7) % 5) as Real).collect();
        let f: Vec<Real> = (0..n).map(|c| ((c * 3) % 4) as Real * 0.5).collect();
        let mut o = DeformOptions::with_alpha(0.25);
        o.tolerance = 1e-12;
        let (out, _) = deform_towards(w, h, &s, &f, &m, &o, &mut PoissonSolver::new()).unwrap();
        let d: Vec<Real> = (0..n).map(|c| out[c] - s[c]).collect();
        let e: Vec<Real> = (0..n).map(|c| if m[c] { f[c] - s[c] } else { 0.0 }).collect();
        let mut le = vec![0.0; n];
        laplacian(w, h, &m, &e, &mut le);
        let beta = 0.25 * (dot(&m, &e, &le) / dot(&m, &e, &e)).powi(2);
        let (mut t, mut ad) = (vec![0.0; n], vec![0.0; n]);
        laplacian(w, h, &m, &d, &mut t);
        laplacian(w, h, &m, &t, &mut ad);
        for c in (0..n).filter(|&c| m[c]) {
            assert!((ad[c] + beta * d[c] - beta * e[c]).abs() < 1e-8, "cell {c}");
        }
    }
}

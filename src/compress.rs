//! Thickness compression to a target depth (DESIGN §4.5; the paper's §4.4, eq. 8).
//!
//! `Compress(d) = log(1 + β d) / β` on the gradient magnitude `d` (the gradient keeps its direction): small
//! slopes are kept, steep ones flattened, as in the gradient-domain bas-relief of Weyrich et al. (2007).
//! The gradients of the solved relief are compressed and integrated again (eq. 5); β is found by bisection
//! on `log β` so that the relief's depth (max − min height) lands on the target within a tolerance.

use crate::error::{Error, ErrorKind, Result};
use crate::gradient::EdgeField;
use crate::heightfield::HeightField;
use crate::math::Real;
use crate::relief::Relief;
use crate::solver::{PoissonOptions, PoissonSolver};
use rayon::prelude::*;

/// Options of [`compress_to_depth`].
#[non_exhaustive]
#[derive(Clone, Debug)]
pub struct CompressOptions {
    /// The depth to reach (max − min height), in the relief's units (mm once fitted to a profile).
    pub target_depth: Real,
    /// Relative tolerance on the depth. Default value: [`CompressOptions::DEFAULT_TOLERANCE`] (1 %, inside the
    /// 2 % the print command promises).
    pub tolerance: Real,
    /// Most bisection steps. Default value: 60.
    pub max_steps: usize,
    /// Options of the Poisson solves.
    pub solver: PoissonOptions,
}

impl CompressOptions {
    /// Default relative tolerance on the depth.
    pub const DEFAULT_TOLERANCE: Real = 0.01;

    /// Options reaching a target depth with the defaults.
    pub fn new(target_depth: Real) -> CompressOptions {
        CompressOptions {
            target_depth,
            tolerance: Self::DEFAULT_TOLERANCE,
            max_steps: 60,
            solver: PoissonOptions::default(),
        }
    }
}

/// What [`compress_to_depth`] measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CompressReport {
    /// The compression factor β (unitless; 0 means none).
    pub beta: Real,
    /// The depth asked for.
    pub target_depth: Real,
    /// The depth reached.
    pub depth: Real,
    /// The depth before compression.
    pub uncompressed_depth: Real,
    /// Largest slope between neighbouring masked cells after compression.
    pub max_slope: Real,
    /// Poisson solves done.
    pub solves: usize,
}

/// Applies eq. 8 to every edge: the magnitude `d` is the edge's own slope combined with the mean of the
/// four perpendicular edges around it.
pub fn compress_gradients(width: usize, height: usize, g: &EdgeField, beta: Real) -> EdgeField {
    if beta <= 0.0 {
        return g.clone();
    }
    let factor = |d: Real| if d > 1e-12 { (1.0 + beta * d).ln() / (beta * d) } else { 1.0 };
    let mut out = g.clone();
    for i in 0..height {
        for j in 0..width {
            let a = i * width + j;
            if j + 1 < width && g.gx[a] != 0.0 {
                let mut perp = g.gy[a] + g.gy[a + 1];
                if i > 0 {
                    perp += g.gy[a - width] + g.gy[a + 1 - width];
                }
                let d = (g.gx[a].powi(2) + (perp / 4.0).powi(2)).sqrt();
                out.gx[a] = g.gx[a] * factor(d);
            }
            if i + 1 < height && g.gy[a] != 0.0 {
                let mut perp = g.gx[a] + g.gx[a + width];
                if j > 0 {
                    perp += g.gx[a - 1] + g.gx[a + width - 1];
                }
                let d = (g.gy[a].powi(2) + (perp / 4.0).powi(2)).sqrt();
                out.gy[a] = g.gy[a] * factor(d);
            }
        }
    }
    out
}

/// The right-hand side of eq. 5 for a relief's own slopes compressed by eq. 8: the same values as
/// `divergence(grid, unknown, &compress_gradients(w, h, &gradients(field, no threshold), beta))`, formed row
/// by row from the heights (rows in parallel), without the two edge fields of the grid's size.
pub fn compressed_divergence(field: &HeightField, unknown: &[bool], beta: Real) -> Vec<Real> {
    let g = field.grid;
    let (w, rows, s) = (g.width, g.height, g.cell_size);
    let (inv, height, mask) = (1.0 / s, &field.height, &field.mask);
    // The relief's own slopes, 0 on edges that leave the mask (as `gradients` with no threshold).
    let gx = |a: usize| {
        if a % w + 1 < w && mask[a] && mask[a + 1] { (height[a + 1] - height[a]) * inv } else { 0.0 }
    };
    let gy = |a: usize| {
        if a / w + 1 < rows && mask[a] && mask[a + w] { (height[a + w] - height[a]) * inv } else { 0.0 }
    };
    let factor = |d: Real| if d > 1e-12 { (1.0 + beta * d).ln() / (beta * d) } else { 1.0 };
    // Eq. 8 on one edge, exactly as `compress_gradients` forms it.
    let cx = |a: usize| {
        let v = gx(a);
        if beta <= 0.0 || v == 0.0 {
            return v;
        }
        let mut perp = gy(a) + gy(a + 1);
        if a >= w {
            perp += gy(a - w) + gy(a + 1 - w);
        }
        v * factor((v.powi(2) + (perp / 4.0).powi(2)).sqrt())
    };
    let cy = |a: usize| {
        let v = gy(a);
        if beta <= 0.0 || v == 0.0 {
            return v;
        }
        let mut perp = gx(a) + gx(a + w);
        if !a.is_multiple_of(w) {
            perp += gx(a - 1) + gx(a + w - 1);
        }
        v * factor((v.powi(2) + (perp / 4.0).powi(2)).sqrt())
    };
    let mut b = vec![0.0; g.cell_count()];
    if w == 0 {
        return b;
    }
    b.par_chunks_mut(w).enumerate().for_each(|(i, row)| {
        let start = i * w;
        let across: Vec<Real> = (start..start + w).map(cx).collect();
        let down: Vec<Real> = (start..start + w).map(cy).collect();
        let above: Vec<Real> = if i > 0 { (start - w..start).map(cy).collect() } else { Vec::new() };
        for (j, v) in row.iter_mut().enumerate() {
            if !unknown[start + j] {
                continue;
            }
            let mut d = -across[j] - down[j];
            if j > 0 {
                d += across[j - 1];
            }
            if i > 0 {
                d += above[j];
            }
            *v = s * d;
        }
    });
    b
}

/// Compresses a relief to a target depth. A relief already within the tolerance of the target, or shallower,
/// is returned unchanged with β = 0 (compression cannot deepen a relief). This keeps the relief and works on
/// a copy; [`compress_to_depth_owned`] takes it and needs less memory.
pub fn compress_to_depth(
    relief: &Relief,
    options: &CompressOptions,
    solver: &mut PoissonSolver,
) -> Result<(Relief, CompressReport)> {
    compress_to_depth_owned(relief.clone(), options, solver)
}

/// [`compress_to_depth`] on a relief it takes: the compressed relief reuses its buffers, and each solve's
/// right-hand side is formed from the heights directly ([`compressed_divergence`]).
pub fn compress_to_depth_owned(
    mut relief: Relief,
    options: &CompressOptions,
    solver: &mut PoissonSolver,
) -> Result<(Relief, CompressReport)> {
    let target = options.target_depth;
    if !(target.is_finite() && target > 0.0) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!("the target depth {target} must be positive"),
        ));
    }
    let field = &relief.field;
    let g = field.grid;
    let (lo, hi) = field.height_range();
    let uncompressed = hi - lo;
    // The relief's own slopes inside its mask (0 on edges that leave it); a solved relief has no jumps left.
    let mut solves = 0usize;
    let solved_beta = std::cell::Cell::new(Real::NAN);
    let unknown = relief.solve_mask();
    let mut h = field.height.clone();
    let mut solve_with = |beta: Real, h: &mut Vec<Real>| -> Result<Real> {
        solved_beta.set(beta);
        let b = compressed_divergence(field, &unknown, beta);
        solver.solve(g.width, g.height, &unknown, None, &b, h, &options.solver).map_err(|e| {
            Error::with_source(ErrorKind::Solver, "the Poisson integration failed during compression", e)
        })?;
        solves += 1;
        let (mut lo, mut hi) = (Real::INFINITY, Real::NEG_INFINITY);
        for ((v, &u), &m) in h.iter_mut().zip(&unknown).zip(&field.mask) {
            if !u {
                *v = 0.0; // outside, or a still cell of a flat print: on the plane
            }
            if m {
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
        }
        Ok(if lo <= hi { hi - lo } else { 0.0 })
    };
    let (beta, depth) = if uncompressed <= target * (1.0 + options.tolerance) {
        (0.0, uncompressed)
    } else {
        // Regula falsi (Illinois) on f(x) = ln depth(e^x) − ln target, x = ln β, from a bracket found by
        // steps of 8×: depth falls smoothly and monotonically with β, so few solves are needed.
        let f = |depth: Real| (depth.max(Real::MIN_POSITIVE) / target).ln();
        let mut x_hi = 0.0f64;
        let mut f_hi = f(solve_with(1.0, &mut h)?);
        let (mut x_lo, mut f_lo) = (Real::NEG_INFINITY, f(uncompressed));
        let mut steps = 0;
        while f_hi > 0.0 && steps < options.max_steps {
            (x_lo, f_lo) = (x_hi, f_hi);
            x_hi += 8f64.ln();
            f_hi = f(solve_with(x_hi.exp(), &mut h)?);
            steps += 1;
        }
        while x_lo == Real::NEG_INFINITY && steps < options.max_steps {
            // β = 1 already compresses too much: step down until the depth exceeds the target.
            let x = x_hi - 8f64.ln();
            let fx = f(solve_with(x.exp(), &mut h)?);
            steps += 1;
            if fx > 0.0 {
                (x_lo, f_lo) = (x, fx);
            } else {
                (x_hi, f_hi) = (x, fx);
            }
        }
        let (mut beta, mut depth) = (x_hi.exp(), target * f_hi.exp());
        let mut side = 0i32;
        while (depth - target).abs() > options.tolerance * target && steps < options.max_steps {
            let x = (x_lo * f_hi - x_hi * f_lo) / (f_hi - f_lo);
            let x = if x.is_finite() && x > x_lo && x < x_hi { x } else { 0.5 * (x_lo + x_hi) };
            let fx = f(solve_with(x.exp(), &mut h)?);
            (beta, depth) = (x.exp(), target * fx.exp());
            steps += 1;
            if fx > 0.0 {
                (x_lo, f_lo) = (x, fx);
                if side == 1 {
                    f_hi /= 2.0;
                }
                side = 1;
            } else {
                (x_hi, f_hi) = (x, fx);
                if side == -1 {
                    f_lo /= 2.0;
                }
                side = -1;
            }
        }
        if solved_beta.get() != beta {
            // The last solve was another β of the bracket: solve again for the chosen one.
            depth = solve_with(beta, &mut h)?;
        }
        if (depth - target).abs() > 2.0 * options.tolerance * target {
            return Err(Error::new(
                ErrorKind::Solver,
                format!(
                    "compression did not reach the depth {target:.4} (got {depth:.4} with β = {beta:.4e})"
                ),
            ));
        }
        (beta, depth)
    };
    if beta == 0.0 {
        h.clone_from(&field.height);
    }
    relief.field.height = h;
    let out = relief;
    let max_slope = out.field.max_slope();
    Ok((
        out,
        CompressReport {
            beta,
            target_depth: target,
            depth,
            uncompressed_depth: uncompressed,
            max_slope,
            solves,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gradient::{GradientOptions, divergence, gradients};
    use crate::heightfield::Grid;

    /// The fused right-hand side equals, bit for bit, the divergence of the compressed edge fields.
    #[test]
    fn compressed_divergence_matches_the_edge_fields() {
        let (w, h) = (37, 23);
        let grid = Grid { width: w, height: h, cell_size: 0.7, origin_x: 0.0, origin_y: 0.0 };
        let hash = |k: usize, salt: u64| {
            let x = (k as u64 ^ salt).wrapping_mul(0x9e37_79b9_7f4a_7c15);
            ((x >> 11) as f64) / (1u64 << 53) as f64
        };
        let mask: Vec<bool> = (0..w * h).map(|k| hash(k, 1) > 0.2).collect();
        let height = (0..w * h).map(|k| if mask[k] { 5.0 * hash(k, 2) - 1.0 } else { 0.0 }).collect();
        let field = HeightField { grid, height, mask: mask.clone(), weight: vec![0.0; w * h], albedo: None };
        let unknown: Vec<bool> = (0..w * h).map(|k| mask[k] && hash(k, 3) > 0.1).collect();
        let keep_all = GradientOptions::default().with_discontinuity_slope(Real::INFINITY);
        let (g, _) = gradients(&field, &keep_all);
        for beta in [0.0, 0.3, 4.0] {
            let expected = divergence(&grid, &unknown, &compress_gradients(w, h, &g, beta));
            let fused = compressed_divergence(&field, &unknown, beta);
            assert!(expected.iter().zip(&fused).all(|(a, b)| a.to_bits() == b.to_bits()), "β = {beta}");
        }
    }
}

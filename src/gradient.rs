//! Gradients on cell edges, with silhouette and occlusion jumps removed (DESIGN §4.3).
//!
//! `gx(i, j) = (h(i, j+1) − h(i, j)) / s` lives on the edge from a cell to its right neighbour and
//! `gy(i, j) = (h(i+1, j) − h(i, j)) / s` on the edge to the lower neighbour (row `i + 1` is below).
//! As in digital bas-relief (Weyrich et al., *Digital bas-relief from 3D scenes*, 2007), an edge that crosses
//! the silhouette, or whose slope exceeds a threshold (an ear in front of a head), gets gradient 0, so the
//! relief rises from the background plane and occluding parts do not stand on each other.

use crate::heightfield::{Grid, HeightField};
use crate::math::Real;
use rayon::prelude::*;

/// Slopes on the edges of a grid (unitless), one right and one lower edge per cell (0 where there is none).
#[derive(Clone, Debug, PartialEq)]
pub struct EdgeField {
    /// Slope on the edge from cell `k` to its right neighbour.
    pub gx: Vec<Real>,
    /// Slope on the edge from cell `k` to its lower neighbour.
    pub gy: Vec<Real>,
}

/// Options of [`gradients`].
#[non_exhaustive]
#[derive(Clone, Debug)]
pub struct GradientOptions {
    /// Slopes (unitless) above this are occlusion jumps and set to 0. Default value:
    /// [`GradientOptions::DEFAULT_DISCONTINUITY_SLOPE`] (about 79°).
    pub discontinuity_slope: Real,
}

impl GradientOptions {
    /// Default discontinuity threshold.
    pub const DEFAULT_DISCONTINUITY_SLOPE: Real = 5.0;

    /// Sets the discontinuity threshold.
    pub fn with_discontinuity_slope(mut self, slope: Real) -> Self {
        self.discontinuity_slope = slope;
        self
    }
}

impl Default for GradientOptions {
    fn default() -> Self {
        GradientOptions { discontinuity_slope: Self::DEFAULT_DISCONTINUITY_SLOPE }
    }
}

/// What [`gradients`] measured.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct GradientReport {
    /// Edges between a masked and an unmasked cell (gradient 0).
    pub silhouette_edges: usize,
    /// Edges inside the mask whose slope exceeded the threshold (gradient 0).
    pub discontinuity_edges: usize,
    /// Largest kept slope.
    pub max_slope: Real,
}

/// The edge gradients of a height field, with jumps removed.
pub fn gradients(field: &HeightField, options: &GradientOptions) -> (EdgeField, GradientReport) {
    let g = &field.grid;
    let n = g.cell_count();
    let mut out = EdgeField { gx: vec![0.0; n], gy: vec![0.0; n] };
    let mut report = GradientReport::default();
    let inv = 1.0 / g.cell_size;
    let edge = |a: usize, b: usize, slot: &mut Real, report: &mut GradientReport| match (
        field.mask[a],
        field.mask[b],
    ) {
        (true, true) => {
            let slope = (field.height[b] - field.height[a]) * inv;
            if slope.abs() > options.discontinuity_slope {
                report.discontinuity_edges += 1;
            } else {
                *slot = slope;
                report.max_slope = report.max_slope.max(slope.abs());
            }
        }
        (false, false) => {}
        _ => report.silhouette_edges += 1,
    };
    for i in 0..g.height {
        for j in 0..g.width {
            let a = g.index(i, j);
            if j + 1 < g.width {
                edge(a, a + 1, &mut out.gx[a], &mut report);
            }
            if i + 1 < g.height {
                edge(a, a + g.width, &mut out.gy[a], &mut report);
            }
        }
    }
    (out, report)
}

/// Bit of [`flattened_edges`]: the edge to the right neighbour was flattened.
pub const FLAT_RIGHT: u8 = 1;
/// Bit of [`flattened_edges`]: the edge to the lower neighbour was flattened.
pub const FLAT_DOWN: u8 = 2;

/// The edges [`gradients`] sets to 0 as jumps (a silhouette: one cell outside the mask; an occlusion: a slope
/// above the threshold), per cell: [`FLAT_RIGHT`] and [`FLAT_DOWN`] bits. Edges at the grid's border and
/// between two cells outside the mask are not jumps. Rows in parallel.
pub fn flattened_edges(field: &HeightField, options: &GradientOptions) -> Vec<u8> {
    let g = &field.grid;
    let (w, inv) = (g.width, 1.0 / g.cell_size);
    let jump = |a: usize, b: usize| match (field.mask[a], field.mask[b]) {
        (true, true) => ((field.height[b] - field.height[a]) * inv).abs() > options.discontinuity_slope,
        (false, false) => false,
        _ => true,
    };
    let mut out = vec![0u8; g.cell_count()];
    if w == 0 {
        return out;
    }
    out.par_chunks_mut(w).enumerate().for_each(|(i, row)| {
        for (j, v) in row.iter_mut().enumerate() {
            let a = i * w + j;
            if j + 1 < w && jump(a, a + 1) {
                *v |= FLAT_RIGHT;
            }
            if i + 1 < g.height && jump(a, a + w) {
                *v |= FLAT_DOWN;
            }
        }
    });
    out
}

/// Multiplies every edge by the mean λ of its two cells (eq. 4: `g' = λ g`). Rows in parallel.
pub fn scale_by_lambda(grid: &Grid, g: &mut EdgeField, lambda: &[Real]) {
    let w = grid.width;
    if w == 0 {
        return;
    }
    g.gx.par_chunks_mut(w).zip(g.gy.par_chunks_mut(w)).enumerate().for_each(|(i, (gx, gy))| {
        let row = i * w;
        for j in 0..w {
            let a = row + j;
            if j + 1 < w {
                gx[j] *= 0.5 * (lambda[a] + lambda[a + 1]);
            }
            if i + 1 < grid.height {
                gy[j] *= 0.5 * (lambda[a] + lambda[a + w]);
            }
        }
    });
}

/// Eq. 11 in one pass, smooth across λ = 0: `g' = (λ / |λ|) ∇s` on the edges between two masked cells that
/// the source kept, 0 on the others (the edges the source flattened: silhouettes, occlusions; with
/// `flattened`, its [`FLAT_RIGHT`] and [`FLAT_DOWN`] bits, else the edges where `support` is 0). `support`
/// is eq. 10's `|λ| g`; each edge takes the sign of its λ (the mean of its two cells). Where that λ is
/// within `band` of 0 the sign is blended: `g' = λ g + σ(λ) (∇s − |λ| g)` with `σ(λ) = sign(λ) ·
/// smoothstep(|λ| / band)`. Eq. 11 writes the perceived surface's gradient `∇s = |λ| g + c` as `λ g +
/// sign(λ) c`, and the correction `c` (the pull towards the face, and what the least-squares integration of
/// `|λ| g` could not follow) would otherwise flip its sign along the λ = 0 curve and leave a crease there.
/// Outside the band (and everywhere with `band = 0`) this is eq. 11 exactly. Rows in parallel.
pub fn signed_gradients(
    grid: &Grid,
    mask: &[bool],
    s: &[Real],
    support: &EdgeField,
    lambda: &[Real],
    flattened: Option<&[u8]>,
    band: Real,
) -> EdgeField {
    let (w, n) = (grid.width, grid.cell_count());
    let inv = 1.0 / grid.cell_size;
    let edge = |a: usize, b: usize, kept: Real, bit: u8| {
        let flat = flattened.map_or(kept == 0.0, |f| f[a] & bit != 0);
        if flat || !(mask[a] && mask[b]) {
            return 0.0;
        }
        let l = 0.5 * (lambda[a] + lambda[b]);
        let slope = (s[b] - s[a]) * inv;
        if l.abs() >= band {
            return sign(l) * slope;
        }
        // |λ| g on this edge is `kept`; λ g is (λ / mean |λ|) of it.
        let magnitude = 0.5 * (lambda[a].abs() + lambda[b].abs());
        let plain = if magnitude > 0.0 { l / magnitude * kept } else { 0.0 };
        let t = l.abs() / band;
        plain + sign(l) * t * t * (3.0 - 2.0 * t) * (slope - kept)
    };
    let mut out = EdgeField { gx: vec![0.0; n], gy: vec![0.0; n] };
    if w == 0 {
        return out;
    }
    out.gx.par_chunks_mut(w).zip(out.gy.par_chunks_mut(w)).enumerate().for_each(|(i, (gx, gy))| {
        let row = i * w;
        for j in 0..w {
            let a = row + j;
            if j + 1 < w {
                gx[j] = edge(a, a + 1, support.gx[a], FLAT_RIGHT);
            }
            if i + 1 < grid.height {
                gy[j] = edge(a, a + w, support.gy[a], FLAT_DOWN);
            }
        }
    });
    out
}

fn sign(l: Real) -> Real {
    if l > 0.0 {
        1.0
    } else if l < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The right-hand side of the normal equations of eq. 5, in height units:
/// `b_c = s (Σ_{edges a→c} g − Σ_{edges c→b} g)` on masked cells, 0 elsewhere.
pub fn divergence(grid: &Grid, mask: &[bool], g: &EdgeField) -> Vec<Real> {
    let (s, w) = (grid.cell_size, grid.width);
    let mut b = vec![0.0; grid.cell_count()];
    if w == 0 {
        return b;
    }
    b.par_chunks_mut(w).enumerate().for_each(|(i, row)| {
        for (j, v) in row.iter_mut().enumerate() {
            let c = i * w + j;
            if !mask[c] {
                continue;
            }
            let mut d = -g.gx[c] - g.gy[c];
            if j > 0 {
                d += g.gx[c - 1];
            }
            if i > 0 {
                d += g.gy[c - w];
            }
            *v = s * d;
        }
    });
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signed_gradients_are_eq_11_step_by_step() {
        let grid = Grid { width: 37, height: 29, cell_size: 0.25, origin_x: -1.0, origin_y: 3.0 };
        let n = grid.cell_count();
        let hash = |c: usize, k: usize| ((c * 2_654_435_761 + k * 40_503) % 1000) as Real / 1000.0;
        let mask: Vec<bool> = (0..n).map(|c| hash(c, 1) > 0.15).collect();
        let s: Vec<Real> = (0..n).map(|c| 3.0 * hash(c, 2) - 1.0).collect();
        // λ of both signs, and exact zeros (an edge whose two λ cancel, and cells with λ = 0).
        let lambda: Vec<Real> = (0..n)
            .map(|c| match c % 7 {
                0 => 0.0,
                1 => 0.5,
                2 => -0.5,
                _ => 2.0 * hash(c, 3) - 0.8,
            })
            .collect();
        let support = EdgeField {
            gx: (0..n).map(|c| if hash(c, 4) < 0.2 { 0.0 } else { 1.0 }).collect(),
            gy: (0..n).map(|c| if hash(c, 5) < 0.2 { 0.0 } else { -0.3 }).collect(),
        };
        let fused = signed_gradients(&grid, &mask, &s, &support, &lambda, None, 0.0);
        // Eq. 11 step by step, as the paper writes it: the gradients of `s` with no slope threshold, 0 where
        // `support` is 0, each edge times the sign of the sum of its two λ.
        let field = HeightField { grid, height: s.clone(), mask, weight: vec![0.0; n], albedo: None };
        let keep_all = GradientOptions::default().with_discontinuity_slope(Real::INFINITY);
        let (raw, _) = gradients(&field, &keep_all);
        let w = grid.width;
        let sign =
            |a: usize, b: usize| (lambda[a] + lambda[b]).signum() * Real::from(lambda[a] + lambda[b] != 0.0);
        let mut reference = raw.clone();
        for a in 0..n {
            reference.gx[a] =
                if support.gx[a] == 0.0 || (a + 1) % w == 0 { 0.0 } else { raw.gx[a] * sign(a, a + 1) };
            reference.gy[a] =
                if support.gy[a] == 0.0 || a + w >= n { 0.0 } else { raw.gy[a] * sign(a, a + w) };
        }
        assert_eq!(fused, reference);
        // The cases occur: edges kept, edges whose sign λ flips, edges the support zeroes.
        let edges = |f: &EdgeField| f.gx.iter().chain(&f.gy).copied().collect::<Vec<Real>>();
        let (fused, raw, kept) = (edges(&fused), edges(&raw), edges(&support));
        assert!(fused.iter().filter(|v| **v != 0.0).count() > n / 2);
        assert!(fused.iter().zip(&raw).any(|(f, r)| f * r < 0.0));
        assert!(fused.iter().zip(&raw).zip(&kept).any(|((f, r), k)| *k == 0.0 && *r != 0.0 && *f == 0.0));
    }

    #[test]
    fn the_blended_sign_is_continuous_across_lambda_zero() {
        // One row, λ from −1 to 1, source slope 1, and a perceived surface whose slope is |λ| + 0.3 (the
        // correction c = 0.3 of a pull): eq. 11 jumps by 2c where λ changes sign, the blend does not, and
        // outside the band the two agree.
        let w = 201;
        let grid = Grid { width: w, height: 1, cell_size: 1.0, origin_x: 0.0, origin_y: 0.0 };
        let lambda: Vec<Real> = (0..w).map(|j| j as Real / 100.0 - 1.0).collect();
        let magnitude = |j: usize| 0.5 * (lambda[j].abs() + lambda[j + 1].abs());
        let support = EdgeField {
            gx: (0..w).map(|j| if j + 1 < w { magnitude(j) } else { 0.0 }).collect(),
            gy: vec![0.0; w],
        };
        let mut s = vec![0.0; w];
        for j in 1..w {
            s[j] = s[j - 1] + support.gx[j - 1] + 0.3;
        }
        let mask = vec![true; w];
        let exact = signed_gradients(&grid, &mask, &s, &support, &lambda, None, 0.0);
        let blended = signed_gradients(&grid, &mask, &s, &support, &lambda, None, 0.5);
        let jump = |g: &[Real]| g.windows(2).take(w - 2).map(|p| (p[1] - p[0]).abs()).fold(0.0, Real::max);
        assert!(jump(&exact.gx) > 0.5, "eq. 11 flips the correction: {}", jump(&exact.gx));
        assert!(jump(&blended.gx) < 0.05, "the blend is smooth: {}", jump(&blended.gx));
        for j in 0..w - 1 {
            let l = 0.5 * (lambda[j] + lambda[j + 1]);
            if l.abs() >= 0.5 {
                assert_eq!(blended.gx[j], exact.gx[j], "edge {j}");
            }
        }
    }
}

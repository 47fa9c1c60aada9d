//! Gradients on cell edges, with silhouette and occlusion jumps removed (DESIGN §4.3).
//!
//! `gx(i, j) = (h(i, j+1) − h(i, j)) / s` lives on the edge from a cell to its right neighbour and
//! `gy(i, j) = (h(i+1, j) − h(i, j)) / s` on the edge to the lower neighbour (row `i + 1` is below).
//! As in digital bas-relief (Weyrich et al., *Digital bas-relief from 3D scenes*, 2007), an edge that crosses
//! the silhouette, or whose slope exceeds a threshold (an ear in front of a head), gets gradient 0, so the
//! relief rises from the background plane and occluding parts do not stand on each other.

use crate::heightfield::{Grid, HeightField};
use crate::math::Real;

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

/// Multiplies every edge by the mean λ of its two cells (eq. 4: `g' = λ g`).
pub fn scale_by_lambda(grid: &Grid, g: &mut EdgeField, lambda: &[Real]) {
    for i in 0..grid.height {
        for j in 0..grid.width {
            let a = grid.index(i, j);
            if j + 1 < grid.width {
                g.gx[a] *= 0.5 * (lambda[a] + lambda[a + 1]);
            }
            if i + 1 < grid.height {
                g.gy[a] *= 0.5 * (lambda[a] + lambda[a + grid.width]);
            }
        }
    }
}

/// Eq. 11's `g' = (λ / |λ|) g`: each edge keeps its magnitude and takes the sign of its λ (the mean of its
/// two cells; 0 where that is 0).
pub fn scale_by_lambda_sign(grid: &Grid, g: &mut EdgeField, lambda: &[Real]) {
    let sign = |l: Real| {
        if l > 0.0 {
            1.0
        } else if l < 0.0 {
            -1.0
        } else {
            0.0
        }
    };
    for i in 0..grid.height {
        for j in 0..grid.width {
            let a = grid.index(i, j);
            if j + 1 < grid.width {
                g.gx[a] *= sign(lambda[a] + lambda[a + 1]);
            }
            if i + 1 < grid.height {
                g.gy[a] *= sign(lambda[a] + lambda[a + grid.width]);
            }
        }
    }
}

/// The right-hand side of the normal equations of eq. 5, in height units:
/// `b_c = s (Σ_{edges a→c} g − Σ_{edges c→b} g)` on masked cells, 0 elsewhere.
pub fn divergence(grid: &Grid, mask: &[bool], g: &EdgeField) -> Vec<Real> {
    let s = grid.cell_size;
    let mut b = vec![0.0; grid.cell_count()];
    for i in 0..grid.height {
        for j in 0..grid.width {
            let c = grid.index(i, j);
            if !mask[c] {
                continue;
            }
            let mut v = -g.gx[c] - g.gy[c];
            if j > 0 {
                v += g.gx[c - 1];
            }
            if i > 0 {
                v += g.gy[c - grid.width];
            }
            b[c] = s * v;
        }
    }
    b
}

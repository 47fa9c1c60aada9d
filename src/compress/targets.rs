//! The slopes each compression method asks of the integrated relief, edge by edge, and the right-hand side
//! of eq. 5 they make, formed row by row from the heights (no edge field of the grid's size is held).
//!
//! An x-edge `a` joins cell `a` to `a + 1`, a y-edge joins `a` to `a + w`; an edge that leaves the mask has
//! slope 0. The magnitude of the slope at an edge is the edge's own slope combined with the mean of the four
//! perpendicular edges around it (eq. 8 as the project has always formed it).

use crate::heightfield::HeightField;
use crate::math::Real;
use rayon::prelude::*;

/// The slopes of a height field's heights (or of any field on its grid), 0 on edges that leave the mask.
pub(crate) struct Slopes<'a> {
    pub w: usize,
    pub rows: usize,
    pub inv: Real,
    pub mask: &'a [bool],
}

impl Slopes<'_> {
    pub fn of(field: &HeightField) -> Slopes<'_> {
        let g = field.grid;
        Slopes { w: g.width, rows: g.height, inv: 1.0 / g.cell_size, mask: &field.mask }
    }

    /// The slope along x-edge `a` of `values`.
    #[inline]
    pub fn x<T: Copy + Into<f64>>(&self, values: &[T], a: usize) -> Real {
        let m = self.mask;
        if a % self.w + 1 < self.w && m[a] && m[a + 1] {
            (values[a + 1].into() - values[a].into()) * self.inv
        } else {
            0.0
        }
    }

    /// The slope along y-edge `a` of `values`.
    #[inline]
    pub fn y<T: Copy + Into<f64>>(&self, values: &[T], a: usize) -> Real {
        let m = self.mask;
        if a / self.w + 1 < self.rows && m[a] && m[a + self.w] {
            (values[a + self.w].into() - values[a].into()) * self.inv
        } else {
            0.0
        }
    }

    /// The mean of the four y-edges beside x-edge `a` (the two above counted as 0 on the first row).
    #[inline]
    pub fn y_beside_x<T: Copy + Into<f64>>(&self, values: &[T], a: usize) -> Real {
        let mut perp = self.y(values, a) + self.y(values, a + 1);
        if a >= self.w {
            perp += self.y(values, a - self.w) + self.y(values, a + 1 - self.w);
        }
        perp / 4.0
    }

    /// The mean of the four x-edges beside y-edge `a` (the two on the left counted as 0 on the first column).
    #[inline]
    pub fn x_beside_y<T: Copy + Into<f64>>(&self, values: &[T], a: usize) -> Real {
        let mut perp = self.x(values, a) + self.x(values, a + self.w);
        if !a.is_multiple_of(self.w) {
            perp += self.x(values, a - 1) + self.x(values, a + self.w - 1);
        }
        perp / 4.0
    }
}

/// Eq. 8's factor on a slope of magnitude `d`: `log(1 + β d) / (β d)`, 1 for β = 0 or a flat edge, 0 for
/// β = ∞.
#[inline]
pub(crate) fn eq8_factor(beta: Real, d: Real) -> Real {
    if beta == Real::INFINITY && d > 1e-12 {
        0.0
    } else if beta > 0.0 && d > 1e-12 {
        (beta * d).ln_1p() / (beta * d)
    } else {
        1.0
    }
}

/// What the detail method asks of one edge: the base slope `b` compressed by eq. 8 on its magnitude
/// (`base_mag`), plus the detail `g − b` scaled by `gain`. Detail steeper than `rim` (a steep rim, not fine
/// relief) keeps `±rim` as detail and gives the rest to the base, which eq. 8 flattens. Both parts are
/// positive multiples of the relief's own base and detail, so each keeps λ's sign.
#[inline]
pub(crate) fn detail_slope(beta: Real, g: Real, b: Real, base_mag: Real, gain: Real, rim: Real) -> Real {
    let detail = (g - b).clamp(-rim, rim);
    let base = g - detail;
    base * eq8_factor(beta, base_mag.max(base.abs())) + detail * gain
}

/// The target slope of every edge for one β, given as two functions of the edge index.
pub(crate) trait EdgeTargets: Sync {
    fn x(&self, a: usize) -> Real;
    fn y(&self, a: usize) -> Real;
}

/// Eq. 8 on the relief's own slopes.
pub(crate) struct Eq8<'a> {
    pub slopes: Slopes<'a>,
    pub heights: &'a [Real],
    pub beta: Real,
}

impl EdgeTargets for Eq8<'_> {
    fn x(&self, a: usize) -> Real {
        let v = self.slopes.x(self.heights, a);
        if self.beta <= 0.0 || v == 0.0 {
            return v;
        }
        let perp = self.slopes.y_beside_x(self.heights, a);
        v * eq8_factor(self.beta, (v.powi(2) + perp.powi(2)).sqrt())
    }

    fn y(&self, a: usize) -> Real {
        let v = self.slopes.y(self.heights, a);
        if self.beta <= 0.0 || v == 0.0 {
            return v;
        }
        let perp = self.slopes.x_beside_y(self.heights, a);
        v * eq8_factor(self.beta, (v.powi(2) + perp.powi(2)).sqrt())
    }
}

/// The detail method: the relief split into a base (its heights blurred at the base width, the plane around
/// it at 0) and the detail above it, the base compressed by eq. 8 and the detail scaled ([`detail_slope`]).
pub(crate) struct Detail<'a> {
    pub slopes: Slopes<'a>,
    pub heights: &'a [Real],
    pub base: &'a [f32],
    pub beta: Real,
    /// The detail's scale factor.
    pub gain: Real,
    /// The detail slope beyond which the detail is a rim and goes to the base ([`detail_slope`]).
    pub rim: Real,
}

impl EdgeTargets for Detail<'_> {
    fn x(&self, a: usize) -> Real {
        let (s, base) = (&self.slopes, self.base);
        let g = s.x(self.heights, a);
        if g == 0.0 {
            return 0.0; // also every edge that leaves the mask or the grid
        }
        let b = s.x(base, a);
        detail_slope(self.beta, g, b, b.hypot(s.y_beside_x(base, a)), self.gain, self.rim)
    }

    fn y(&self, a: usize) -> Real {
        let (s, base) = (&self.slopes, self.base);
        let g = s.y(self.heights, a);
        if g == 0.0 {
            return 0.0;
        }
        let b = s.y(base, a);
        detail_slope(self.beta, g, b, b.hypot(s.x_beside_y(base, a)), self.gain, self.rim)
    }
}

/// The right-hand side of eq. 5 (the divergence of the target slopes, times the cell size) on the unknown
/// cells, 0 elsewhere; rows in parallel, each forming its row's edges and the row above's y-edges.
pub(crate) fn divergence_of(w: usize, cell_size: Real, unknown: &[bool], t: &impl EdgeTargets) -> Vec<Real> {
    let mut b = vec![0.0; unknown.len()];
    if w == 0 {
        return b;
    }
    b.par_chunks_mut(w).enumerate().for_each(|(i, row)| {
        let start = i * w;
        let across: Vec<Real> = (start..start + w).map(|a| t.x(a)).collect();
        let down: Vec<Real> = (start..start + w).map(|a| t.y(a)).collect();
        let above: Vec<Real> = if i > 0 { (start - w..start).map(|a| t.y(a)).collect() } else { Vec::new() };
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
            *v = cell_size * d;
        }
    });
    b
}

/// The median magnitude of the detail slopes (`heights` less `base`) on the masked edges, from at most
/// about 200,000 of them taken at a fixed stride (0 where no edge is masked).
pub(crate) fn median_detail_slope(s: &Slopes, heights: &[Real], base: &[f32]) -> Real {
    let n = heights.len();
    let stride = (2 * n / 200_000).max(1);
    let mut d: Vec<f32> = (0..2 * n)
        .into_par_iter()
        .step_by(stride)
        .filter_map(|e| {
            let a = e / 2;
            let (g, b) =
                if e % 2 == 0 { (s.x(heights, a), s.x(base, a)) } else { (s.y(heights, a), s.y(base, a)) };
            (g != 0.0).then_some((g - b).abs() as f32)
        })
        .collect();
    if d.is_empty() {
        return 0.0;
    }
    let mid = d.len() / 2;
    *d.select_nth_unstable_by(mid, f32::total_cmp).1 as Real
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eq. 8's factor is 1 for a vanishing β d (not the 0 that `ln(1 + x)` rounds to under 1e-16).
    #[test]
    fn a_vanishing_beta_leaves_the_slope() {
        for beta in [1e-60, 1e-20, 1e-9] {
            assert!((eq8_factor(beta, 3.0) - 1.0).abs() < 1e-8, "{beta}");
        }
        assert!((eq8_factor(1.0, 1.0) - std::f64::consts::LN_2).abs() < 1e-15);
    }

    /// Detail within the rim keeps its gain; beyond it the excess goes to the base and is compressed.
    #[test]
    fn detail_beyond_the_rim_goes_to_the_base() {
        assert_eq!(detail_slope(0.0, 0.5, 0.2, 0.2, 3.0, 1.0), 0.2 + 3.0 * (0.5 - 0.2));
        let (g, b) = (10.0, 1.0);
        let kept = detail_slope(5.0, g, b, b, 3.0, 2.0);
        assert!((kept - (8.0 * eq8_factor(5.0, 8.0) + 3.0 * 2.0)).abs() < 1e-12);
        assert!(detail_slope(5.0, -g, -b, b, 3.0, 2.0) == -kept);
    }
}

//! What a compression did to the relief's slopes and to its side of the plane, for the report.

use super::targets::Slopes;
use crate::blur::blur_on_plane;
use crate::heightfield::HeightField;
use crate::math::Real;
use rayon::prelude::*;

/// Edges (both endpoints in the mask) steeper than a tenth of the mean slope whose slope in `after` is
/// against their slope in `field` (or flat), and their share of such edges (0 when there are none).
pub(crate) fn reversed_slopes(field: &HeightField, after: &[Real]) -> (usize, Real) {
    reversed(&Slopes::of(field), &field.height, after)
}

/// The share of the edges, steeper than a tenth of their mean, whose slope in the base of `field` (its
/// heights blurred by σ `base_sigma`, the plane around at 0) is against it in the base of `after`.
pub(crate) fn base_reversed_share(field: &HeightField, after: &[Real], base_sigma: Real) -> Real {
    let g = field.grid;
    let sigma = base_sigma / g.cell_size;
    let before = blur_on_plane(g.width, g.height, &field.height, &field.mask, sigma);
    let now = blur_on_plane(g.width, g.height, after, &field.mask, sigma);
    reversed(&Slopes::of(field), &before, &now).1
}

/// [`reversed_slopes`] of any two fields on the grid of `s`.
fn reversed<T: Copy + Into<f64> + Sync>(s: &Slopes, before: &[T], after: &[T]) -> (usize, Real) {
    let n = before.len();
    let (sum, count) = (0..n)
        .into_par_iter()
        .map(|a| {
            let (x, y) = (s.x(before, a).abs(), s.y(before, a).abs());
            (x + y, (x > 0.0) as usize + (y > 0.0) as usize)
        })
        .reduce(|| (0.0, 0), |p, q| (p.0 + q.0, p.1 + q.1));
    if count == 0 {
        return (0, 0.0);
    }
    let floor = 0.1 * sum / count as Real;
    let (reversed, steep) = (0..n)
        .into_par_iter()
        .map(|a| {
            let mut r = (0usize, 0usize);
            for (was, now) in [(s.x(before, a), s.x(after, a)), (s.y(before, a), s.y(after, a))] {
                if was.abs() > floor {
                    r.1 += 1;
                    r.0 += (was * now <= 0.0) as usize;
                }
            }
            r
        })
        .reduce(|| (0, 0), |p, q| (p.0 + q.0, p.1 + q.1));
    (reversed, if steep > 0 { reversed as Real / steep as Real } else { 0.0 })
}

/// Masked cells more than `floor` off the plane in `field` that are on its other side in `after`.
pub(crate) fn plane_crossings(field: &HeightField, after: &[Real], floor: Real) -> usize {
    field
        .height
        .par_iter()
        .zip(after.par_iter())
        .zip(field.mask.par_iter())
        .filter(|&((&b, &a), &m)| m && b.abs() > floor && a * b <= 0.0)
        .count()
}

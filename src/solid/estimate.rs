//! How many vertices the adaptive top of a height field will need at an error, estimated before it is
//! built, for the memory budget: a TIN of pure noise has a vertex at almost every cell, a smooth relief a
//! few thousand, and the triangulation's memory follows its vertices, not the grid.
//!
//! A triangle of side `L` cells over a surface whose second difference is `d` (height per cell²) departs
//! from it by about `d L² / 8`, so a top within `e` needs about `d / (8 e)` vertices per cell, and never
//! more than one. The estimate sums `min(1, 1.5 d / (8 e))` over the cells, `d` the larger of the second
//! differences along the rows and the columns (cells outside the mask at 0, as the solid has them). On
//! the shared height maps it is 1.0 to 1.5 times the vertices the TIN has (`hm1024.png`, `hm2048.png`,
//! `det1024.png` at 1/300 of the depth, `hm2048.png` at 1/10,000, and a 2048² map of uniform noise).

use crate::heightfield::HeightField;
use crate::math::Real;
use rayon::prelude::*;

/// The estimate's allowance over `d / (8 e)` (the worst of the shared maps' ratios, rounded up).
const ALLOWANCE: Real = 1.5;

/// About how many vertices (at least the four corners) the top of `field` needs within `max_error`.
pub fn estimate_top_vertices(field: &HeightField, max_error: Real) -> usize {
    let g = field.grid;
    let (w, h) = (g.width, g.height);
    if w == 0 || h == 0 || !(max_error.is_finite() && max_error > 0.0) {
        return 4;
    }
    let z = |i: usize, j: usize| {
        let k = i * w + j;
        if field.mask[k] { field.height[k] } else { 0.0 }
    };
    let per_cell = ALLOWANCE / (8.0 * max_error);
    let sum: Real = (0..h)
        .into_par_iter()
        .map(|i| {
            let mut row = 0.0;
            for j in 0..w {
                let c = z(i, j);
                let mut d: Real = 0.0;
                if j > 0 && j + 1 < w {
                    d = d.max((z(i, j - 1) - 2.0 * c + z(i, j + 1)).abs());
                }
                if i > 0 && i + 1 < h {
                    d = d.max((z(i - 1, j) - 2.0 * c + z(i + 1, j)).abs());
                }
                row += (d * per_cell).min(1.0);
            }
            row
        })
        .sum();
    (sum.ceil() as usize).max(4)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::heightfield::Grid;
    use crate::solid::triangulate;

    fn field(w: usize, h: usize, mut f: impl FnMut(usize, usize) -> Real) -> HeightField {
        let grid = Grid { width: w, height: h, cell_size: 1.0, origin_x: 0.0, origin_y: 0.0 };
        let mut field = HeightField::empty(grid);
        for k in 0..w * h {
            field.mask[k] = true;
            field.height[k] = f(k / w, k % w);
        }
        field
    }

    #[test]
    fn the_estimate_follows_the_vertices_of_the_tin() {
        // A plane needs its corners only; noise far above the error a vertex per cell; smooth hills between.
        let plane = field(64, 48, |i, j| 0.3 * i as Real - 0.1 * j as Real);
        assert_eq!(estimate_top_vertices(&plane, 1e-3), 4);
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let noise = field(64, 48, |_, _| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as Real / (1u64 << 53) as Real
        });
        assert!(estimate_top_vertices(&noise, 1e-3) > 64 * 48 * 9 / 10);
        let hills = field(200, 150, |i, j| (i as Real * 0.05).sin() * (j as Real * 0.07).cos());
        for e in [1e-2, 1e-3] {
            let estimate = estimate_top_vertices(&hills, e) as f64;
            let tin = triangulate(200, 150, &hills.height, e, 1 << 20).unwrap();
            let ratio = estimate / tin.vertices.len() as f64;
            assert!(
                (0.5..=3.0).contains(&ratio),
                "error {e}: estimate {estimate}, tin {}",
                tin.vertices.len()
            );
        }
    }
}

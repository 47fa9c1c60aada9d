//! Blocks of a grid: a coarser grid whose cells are `scale` fine cells wide, for any real `scale ≥ 1`, the
//! area-weighted means of fine values over it, and the way back (bilinear, or a C² cubic B-spline). With a
//! real scale a face spans the same number of blocks on any grid, so what is solved and measured on the
//! blocks does not move with the rounding of a whole number of cells per block.

use rayon::prelude::*;

use crate::math::Real;

/// A fine cell's overlap with the block it starts in and the next one: `share` of the cell lies in `block`,
/// the rest in `next` (the same block when the cell lies wholly in one).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Overlap {
    block: usize,
    next: usize,
    share: Real,
}

impl Overlap {
    /// The share of the cell in block `b`.
    fn in_block(&self, b: usize) -> Real {
        if b == self.block {
            self.share
        } else if b == self.next {
            1.0 - self.share
        } else {
            0.0
        }
    }
}

/// `cells` fine cells along one axis in blocks `scale` cells wide: the block count and every cell's overlap.
/// A whole `scale` puts every cell wholly in one block (shares exactly 1).
fn overlaps(cells: usize, scale: Real) -> (usize, Vec<Overlap>) {
    let blocks = ((cells as Real / scale).ceil() as usize).max(1);
    let v = (0..cells)
        .map(|i| {
            let (a, b) = (i as Real / scale, (i + 1) as Real / scale);
            let block = (a.floor() as usize).min(blocks - 1);
            let edge = (block + 1) as Real;
            let share = if b <= edge { 1.0 } else { ((edge - a) / (b - a)).clamp(0.0, 1.0) };
            Overlap { block, next: (block + 1).min(blocks - 1), share }
        })
        .collect();
    (blocks, v)
}

/// A `width × height` grid in blocks `scale ≥ 1` cells wide, `cw × ch` of them, row-major like the grid.
#[derive(Clone, Debug)]
pub(crate) struct Blocks {
    /// Fine cells per block side.
    pub scale: Real,
    /// The fine grid's size.
    pub width: usize,
    /// The fine grid's size.
    pub height: usize,
    /// Blocks along a row.
    pub cw: usize,
    /// Blocks along a column.
    pub ch: usize,
    columns: Vec<Overlap>,
    rows: Vec<Overlap>,
}

impl Blocks {
    /// Blocks `scale` cells wide (at least 1) over a `width × height` grid.
    pub fn new(width: usize, height: usize, scale: Real) -> Blocks {
        let scale = if scale.is_finite() { scale.max(1.0) } else { 1.0 };
        let (cw, columns) = overlaps(width, scale);
        let (ch, rows) = overlaps(height, scale);
        Blocks { scale, width, height, cw, ch, columns, rows }
    }

    /// The fine rows that reach block row `bi`.
    fn rows_of(&self, bi: usize) -> std::ops::Range<usize> {
        let first = ((bi as Real * self.scale).floor() as usize).saturating_sub(1).min(self.height);
        let last = ((((bi + 1) as Real) * self.scale).ceil() as usize + 1).min(self.height);
        first..last.max(first)
    }

    /// Per block, the area (in fine cells) of the cells where `mask` holds and the area-weighted sums of the
    /// `K` fields over them; block rows in parallel, each summed in the cells' order.
    fn sums<const K: usize>(&self, mask: &[bool], fields: [&[Real]; K]) -> (Vec<[Real; K]>, Vec<Real>) {
        let (cw, width) = (self.cw, self.width);
        let mut sums = vec![[0.0; K]; cw * self.ch];
        let mut area = vec![0.0; cw * self.ch];
        sums.par_chunks_mut(cw).zip(area.par_chunks_mut(cw)).enumerate().for_each(|(bi, (sums, area))| {
            for i in self.rows_of(bi) {
                let wy = self.rows[i].in_block(bi);
                if wy == 0.0 {
                    continue;
                }
                for (j, o) in self.columns.iter().enumerate() {
                    let c = i * width + j;
                    if !mask[c] {
                        continue;
                    }
                    for (b, w) in [(o.block, o.share), (o.next, 1.0 - o.share)] {
                        if w == 0.0 {
                            continue;
                        }
                        let w = w * wy;
                        area[b] += w;
                        for (s, f) in sums[b].iter_mut().zip(&fields) {
                            *s += w * f[c];
                        }
                    }
                }
            }
        });
        (sums, area)
    }

    /// The area-weighted means of the `K` fields over the `mask` cells of every block (0 where none), and the
    /// share of each block's area (`scale²`) that the mask covers.
    pub fn means<const K: usize>(&self, mask: &[bool], fields: [&[Real]; K]) -> (Vec<[Real; K]>, Vec<Real>) {
        let (mut sums, area) = self.sums(mask, fields);
        let full = self.scale * self.scale;
        let covered = sums
            .iter_mut()
            .zip(&area)
            .map(|(s, &a)| {
                if a > 0.0 {
                    s.iter_mut().for_each(|v| *v /= a);
                }
                a / full
            })
            .collect();
        (sums, covered)
    }

    /// Each fine cell's position along an axis in block coordinates (block centres at whole numbers).
    fn position(&self, i: usize) -> Real {
        (i as Real + 0.5) / self.scale - 0.5
    }

    /// Adds the bilinear interpolation of the block values `d` (clamped at the edges) to `out` on the
    /// `mask` cells.
    pub fn bilinear_add(&self, d: &[Real], mask: &[bool], out: &mut [Real]) {
        let taps = |n: usize, coarse: usize| -> Vec<(usize, usize, Real)> {
            (0..n)
                .map(|i| {
                    let x = self.position(i).clamp(0.0, (coarse - 1) as Real);
                    let x0 = x.floor() as usize;
                    (x0, (x0 + 1).min(coarse - 1), x - x0 as Real)
                })
                .collect()
        };
        let (cw, width) = (self.cw, self.width);
        let (columns, rows) = (taps(self.width, cw), taps(self.height, self.ch));
        out.par_chunks_mut(width).enumerate().for_each(|(i, row)| {
            let (y0, y1, fy) = rows[i];
            let (d0, d1) = (&d[y0 * cw..(y0 + 1) * cw], &d[y1 * cw..(y1 + 1) * cw]);
            for (j, (v, &(x0, x1, fx))) in row.iter_mut().zip(&columns).enumerate() {
                if mask[i * width + j] {
                    *v += (1.0 - fy) * ((1.0 - fx) * d0[x0] + fx * d0[x1])
                        + fy * ((1.0 - fx) * d1[x0] + fx * d1[x1]);
                }
            }
        });
    }

    /// Adds the cubic B-spline of the block values `d` (nodes at the blocks' centres, indices clamped at the
    /// edges) to `out` on the `mask` cells.
    pub fn bspline_add(&self, d: &[Real], mask: &[bool], out: &mut [Real]) {
        // Per fine row or column: the four nodes and their weights.
        let taps = |n: usize, coarse: usize| -> Vec<([usize; 4], [Real; 4])> {
            (0..n)
                .map(|i| {
                    let x = self.position(i);
                    let x0 = x.floor();
                    let w = bspline_weights(x - x0);
                    let node = |k: isize| (x0 as isize + k).clamp(0, coarse as isize - 1) as usize;
                    ([node(-1), node(0), node(1), node(2)], w)
                })
                .collect()
        };
        let (cw, width) = (self.cw, self.width);
        let (columns, rows) = (taps(self.width, cw), taps(self.height, self.ch));
        out.par_chunks_mut(width).enumerate().for_each(|(i, row)| {
            let (ry, wy) = rows[i];
            let mut line = vec![0.0; cw];
            for (r, w) in ry.iter().zip(wy) {
                for (l, v) in line.iter_mut().zip(&d[r * cw..(r + 1) * cw]) {
                    *l += w * v;
                }
            }
            for (j, (v, (cx, wx))) in row.iter_mut().zip(&columns).enumerate() {
                if mask[i * width + j] {
                    *v += cx.iter().zip(wx).map(|(&c, w)| w * line[c]).sum::<Real>();
                }
            }
        });
    }
}

/// The uniform cubic B-spline's weights at `t ∈ [0, 1)` for the nodes −1, 0, 1, 2.
fn bspline_weights(t: Real) -> [Real; 4] {
    let s = 1.0 - t;
    [
        s * s * s / 6.0,
        (3.0 * t * t * t - 6.0 * t * t + 4.0) / 6.0,
        (-3.0 * t * t * t + 3.0 * t * t + 3.0 * t + 1.0) / 6.0,
        t * t * t / 6.0,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_cell_is_shared_out_whole() {
        for scale in [1.0, 1.7, 2.0, 2.5, 3.0, 7.31] {
            let (blocks, o) = overlaps(53, scale);
            assert_eq!(blocks, (53.0 / scale).ceil() as usize, "scale {scale}");
            for (i, o) in o.iter().enumerate() {
                let total: Real = (0..blocks).map(|b| o.in_block(b)).sum();
                assert!((total - 1.0).abs() < 1e-12, "scale {scale}, cell {i}: {o:?}");
                assert!(o.next == o.block || o.next == o.block + 1);
            }
            // Every block but the last holds `scale` cells.
            for b in 0..blocks - 1 {
                let held: Real = o.iter().map(|o| o.in_block(b)).sum();
                assert!((held - scale).abs() < 1e-9, "scale {scale}, block {b} holds {held}");
            }
        }
        // A whole scale puts every cell in one block.
        assert!(overlaps(40, 4.0).1.iter().all(|o| o.share == 1.0));
    }

    #[test]
    fn means_are_exact_on_linear_fields_and_the_areas_add_up() {
        let (w, h) = (61, 47);
        let linear: Vec<Real> =
            (0..w * h).map(|c| 0.3 * (c % w) as Real - 0.7 * (c / w) as Real + 2.0).collect();
        let mask: Vec<bool> = (0..w * h).map(|c| (c * 7) % 11 != 0).collect();
        for scale in [1.0, 2.5, 3.0, 4.2] {
            let b = Blocks::new(w, h, scale);
            let (means, covered) = b.means(&vec![true; w * h], [&linear]);
            for bi in 0..b.ch - 1 {
                for bj in 0..b.cw - 1 {
                    // The mean over a whole block is the field at the block's centre, exactly for whole scales;
                    // cells cut by a block's edge count as constant over their share (within a tenth of a
                    // cell's change).
                    let (x, y) = ((bj as Real + 0.5) * scale - 0.5, (bi as Real + 0.5) * scale - 0.5);
                    let expected = 0.3 * x - 0.7 * y + 2.0;
                    let k = bi * b.cw + bj;
                    let tolerance = if scale.fract() == 0.0 { 1e-9 } else { 0.1 };
                    assert!((means[k][0] - expected).abs() < tolerance, "scale {scale}, block {k}");
                    assert!((covered[k] - 1.0).abs() < 1e-9);
                }
            }
            let (_, covered) = b.means::<0>(&mask, []);
            let area: Real = covered.iter().sum::<Real>() * scale * scale;
            let cells = mask.iter().filter(|&&m| m).count() as Real;
            assert!((area - cells).abs() < 1e-6, "scale {scale}: {area} of {cells}");
        }
    }

    #[test]
    fn the_spline_is_exact_on_linear_displacements() {
        // A cubic B-spline of nodes on a line is that line, away from the clamped edges.
        for scale in [4.0, 2.5] {
            let (cw, ch) = (12, 10);
            let (w, h) = ((scale * cw as Real) as usize, (scale * ch as Real) as usize);
            let b = Blocks::new(w, h, scale);
            assert_eq!((b.cw, b.ch), (cw, ch));
            let d: Vec<Real> =
                (0..cw * ch).map(|k| 0.5 * (k % cw) as Real - 0.25 * (k / cw) as Real).collect();
            let mut out = vec![1.0; w * h];
            b.bspline_add(&d, &vec![true; w * h], &mut out);
            let reach = (2.0 * scale).ceil() as usize;
            for i in reach..h - reach {
                for j in reach..w - reach {
                    let expected = 1.0 + 0.5 * b.position(j) - 0.25 * b.position(i);
                    assert!((out[i * w + j] - expected).abs() < 1e-12, "scale {scale}: ({i}, {j})");
                }
            }
        }
    }
}

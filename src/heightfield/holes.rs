//! Enclosed holes of a set of cells and their filling from the rim: the pinholes a mesh's cracks and
//! slits leave in its raster (filled by [`super::rasterize`]) and the cells a fitted face's render misses
//! inside the face (filled by the face prior).

use crate::math::Real;

/// A 4-connected set of cells that touches neither the grid's border nor a blocked cell, in breadth-first
/// order, with its outline's length in cell edges.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Hole {
    /// The hole's cells, row-major indices.
    pub cells: Vec<usize>,
    /// Edges between a hole cell and a cell not in the hole.
    pub perimeter: usize,
}

impl Hole {
    /// Its mean width, `2 · area / perimeter`, in cells: half the side of a square hole, the width of a
    /// long slit.
    pub fn mean_width(&self) -> Real {
        2.0 * self.cells.len() as Real / self.perimeter.max(1) as Real
    }
}

/// The enclosed holes among the cells where `candidate` holds: each 4-connected set of them that touches
/// no cell where `blocked` holds and not the grid's border.
pub(crate) fn enclosed_holes(
    width: usize,
    height: usize,
    candidate: impl Fn(usize) -> bool,
    blocked: impl Fn(usize) -> bool,
) -> Vec<Hole> {
    let n = width * height;
    let mut seen = vec![false; n];
    let mut holes = Vec::new();
    for start in 0..n {
        if seen[start] || !candidate(start) {
            continue;
        }
        seen[start] = true;
        let (mut cells, mut next, mut perimeter, mut enclosed) = (vec![start], 0, 0, true);
        while next < cells.len() {
            let c = cells[next];
            next += 1;
            let (i, j) = (c / width, c % width);
            if i == 0 || j == 0 || i + 1 == height || j + 1 == width {
                enclosed = false;
            }
            let neighbours = [
                (j > 0).then(|| c - 1),
                (j + 1 < width).then(|| c + 1),
                (i > 0).then(|| c - width),
                (i + 1 < height).then(|| c + width),
            ];
            for nb in neighbours.into_iter().flatten() {
                if blocked(nb) {
                    enclosed = false;
                }
                if !candidate(nb) {
                    perimeter += 1;
                } else if !seen[nb] {
                    seen[nb] = true;
                    cells.push(nb);
                }
            }
        }
        if enclosed {
            holes.push(Hole { cells, perimeter });
        }
    }
    holes
}

/// Fills `hole` from its rim inwards, a layer at a time: every hole cell with `known` 8-neighbours gets
/// `fill(cell, those neighbours)` and becomes known; the next layer sees it. Every cell of a hole that
/// touches a known cell is reached.
pub(crate) fn fill_from_rim(
    width: usize,
    height: usize,
    known: &mut [bool],
    hole: &[usize],
    mut fill: impl FnMut(usize, &[usize]),
) {
    let mut left: Vec<usize> = hole.to_vec();
    let mut neighbours = Vec::with_capacity(8);
    while !left.is_empty() {
        let mut layer = Vec::new();
        for &c in &left {
            let (i, j) = ((c / width) as isize, (c % width) as isize);
            neighbours.clear();
            for (di, dj) in [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)] {
                let (y, x) = (i + di, j + dj);
                if y >= 0 && x >= 0 && y < height as isize && x < width as isize {
                    let nb = y as usize * width + x as usize;
                    if known[nb] {
                        neighbours.push(nb);
                    }
                }
            }
            if !neighbours.is_empty() {
                fill(c, &neighbours);
                layer.push(c);
            }
        }
        if layer.is_empty() {
            break;
        }
        for &c in &layer {
            known[c] = true;
        }
        left.retain(|c| !known[*c]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holes_are_enclosed_and_measured() {
        // 10 × 8: a 2 × 2 hole, a 1 × 4 slit, a gap on the border and a hole next to a blocked cell.
        let (w, h) = (10, 8);
        let empty = [
            2 * w + 2,
            2 * w + 3,
            3 * w + 2,
            3 * w + 3,
            5 * w + 3,
            5 * w + 4,
            5 * w + 5,
            5 * w + 6,
            7 * w + 8,
            2 * w + 7,
        ];
        let blocked = [2 * w + 8];
        let holes = enclosed_holes(w, h, |c| empty.contains(&c), |c| blocked.contains(&c));
        assert_eq!(holes.len(), 2, "{holes:?}");
        assert_eq!((holes[0].cells.len(), holes[0].perimeter), (4, 8));
        assert_eq!(holes[0].mean_width(), 1.0);
        assert_eq!((holes[1].cells.len(), holes[1].perimeter), (4, 10));
        assert_eq!(holes[1].mean_width(), 0.8);
    }

    #[test]
    fn a_hole_is_filled_from_its_rim_inwards() {
        // A 3 × 3 hole in a 7 × 7 grid whose values are 1: every hole cell gets the mean of its known
        // neighbours, the centre last.
        let (w, h) = (7, 7);
        let hole: Vec<usize> = (2..5).flat_map(|i| (2..5).map(move |j| i * w + j)).collect();
        let mut known: Vec<bool> = (0..w * h).map(|c| !hole.contains(&c)).collect();
        let mut value: Vec<Real> = known.iter().map(|&k| if k { 1.0 } else { 0.0 }).collect();
        let mut order = Vec::new();
        fill_from_rim(w, h, &mut known, &hole, |c, from| {
            value[c] = from.iter().map(|&n| value[n]).sum::<Real>() / from.len() as Real;
            order.push(c);
        });
        assert!(known.iter().all(|&k| k));
        assert!(value.iter().all(|&v| (v - 1.0).abs() < 1e-12));
        assert_eq!(order.last(), Some(&(3 * w + 3)));
    }
}

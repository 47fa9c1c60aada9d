//! Connected regions of a mask (the raised regions of a flat print, the parts of a relief): 4-connected,
//! holes filled, with their traced outlines.

use crate::heightfield::HeightField;
use crate::math::Real;
use crate::solid::{plate_region, simplify, trace};

/// One connected region of moving cells (4-connected, holes filled), in the relief's world units.
#[derive(Clone, Debug, PartialEq)]
pub struct RegionCells {
    /// The region's cells (holes filled), row-major over the whole grid.
    pub cells: Vec<bool>,
    /// Number of cells in `cells`.
    pub count: usize,
    /// Bounding box in cells: first row, last row, first column, last column (inclusive).
    pub bounds: [usize; 4],
    /// The outline through cell corners, in cell coordinates (x = column, y = row, centres at integers),
    /// counter-clockwise with y up, simplified by at most a third of a cell.
    pub outline: Vec<[f64; 2]>,
    /// Lowest and highest height inside the region.
    pub height_range: [Real; 2],
}

/// The 4-connected components of `moving`, largest first (ties by position, so the order is fixed), each
/// with its holes filled and its outline traced.
pub fn find_regions(field: &HeightField, moving: &[bool]) -> Vec<RegionCells> {
    let g = &field.grid;
    let (w, h) = (g.width, g.height);
    let mut label = vec![u32::MAX; w * h];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for start in 0..w * h {
        if !moving[start] || label[start] != u32::MAX {
            continue;
        }
        let id = out.len() as u32;
        let mut members = Vec::new();
        label[start] = id;
        stack.push(start);
        while let Some(c) = stack.pop() {
            members.push(c);
            let (i, j) = (c / w, c % w);
            let mut visit = |n: usize| {
                if moving[n] && label[n] == u32::MAX {
                    label[n] = id;
                    stack.push(n);
                }
            };
            if j > 0 {
                visit(c - 1);
            }
            if j + 1 < w {
                visit(c + 1);
            }
            if i > 0 {
                visit(c - w);
            }
            if i + 1 < h {
                visit(c + w);
            }
        }
        let mut own = vec![false; w * h];
        for &c in &members {
            own[c] = true;
        }
        // Fill holes and remove diagonal-only contacts: the region is cut out as one piece.
        let cells = plate_region(&own, w, h, 0).unwrap_or(own);
        let mut bounds = [usize::MAX, 0, usize::MAX, 0];
        let mut count = 0;
        let mut range = [Real::INFINITY, Real::NEG_INFINITY];
        for (c, _) in cells.iter().enumerate().filter(|(_, m)| **m) {
            let (i, j) = (c / w, c % w);
            bounds = [bounds[0].min(i), bounds[1].max(i), bounds[2].min(j), bounds[3].max(j)];
            count += 1;
            range = [range[0].min(field.height[c]), range[1].max(field.height[c])];
        }
        let outline = simplify(&trace(&cells, w, h), 1.0 / 3.0);
        out.push(RegionCells { cells, count, bounds, outline, height_range: range });
    }
    out.sort_by(|a, b| b.count.cmp(&a.count).then(a.bounds.cmp(&b.bounds)));
    out
}

/// A label for the k-th region: A, B, …, Z, AA, AB, …
pub fn region_label(k: usize) -> String {
    let mut k = k;
    let mut s = Vec::new();
    loop {
        s.push(b'A' + (k % 26) as u8);
        if k < 26 {
            break;
        }
        k = k / 26 - 1;
    }
    s.reverse();
    String::from_utf8(s).unwrap_or_default()
}

/// Area of a polygon (shoelace), positive when counter-clockwise with y up.
pub fn polygon_area(poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    0.5 * (0..n).map(|k| poly[k][0] * poly[(k + 1) % n][1] - poly[(k + 1) % n][0] * poly[k][1]).sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::heightfield::Grid;

    #[test]
    fn labels_run_like_spreadsheet_columns() {
        let l: Vec<String> = [0, 1, 25, 26, 27, 51, 52, 701, 702].iter().map(|&k| region_label(k)).collect();
        assert_eq!(l, ["A", "B", "Z", "AA", "AB", "AZ", "BA", "ZZ", "AAA"]);
    }

    #[test]
    fn two_blobs_and_a_ring_are_three_regions_with_holes_filled() {
        let grid = Grid { width: 30, height: 20, cell_size: 1.0, origin_x: 0.0, origin_y: 0.0 };
        let mut f = HeightField::empty(grid);
        let mut moving = vec![false; 600];
        for i in 0..20 {
            for j in 0..30 {
                let k = i * 30 + j;
                f.mask[k] = true;
                let (di, dj) = (i as f64 - 10.0, j as f64 - 20.0);
                let r2 = di * di + dj * dj;
                // A ring around (10, 20) with a hole, a 3×3 square, and one cell.
                moving[k] = (9.0..=25.0).contains(&r2) || (i < 3 && j < 3) || (i == 15 && j == 5);
                f.height[k] = if moving[k] { -1.0 } else { 0.0 };
            }
        }
        let regions = find_regions(&f, &moving);
        assert_eq!(regions.len(), 3);
        assert_eq!(regions[1].count, 9);
        assert_eq!(regions[2].count, 1);
        // The ring's hole is filled: every cell within radius 5 belongs to it.
        let ring = &regions[0];
        let disc = (0..600).filter(|&k| {
            let (di, dj) = ((k / 30) as f64 - 10.0, (k % 30) as f64 - 20.0);
            di * di + dj * dj <= 25.0
        });
        assert!(disc.clone().all(|k| ring.cells[k]));
        assert_eq!(ring.count, disc.count());
        // The outline encloses the cells: its area matches to the simplification tolerance.
        let area = polygon_area(&ring.outline).abs();
        assert!((area - ring.count as f64).abs() < 0.1 * ring.count as f64, "{area} vs {}", ring.count);
        assert_eq!(polygon_area(&regions[1].outline).abs(), 9.0);
        assert_eq!(regions[0].height_range, [-1.0, 0.0]);
    }
}

//! The fitted face's small holes on the surface: cells of the surface that the face's render misses although
//! the face covers all around them (a cell centre in a fold at a lip's corner, a crack between triangles).
//! Left out of the footprint they would be seams, where the pull fades to nothing over two blocks and leaves
//! a dimple; filled, the pull goes over them like over the face around.

use crate::heightfield::holes::{enclosed_holes, fill_from_rim};
use crate::math::Real;

/// The largest hole filled, as a share of the footprint's cells: holes larger than this are where the face
/// space really has no surface (an open mouth, eyes left out), and stay seams.
pub(crate) const MAX_HOLE_SHARE: Real = 0.005;

/// Fills the footprint's small holes: every 4-connected set of `mask` cells off the `footprint` that touches
/// neither a cell off the mask nor the grid's border (so the footprint surrounds it) and holds at most
/// `max_cells` cells joins the footprint, its face heights the surface's plus the difference `face −
/// surface` carried in from the hole's rim (each cell, from the rim inwards, the mean of its known
/// 8-neighbours'). Returns the cells filled.
pub(crate) fn fill_small_holes(
    width: usize,
    height: usize,
    mask: &[bool],
    surface: &[Real],
    footprint: &mut [bool],
    face: &mut [Real],
    max_cells: usize,
) -> usize {
    let holes = enclosed_holes(width, height, |c| mask[c] && !footprint[c], |c| !mask[c]);
    let mut filled = 0;
    for hole in holes.iter().filter(|h| h.cells.len() <= max_cells) {
        fill_from_rim(width, height, footprint, &hole.cells, |c, from| {
            let e = from.iter().map(|&n| face[n] - surface[n]).sum::<Real>() / from.len() as Real;
            face[c] = surface[c] + e;
        });
        filled += hole.cells.len();
    }
    filled
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 12 × 10 grid, all surface; the footprint all but a border ring and the given holes.
    fn case(holes: &[usize]) -> (usize, usize, Vec<bool>, Vec<bool>) {
        let (w, h) = (12, 10);
        let mask = vec![true; w * h];
        let footprint: Vec<bool> = (0..w * h)
            .map(|c| {
                let (i, j) = (c / w, c % w);
                i > 0 && j > 0 && i + 1 < h && j + 1 < w && !holes.contains(&c)
            })
            .collect();
        (w, h, mask, footprint)
    }

    #[test]
    fn an_enclosed_hole_takes_the_difference_around_it() {
        let (w, h, mask, mut footprint) = case(&[4 * 12 + 5, 4 * 12 + 6, 5 * 12 + 5]);
        let surface: Vec<Real> = (0..w * h).map(|c| (c % 7) as Real).collect();
        // The difference face − surface is 2 on the footprint: the hole's cells get 2 too.
        let mut face: Vec<Real> =
            surface.iter().zip(&footprint).map(|(s, &f)| if f { s + 2.0 } else { *s }).collect();
        let filled = fill_small_holes(w, h, &mask, &surface, &mut footprint, &mut face, 10);
        assert_eq!(filled, 3);
        for c in [4 * 12 + 5, 4 * 12 + 6, 5 * 12 + 5] {
            assert!(footprint[c]);
            assert!((face[c] - surface[c] - 2.0).abs() < 1e-12, "cell {c}");
        }
    }

    #[test]
    fn open_large_and_off_mask_gaps_stay() {
        // The border ring is open (it touches the grid's border); a hole of 3 cells is over a limit of 2.
        let (w, h, mut mask, mut footprint) = case(&[4 * 12 + 5, 4 * 12 + 6, 4 * 12 + 7, 7 * 12 + 3]);
        // A hole next to a cell off the mask (a hole of the surface itself) stays too.
        mask[7 * 12 + 4] = false;
        footprint[7 * 12 + 4] = false;
        let surface = vec![0.0; w * h];
        let mut face = vec![1.0; w * h];
        let before = footprint.clone();
        assert_eq!(fill_small_holes(w, h, &mask, &surface, &mut footprint, &mut face, 2), 0);
        assert_eq!(footprint, before);
    }
}

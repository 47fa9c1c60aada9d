//! Choosing a few example poses that cover a clip's motion: farthest-point sampling (Gonzalez 1985, the
//! greedy 2-approximation of the k-center problem) in the space of vertex displacements from the rest pose.
//!
//! A pose is the vector of its vertices' displacements from the rest mesh; the distance of two poses is the
//! RMS over vertices of the difference of their positions. The rest pose is the origin and counts as
//! already chosen, so the first pick is the pose farthest from rest and every later pick the pose farthest
//! from the rest pose and all poses picked so far.

use crate::math::{Real, Vec3};
use rayon::prelude::*;

/// The poses chosen, in the order they were picked.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseChoice {
    /// Indices into the candidates, in the order picked.
    pub picked: Vec<usize>,
    /// For each pick, its RMS distance (mesh units) from the rest pose and the poses picked before it.
    pub distances: Vec<Real>,
    /// The largest RMS distance of any candidate from the rest pose and the picked poses once all are picked.
    pub coverage: Real,
}

/// Picks up to `count` candidates by farthest-point sampling (see the module docs).
///
/// Every candidate has `rest.len()` positions. Fewer than `count` are picked when the others coincide with
/// the rest pose or a picked pose (within `1e-9` of the rest mesh's size): a clip with two distinct poses
/// gives two. Ties go to the earlier candidate, so the result does not depend on anything but the input.
pub fn choose_poses(rest: &[Vec3], candidates: &[Vec<Vec3>], count: usize) -> PoseChoice {
    let n = rest.len().max(1) as Real;
    let rms = |a: &[Vec3], b: &[Vec3]| {
        (a.iter().zip(b).map(|(p, q)| (p - q).norm_squared()).sum::<Real>() / n).sqrt()
    };
    let size = rest.iter().map(|p| p.norm()).fold(0.0, Real::max).max(Real::MIN_POSITIVE);
    let mut nearest: Vec<Real> = candidates.par_iter().map(|c| rms(c, rest)).collect();
    let mut choice = PoseChoice { picked: Vec::new(), distances: Vec::new(), coverage: 0.0 };
    while choice.picked.len() < count {
        let Some((best, &d)) = nearest.iter().enumerate().reduce(|a, b| if b.1 > a.1 { b } else { a }) else {
            break;
        };
        if d <= 1e-9 * size {
            break;
        }
        choice.picked.push(best);
        choice.distances.push(d);
        let picked = &candidates[best];
        nearest.par_iter_mut().zip(candidates).for_each(|(m, c)| *m = m.min(rms(c, picked)));
    }
    choice.coverage = nearest.iter().copied().fold(0.0, Real::max);
    choice
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One vertex moving along x: candidates at x = 0 … 10; picks are the far end, then the middle.
    fn line() -> (Vec<Vec3>, Vec<Vec<Vec3>>) {
        let rest = vec![Vec3::zeros()];
        let candidates = (0..=10).map(|i| vec![Vec3::new(i as Real, 0.0, 0.0)]).collect();
        (rest, candidates)
    }

    #[test]
    fn farthest_first_then_the_gaps() {
        let (rest, candidates) = line();
        let c = choose_poses(&rest, &candidates, 3);
        assert_eq!(c.picked, vec![10, 5, 2]);
        assert_eq!(c.distances, vec![10.0, 5.0, 2.0]);
        assert_eq!(c.coverage, 2.0);
    }

    #[test]
    fn repeated_poses_are_not_picked_twice() {
        let rest = vec![Vec3::zeros()];
        let candidates = vec![vec![Vec3::zeros()], vec![Vec3::x()], vec![Vec3::x()]];
        assert_eq!(choose_poses(&rest, &candidates, 3).picked, vec![1]);
    }
}

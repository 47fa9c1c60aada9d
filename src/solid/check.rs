//! Topology and geometry checks of a triangle solid: what a slicer needs to accept it.

use crate::math::{Real, Vec3};

/// What [`check_solid`] found. A solid is valid when every flag holds.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SolidChecks {
    /// Vertices used by a triangle.
    pub vertex_count: usize,
    /// Undirected edges.
    pub edge_count: usize,
    /// Triangles.
    pub triangle_count: usize,
    /// Every edge is shared by exactly two triangles that run it in opposite directions.
    pub closed_and_oriented: bool,
    /// Edges used by one triangle only (holes).
    pub open_edges: usize,
    /// Edges used by more than two triangles, or twice in the same direction.
    pub bad_edges: usize,
    /// Triangles with (near) zero area.
    pub degenerate_triangles: usize,
    /// Connected pieces (1 for one shell).
    pub shell_count: usize,
    /// `V − E + F` (2 for a sphere-like solid).
    pub euler_characteristic: i64,
    /// Signed volume (positive when the triangles face outwards).
    pub volume: Real,
}

impl SolidChecks {
    /// True when the solid is closed, oriented, 2-manifold, one shell of genus 0, without degenerate
    /// triangles and with a positive volume.
    pub fn is_valid(&self) -> bool {
        self.closed_and_oriented
            && self.degenerate_triangles == 0
            && self.shell_count == 1
            && self.euler_characteristic == 2
            && self.volume > 0.0
    }
}

fn find(parent: &mut [usize], mut x: usize) -> usize {
    while parent[x] != x {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    x
}

/// Counts `(open, bad, undirected)` edges: every directed edge gets a key that sorts the two directions of
/// an edge next to each other; a closed, oriented 2-manifold has each edge once in each direction.
fn count_edges<K: Ord + Copy + Send>(
    triangles: &[[u32; 3]],
    key: impl Fn(u32, u32) -> K + Sync,
    edge: impl Fn(K) -> K,
    reversed: impl Fn(K) -> bool,
) -> (usize, usize, usize) {
    use rayon::prelude::*;
    let mut keys: Vec<K> =
        triangles.par_iter().flat_map_iter(|t| (0..3).map(|k| key(t[k], t[(k + 1) % 3]))).collect();
    keys.par_sort_unstable();
    let (mut open, mut bad, mut edges) = (0, 0, 0);
    for group in keys.chunk_by(|&a, &b| edge(a) == edge(b)) {
        edges += 1;
        let backward = group.iter().filter(|&&k| reversed(k)).count();
        match (group.len() - backward, backward) {
            (1, 1) => {}
            (1, 0) | (0, 1) => open += 1,
            _ => bad += 1,
        }
    }
    (open, bad, edges)
}

/// Checks a triangle soup over shared vertices. `area_epsilon` is the smallest area (in squared units) that
/// does not count as degenerate.
pub fn check_solid(positions: &[Vec3], triangles: &[[u32; 3]], area_epsilon: Real) -> SolidChecks {
    let (open, bad, edges) = if positions.len() <= 1 << 31 {
        // (smaller vertex, larger vertex, whether the edge runs from the larger): 31 + 32 + 1 bits.
        let key = |a: u32, b: u32| ((a.min(b) as u64) << 33) | ((a.max(b) as u64) << 1) | (a > b) as u64;
        count_edges(triangles, key, |k| k >> 1, |k| k & 1 == 1)
    } else {
        let key = |a: u32, b: u32| ((a.min(b) as u128) << 33) | ((a.max(b) as u128) << 1) | (a > b) as u128;
        count_edges(triangles, key, |k| k >> 1, |k| k & 1 == 1)
    };
    let degenerate = triangles
        .iter()
        .filter(|t| {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            0.5 * (b - a).cross(&(c - a)).norm() <= area_epsilon
        })
        .count();
    // Shells: triangles joined through shared vertices.
    let mut parent: Vec<usize> = (0..positions.len()).collect();
    let mut used = vec![false; positions.len()];
    for t in triangles {
        for &v in t {
            used[v as usize] = true;
        }
        let r0 = find(&mut parent, t[0] as usize);
        for &v in &t[1..] {
            let r = find(&mut parent, v as usize);
            parent[r] = r0;
        }
    }
    let vertex_count = used.iter().filter(|&&u| u).count();
    let shell_count = (0..positions.len()).filter(|&v| used[v] && find(&mut parent, v) == v).count();
    let volume = triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum();
    SolidChecks {
        vertex_count,
        edge_count: edges,
        triangle_count: triangles.len(),
        closed_and_oriented: open == 0 && bad == 0,
        open_edges: open,
        bad_edges: bad,
        degenerate_triangles: degenerate,
        shell_count,
        euler_characteristic: vertex_count as i64 - edges as i64 + triangles.len() as i64,
        volume,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tetrahedron_is_valid_and_flipped_one_is_not() {
        let p = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.0, 0.0, 1.0),
        ];
        let t = vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]];
        let c = check_solid(&p, &t, 1e-12);
        assert!(c.is_valid(), "{c:?}");
        assert!((c.volume - 1.0 / 6.0).abs() < 1e-12);
        let mut flipped = t.clone();
        flipped[0] = [0, 1, 2];
        assert!(!check_solid(&p, &flipped, 1e-12).closed_and_oriented);
        assert_eq!(check_solid(&p, &t[..3], 1e-12).open_edges, 3);
    }
}

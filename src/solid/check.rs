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

/// Checks a triangle soup over shared vertices. `area_epsilon` is the smallest area (in squared units) that
/// does not count as degenerate.
pub fn check_solid(positions: &[Vec3], triangles: &[[u32; 3]], area_epsilon: Real) -> SolidChecks {
    // Directed edges as sorted keys: each must appear once, with its reverse once.
    let mut directed: Vec<u64> = triangles
        .iter()
        .flat_map(|t| (0..3).map(move |k| ((t[k] as u64) << 32) | t[(k + 1) % 3] as u64))
        .collect();
    directed.sort_unstable();
    let (mut open, mut bad, mut edges) = (0, 0, 0);
    let mut k = 0;
    while k < directed.len() {
        let key = directed[k];
        let mut n = 1;
        while k + n < directed.len() && directed[k + n] == key {
            n += 1;
        }
        let (a, b) = ((key >> 32) as u32, key as u32);
        let reverse = ((b as u64) << 32) | a as u64;
        let back = directed.partition_point(|&e| e < reverse);
        let back_count = directed[back..].iter().take_while(|&&e| e == reverse).count();
        if a < b || back_count == 0 {
            edges += 1;
        }
        if n != 1 {
            bad += 1;
        } else if back_count == 0 {
            open += 1;
        } else if back_count != 1 {
            bad += 1;
        }
        k += n;
    }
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

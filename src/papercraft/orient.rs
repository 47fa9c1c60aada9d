//! Consistent orientation: faces re-oriented to agree with their neighbours, and each closed part turned so
//! that its faces point outwards (the printed side of a net is the outside of the model).

use crate::math::Real;
use std::collections::HashMap;

/// Flips faces (swapping their last two corners) so that every edge shared by two faces is run in opposite
/// directions by them wherever the surface allows it; a closed part ends with a positive volume, an open one
/// with the orientation most of its faces had. Edges of more than two faces do not propagate. Returns which
/// faces were flipped.
pub fn orient_consistently(positions: &[[Real; 3]], triangles: &mut [[u32; 3]]) -> Vec<bool> {
    let mut edges: HashMap<(u32, u32), Vec<(usize, bool)>> = HashMap::new();
    for (f, t) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            edges.entry((a.min(b), a.max(b))).or_default().push((f, a < b));
        }
    }
    let mut flip = vec![false; triangles.len()];
    let mut seen = vec![false; triangles.len()];
    for seed in 0..triangles.len() {
        if seen[seed] {
            continue;
        }
        let (part, closed) = grow_part(seed, triangles, &edges, &mut flip, &mut seen);
        let flipped = part.iter().filter(|&&f| flip[f]).count();
        let turn = if closed {
            signed_volume(positions, triangles, &part, &flip) < 0.0
        } else {
            2 * flipped > part.len()
        };
        if turn {
            for &f in &part {
                flip[f] = !flip[f];
            }
        }
    }
    for (t, &f) in triangles.iter_mut().zip(&flip) {
        if f {
            t.swap(1, 2);
        }
    }
    flip
}

/// The faces reachable from `seed` across two-face edges, each given the flip that agrees with the face it
/// was reached from; and whether the part is closed (every edge of it shared by exactly two faces).
fn grow_part(
    seed: usize,
    triangles: &[[u32; 3]],
    edges: &HashMap<(u32, u32), Vec<(usize, bool)>>,
    flip: &mut [bool],
    seen: &mut [bool],
) -> (Vec<usize>, bool) {
    let mut part = vec![seed];
    let mut closed = true;
    seen[seed] = true;
    let mut next = 0;
    while next < part.len() {
        let f = part[next];
        next += 1;
        let t = triangles[f];
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let sharing = &edges[&(a.min(b), a.max(b))];
            if sharing.len() != 2 {
                closed = false;
                continue;
            }
            let forward = (a < b) != flip[f];
            let &(g, g_forward) = sharing.iter().find(|(g, _)| *g != f).unwrap_or(&sharing[0]);
            if g != f && !seen[g] {
                // Agreeing faces run a shared edge in opposite directions.
                flip[g] = g_forward == forward;
                seen[g] = true;
                part.push(g);
            }
        }
    }
    (part, closed)
}

fn signed_volume(positions: &[[Real; 3]], triangles: &[[u32; 3]], part: &[usize], flip: &[bool]) -> Real {
    part.iter()
        .map(|&f| {
            let [a, b, c] = triangles[f].map(|i| positions[i as usize]);
            let cross = [b[1] * c[2] - b[2] * c[1], b[2] * c[0] - b[0] * c[2], b[0] * c[1] - b[1] * c[0]];
            let v = a[0] * cross[0] + a[1] * cross[1] + a[2] * cross[2];
            if flip[f] { -v } else { v }
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> (Vec<[Real; 3]>, Vec<[u32; 3]>) {
        let p = (0..8).map(|i| [(i & 1) as Real, ((i >> 1) & 1) as Real, ((i >> 2) & 1) as Real]).collect();
        let t = vec![
            [0, 2, 1],
            [1, 2, 3],
            [4, 5, 6],
            [5, 7, 6],
            [0, 1, 4],
            [1, 5, 4],
            [2, 6, 3],
            [3, 6, 7],
            [0, 4, 2],
            [2, 4, 6],
            [1, 3, 5],
            [3, 7, 5],
        ];
        (p, t)
    }

    #[test]
    fn a_flipped_face_and_an_inside_out_cube_are_turned_outwards() {
        let (p, good) = cube();
        let mut t = good.clone();
        assert!(orient_consistently(&p, &mut t).iter().all(|f| !f));
        assert_eq!(t, good);
        t[5].swap(0, 1);
        let flips = orient_consistently(&p, &mut t);
        assert_eq!(flips.iter().filter(|&&f| f).count(), 1);
        assert!(signed_volume(&p, &t, &(0..12).collect::<Vec<_>>(), &[false; 12]) > 0.0);
        let mut inside_out: Vec<[u32; 3]> = good.iter().map(|t| [t[0], t[2], t[1]]).collect();
        assert_eq!(orient_consistently(&p, &mut inside_out).iter().filter(|&&f| f).count(), 12);
        assert!(signed_volume(&p, &inside_out, &(0..12).collect::<Vec<_>>(), &[false; 12]) > 0.0);
    }

    #[test]
    fn an_open_sheet_keeps_the_orientation_most_faces_had() {
        let p = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [2.0, 0.0, 0.0]];
        let mut t = vec![[0, 1, 2], [0, 3, 2], [1, 4, 2]];
        let flips = orient_consistently(&p, &mut t);
        assert_eq!(flips, [false, true, false]);
        assert_eq!(t[1], [0, 2, 3]);
    }
}

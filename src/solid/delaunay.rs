//! A lean incremental Delaunay triangulation of grid points in a rectangle, for the top's refinement.
//!
//! The greedy refinement always knows which triangle holds the point it inserts (the one whose worst
//! sample it is), so it needs no point location, and its points are grid samples: integer coordinates,
//! for which the orientation and in-circle tests are exact in integer arithmetic (`i64` and `i128`), with no
//! floating-point filter or expansion arithmetic. The triangles are flat arrays of corners and neighbours
//! (as in fogleman/hmm), split in three (a point inside) or in four (a point on an edge, two on the hull),
//! then made Delaunay again by Lawson's flips of the edges opposite the new point. Every triangle an
//! insertion changes ends with the new point as a corner, so the changed triangles are the new point's star,
//! which the insertion hands back for rescanning.

use super::tin::Sample;
use crate::error::{Error, ErrorKind, Result};

/// No triangle (across a hull edge).
const NONE: u32 = u32::MAX;

/// A Delaunay triangulation of grid points: corners counter-clockwise in `(column, row)`, with
/// `tris[t].n[k]` the triangle across the edge opposite corner `k` (from corner `k + 1` to `k + 2`).
pub(super) struct Lean {
    pub(super) points: Vec<Sample>,
    /// Integer `(column, row)` of each point.
    grid: Vec<[i64; 2]>,
    /// Each triangle's corners and neighbours side by side (24 bytes), so that one cache miss brings both.
    tris: Vec<Tri>,
    /// Triangles changed by the last insertion (the new point's star), with repeats.
    changed: Vec<u32>,
    /// Edges still to check after an insertion: triangles whose corner 0 is the new point.
    stack: Vec<u32>,
}

/// Twice the signed area of `(a, b, c)`: positive when counter-clockwise.
#[inline(always)]
fn orient(a: [i64; 2], b: [i64; 2], c: [i64; 2]) -> i64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Positive when `d` is strictly inside the circle through the counter-clockwise `a, b, c`.
#[inline(always)]
fn in_circle(a: [i64; 2], b: [i64; 2], c: [i64; 2], d: [i64; 2]) -> bool {
    let l = |p: [i64; 2]| {
        let (x, y) = (i128::from(p[0] - d[0]), i128::from(p[1] - d[1]));
        (x, y, x * x + y * y)
    };
    let (ax, ay, al) = l(a);
    let (bx, by, bl) = l(b);
    let (cx, cy, cl) = l(c);
    al * (bx * cy - by * cx) - bl * (ax * cy - ay * cx) + cl * (ax * by - ay * bx) > 0
}

/// A triangle: its corners counter-clockwise, and the triangle across the edge opposite each.
#[derive(Clone, Copy, Debug)]
struct Tri {
    v: [u32; 3],
    n: [u32; 3],
}

/// Where a point is against a triangle.
enum Place {
    Inside,
    /// On the edge opposite corner `k`.
    OnEdge(usize),
    /// On a corner, or outside.
    Not,
}

impl Lean {
    /// The two triangles of the rectangle `x0..=x1 × y0..=y1` (its corners' samples given, counter-clockwise
    /// from `(x0, y0)`).
    pub(super) fn rectangle(corners: [Sample; 4]) -> Result<Lean> {
        let grid: Vec<[i64; 2]> = corners.iter().map(|s| [s.p.x as i64, s.p.y as i64]).collect();
        if orient(grid[0], grid[1], grid[2]) <= 0 || orient(grid[0], grid[2], grid[3]) <= 0 {
            return Err(Error::new(
                ErrorKind::Internal,
                "a tile's corners are not a counter-clockwise rectangle",
            ));
        }
        Ok(Lean {
            points: corners.to_vec(),
            grid,
            tris: vec![Tri { v: [0, 1, 2], n: [NONE, 1, NONE] }, Tri { v: [0, 2, 3], n: [NONE, NONE, 0] }],
            changed: Vec::new(),
            stack: Vec::new(),
        })
    }

    /// The triangles changed by the last insertion, each once, in ascending order.
    pub(super) fn star(&mut self) -> &[u32] {
        self.changed.sort_unstable();
        self.changed.dedup();
        &self.changed
    }

    /// The star of the last insertion (see [`Lean::star`]) with each triangle's corner samples, into `out`.
    pub(super) fn star_into(&mut self, out: &mut Vec<(usize, [Sample; 3])>) {
        self.star();
        let (tris, points) = (&self.tris, &self.points);
        out.extend(
            self.changed.iter().map(|&f| (f as usize, tris[f as usize].v.map(|v| points[v as usize]))),
        );
    }

    fn place(&self, t: usize, p: [i64; 2]) -> Place {
        let [a, b, c] = self.tris[t].v.map(|v| self.grid[v as usize]);
        let o = [orient(b, c, p), orient(c, a, p), orient(a, b, p)];
        match (o.iter().filter(|&&x| x < 0).count(), o.iter().filter(|&&x| x == 0).count()) {
            (0, 0) => Place::Inside,
            (0, 1) => Place::OnEdge(o.iter().position(|&x| x == 0).expect("one zero")),
            _ => Place::Not,
        }
    }

    /// The triangle holding `p` (inside or on an edge), by walking from triangle 0; `None` outside.
    fn locate(&self, p: [i64; 2]) -> Option<usize> {
        let mut t = 0usize;
        for _ in 0..self.tris.len() + 8 {
            let [a, b, c] = self.tris[t].v.map(|v| self.grid[v as usize]);
            let o = [orient(b, c, p), orient(c, a, p), orient(a, b, p)];
            match (0..3).find(|&k| o[k] < 0) {
                None => return Some(t),
                Some(k) => {
                    let n = self.tris[t].n[k];
                    if n == NONE {
                        return None;
                    }
                    t = n as usize;
                }
            }
        }
        // A walk that does not end (it cannot on a Delaunay triangulation): look at every triangle.
        (0..self.tris.len()).find(|&t| !matches!(self.place(t, p), Place::Not))
    }

    /// Inserts `s` anywhere in the rectangle. Returns `false` if it is already a point (or outside).
    pub(super) fn insert(&mut self, s: Sample) -> Result<bool> {
        let p = [s.p.x as i64, s.p.y as i64];
        match self.locate(p) {
            Some(t) => self.insert_in(t, s),
            None => Ok(false),
        }
    }

    /// Inserts `s` into triangle `t`, which holds it (inside or on an edge). Returns `false`, changing
    /// nothing, if `s` is one of its corners.
    pub(super) fn insert_in(&mut self, t: usize, s: Sample) -> Result<bool> {
        let p = [s.p.x as i64, s.p.y as i64];
        if p[0] as f64 != s.p.x || p[1] as f64 != s.p.y {
            return Err(Error::new(ErrorKind::Internal, "a point off the grid"));
        }
        let place = match self.place(t, p) {
            Place::Not => match self.locate(p) {
                Some(u) if u != t => return self.insert_in(u, s),
                _ => return Ok(false),
            },
            place => place,
        };
        let v = self.points.len() as u32;
        self.points.push(s);
        self.grid.push(p);
        self.changed.clear();
        match place {
            Place::Inside => self.split_triangle(t, v),
            Place::OnEdge(k) => self.split_edge(t, k, v),
            Place::Not => unreachable!("handled above"),
        }
        self.legalise();
        Ok(true)
    }

    /// Points `n`'s link across from `old` to `new` (nothing across a hull edge).
    fn repoint(&mut self, n: u32, old: u32, new: u32) {
        if n != NONE {
            let k = self.tris[n as usize].n.iter().position(|&x| x == old).expect("linked both ways");
            self.tris[n as usize].n[k] = new;
        }
    }

    fn push(&mut self, v: [u32; 3], n: [u32; 3]) -> u32 {
        self.tris.push(Tri { v, n });
        (self.tris.len() - 1) as u32
    }

    /// Sets triangle `t`'s corners and neighbours.
    fn set(&mut self, t: usize, v: [u32; 3], n: [u32; 3]) {
        self.tris[t] = Tri { v, n };
    }

    /// The corners of each triangle, counter-clockwise.
    pub(super) fn triangles(&self) -> impl ExactSizeIterator<Item = [u32; 3]> + '_ {
        self.tris.iter().map(|t| t.v)
    }

    /// The corners of triangle `t`, if there is one.
    pub(super) fn corners_of(&self, t: usize) -> Option<[u32; 3]> {
        self.tris.get(t).map(|t| t.v)
    }

    /// Splits triangle `t = [a, b, c]` in three around the new point `p`: `[p, a, b]` (in place),
    /// `[p, b, c]`, `[p, c, a]`.
    fn split_triangle(&mut self, t: usize, p: u32) {
        let Tri { v: [a, b, c], n: [n_bc, n_ca, n_ab] } = self.tris[t];
        let (t0, t1, t2) = (t as u32, self.tris.len() as u32, self.tris.len() as u32 + 1);
        self.set(t, [p, a, b], [n_ab, t1, t2]);
        self.push([p, b, c], [n_bc, t2, t0]);
        self.push([p, c, a], [n_ca, t0, t1]);
        self.repoint(n_bc, t0, t1);
        self.repoint(n_ca, t0, t2);
        self.stack.extend([t0, t1, t2]);
    }

    /// Splits the edge opposite corner `k` of triangle `t` at the new point `p`: `t` and the triangle
    /// across (if any) each in two.
    fn split_edge(&mut self, t: usize, k: usize, p: u32) {
        // t = [c, a, b] with p on a–b; the triangle across is u = [d, b, a].
        let r = |x: [u32; 3]| [x[k], x[(k + 1) % 3], x[(k + 2) % 3]];
        let ([c, a, b], [u, n_bc, n_ca]) = (r(self.tris[t].v), r(self.tris[t].n));
        let t0 = t as u32;
        let t1 = self.tris.len() as u32;
        if u == NONE {
            self.set(t, [p, c, a], [n_ca, NONE, t1]);
            self.push([p, b, c], [n_bc, t0, NONE]);
            self.repoint(n_bc, t0, t1);
            self.stack.extend([t0, t1]);
            return;
        }
        let Tri { v: uv, n: un } = self.tris[u as usize];
        let j = un.iter().position(|&x| x == t0).expect("linked both ways");
        let ru = |x: [u32; 3]| [x[j], x[(j + 1) % 3], x[(j + 2) % 3]];
        let ([d, _, _], [_, u_ad, u_db]) = (ru(uv), ru(un));
        let u1 = t1 + 1;
        self.set(t, [p, c, a], [n_ca, u, t1]);
        self.push([p, b, c], [n_bc, t0, u1]);
        self.set(u as usize, [p, a, d], [u_ad, u1, t0]);
        self.push([p, d, b], [u_db, t1, u]);
        self.repoint(n_bc, t0, t1);
        self.repoint(u_db, u, u1);
        self.stack.extend([t0, t1, u, u1]);
    }

    /// Lawson's flips: each triangle on the stack has the new point as corner 0; its opposite edge is
    /// flipped while the point across is inside its circle.
    fn legalise(&mut self) {
        while let Some(t) = self.stack.pop() {
            self.changed.push(t);
            let Tri { v: [p, a, b], n: [u, n_bp, n_pa] } = self.tris[t as usize];
            if u == NONE {
                continue;
            }
            let Tri { v: uv, n: un } = self.tris[u as usize];
            let j = un.iter().position(|&x| x == t).expect("linked both ways");
            let ru = |x: [u32; 3]| [x[j], x[(j + 1) % 3], x[(j + 2) % 3]];
            let ([d, _, _], [_, u_ad, u_db]) = (ru(uv), ru(un));
            let g = |v: u32| self.grid[v as usize];
            if !in_circle(g(p), g(a), g(b), g(d)) {
                continue;
            }
            // [p, a, b] | [d, b, a]  →  [p, a, d] | [p, d, b]
            self.set(t as usize, [p, a, d], [u_ad, u, n_pa]);
            self.set(u as usize, [p, d, b], [u_db, n_bp, t]);
            self.repoint(u_ad, u, t);
            self.repoint(n_bp, t, u);
            self.stack.extend([t, u]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use spade::Point2;

    fn sample(x: i64, y: i64) -> Sample {
        Sample { p: Point2::new(x as f64, y as f64), z: 0.0 }
    }

    /// Every triangle counter-clockwise, the links symmetric and matching shared edges, the area the
    /// rectangle's, and no point inside any triangle's circumcircle (Delaunay).
    fn check(t: &Lean, area: i64) {
        let mut total = 0;
        for (i, c) in t.triangles().enumerate() {
            let g = c.map(|v| t.grid[v as usize]);
            let o = orient(g[0], g[1], g[2]);
            assert!(o > 0, "triangle {i} is not counter-clockwise");
            total += o;
            for k in 0..3 {
                let n = t.tris[i].n[k];
                if n != NONE {
                    let (a, b) = (c[(k + 1) % 3], c[(k + 2) % 3]);
                    let m = t.tris[n as usize].v;
                    let back = t.tris[n as usize].n.iter().position(|&x| x == i as u32).expect("symmetric");
                    assert_eq!((m[(back + 1) % 3], m[(back + 2) % 3]), (b, a), "the shared edge");
                }
            }
            for (v, &q) in t.grid.iter().enumerate() {
                if !c.contains(&(v as u32)) {
                    assert!(!in_circle(g[0], g[1], g[2], q), "point {v} in triangle {i}'s circle");
                }
            }
        }
        assert_eq!(total, 2 * area);
    }

    #[test]
    fn insertions_keep_a_delaunay_triangulation_of_the_rectangle() {
        let (w, h) = (40i64, 30i64);
        let mut t = Lean::rectangle([sample(0, 0), sample(w, 0), sample(w, h), sample(0, h)]).unwrap();
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut inserted = 0;
        for step in 0..400 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            // Many on the hull and on shared grid lines, so edges are split often, and repeats.
            let x = (state % (w as u64 + 1)) as i64;
            let y = if step % 5 == 0 { 0 } else { ((state >> 20) % (h as u64 + 1)) as i64 };
            if t.insert(sample(x, y)).unwrap() {
                inserted += 1;
                let star = t.star().to_vec();
                let v = (t.points.len() - 1) as u32;
                assert!(
                    star.iter().all(|&f| t.tris[f as usize].v.contains(&v)),
                    "the star is the new point's"
                );
                let around = t.triangles().filter(|c| c.contains(&v)).count();
                assert_eq!(star.len(), around, "every triangle around the new point is in its star");
            }
            if step % 40 == 0 {
                check(&t, w * h);
            }
        }
        check(&t, w * h);
        assert_eq!(t.points.len(), 4 + inserted);
        // A point already there, and one outside, change nothing.
        let again = t.points[7];
        assert!(!t.insert(again).unwrap());
        assert!(!t.insert(sample(w + 1, 0)).unwrap(), "outside");
        assert_eq!(t.points.len(), 4 + inserted);
        check(&t, w * h);
    }

    #[test]
    fn cocircular_grid_points_need_no_flip_and_stay_valid() {
        // A full 6 × 6 lattice: every cell's four corners are cocircular.
        let mut t = Lean::rectangle([sample(0, 0), sample(5, 0), sample(5, 5), sample(0, 5)]).unwrap();
        for y in 0..=5 {
            for x in 0..=5 {
                t.insert(sample(x, y)).unwrap();
            }
        }
        assert_eq!(t.points.len(), 36);
        assert_eq!(t.triangles().len(), 50);
        check(&t, 25);
    }
}

//! Small 2-D / 3-D geometry helpers (no external dependencies).

use std::collections::HashMap;

pub type P2 = [f64; 2];
pub type P3 = [f64; 3];

#[inline]
pub fn sub(a: P2, b: P2) -> P2 {
    [a[0] - b[0], a[1] - b[1]]
}
#[inline]
pub fn add(a: P2, b: P2) -> P2 {
    [a[0] + b[0], a[1] + b[1]]
}
#[inline]
pub fn mul(a: P2, s: f64) -> P2 {
    [a[0] * s, a[1] * s]
}
#[inline]
pub fn dot(a: P2, b: P2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
#[inline]
pub fn cross(a: P2, b: P2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}
#[inline]
pub fn norm(a: P2) -> f64 {
    // (no `hypot`: its overflow guard costs, and page millimetres never overflow)
    (a[0] * a[0] + a[1] * a[1]).sqrt()
}
#[inline]
pub fn dist(a: P2, b: P2) -> f64 {
    norm(sub(a, b))
}
/// Twice the signed area; negative for the orientation used on the page
/// (visually counter-clockwise with y pointing down).
#[inline]
pub fn area2(a: P2, b: P2, c: P2) -> f64 {
    cross(sub(b, a), sub(c, a))
}

pub fn polygon_area(p: &[P2]) -> f64 {
    let n = p.len();
    let mut s = 0.0;
    for i in 0..n {
        s += cross(p[i], p[(i + 1) % n]);
    }
    0.5 * s
}

#[inline]
pub fn sub3(a: P3, b: P3) -> P3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
pub fn dot3(a: P3, b: P3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
pub fn cross3(a: P3, b: P3) -> P3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
#[inline]
pub fn norm3(a: P3) -> f64 {
    dot3(a, a).sqrt()
}
#[inline]
pub fn dist3(a: P3, b: P3) -> f64 {
    norm3(sub3(a, b))
}

/// Place the third corner `w` of a triangle whose directed edge `u -> v`
/// (in the face's own corner order) is already placed at `pu`, `pv`, so that
/// the triangle gets the page orientation (negative `area2`).
/// Uses only the 3-D edge lengths, so no rotation error accumulates.
pub fn place_third(pu: P2, pv: P2, luw: f64, lvw: f64, luv: f64) -> P2 {
    let d = sub(pv, pu);
    let l2 = norm(d);
    let e = [d[0] / l2, d[1] / l2];
    let n = [e[1], -e[0]];
    let x = (luw * luw - lvw * lvw + luv * luv) / (2.0 * luv);
    let h = (luw * luw - x * x).max(0.0).sqrt();
    add(pu, add(mul(e, x), mul(n, h)))
}

/// Proper rigid motion `p -> R p + t` (rotation, no mirroring).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rigid {
    pub c: f64,
    pub s: f64,
    pub t: P2,
}

impl Rigid {
    pub const IDENTITY: Rigid = Rigid { c: 1.0, s: 0.0, t: [0.0, 0.0] };
    pub fn rotation(angle: f64) -> Rigid {
        Rigid { c: angle.cos(), s: angle.sin(), t: [0.0, 0.0] }
    }
    #[inline]
    pub fn apply(&self, p: P2) -> P2 {
        [self.c * p[0] - self.s * p[1] + self.t[0], self.s * p[0] + self.c * p[1] + self.t[1]]
    }
    /// `other ∘ self` (first self, then other).
    pub fn then(&self, o: &Rigid) -> Rigid {
        Rigid { c: o.c * self.c - o.s * self.s, s: o.s * self.c + o.c * self.s, t: o.apply(self.t) }
    }
    pub fn angle(&self) -> f64 {
        self.s.atan2(self.c)
    }
    /// Maps `b0 -> a0` and the direction `b0->b1` onto `a0->a1`.
    pub fn from_segments(b0: P2, b1: P2, a0: P2, a1: P2) -> Rigid {
        let db = sub(b1, b0);
        let da = sub(a1, a0);
        let nn = norm(db) * norm(da);
        let c = dot(db, da) / nn;
        let s = cross(db, da) / nn;
        let k = 1.0 / c.hypot(s);
        let r = Rigid { c: c * k, s: s * k, t: [0.0, 0.0] };
        let rb = r.apply(b0);
        Rigid { t: sub(a0, rb), ..r }
    }
}

/// Separating-axis test for convex polygons: true when the interiors overlap
/// by more than `eps` along every axis (touching polygons do not overlap).
pub fn convex_overlap(p: &[P2], q: &[P2], eps: f64) -> bool {
    fn separated(p: &[P2], q: &[P2], eps: f64) -> bool {
        let n = p.len();
        for i in 0..n {
            let e = sub(p[(i + 1) % n], p[i]);
            let l = norm(e);
            if l < 1e-15 {
                continue;
            }
            let ax = [-e[1] / l, e[0] / l];
            let (mut a0, mut a1) = (f64::MAX, f64::MIN);
            for &v in p {
                let d = dot(v, ax);
                a0 = a0.min(d);
                a1 = a1.max(d);
            }
            let (mut b0, mut b1) = (f64::MAX, f64::MIN);
            for &v in q {
                let d = dot(v, ax);
                b0 = b0.min(d);
                b1 = b1.max(d);
            }
            if a1 <= b0 + eps || b1 <= a0 + eps {
                return true;
            }
        }
        false
    }
    !(separated(p, q, eps) || separated(q, p, eps))
}

pub fn bbox(pts: &[P2]) -> [f64; 4] {
    let mut b = [f64::MAX, f64::MAX, f64::MIN, f64::MIN];
    for p in pts {
        b[0] = b[0].min(p[0]);
        b[1] = b[1].min(p[1]);
        b[2] = b[2].max(p[0]);
        b[3] = b[3].max(p[1]);
    }
    b
}

/// Andrew's monotone chain; returns the hull (any orientation), no duplicates.
pub fn convex_hull(mut pts: Vec<P2>) -> Vec<P2> {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let mut h: Vec<P2> = Vec::with_capacity(pts.len() * 2);
    for pass in 0..2 {
        let start = h.len();
        let it: Box<dyn Iterator<Item = &P2>> =
            if pass == 0 { Box::new(pts.iter()) } else { Box::new(pts.iter().rev()) };
        for &p in it {
            while h.len() >= start + 2 && area2(h[h.len() - 2], h[h.len() - 1], p) <= 0.0 {
                h.pop();
            }
            h.push(p);
        }
        h.pop();
    }
    h
}

/// Candidate orientations of a hull: angles `a` such that rotating by `-a`
/// makes a hull edge horizontal. Returns (angle, width, height) per edge.
pub fn hull_rects(hull: &[P2]) -> Vec<(f64, f64, f64)> {
    let n = hull.len();
    let mut out = Vec::with_capacity(n.max(1));
    if n < 2 {
        out.push((0.0, 0.0, 0.0));
        return out;
    }
    for i in 0..n {
        let e = sub(hull[(i + 1) % n], hull[i]);
        if norm(e) < 1e-12 {
            continue;
        }
        let a = e[1].atan2(e[0]);
        let r = Rigid::rotation(-a);
        let mut b = [f64::MAX, f64::MAX, f64::MIN, f64::MIN];
        for &p in hull {
            let q = r.apply(p);
            b[0] = b[0].min(q[0]);
            b[1] = b[1].min(q[1]);
            b[2] = b[2].max(q[0]);
            b[3] = b[3].max(q[1]);
        }
        out.push((a, b[2] - b[0], b[3] - b[1]));
    }
    out
}

/// Does the hull (grown by `grow` on each side) fit a `w x h` box in some rotation?
pub fn hull_fits(hull: &[P2], grow: f64, w: f64, h: f64) -> bool {
    let ok = |a: f64, b: f64| {
        let (a, b) = (a + 2.0 * grow, b + 2.0 * grow);
        (a <= w && b <= h) || (b <= w && a <= h)
    };
    let bb = bbox(hull);
    if ok(bb[2] - bb[0], bb[3] - bb[1]) {
        return true;
    }
    let n = hull.len();
    for i in 0..n {
        let e = sub(hull[(i + 1) % n], hull[i]);
        let l = norm(e);
        if l < 1e-12 {
            continue;
        }
        let u = [e[0] / l, e[1] / l];
        let (mut a0, mut a1, mut b0, mut b1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &p in hull {
            let x = dot(p, u);
            let y = cross(u, p);
            a0 = a0.min(x);
            a1 = a1.max(x);
            b0 = b0.min(y);
            b1 = b1.max(y);
        }
        if ok(a1 - a0, b1 - b0) {
            return true;
        }
    }
    false
}

/// Fast deterministic hasher for grid cells.
#[derive(Default, Clone, Copy)]
pub struct CellHasher(u64);

impl std::hash::Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(5) ^ b as u64).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
        }
    }
    fn write_i32(&mut self, v: i32) {
        self.0 = (self.0.rotate_left(5) ^ v as u32 as u64).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_u32(&mut self, v: u32) {
        self.0 = (self.0.rotate_left(5) ^ v as u64).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

pub type FastMap<K, V> = HashMap<K, V, std::hash::BuildHasherDefault<CellHasher>>;

/// Uniform hash grid of bounding boxes.
#[derive(Clone, Debug, Default)]
pub struct Grid {
    pub cell: f64,
    pub map: FastMap<(i32, i32), Vec<u32>>,
}

impl Grid {
    pub fn new(cell: f64) -> Grid {
        Grid { cell, map: FastMap::default() }
    }
    fn range(&self, b: &[f64; 4]) -> (i32, i32, i32, i32) {
        let f = |v: f64| (v / self.cell).floor().clamp(-1e9, 1e9) as i32;
        (f(b[0]), f(b[1]), f(b[2]), f(b[3]))
    }
    pub fn insert(&mut self, id: u32, b: &[f64; 4]) {
        let (x0, y0, x1, y1) = self.range(b);
        for x in x0..=x1 {
            for y in y0..=y1 {
                self.map.entry((x, y)).or_default().push(id);
            }
        }
    }
    /// Calls `f` for candidate ids (may repeat); stops early when `f` returns true.
    pub fn any(&self, b: &[f64; 4], mut f: impl FnMut(u32) -> bool) -> bool {
        let (x0, y0, x1, y1) = self.range(b);
        for x in x0..=x1 {
            for y in y0..=y1 {
                if let Some(v) = self.map.get(&(x, y)) {
                    for &id in v {
                        if f(id) {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn sat_touching_and_overlapping() {
        let a = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        let b = [[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]];
        assert!(!convex_overlap(&a, &b, 1e-9));
        let c = [[0.2, 0.2], [2.0, 0.2], [0.2, 2.0]];
        assert!(convex_overlap(&a, &c, 1e-9));
    }
    #[test]
    fn rigid_maps_segments() {
        let r = Rigid::from_segments([1.0, 1.0], [2.0, 1.0], [0.0, 0.0], [0.0, 1.0]);
        let p = r.apply([2.0, 1.0]);
        assert!(dist(p, [0.0, 1.0]) < 1e-12);
    }
    #[test]
    fn place_third_orientation() {
        let w = place_third([0.0, 0.0], [1.0, 0.0], 1.0, 1.0, 1.0);
        assert!(area2([0.0, 0.0], [1.0, 0.0], w) < 0.0);
        assert!((norm(w) - 1.0).abs() < 1e-12);
    }
}

//! Short edges and thin triangles removed from a mesh, so that no edge and no face altitude is below a
//! minimum feature size (what a papercraft model can cut and fold at its printed size).
//!
//! Rounds of two phases, until no face is thin or a round changes nothing:
//! * **Short edges** (a needle's short side): every edge shorter than the minimum, in the order of its
//!   quadric collapse cost ([`simplify`](super::simplify)'s quadrics, placement, boundary rules, link
//!   condition and normal-flip test), collapsed where the checks allow; swept again while any collapses.
//! * **Thin faces** (a cap: an obtuse triangle whose altitude is small though no edge is short), thinnest
//!   first: its longest edge flipped when the flip keeps the surface close (the two new faces within 30° of
//!   each other and facing the old pair's way, the two diagonals within the error bound) and raises the
//!   pair's smallest altitude; otherwise the cheapest valid collapse of one of its three edges.
//!
//! Collapses remove faces and flips raise the sorted list of altitudes, so the rounds end. Collapse errors
//! (the quadric's RMS distance) and flip errors (the distance between the old and the new diagonal) are
//! kept within [`SliverOptions::max_error`]; the caller measures the true distance. The rounds run in
//! stages of growing error limits (5 %, 15 % and 50 % of the minimum, then the bound), so that cheap fixes
//! come first everywhere; in the last stage the boundary's corners may move along the boundary too (a
//! short boundary edge between two corners is otherwise kept). Everything is
//! sequential and ordered by value and index: the result is deterministic.

use super::{
    Adjacency, BORDER, CORNER, FLIP_COS, LOCKED, Plan, State, build_state, compact_vertices, dot, is_border,
    sub, tri_normal,
};

/// Cosine of the largest angle between the normals of the two faces a flip makes (30°).
const FLIP_DIHEDRAL_COS: f64 = 0.866_025_403_784_438_6;
/// Rounds of the two phases before a stage stops.
const MAX_ROUNDS: usize = 64;
/// The error limits of the stages before the last, as fractions of the minimum feature; the last stage's
/// limit is the error bound (or none).
const STAGES: [f64; 3] = [0.05, 0.15, 0.5];

/// Options of [`remove_slivers`].
#[derive(Clone, Debug, PartialEq)]
pub struct SliverOptions {
    /// The smallest edge length and face altitude to leave, mesh units.
    pub min_feature: f64,
    /// The largest error of one collapse (the quadric's RMS distance) or flip (the distance between the
    /// flipped diagonals), mesh units. `None`: no bound.
    pub max_error: Option<f64>,
    /// Keep open boundaries in place, as [`SimplifyOptions::preserve_boundary`](super::SimplifyOptions).
    pub preserve_boundary: bool,
}

/// What [`remove_slivers`] did and left.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct SliverReport {
    /// Faces given.
    pub input_faces: usize,
    /// Faces left.
    pub output_faces: usize,
    /// Edges collapsed.
    pub collapses: usize,
    /// Edges flipped.
    pub flips: usize,
    /// Rounds run (short edges, then thin faces).
    pub rounds: usize,
    /// Largest error of a collapse or flip, mesh units.
    pub max_error: f64,
    /// Faces left with an altitude below the minimum.
    pub faces_below: usize,
    /// The smallest face altitude left, mesh units.
    pub min_altitude: f64,
    /// The shortest edge left, mesh units.
    pub min_edge: f64,
}

/// The smallest altitude of a triangle (twice its area over its longest edge); 0 for a degenerate one.
pub fn altitude(p: [[f64; 3]; 3]) -> f64 {
    let n = tri_normal(p[0], p[1], p[2]);
    let longest = (0..3).map(|k| len(sub(p[(k + 1) % 3], p[k]))).fold(0.0, f64::max);
    if longest > 0.0 { dot(n, n).sqrt() / longest } else { 0.0 }
}

/// The smallest face altitude, the shortest edge and the number of faces with an altitude below `min`
/// (a face's altitudes are never longer than its edges).
pub fn feature_sizes(pos: &[[f64; 3]], tris: &[[u32; 3]], min: f64) -> (f64, f64, usize) {
    let mut out = (f64::INFINITY, f64::INFINITY, 0);
    for t in tris {
        let p = t.map(|i| pos[i as usize]);
        let h = altitude(p);
        out.0 = out.0.min(h);
        for k in 0..3 {
            out.1 = out.1.min(len(sub(p[(k + 1) % 3], p[k])));
        }
        out.2 += usize::from(h < min);
    }
    out
}

#[inline]
fn len(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// The distance between the segments `p0 p1` and `q0 q1`.
fn segment_distance(p0: [f64; 3], p1: [f64; 3], q0: [f64; 3], q1: [f64; 3]) -> f64 {
    let (d1, d2, r) = (sub(p1, p0), sub(q1, q0), sub(p0, q0));
    let (a, e, f) = (dot(d1, d1), dot(d2, d2), dot(d2, r));
    let (s, t) = if a <= 0.0 && e <= 0.0 {
        (0.0, 0.0)
    } else if a <= 0.0 {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = dot(d1, r);
        if e <= 0.0 {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = dot(d1, d2);
            let denom = a * e - b * b;
            let mut s = if denom > 0.0 { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    let pc = [p0[0] + d1[0] * s, p0[1] + d1[1] * s, p0[2] + d1[2] * s];
    let qc = [q0[0] + d2[0] * t, q0[1] + d2[1] * t, q0[2] + d2[2] * t];
    len(sub(pc, qc))
}

/// The mesh being edited: faces with a live flag and each vertex's live faces.
struct Work {
    st: State,
    tris: Vec<[u32; 3]>,
    alive: Vec<bool>,
    vf: Vec<Vec<u32>>,
    min: f64,
    max_error2: f64,
    report: SliverReport,
}

impl Work {
    fn corners(&self, f: usize) -> [[f64; 3]; 3] {
        self.tris[f].map(|i| self.st.pos[i as usize])
    }

    fn altitude(&self, f: usize) -> f64 {
        altitude(self.corners(f))
    }

    /// Faces that must stay around `v` (a disc: 3; a boundary fan: 1).
    fn min_faces(&self, v: u32) -> usize {
        if is_border(self.st.kind[v as usize]) { 1 } else { 3 }
    }

    /// The live faces on the edge `a b`.
    fn edge_faces(&self, a: u32, b: u32) -> Vec<u32> {
        self.vf[a as usize].iter().copied().filter(|&f| self.tris[f as usize].contains(&b)).collect()
    }

    /// The vertices sharing a face with `v`, sorted.
    fn neighbours(&self, v: u32) -> Vec<u32> {
        let mut n: Vec<u32> =
            self.vf[v as usize].iter().flat_map(|&f| self.tris[f as usize]).filter(|&w| w != v).collect();
        n.sort_unstable();
        n.dedup();
        n
    }

    fn plan(&self, a: u32, b: u32) -> Option<Plan> {
        let shared = self.edge_faces(a, b).len();
        if shared == 0 || shared > 2 {
            return None;
        }
        self.st.plan(a, b, shared == 1)
    }

    /// Collapses the edge `a b` if the error bound, the topology and the faces' normals allow.
    fn try_collapse(&mut self, a: u32, b: u32) -> bool {
        let Some(plan) = self.plan(a, b) else { return false };
        if plan.err2 > self.max_error2 {
            return false;
        }
        let (l, s, p) = (plan.loser, plan.survivor, plan.p);
        let shared = self.edge_faces(l, s);
        let opposite: Vec<u32> = shared
            .iter()
            .map(|&f| self.tris[f as usize].into_iter().find(|&w| w != l && w != s).unwrap())
            .collect();
        // The link condition: the edge's two ends share no neighbour but the opposite corners.
        let (nl, ns) = (self.neighbours(l), self.neighbours(s));
        let common = nl.iter().filter(|w| ns.binary_search(w).is_ok()).count();
        if common != opposite.len() {
            return false;
        }
        for &o in &opposite {
            if self.vf[o as usize].len() - 1 < self.min_faces(o) {
                return false;
            }
        }
        if self.vf[l as usize].len() + self.vf[s as usize].len() - 2 * shared.len() < self.min_faces(s) {
            return false;
        }
        // No surviving face degenerates or turns by more than FLIP_COS.
        for v in [l, s] {
            if v == s && p == self.st.pos[s as usize] {
                continue;
            }
            for &f in &self.vf[v as usize] {
                if shared.contains(&f) {
                    continue;
                }
                let t = self.tris[f as usize];
                let old = self.corners(f as usize);
                let mut new = old;
                for k in 0..3 {
                    if t[k] == l || t[k] == s {
                        new[k] = p;
                    }
                }
                let (n_old, n_new) = (tri_normal(old[0], old[1], old[2]), tri_normal(new[0], new[1], new[2]));
                let (lo, ln) = (dot(n_old, n_old), dot(n_new, n_new));
                if ln.is_nan() || ln <= lo * 1e-12 || ln == 0.0 {
                    return false;
                }
                if lo > 0.0 && dot(n_old, n_new) < FLIP_COS * (lo * ln).sqrt() {
                    return false;
                }
            }
        }
        // Apply.
        self.st.pos[s as usize] = p;
        let q = self.st.quad[l as usize];
        self.st.quad[s as usize].add(&q);
        for f in std::mem::take(&mut self.vf[l as usize]) {
            let t = &mut self.tris[f as usize];
            if t.contains(&s) {
                self.alive[f as usize] = false;
                for w in *t {
                    if w != l {
                        self.vf[w as usize].retain(|&g| g != f);
                    }
                }
            } else {
                t.iter_mut().filter(|w| **w == l).for_each(|w| *w = s);
                self.vf[s as usize].push(f);
            }
        }
        self.report.collapses += 1;
        self.report.max_error = self.report.max_error.max(plan.err2.sqrt());
        true
    }

    /// Flips the edge `a b` to the other diagonal of its two faces if that keeps the surface close and
    /// raises the pair's smallest altitude.
    fn try_flip(&mut self, a: u32, b: u32) -> bool {
        if self.st.kind[a as usize] == LOCKED || self.st.kind[b as usize] == LOCKED {
            return false;
        }
        let faces = self.edge_faces(a, b);
        let [f1, f2] = faces[..] else { return false };
        // f1 runs a → b, f2 runs b → a (one of each, or the orientation is broken).
        let runs = |f: u32, x: u32, y: u32| {
            let t = self.tris[f as usize];
            (0..3).any(|k| t[k] == x && t[(k + 1) % 3] == y)
        };
        let (f1, f2) = match (runs(f1, a, b), runs(f2, b, a), runs(f2, a, b), runs(f1, b, a)) {
            (true, true, _, _) => (f1, f2),
            (_, _, true, true) => (f2, f1),
            _ => return false,
        };
        let third = |f: u32| self.tris[f as usize].into_iter().find(|&w| w != a && w != b).unwrap();
        let (c, d) = (third(f1), third(f2));
        if c == d || self.neighbours(c).binary_search(&d).is_ok() {
            return false;
        }
        if self.vf[a as usize].len() - 1 < self.min_faces(a)
            || self.vf[b as usize].len() - 1 < self.min_faces(b)
        {
            return false;
        }
        let [pa, pb, pc, pd] = [a, b, c, d].map(|v| self.st.pos[v as usize]);
        let (n1, n2) = (tri_normal(pa, pd, pc), tri_normal(pd, pb, pc));
        let (o1, o2) = (tri_normal(pa, pb, pc), tri_normal(pb, pa, pd));
        let old = [o1[0] + o2[0], o1[1] + o2[1], o1[2] + o2[2]];
        let (l1, l2, lo) = (dot(n1, n1), dot(n2, n2), dot(old, old));
        if !(l1 > lo * 1e-12 && l2 > lo * 1e-12 && dot(n1, old) > 0.0 && dot(n2, old) > 0.0) {
            return false;
        }
        if dot(n1, n2) < FLIP_DIHEDRAL_COS * (l1 * l2).sqrt() {
            return false;
        }
        let before = self.altitude(f1 as usize).min(self.altitude(f2 as usize));
        let after = altitude([pa, pd, pc]).min(altitude([pd, pb, pc]));
        if after <= before * (1.0 + 1e-9) {
            return false;
        }
        let err = segment_distance(pa, pb, pc, pd);
        if err * err > self.max_error2 {
            return false;
        }
        self.tris[f1 as usize] = [a, d, c];
        self.tris[f2 as usize] = [d, b, c];
        self.vf[b as usize].retain(|&g| g != f1);
        self.vf[a as usize].retain(|&g| g != f2);
        self.vf[d as usize].push(f1);
        self.vf[c as usize].push(f2);
        self.report.flips += 1;
        self.report.max_error = self.report.max_error.max(err);
        true
    }

    /// Collapses the edges shorter than the minimum, cheapest first, sweeping again while any collapses.
    fn short_edges(&mut self) -> bool {
        let mut any = false;
        loop {
            let mut edges: Vec<(u32, u32)> = Vec::new();
            for (t, _) in self.tris.iter().zip(&self.alive).filter(|(_, a)| **a) {
                for k in 0..3 {
                    let (a, b) = (t[k], t[(k + 1) % 3]);
                    if len(sub(self.st.pos[a as usize], self.st.pos[b as usize])) < self.min {
                        edges.push((a.min(b), a.max(b)));
                    }
                }
            }
            edges.sort_unstable();
            edges.dedup();
            let mut ranked: Vec<(f64, u32, u32)> = edges
                .into_iter()
                .filter_map(|(a, b)| self.plan(a, b).map(|p| (p.err2, a, b)))
                .filter(|c| c.0 <= self.max_error2)
                .collect();
            ranked.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then((x.1, x.2).cmp(&(y.1, y.2))));
            let mut collapsed = false;
            for (_, a, b) in ranked {
                let (pa, pb) = (self.st.pos[a as usize], self.st.pos[b as usize]);
                if len(sub(pa, pb)) < self.min && self.try_collapse(a, b) {
                    collapsed = true;
                }
            }
            if !collapsed {
                return any;
            }
            any = true;
        }
    }

    /// Flips or collapses the faces thinner than the minimum, thinnest first.
    fn thin_faces(&mut self) -> bool {
        let mut thin: Vec<(f64, usize)> = (0..self.tris.len())
            .filter(|&f| self.alive[f])
            .map(|f| (self.altitude(f), f))
            .filter(|&(h, _)| h < self.min)
            .collect();
        thin.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        let mut any = false;
        for (_, f) in thin {
            if !self.alive[f] || self.altitude(f) >= self.min {
                continue;
            }
            let t = self.tris[f];
            let p = self.corners(f);
            let side = |k: usize| len(sub(p[(k + 1) % 3], p[k]));
            let longest = (0..3).max_by(|&x, &y| side(x).total_cmp(&side(y)).then(y.cmp(&x))).unwrap();
            if self.try_flip(t[longest], t[(longest + 1) % 3]) {
                any = true;
                continue;
            }
            let mut options: Vec<(f64, u32, u32)> = (0..3)
                .filter_map(|k| {
                    let (a, b) = (t[k], t[(k + 1) % 3]);
                    self.plan(a, b).map(|p| (p.err2, a, b))
                })
                .collect();
            options.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then((x.1, x.2).cmp(&(y.1, y.2))));
            for (_, a, b) in options {
                if self.try_collapse(a, b) {
                    any = true;
                    break;
                }
            }
        }
        any
    }
}

/// Removes the edges shorter than, and the faces with an altitude below, `options.min_feature` where the
/// mesh allows (see the [module](self) documentation). Returns compacted positions and triangles
/// (orientation kept) and a report.
pub fn remove_slivers(
    positions: &[[f64; 3]],
    triangles: &[[u32; 3]],
    options: &SliverOptions,
) -> (Vec<[f64; 3]>, Vec<[u32; 3]>, SliverReport) {
    let mut tris: Vec<[u32; 3]> = triangles
        .iter()
        .copied()
        .filter(|t| {
            t[0] != t[1] && t[1] != t[2] && t[2] != t[0] && t.iter().all(|&i| (i as usize) < positions.len())
        })
        .collect();
    let mut pos = Vec::new();
    compact_vertices(&mut tris, positions.len(), |map| {
        pos = vec![[0.0; 3]; map.iter().filter(|&&x| x != u32::MAX).count()];
        for (o, &n) in map.iter().enumerate().filter(|(_, n)| **n != u32::MAX) {
            pos[n as usize] = positions[o];
        }
    });
    let mut report = SliverReport { input_faces: tris.len(), ..SliverReport::default() };
    let min = options.min_feature;
    if min.is_nan() || min <= 0.0 || tris.is_empty() || feature_sizes(&pos, &tris, min).2 == 0 {
        let (h, e, below) = feature_sizes(&pos, &tris, min.max(0.0));
        report = SliverReport {
            output_faces: tris.len(),
            faces_below: below,
            min_altitude: h,
            min_edge: e,
            ..report
        };
        return (pos, tris, report);
    }
    let mut adj = Adjacency { offsets: Vec::new(), faces: Vec::new() };
    Adjacency::build(pos.len(), &tris, &mut adj);
    let st = build_state(pos, &tris, &adj, options.preserve_boundary);
    let mut vf = vec![Vec::new(); st.pos.len()];
    for (f, t) in tris.iter().enumerate() {
        for &v in t {
            vf[v as usize].push(f as u32);
        }
    }
    // Stages of growing error limits (fractions of the minimum, then the bound): the cheap fixes are made
    // everywhere before a costly one is tried, and the last stage lets boundary corners move too.
    let bound = options.max_error.unwrap_or(f64::INFINITY);
    let mut limits: Vec<f64> = STAGES.iter().map(|k| k * min).filter(|&l| l < bound).collect();
    limits.push(bound);
    let alive = vec![true; tris.len()];
    let mut w = Work { st, tris, alive, vf, min, max_error2: 0.0, report };
    for (stage, &limit) in limits.iter().enumerate() {
        w.max_error2 = limit * limit;
        if stage + 1 == limits.len() {
            w.st.kind.iter_mut().filter(|k| **k == CORNER).for_each(|k| *k = BORDER);
        }
        for _ in 0..MAX_ROUNDS {
            w.report.rounds += 1;
            let collapsed = w.short_edges();
            let fixed = w.thin_faces();
            if !(collapsed || fixed) {
                break;
            }
        }
        let thin = (0..w.tris.len()).any(|f| w.alive[f] && w.altitude(f) < min);
        if !thin {
            break;
        }
    }
    let Work { st, tris, alive, mut report, .. } = w;
    let mut tris: Vec<[u32; 3]> = tris.into_iter().zip(alive).filter_map(|(t, a)| a.then_some(t)).collect();
    let mut pos = Vec::new();
    compact_vertices(&mut tris, st.pos.len(), |map| {
        pos = vec![[0.0; 3]; map.iter().filter(|&&x| x != u32::MAX).count()];
        for (o, &n) in map.iter().enumerate().filter(|(_, n)| **n != u32::MAX) {
            pos[n as usize] = st.pos[o];
        }
    });
    let (h, e, below) = feature_sizes(&pos, &tris, min);
    report.output_faces = tris.len();
    report.faces_below = below;
    report.min_altitude = h;
    report.min_edge = e;
    (pos, tris, report)
}

#[cfg(test)]
mod tests {
    use super::super::tests::{assert_closed_manifold_oriented, grid, icosphere, signed_volume};
    use super::*;

    /// A flat 12 × 12 grid of unit squares with two needles (a vertex 0.03 from its neighbour) and two caps
    /// (a vertex 0.05 off a square's diagonal).
    fn slivered_grid() -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        let (mut p, t) = grid(12, |_, _| 0.0);
        p.iter_mut().for_each(|v| *v = [v[0] * 12.0, v[1] * 12.0, 0.0]);
        let id = |i: usize, j: usize| j * 13 + i;
        p[id(3, 3)] = [3.97, 3.0, 0.0];
        p[id(8, 3)] = [8.0, 3.97, 0.0];
        p[id(7, 8)] = [7.46, 7.54, 0.0];
        p[id(4, 9)] = [4.47, 8.55, 0.0];
        for f in &t {
            let n = tri_normal(p[f[0] as usize], p[f[1] as usize], p[f[2] as usize]);
            assert!(n[2] > 0.0, "the test mesh folds over at {f:?}");
        }
        (p, t)
    }

    fn options(min: f64, max_error: Option<f64>) -> SliverOptions {
        SliverOptions { min_feature: min, max_error, preserve_boundary: true }
    }

    #[test]
    fn needles_and_caps_of_a_plane_are_removed_without_moving_it() {
        let (p, t) = slivered_grid();
        let (h0, e0, below0) = feature_sizes(&p, &t, 0.6);
        assert!(h0 < 0.05 && e0 < 0.05 && below0 >= 6, "{h0} {e0} {below0}");
        for bound in [None, Some(1e-9)] {
            let (q, u, r) = remove_slivers(&p, &t, &options(0.6, bound));
            let (h, e, below) = feature_sizes(&q, &u, 0.6);
            assert_eq!(below, 0, "altitude {h}, edge {e}: {r:?}");
            assert!(h >= 0.6 && e >= 0.6 && r.faces_below == 0 && r.min_altitude == h);
            assert!(r.collapses > 0 && r.flips > 0, "{r:?}");
            assert_eq!(r.output_faces, u.len());
            // Flat, facing up, and the same area: the plane did not move; the outline is intact.
            assert!(q.iter().all(|v| v[2] == 0.0));
            let area: f64 = u
                .iter()
                .map(|f| {
                    let n = tri_normal(q[f[0] as usize], q[f[1] as usize], q[f[2] as usize]);
                    assert!(n[2] > 0.0, "face {f:?} flipped");
                    0.5 * n[2]
                })
                .sum();
            assert!((area - 144.0).abs() < 1e-9, "{area}");
        }
    }

    #[test]
    fn a_closed_mesh_stays_closed_and_outward() {
        let (mut p, t) = icosphere(3);
        // Needles: vertices pulled next to a neighbour; caps: vertices pushed onto an opposite edge.
        for (v, towards, by) in [(20, 0, 0.97), (45, 1, 0.97), (100, 7, 0.9), (300, 9, 0.95)] {
            let (a, b) = (p[v], p[towards]);
            p[v] = [0, 1, 2].map(|k| a[k] + by * (b[k] - a[k]));
        }
        let min = 0.5 * feature_sizes(&icosphere(3).0, &t, 0.0).0;
        assert!(feature_sizes(&p, &t, min).2 > 0);
        let (q, u, r) = remove_slivers(&p, &t, &options(min, None));
        assert_closed_manifold_oriented(&q, &u);
        assert!(signed_volume(&q, &u) > 0.0);
        assert_eq!(feature_sizes(&q, &u, min).2, 0, "{r:?}");
        // Deterministic.
        let again = remove_slivers(&p, &t, &options(min, None));
        assert_eq!((q, u, r), again);
    }

    #[test]
    fn a_tight_bound_leaves_the_slivers_it_cannot_remove() {
        // A bumpy grid: collapses move the surface, so an error bound of 1e-9 forbids most of them.
        let (p, t) = grid(20, |x, y| 0.3 * (9.0 * x).sin() * (7.0 * y).cos());
        let min = 0.2;
        let (_, _, loose) = remove_slivers(&p, &t, &options(min, None));
        let (_, _, tight) = remove_slivers(&p, &t, &options(min, Some(1e-9)));
        assert_eq!(loose.faces_below, 0, "{loose:?}");
        assert!(tight.faces_below > 0 && tight.max_error <= 1e-9, "{tight:?}");
        // No minimum: nothing to do.
        let (q, u, r) = remove_slivers(&p, &t, &options(0.0, None));
        assert_eq!((q, u, r.collapses + r.flips), (p, t, 0));
    }
}

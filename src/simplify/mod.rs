//! Quadric-error edge-collapse simplification (Garland–Heckbert).
//!
//! Design (see the crate report for the rationale):
//! * Area-weighted plane quadrics per vertex (weight = triangle area); the collapse error is
//!   `sqrt(Q(p) / W)` where `W` is the summed area weight, i.e. an RMS distance in mesh units.
//! * Collapses run in passes (meshoptimizer style): every pass rebuilds a CSR vertex→face
//!   adjacency and evaluates every candidate edge (in parallel). Each vertex takes part in at
//!   most one collapse per pass, so costs (which only depend on the two endpoint quadrics) stay
//!   exact within the pass; topology and flip checks run against the current state.
//!   Far from the target the pass takes the greedy matching of candidates below an error quantile
//!   by "locally dominant" rounds in memory order (an edge collapses when it is the cheapest
//!   remaining candidate at both endpoints; cache friendly). Near the target a stable radix sort
//!   ranks candidates and the cheapest are swept greedily until the face budget is met.
//!   Everything is deterministic and independent of the thread count.
//! * The new position is the minimiser of the summed quadric (3×3 solve) when the system is well
//!   conditioned and the solution stays near the edge, otherwise the minimiser on the edge
//!   segment (which includes endpoints and midpoint).
//! * A collapse is rejected if a surviving face turns by more than ~78° (`dot(n_old, n_new) <
//!   0.2` for unit normals, [`FLIP_COS`]), becomes degenerate, violates the link condition
//!   (would create a non-manifold edge) or leaves a vertex with too few faces.
//! * Boundaries: boundary vertices only collapse along a boundary edge into a neighbouring
//!   boundary vertex, onto the segment between them; interior vertices may collapse into a
//!   boundary vertex (which stays put); boundary "corners" (turn > 25°) never move; boundary
//!   edges add heavily weighted constraint planes (perpendicular to the face, containing the
//!   edge) so the outline is kept.
//! * Vertices on non-manifold edges (3+ faces, or two faces with the same orientation) and
//!   non-manifold boundary fans are locked.
//! * [`slivers`]: a pass after the simplification that collapses edges shorter than a minimum
//!   feature and flips or collapses the faces thinner than it (needles and caps), with the same
//!   quadrics, placement and checks.

#![allow(clippy::needless_range_loop)] // coordinate loops index several arrays

pub mod hausdorff;
pub mod slivers;

pub use hausdorff::{HausdorffReport, hausdorff};
use rayon::prelude::*;
pub use slivers::{SliverOptions, SliverReport, remove_slivers};
use std::fmt;

/// Reject a collapse when a surviving face's unit normal changes by `dot(old, new) < FLIP_COS`.
pub const FLIP_COS: f64 = 0.2;
/// Weight of boundary constraint planes relative to face-area weights (times edge length²).
const BOUNDARY_WEIGHT: f64 = 10.0;
/// Boundary vertices turning more than this (cosine of 25°) are corners and never move.
const CORNER_COS: f64 = 0.906_307_787;

/// Simplified positions, triangles and the run's report.
pub type SimplifyOutput = (Vec<[f64; 3]>, Vec<[u32; 3]>, SimplifyReport);

/// Options for [`simplify`].
#[derive(Clone, Debug, PartialEq)]
pub struct SimplifyOptions {
    /// Stop once the face count is at or below this. `None`: only `max_error` limits.
    pub target_faces: Option<usize>,
    /// Absolute error bound in mesh units: no collapse with an error (sqrt of the area-normalised
    /// quadric cost) above it is performed.
    pub max_error: Option<f64>,
    /// Keep open boundaries in place (default true).
    pub preserve_boundary: bool,
}

impl Default for SimplifyOptions {
    fn default() -> Self {
        SimplifyOptions { target_faces: None, max_error: None, preserve_boundary: true }
    }
}

/// Statistics of a [`simplify`] run.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct SimplifyReport {
    /// Faces of the input.
    pub input_faces: usize,
    /// Faces of the output.
    pub output_faces: usize,
    /// Vertices of the output.
    pub output_vertices: usize,
    /// Edge collapses done.
    pub collapses: usize,
    /// Collapses rejected because a face would flip or become degenerate.
    pub rejected_flips: usize,
    /// Largest collapse error (area-weighted RMS distance to the planes), mesh units.
    pub max_collapse_error: f64,
    /// Vertices never moved because they touch non-manifold geometry.
    pub locked_vertices: usize,
    /// Input faces dropped because they repeat a vertex index.
    pub dropped_degenerate_faces: usize,
}

/// Invalid input for [`simplify`].
#[derive(Clone, Debug, PartialEq)]
pub enum SimplifyError {
    /// The mesh has no triangles.
    EmptyMesh,
    /// A face names a vertex that does not exist.
    IndexOutOfRange {
        /// The face.
        face: usize,
        /// The missing vertex.
        index: u32,
        /// Vertices there are.
        vertex_count: usize,
    },
    /// A vertex has a NaN or infinite coordinate.
    NonFiniteCoordinate {
        /// The vertex.
        vertex: usize,
    },
    /// More vertices than 32-bit indices address.
    TooManyVertices {
        /// Vertices given.
        count: usize,
    },
}

impl fmt::Display for SimplifyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimplifyError::EmptyMesh => {
                write!(f, "cannot simplify an empty mesh (no vertices or no triangles)")
            }
            SimplifyError::IndexOutOfRange { face, index, vertex_count } => write!(
                f,
                "triangle {face} references vertex {index}, but the mesh has only {vertex_count} vertices"
            ),
            SimplifyError::NonFiniteCoordinate { vertex } => {
                write!(f, "vertex {vertex} has a non-finite coordinate (NaN or infinity)")
            }
            SimplifyError::TooManyVertices { count } => {
                write!(f, "mesh has {count} vertices, more than u32 indices can address")
            }
        }
    }
}

impl std::error::Error for SimplifyError {}

// ---------------------------------------------------------------------------------------------
// Quadrics

#[derive(Clone, Copy, Debug, Default)]
struct Quadric {
    // symmetric A: xx xy xz yy yz zz, b: x y z, c, weight w
    m: [f64; 11],
}

impl Quadric {
    fn from_plane(n: [f64; 3], d: f64, s: f64, w: f64) -> Quadric {
        let [x, y, z] = n;
        Quadric {
            m: [
                s * x * x,
                s * x * y,
                s * x * z,
                s * y * y,
                s * y * z,
                s * z * z,
                s * d * x,
                s * d * y,
                s * d * z,
                s * d * d,
                w,
            ],
        }
    }
    #[inline]
    fn add(&mut self, o: &Quadric) {
        for i in 0..11 {
            self.m[i] += o.m[i];
        }
    }
    #[inline]
    fn sum(a: &Quadric, b: &Quadric) -> Quadric {
        let mut q = *a;
        q.add(b);
        q
    }
    #[inline]
    fn eval(&self, p: [f64; 3]) -> f64 {
        let m = &self.m;
        let [x, y, z] = p;
        let r = x * (m[0] * x + 2.0 * (m[1] * y + m[2] * z + m[6]))
            + y * (m[3] * y + 2.0 * (m[4] * z + m[7]))
            + z * (m[5] * z + 2.0 * m[8])
            + m[9];
        r.max(0.0)
    }
    /// Squared area-normalised error (mesh units squared).
    #[inline]
    fn error2(&self, p: [f64; 3]) -> f64 {
        let c = self.eval(p);
        if self.m[10] > 0.0 { c / self.m[10] } else { c }
    }
    /// Minimiser of the quadric if the 3×3 system is well conditioned.
    #[inline]
    fn optimum(&self) -> Option<[f64; 3]> {
        let m = &self.m;
        let (a, b, c, d, e, f) = (m[0], m[1], m[2], m[3], m[4], m[5]);
        // cofactors
        let c00 = d * f - e * e;
        let c01 = c * e - b * f;
        let c02 = b * e - c * d;
        let det = a * c00 + b * c01 + c * c02;
        let tr = a + d + f;
        if det.is_nan() || det <= 1e-10 * tr * tr * tr || tr <= 0.0 {
            return None;
        }
        let c11 = a * f - c * c;
        let c12 = b * c - a * e;
        let c22 = a * d - b * b;
        let inv = 1.0 / det;
        let (rx, ry, rz) = (-m[6], -m[7], -m[8]);
        Some([
            (c00 * rx + c01 * ry + c02 * rz) * inv,
            (c01 * rx + c11 * ry + c12 * rz) * inv,
            (c02 * rx + c12 * ry + c22 * rz) * inv,
        ])
    }
    /// Minimiser on the segment `p0 + t (p1 - p0)`, `t ∈ [0, 1]`.
    /// `origin` is the shift applied to the coordinates the quadric was built in.
    #[inline]
    fn segment_optimum(&self, o0: [f64; 3], o1: [f64; 3], origin: [f64; 3]) -> [f64; 3] {
        let (p0, p1) = (sub(o0, origin), sub(o1, origin));
        let m = &self.m;
        let dv = sub(p1, p0);
        let ad = [
            m[0] * dv[0] + m[1] * dv[1] + m[2] * dv[2],
            m[1] * dv[0] + m[3] * dv[1] + m[4] * dv[2],
            m[2] * dv[0] + m[4] * dv[1] + m[5] * dv[2],
        ];
        let dad = dot(dv, ad);
        let ap0b = [
            m[0] * p0[0] + m[1] * p0[1] + m[2] * p0[2] + m[6],
            m[1] * p0[0] + m[3] * p0[1] + m[4] * p0[2] + m[7],
            m[2] * p0[0] + m[4] * p0[1] + m[5] * p0[2] + m[8],
        ];
        let num = -dot(dv, ap0b);
        let scale = m[0] + m[3] + m[5];
        let t = if dad > 1e-12 * scale * dot(dv, dv) { num / dad } else { 0.5 };
        // interpolate in the caller's (unshifted) coordinates so that collinear points stay exact
        let (p0, p1) = (o0, o1);
        let dv = sub(p1, p0);
        if t <= 0.0 {
            p0
        } else if t >= 1.0 {
            p1
        } else {
            [p0[0] + t * dv[0], p0[1] + t * dv[1], p0[2] + t * dv[2]]
        }
    }
}

#[inline]
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
#[inline]
fn tri_normal(p0: [f64; 3], p1: [f64; 3], p2: [f64; 3]) -> [f64; 3] {
    cross(sub(p1, p0), sub(p2, p0))
}

// ---------------------------------------------------------------------------------------------
// Vertex kinds

const INTERIOR: u8 = 0;
const BORDER: u8 = 1;
const CORNER: u8 = 2;
const LOCKED: u8 = 3;

#[inline]
fn is_border(k: u8) -> bool {
    k == BORDER || k == CORNER
}

/// CSR vertex → face adjacency.
struct Adjacency {
    offsets: Vec<u32>,
    faces: Vec<u32>,
}

impl Adjacency {
    fn build(n: usize, tris: &[[u32; 3]], adj: &mut Adjacency) {
        adj.offsets.clear();
        adj.offsets.resize(n + 1, 0);
        for t in tris {
            for &v in t {
                adj.offsets[v as usize + 1] += 1;
            }
        }
        for i in 0..n {
            adj.offsets[i + 1] += adj.offsets[i];
        }
        adj.faces.clear();
        adj.faces.resize(tris.len() * 3, 0);
        // fill using a cursor per vertex (reuse offsets shifted by one, then restore)
        for (f, t) in tris.iter().enumerate() {
            for &v in t {
                let slot = &mut adj.offsets[v as usize];
                adj.faces[*slot as usize] = f as u32;
                *slot += 1;
            }
        }
        for i in (1..=n).rev() {
            adj.offsets[i] = adj.offsets[i - 1];
        }
        adj.offsets[0] = 0;
    }
    #[inline]
    fn of(&self, v: u32) -> &[u32] {
        let s = self.offsets[v as usize] as usize;
        let e = self.offsets[v as usize + 1] as usize;
        &self.faces[s..e]
    }
}

/// Does the directed half-edge `from → to` exist among the faces around `from`?
#[inline]
fn has_half_edge(adj: &Adjacency, tris: &[[u32; 3]], from: u32, to: u32) -> bool {
    adj.of(from).iter().any(|&f| {
        let t = tris[f as usize];
        (t[0] == from && t[1] == to) || (t[1] == from && t[2] == to) || (t[2] == from && t[0] == to)
    })
}

/// Per-vertex mutable data touched together in the collapse loop (one cache line fetch).
#[derive(Clone, Copy, Default)]
struct VHot {
    remap: u32,
    mark: u32,
    valence: u32,
    lock: u32,
}

#[inline]
fn prefetch<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: prefetch is a hint and never faults, even for invalid addresses.
    unsafe {
        std::arch::x86_64::_mm_prefetch(p as *const i8, std::arch::x86_64::_MM_HINT_T0);
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

#[inline]
fn prefetch_cand(edges: &[Cand], i: usize, vh: &[VHot], adj: &Adjacency, st: &State, tris: &[[u32; 3]]) {
    // stage 1: per-vertex records
    if let Some(c) = edges.get(i + 12) {
        for v in [c.a as usize, c.b as usize] {
            prefetch(vh.as_ptr().wrapping_add(v));
            prefetch(adj.offsets.as_ptr().wrapping_add(v));
            prefetch(st.pos.as_ptr().wrapping_add(v));
            let q = st.quad.as_ptr().wrapping_add(v) as *const u8;
            prefetch(q);
            prefetch(q.wrapping_add(64));
        }
    }
    // stage 2: face lists
    if let Some(c) = edges.get(i + 6) {
        for v in [c.a, c.b] {
            let s = adj.offsets[v as usize] as usize;
            prefetch(adj.faces.as_ptr().wrapping_add(s));
        }
    }
    // stage 3: the faces themselves
    if let Some(c) = edges.get(i + 3) {
        for v in [c.a, c.b] {
            for &f in adj.of(v) {
                prefetch(tris.as_ptr().wrapping_add(f as usize));
            }
        }
    }
}

struct State {
    pos: Vec<[f64; 3]>,
    quad: Vec<Quadric>,
    kind: Vec<u8>,
    origin: [f64; 3],
    preserve_boundary: bool,
}

/// Plan for collapsing one edge: `loser` merges into `survivor` which moves to `p`.
#[derive(Clone, Copy)]
struct Plan {
    survivor: u32,
    loser: u32,
    p: [f64; 3],
    /// squared error
    err2: f64,
}

impl State {
    /// `boundary_edge`: the edge (a, b) is a boundary edge (both endpoints are border vertices).
    #[inline]
    fn plan(&self, a: u32, b: u32, boundary_edge: bool) -> Option<Plan> {
        let (ka, kb) = (self.kind[a as usize], self.kind[b as usize]);
        if ka == LOCKED || kb == LOCKED {
            return None;
        }
        let pa = self.pos[a as usize];
        let pb = self.pos[b as usize];
        let q = Quadric::sum(&self.quad[a as usize], &self.quad[b as usize]);
        let org = self.origin;
        let fixed = |survivor: u32, loser: u32, p: [f64; 3]| {
            Some(Plan { survivor, loser, p, err2: q.error2(sub(p, org)) })
        };
        if boundary_edge {
            if self.preserve_boundary {
                match (ka == CORNER, kb == CORNER) {
                    (true, true) => return None,
                    (true, false) => return fixed(a, b, pa),
                    (false, true) => return fixed(b, a, pb),
                    _ => {
                        let p = q.segment_optimum(pa, pb, org);
                        return fixed(b, a, p);
                    }
                }
            }
        } else if is_border(ka) {
            if is_border(kb) {
                return None; // chord between two boundary vertices
            }
            return fixed(a, b, pa);
        } else if is_border(kb) {
            return fixed(b, a, pb);
        }
        // general placement
        if let Some(o) = q.optimum() {
            let o = [o[0] + org[0], o[1] + org[1], o[2] + org[2]];
            let mid = [(pa[0] + pb[0]) * 0.5, (pa[1] + pb[1]) * 0.5, (pa[2] + pb[2]) * 0.5];
            let e = sub(pb, pa);
            let off = sub(o, mid);
            if dot(off, off) <= dot(e, e) {
                return fixed(b, a, o);
            }
        }
        fixed(b, a, q.segment_optimum(pa, pb, org))
    }
}

/// A candidate collapse: edge (a, b), boundary flag, error (f32, for ranking only).
#[derive(Clone, Copy, Default)]
struct Cand {
    a: u32,
    b: u32,
    /// squared error, for ranking
    err: f32,
    boundary: u32,
}

/// Stable LSD radix sort of candidates by the top 22 bits of their non-negative f32 errors.
fn radix_sort(c: &mut Vec<Cand>, tmp: &mut Vec<Cand>) {
    let n = c.len();
    tmp.clear();
    tmp.resize(n, Cand::default());
    let k = |x: &Cand| x.err.to_bits() >> 9; // 22 bits (sign bit is zero)
    for shift in [0u32, 11] {
        let mut hist = vec![0u32; 2049];
        for x in c.iter() {
            hist[((k(x) >> shift) & 2047) as usize + 1] += 1;
        }
        for b in 0..2048 {
            hist[b + 1] += hist[b];
        }
        for x in c.iter() {
            let b = ((k(x) >> shift) & 2047) as usize;
            tmp[hist[b] as usize] = *x;
            hist[b] += 1;
        }
        std::mem::swap(c, tmp);
    }
}

/// Per pass, only collapses with a squared error up to this factor times the squared error of
/// the `goal / 2`-th cheapest candidate are taken: 1.5 (as meshoptimizer) in the sorted sweep,
/// 9 (3× in distance) in the locally-dominant rounds: fewer passes for a little accuracy
/// (hm1024 → 20,931 faces: Hausdorff 0.0106 % of the diagonal vs 0.0076 % with 1.5; unbounded
/// is 10× worse).
const SORTED_GOAL_FACTOR: f32 = 1.5;
const ROUNDS_GOAL_FACTOR: f32 = 9.0;

/// Error value below which about `rank` candidates lie (16-bit histogram of the f32 bits).
fn quantile(c: &[Cand], rank: usize) -> f32 {
    if rank >= c.len() {
        return f32::INFINITY;
    }
    let mut hist = vec![0u32; 1 << 16];
    for x in c {
        hist[(x.err.to_bits() >> 15) as usize] += 1;
    }
    let mut acc = 0usize;
    for (b, &h) in hist.iter().enumerate() {
        acc += h as usize;
        if acc > rank {
            return f32::from_bits(((b as u32) << 15) | 0x7fff);
        }
    }
    f32::INFINITY
}

/// Mutable bookkeeping shared by the collapse loops.
struct Ctx<'a> {
    pass: u32,
    /// squared error bound
    max_error2: f64,
    stamp: &'a mut u32,
    losers: &'a mut Vec<u32>,
    report: &'a mut SimplifyReport,
}

/// Check and perform one collapse; returns the number of faces removed.
fn try_collapse(
    st: &mut State,
    vh: &mut [VHot],
    adj: &Adjacency,
    tris: &[[u32; 3]],
    c: &Cand,
    ctx: &mut Ctx<'_>,
) -> Option<usize> {
    let plan = st.plan(c.a, c.b, c.boundary != 0)?;
    if plan.err2 > ctx.max_error2 {
        return None;
    }
    *ctx.stamp = ctx.stamp.wrapping_add(2);
    if *ctx.stamp < 2 {
        vh.iter_mut().for_each(|m| m.mark = 0);
        *ctx.stamp = 2;
    }
    match check_collapse(st, adj, tris, vh, *ctx.stamp, &plan) {
        Check::Ok(shared, opp) => {
            let (s, l) = (plan.survivor as usize, plan.loser as usize);
            vh[l].remap = plan.survivor;
            st.pos[s] = plan.p;
            let ql = st.quad[l];
            st.quad[s].add(&ql);
            vh[s].valence = vh[s].valence + vh[l].valence - 2 * shared as u32;
            for &o in &opp[..shared] {
                vh[o as usize].valence -= 1;
            }
            vh[s].lock = ctx.pass;
            vh[l].lock = ctx.pass;
            ctx.losers.push(plan.loser);
            ctx.report.collapses += 1;
            let err = plan.err2.sqrt();
            if err > ctx.report.max_collapse_error {
                ctx.report.max_collapse_error = err;
            }
            Some(shared)
        }
        Check::Flip => {
            ctx.report.rejected_flips += 1;
            None
        }
        Check::Topology => None,
    }
}

/// Simplify a triangle mesh by quadric-error edge collapses.
///
/// Returns compacted positions and triangles (orientation preserved) and a report.
pub fn simplify(
    positions: &[[f64; 3]],
    triangles: &[[u32; 3]],
    options: &SimplifyOptions,
) -> Result<SimplifyOutput, SimplifyError> {
    if positions.is_empty() || triangles.is_empty() {
        return Err(SimplifyError::EmptyMesh);
    }
    if positions.len() > u32::MAX as usize - 1 {
        return Err(SimplifyError::TooManyVertices { count: positions.len() });
    }
    if let Some(v) = positions.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
        return Err(SimplifyError::NonFiniteCoordinate { vertex: v });
    }
    let nv = positions.len();
    for (f, t) in triangles.iter().enumerate() {
        for &i in t {
            if i as usize >= nv {
                return Err(SimplifyError::IndexOutOfRange { face: f, index: i, vertex_count: nv });
            }
        }
    }
    let input_faces = triangles.len();
    let target = options.target_faces.unwrap_or(0);
    let mut report = SimplifyReport { input_faces, ..Default::default() };
    if target >= input_faces {
        report.output_faces = input_faces;
        report.output_vertices = nv;
        return Ok((positions.to_vec(), triangles.to_vec(), report));
    }
    let max_error2 = options.max_error.map_or(f64::INFINITY, |e| e * e);

    let mut tris: Vec<[u32; 3]> =
        triangles.iter().copied().filter(|t| t[0] != t[1] && t[1] != t[2] && t[2] != t[0]).collect();
    report.dropped_degenerate_faces = input_faces - tris.len();
    // compact vertices to those referenced
    let mut pos: Vec<[f64; 3]> = Vec::new();
    compact_vertices(&mut tris, nv, |old_to_new| {
        pos = vec![[0.0; 3]; old_to_new.iter().filter(|&&x| x != u32::MAX).count()];
        for (o, &nw) in old_to_new.iter().enumerate() {
            if nw != u32::MAX {
                pos[nw as usize] = positions[o];
            }
        }
    });
    let n = pos.len();

    let mut adj = Adjacency { offsets: Vec::new(), faces: Vec::new() };
    Adjacency::build(n, &tris, &mut adj);

    let mut st = build_state(pos, &tris, &adj, options.preserve_boundary);
    report.locked_vertices = st.kind.iter().filter(|&&k| k == LOCKED).count();

    let mut valence = vec![0u32; n];
    for v in 0..n {
        valence[v] = adj.offsets[v + 1] - adj.offsets[v];
    }

    // --- passes
    let mut vh: Vec<VHot> =
        (0..n).map(|v| VHot { remap: v as u32, mark: 0, valence: valence[v], lock: 0 }).collect();
    let mut mark_stamp = 0u32;
    let mut pass = 0u32;
    let mut edges: Vec<Cand> = Vec::new();
    let mut live: Vec<u32> = Vec::new();
    let mut parts: Vec<Vec<Cand>> = Vec::new();
    const GEN_CHUNK: usize = 1 << 14;
    let mut best: Vec<u64> = Vec::new();
    let mut tmp: Vec<Cand> = Vec::new();
    let mut losers: Vec<u32> = Vec::new();
    let mut first = true;
    while tris.len() > target {
        pass += 1;
        if !first {
            Adjacency::build(st.pos.len(), &tris, &mut adj);
        }
        first = false;
        // candidate edges with their errors
        edges.clear();
        {
            let stv = &st;
            let kind = &st.kind;
            let adj = &adj;
            let tris_r = &tris;
            parts.resize_with(tris.len().div_ceil(GEN_CHUNK), Vec::new);
            tris.par_chunks(GEN_CHUNK).zip(parts.par_iter_mut()).for_each(|(ch, out)| {
                out.clear();
                for t in ch {
                    for k in 0..3 {
                        let (a, b) = (t[k], t[(k + 1) % 3]);
                        let (ka, kb) = (kind[a as usize], kind[b as usize]);
                        if ka == LOCKED || kb == LOCKED {
                            continue;
                        }
                        let boundary = if is_border(ka) && is_border(kb) {
                            if has_half_edge(adj, tris_r, b, a) {
                                continue;
                            }
                            true
                        } else if a < b {
                            false
                        } else {
                            continue;
                        };
                        if let Some(p) = stv.plan(a, b, boundary) {
                            out.push(Cand { a, b, err: p.err2 as f32, boundary: boundary as u32 });
                        }
                    }
                }
            });
            let parts = &parts[..tris.len().div_ceil(GEN_CHUNK)];
            let total: usize = parts.iter().map(|p| p.len()).sum();
            edges.reserve(total);
            for p in parts {
                edges.extend_from_slice(p);
            }
        }
        if edges.is_empty() {
            break;
        }
        let goal = tris.len() - target; // faces still to remove
        let edge_goal = goal / 2;
        let mut removed = 0usize;
        let mut pass_collapses = 0usize;
        losers.clear();
        let mut ctx =
            Ctx { pass, max_error2, stamp: &mut mark_stamp, losers: &mut losers, report: &mut report };
        // Far from the target: locally-dominant rounds in memory order (cache friendly, the same
        // matching as the greedy sorted sweep up to the order of flip checks). Near the target:
        // a greedy sweep over the sorted candidates so the budget is spent on the cheapest.
        let rounds_mode = tris.len() > 8 * target.max(1) && edges.len() > 100_000;
        if rounds_mode {
            let thr = quantile(&edges, edge_goal) * ROUNDS_GOAL_FACTOR;
            let cap = if max_error2.is_finite() { (max_error2 * (1.0 + 2e-5)) as f32 } else { f32::INFINITY };
            let thr = thr.min(cap);
            live.clear();
            live.extend((0..edges.len() as u32).filter(|&i| edges[i as usize].err <= thr));
            if best.len() < st.pos.len() {
                best.resize(st.pos.len(), u64::MAX);
            }
            while !live.is_empty() && removed < goal {
                for &ci in &live {
                    let c = &edges[ci as usize];
                    let key = ((c.err.to_bits() as u64) << 32) | ci as u64;
                    let (a, b) = (c.a as usize, c.b as usize);
                    best[a] = best[a].min(key);
                    best[b] = best[b].min(key);
                }
                let mut kept = 0usize;
                let mut dominant = 0usize;
                for li in 0..live.len() {
                    let ci = live[li];
                    let c = edges[ci as usize];
                    let (a, b) = (c.a as usize, c.b as usize);
                    if vh[a].lock == pass || vh[b].lock == pass {
                        continue;
                    }
                    let key = ((c.err.to_bits() as u64) << 32) | ci as u64;
                    if best[a] == key && best[b] == key {
                        dominant += 1;
                        if removed < goal
                            && let Some(r) = try_collapse(&mut st, &mut vh, &adj, &tris, &c, &mut ctx)
                        {
                            removed += r;
                            pass_collapses += 1;
                        }
                    } else {
                        live[kept] = ci;
                        kept += 1;
                    }
                }
                for &ci in &live {
                    let c = &edges[ci as usize];
                    best[c.a as usize] = u64::MAX;
                    best[c.b as usize] = u64::MAX;
                }
                live.truncate(kept);
                if dominant == 0 {
                    break;
                }
            }
        } else {
            radix_sort(&mut edges, &mut tmp);
            let error_goal = if edge_goal < edges.len() {
                edges[edge_goal].err * SORTED_GOAL_FACTOR
            } else {
                f32::INFINITY
            };
            for (ci, c) in edges.iter().enumerate() {
                let e = c.err;
                if e == f32::INFINITY {
                    break;
                }
                if e as f64 > max_error2 * (1.0 + 2e-5) {
                    break;
                }
                if removed >= goal {
                    break;
                }
                if e > error_goal && removed > goal / 10 {
                    break;
                }
                prefetch_cand(&edges, ci, &vh, &adj, &st, &tris);
                if vh[c.a as usize].lock == pass || vh[c.b as usize].lock == pass {
                    continue;
                }
                if let Some(r) = try_collapse(&mut st, &mut vh, &adj, &tris, c, &mut ctx) {
                    removed += r;
                    pass_collapses += 1;
                }
            }
        }
        if pass_collapses == 0 {
            break;
        }
        // apply remap, drop collapsed faces
        tris.retain_mut(|t| {
            for v in t.iter_mut() {
                *v = vh[*v as usize].remap;
            }
            t[0] != t[1] && t[1] != t[2] && t[2] != t[0]
        });
        for &l in &losers {
            vh[l as usize].remap = l;
        }
        // compact vertex arrays when many are gone
        let live = st.pos.len() - losers.len();
        if live * 2 < st.pos.len() || (st.pos.len() > 4096 && live * 10 < st.pos.len() * 8) {
            // in place: new indices never exceed old ones
            compact_vertices(&mut tris, st.pos.len(), |old_to_new| {
                let mut m = 0;
                for (o, &nw) in old_to_new.iter().enumerate() {
                    if nw != u32::MAX {
                        let nw = nw as usize;
                        st.pos[nw] = st.pos[o];
                        st.quad[nw] = st.quad[o];
                        st.kind[nw] = st.kind[o];
                        vh[nw] = VHot { remap: nw as u32, mark: 0, valence: vh[o].valence, lock: 0 };
                        m = nw + 1;
                    }
                }
                st.pos.truncate(m);
                st.quad.truncate(m);
                st.kind.truncate(m);
                vh.truncate(m);
            });
            best.clear();
        }
    }

    // final compaction
    compact_vertices(&mut tris, st.pos.len(), |old_to_new| {
        let m = old_to_new.iter().filter(|&&x| x != u32::MAX).count();
        let mut pos = vec![[0.0; 3]; m];
        for (o, &nw) in old_to_new.iter().enumerate() {
            if nw != u32::MAX {
                pos[nw as usize] = st.pos[o];
            }
        }
        st.pos = pos;
    });
    report.output_faces = tris.len();
    report.output_vertices = st.pos.len();
    Ok((st.pos, tris, report))
}

/// The collapse state of a mesh: vertex kinds (interior, border, corner, locked), area-weighted plane
/// quadrics with the boundary's constraint planes, relative to the bounding-box centre.
fn build_state(pos: Vec<[f64; 3]>, tris: &[[u32; 3]], adj: &Adjacency, preserve_boundary: bool) -> State {
    let n = pos.len();
    // --- classify vertices, collect boundary half-edges (from, to, face)
    let classify = |v: usize, buf: &mut Vec<(u32, u8, u32)>, bedges: &mut Vec<(u32, u32, u32)>| -> u8 {
        buf.clear();
        let vv = v as u32;
        for &f in adj.of(vv) {
            let t = tris[f as usize];
            let k = if t[0] == vv {
                0
            } else if t[1] == vv {
                1
            } else {
                2
            };
            buf.push((t[(k + 1) % 3], 1, f)); // out edge v -> next
            buf.push((t[(k + 2) % 3], 0, f)); // in edge prev -> v
        }
        buf.sort_unstable();
        let mut locked = false;
        let mut nb = 0;
        let mut i = 0;
        while i < buf.len() {
            let mut j = i;
            let (mut o, mut inn) = (0, 0);
            while j < buf.len() && buf[j].0 == buf[i].0 {
                if buf[j].1 == 1 {
                    o += 1
                } else {
                    inn += 1
                }
                j += 1;
            }
            if o > 1 || inn > 1 {
                locked = true;
            } else if o + inn == 1 {
                nb += 1;
                if o == 1 {
                    bedges.push((vv, buf[i].0, buf[i].2));
                }
            }
            i = j;
        }
        if locked || (nb != 0 && nb != 2) {
            LOCKED
        } else if nb == 2 {
            BORDER
        } else {
            INTERIOR
        }
    };
    let chunk = 1 << 14;
    type Part = (Vec<u8>, Vec<(u32, u32, u32)>);
    let parts: Vec<Part> = (0..n.div_ceil(chunk))
        .into_par_iter()
        .map(|c| {
            let mut buf = Vec::new();
            let mut be = Vec::new();
            let ks = (c * chunk..((c + 1) * chunk).min(n)).map(|v| classify(v, &mut buf, &mut be)).collect();
            (ks, be)
        })
        .collect();
    let mut kind = Vec::with_capacity(n);
    let mut bedges = Vec::new();
    for (k, b) in parts {
        kind.extend(k);
        bedges.extend(b);
    }

    // --- quadrics, built relative to the bounding-box centre for precision
    let origin = {
        let mut mn = [f64::INFINITY; 3];
        let mut mx = [f64::NEG_INFINITY; 3];
        for v in &pos {
            for k in 0..3 {
                mn[k] = mn[k].min(v[k]);
                mx[k] = mx[k].max(v[k]);
            }
        }
        [(mn[0] + mx[0]) * 0.5, (mn[1] + mx[1]) * 0.5, (mn[2] + mx[2]) * 0.5]
    };
    let mut quad = vec![Quadric::default(); n];
    for t in tris {
        let (p0, p1, p2) = (pos[t[0] as usize], pos[t[1] as usize], pos[t[2] as usize]);
        let nrm = tri_normal(p0, p1, p2);
        let len = dot(nrm, nrm).sqrt();
        if len > 0.0 {
            let u = [nrm[0] / len, nrm[1] / len, nrm[2] / len];
            let area = 0.5 * len;
            let q = Quadric::from_plane(u, -dot(u, sub(p0, origin)), area, area);
            for &v in t {
                quad[v as usize].add(&q);
            }
        }
    }
    let bweight = if preserve_boundary { BOUNDARY_WEIGHT } else { 1.0 };
    for &(a, b, f) in &bedges {
        let t = tris[f as usize];
        let (p0, p1, p2) = (pos[t[0] as usize], pos[t[1] as usize], pos[t[2] as usize]);
        let fnrm = tri_normal(p0, p1, p2);
        let (pa, pb) = (pos[a as usize], pos[b as usize]);
        let e = sub(pb, pa);
        let m = cross(e, fnrm);
        let ml = dot(m, m).sqrt();
        if ml > 0.0 {
            let u = [m[0] / ml, m[1] / ml, m[2] / ml];
            let q = Quadric::from_plane(u, -dot(u, sub(pa, origin)), bweight * dot(e, e), 0.0);
            quad[a as usize].add(&q);
            quad[b as usize].add(&q);
        }
    }
    // corners
    if preserve_boundary {
        let mut prev = vec![u32::MAX; n];
        let mut next = vec![u32::MAX; n];
        for &(a, b, _) in &bedges {
            next[a as usize] = b;
            prev[b as usize] = a;
        }
        for v in 0..n {
            if kind[v] == BORDER && prev[v] != u32::MAX && next[v] != u32::MAX {
                let d1 = sub(pos[v], pos[prev[v] as usize]);
                let d2 = sub(pos[next[v] as usize], pos[v]);
                let l = (dot(d1, d1) * dot(d2, d2)).sqrt();
                let c = dot(d1, d2);
                if c.is_nan() || c <= CORNER_COS * l {
                    kind[v] = CORNER;
                }
            }
        }
    }
    drop(bedges);
    State { pos, quad, kind, origin, preserve_boundary }
}

/// Renumber the vertices referenced by `tris` in increasing old-index order; `apply` receives
/// the old → new map (`u32::MAX` for unreferenced vertices) to permute vertex attributes.
fn compact_vertices(tris: &mut [[u32; 3]], n: usize, apply: impl FnOnce(&[u32])) {
    let mut map = vec![u32::MAX; n];
    for t in tris.iter() {
        for &v in t {
            map[v as usize] = 0;
        }
    }
    let mut next = 0u32;
    for m in map.iter_mut() {
        if *m == 0 {
            *m = next;
            next += 1;
        }
    }
    for t in tris.iter_mut() {
        for v in t.iter_mut() {
            *v = map[*v as usize];
        }
    }
    apply(&map);
}

enum Check {
    Ok(usize, [u32; 2]),
    Flip,
    Topology,
}

#[inline]
fn live_face(tris: &[[u32; 3]], vh: &[VHot], f: u32) -> Option<[u32; 3]> {
    let t = tris[f as usize];
    let r = [vh[t[0] as usize].remap, vh[t[1] as usize].remap, vh[t[2] as usize].remap];
    if r[0] == r[1] || r[1] == r[2] || r[2] == r[0] { None } else { Some(r) }
}

fn check_collapse(
    st: &State,
    adj: &Adjacency,
    tris: &[[u32; 3]],
    vh: &mut [VHot],
    stamp: u32,
    plan: &Plan,
) -> Check {
    let (a, b) = (plan.loser, plan.survivor);
    // neighbours of a
    for &f in adj.of(a) {
        if let Some(t) = live_face(tris, vh, f) {
            for &v in &t {
                vh[v as usize].mark = stamp;
            }
        }
    }
    let mut shared = 0usize;
    let mut opp = [u32::MAX; 2];
    let mut common = 0usize;
    for &f in adj.of(b) {
        if let Some(t) = live_face(tris, vh, f) {
            let has_a = t.contains(&a);
            if has_a {
                if shared == 2 {
                    return Check::Topology;
                }
                opp[shared] = t[0] ^ t[1] ^ t[2] ^ a ^ b;
                shared += 1;
            }
            for &v in &t {
                if v != a && v != b && vh[v as usize].mark == stamp {
                    vh[v as usize].mark = stamp + 1;
                    common += 1;
                }
            }
        }
    }
    if shared == 0 || common != shared {
        return Check::Topology;
    }
    // valence
    let min_val = |v: u32| if is_border(st.kind[v as usize]) { 1 } else { 3 };
    for &c in &opp[..shared] {
        if vh[c as usize].valence - 1 < min_val(c) {
            return Check::Topology;
        }
    }
    let sv = vh[a as usize].valence + vh[b as usize].valence - 2 * shared as u32;
    if sv < min_val(b) {
        return Check::Topology;
    }
    // flips
    let p = plan.p;
    for (v, moved) in [(a, true), (b, p != st.pos[b as usize])] {
        if !moved {
            continue;
        }
        for &f in adj.of(v) {
            let Some(t) = live_face(tris, vh, f) else { continue };
            if t.contains(&a) && t.contains(&b) {
                continue;
            }
            let q = [st.pos[t[0] as usize], st.pos[t[1] as usize], st.pos[t[2] as usize]];
            let n_old = tri_normal(q[0], q[1], q[2]);
            let mut r = q;
            for k in 0..3 {
                if t[k] == a || t[k] == b {
                    r[k] = p;
                }
            }
            let n_new = tri_normal(r[0], r[1], r[2]);
            let lo = dot(n_old, n_old);
            let ln = dot(n_new, n_new);
            if lo > 0.0 {
                if ln.is_nan() || ln <= lo * 1e-12 {
                    return Check::Flip;
                }
                if dot(n_old, n_new) < FLIP_COS * (lo * ln).sqrt() {
                    return Check::Flip;
                }
            }
        }
    }
    Check::Ok(shared, opp)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::collections::HashMap;

    pub(crate) fn icosphere(subdiv: usize) -> MeshBuf {
        let t = (1.0 + 5f64.sqrt()) / 2.0;
        let mut p: Vec<[f64; 3]> = vec![
            [-1.0, t, 0.0],
            [1.0, t, 0.0],
            [-1.0, -t, 0.0],
            [1.0, -t, 0.0],
            [0.0, -1.0, t],
            [0.0, 1.0, t],
            [0.0, -1.0, -t],
            [0.0, 1.0, -t],
            [t, 0.0, -1.0],
            [t, 0.0, 1.0],
            [-t, 0.0, -1.0],
            [-t, 0.0, 1.0],
        ];
        let mut f: Vec<[u32; 3]> = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        for _ in 0..subdiv {
            let mut cache: HashMap<(u32, u32), u32> = HashMap::new();
            let mut mid = |a: u32, b: u32, p: &mut Vec<[f64; 3]>| {
                *cache.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    let (x, y) = (p[a as usize], p[b as usize]);
                    p.push([(x[0] + y[0]) / 2.0, (x[1] + y[1]) / 2.0, (x[2] + y[2]) / 2.0]);
                    (p.len() - 1) as u32
                })
            };
            let mut nf = Vec::new();
            for t in &f {
                let a = mid(t[0], t[1], &mut p);
                let b = mid(t[1], t[2], &mut p);
                let c = mid(t[2], t[0], &mut p);
                nf.extend([[t[0], a, c], [t[1], b, a], [t[2], c, b], [a, b, c]]);
            }
            f = nf;
        }
        for v in p.iter_mut() {
            let l = dot(*v, *v).sqrt();
            *v = [v[0] / l, v[1] / l, v[2] / l];
        }
        (p, f)
    }

    /// Grid over the unit square with `n × n` quads and height `h(x, y)`.
    pub(crate) fn grid(n: usize, h: impl Fn(f64, f64) -> f64) -> MeshBuf {
        let mut p = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                let (x, y) = (i as f64 / n as f64, j as f64 / n as f64);
                p.push([x, y, h(x, y)]);
            }
        }
        let w = (n + 1) as u32;
        let mut t = Vec::new();
        for j in 0..n as u32 {
            for i in 0..n as u32 {
                let v = j * w + i;
                t.push([v, v + 1, v + w + 1]);
                t.push([v, v + w + 1, v + w]);
            }
        }
        (p, t)
    }

    fn bumpy(x: f64, y: f64) -> f64 {
        0.08 * (6.0 * x).sin() * (5.0 * y).cos() + 0.03 * (17.0 * x * y).sin()
    }

    pub(crate) type MeshBuf = (Vec<[f64; 3]>, Vec<[u32; 3]>);

    fn load_obj(path: &str) -> Option<MeshBuf> {
        let s = std::fs::read_to_string(path).ok()?;
        let (mut p, mut t) = (Vec::new(), Vec::new());
        for l in s.lines() {
            let mut it = l.split_whitespace();
            match it.next() {
                Some("v") => {
                    let c: Vec<f64> = it.take(3).map(|x| x.parse().unwrap()).collect();
                    p.push([c[0], c[1], c[2]]);
                }
                Some("f") => {
                    let idx: Vec<u32> =
                        it.map(|x| x.split('/').next().unwrap().parse::<u32>().unwrap() - 1).collect();
                    for k in 1..idx.len() - 1 {
                        t.push([idx[0], idx[k], idx[k + 1]]);
                    }
                }
                _ => {}
            }
        }
        Some((p, t))
    }

    /// (undirected edge → face count, directed half-edge → count)
    type EdgeMap = HashMap<(u32, u32), usize>;

    fn edge_counts(t: &[[u32; 3]]) -> (EdgeMap, EdgeMap) {
        let mut und = HashMap::new();
        let mut dir = HashMap::new();
        for f in t {
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                *und.entry((a.min(b), a.max(b))).or_insert(0) += 1;
                *dir.entry((a, b)).or_insert(0) += 1;
            }
        }
        (und, dir)
    }

    pub(crate) fn assert_closed_manifold_oriented(p: &[[f64; 3]], t: &[[u32; 3]]) {
        let (und, dir) = edge_counts(t);
        for (e, c) in &und {
            assert_eq!(*c, 2, "edge {e:?} used by {c} faces");
        }
        for (e, c) in &dir {
            assert_eq!(*c, 1, "half-edge {e:?} used {c} times: inconsistent orientation");
            assert!(dir.contains_key(&(e.1, e.0)), "half-edge {e:?} has no twin");
        }
        for f in t {
            assert!(f.iter().all(|&i| (i as usize) < p.len()));
            assert!(f[0] != f[1] && f[1] != f[2] && f[0] != f[2]);
        }
        // every vertex is used (compacted output) and its fan is a single disc
        let mut used = vec![false; p.len()];
        t.iter().flatten().for_each(|&i| used[i as usize] = true);
        assert!(used.iter().all(|&u| u), "output is not compacted");
        // Euler characteristic of a sphere-like closed surface is even
        let chi = p.len() as i64 - und.len() as i64 + t.len() as i64;
        assert!(chi % 2 == 0 && chi <= 2, "Euler characteristic {chi}");
    }

    pub(crate) fn signed_volume(p: &[[f64; 3]], t: &[[u32; 3]]) -> f64 {
        t.iter().map(|f| dot(p[f[0] as usize], cross(p[f[1] as usize], p[f[2] as usize])) / 6.0).sum()
    }

    fn opts(target: usize) -> SimplifyOptions {
        SimplifyOptions { target_faces: Some(target), ..Default::default() }
    }

    #[test]
    fn icosphere_stays_closed_and_hits_budget() {
        let (p, t) = icosphere(4); // 5120 faces
        let vol0 = signed_volume(&p, &t);
        for target in [2000, 500, 100, 40] {
            let (op, ot, rep) = simplify(&p, &t, &opts(target)).unwrap();
            assert!(ot.len() <= target && ot.len() + 2 >= target, "target {target}, got {}", ot.len());
            assert_eq!(rep.output_faces, ot.len());
            assert_eq!(rep.output_vertices, op.len());
            assert_closed_manifold_oriented(&op, &ot);
            let vol = signed_volume(&op, &ot);
            assert!(vol > 0.0 && vol0 > 0.0, "orientation must be preserved");
            let h = crate::simplify::hausdorff::hausdorff((&p, &t), (&op, &ot), 20_000);
            assert!(h.symmetric < 0.3, "target {target}: hausdorff {}", h.symmetric);
        }
    }

    #[test]
    fn bunny_stays_closed_and_hits_budget() {
        let path = "/work/shared/data/bunny/bunny.obj";
        let Some((p, t)) = load_obj(path) else {
            println!("skipping: {path} not found");
            return;
        };
        let (op, ot, rep) = simplify(&p, &t, &opts(500)).unwrap();
        assert!(ot.len() <= 500 && ot.len() >= 498, "got {}", ot.len());
        assert_eq!(rep.input_faces, t.len());
        assert_closed_manifold_oriented(&op, &ot);
        assert!(signed_volume(&op, &ot) * signed_volume(&p, &t) > 0.0);
    }

    fn torus(nu: u32, nv: u32) -> MeshBuf {
        let mut p = Vec::new();
        for j in 0..nv {
            for i in 0..nu {
                let (u, v) = (
                    i as f64 / nu as f64 * std::f64::consts::TAU,
                    j as f64 / nv as f64 * std::f64::consts::TAU,
                );
                let r = 1.0 + 0.35 * v.cos();
                p.push([r * u.cos(), r * u.sin(), 0.35 * v.sin()]);
            }
        }
        let mut t = Vec::new();
        for j in 0..nv {
            for i in 0..nu {
                let (a, b) = (j * nu + i, j * nu + (i + 1) % nu);
                let (c, d) = (((j + 1) % nv) * nu + (i + 1) % nu, ((j + 1) % nv) * nu + i);
                t.push([a, b, c]);
                t.push([a, c, d]);
            }
        }
        (p, t)
    }

    #[test]
    fn topology_is_preserved_under_extreme_reduction() {
        // genus 1: the link condition must keep the handle (Euler characteristic 0)
        let (p, t) = torus(48, 24);
        for target in [200, 60, 0] {
            let (op, ot, _) = simplify(&p, &t, &opts(target)).unwrap();
            assert_closed_manifold_oriented(&op, &ot);
            let (und, _) = edge_counts(&ot);
            let chi = op.len() as i64 - und.len() as i64 + ot.len() as i64;
            assert_eq!(chi, 0, "target {target}: torus lost its handle ({} faces)", ot.len());
            if target > 0 {
                assert!(ot.len() <= target && ot.len() + 2 >= target, "got {}", ot.len());
            }
        }
        // a sphere collapses to at most a few faces but stays a closed 2-manifold
        let (p, t) = icosphere(3);
        let (op, ot, _) = simplify(&p, &t, &opts(0)).unwrap();
        assert!(ot.len() <= 8, "{} faces left", ot.len());
        assert_closed_manifold_oriented(&op, &ot);
    }

    #[test]
    fn open_grid_keeps_rectangular_outline() {
        let (p, t) = grid(40, bumpy);
        let (op, ot, rep) = simplify(&p, &t, &opts(300)).unwrap();
        assert!(ot.len() <= 300 && ot.len() >= 298, "got {}", ot.len());
        assert_eq!(rep.locked_vertices, 0);
        let (und, _) = edge_counts(&ot);
        let on_side = |v: [f64; 3]| [v[0] == 0.0, v[0] == 1.0, v[1] == 0.0, v[1] == 1.0];
        let mut boundary_len = 0.0;
        for (&(a, b), &c) in &und {
            assert!(c <= 2, "non-manifold edge");
            if c == 1 {
                let (pa, pb) = (op[a as usize], op[b as usize]);
                let (sa, sb) = (on_side(pa), on_side(pb));
                assert!(sa.iter().any(|&s| s), "boundary vertex {pa:?} left the outline");
                assert!(
                    (0..4).any(|k| sa[k] && sb[k]),
                    "boundary edge {pa:?}-{pb:?} cuts across the outline"
                );
                boundary_len += ((pa[0] - pb[0]).powi(2) + (pa[1] - pb[1]).powi(2)).sqrt();
            }
        }
        assert!((boundary_len - 4.0).abs() < 1e-12, "outline length {boundary_len}");
        for corner in [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]] {
            let z = bumpy(corner[0], corner[1]);
            assert!(
                op.iter().any(|v| v[0] == corner[0] && v[1] == corner[1] && v[2] == z),
                "corner {corner:?} moved"
            );
        }
        // same orientation (+z up) everywhere: no face flipped
        for f in &ot {
            let n = tri_normal(op[f[0] as usize], op[f[1] as usize], op[f[2] as usize]);
            assert!(n[2] > 0.0, "face {f:?} flipped");
        }
    }

    #[test]
    fn no_flips_on_curved_mesh() {
        // a wavy sphere: curved and concave in places
        let (mut p, t) = icosphere(4);
        for v in p.iter_mut() {
            let r = 1.0 + 0.15 * (5.0 * v[0]).sin() * (4.0 * v[1]).cos() * (3.0 * v[2] + 1.0).sin();
            *v = [v[0] * r, v[1] * r, v[2] * r];
        }
        let centroid = |p: &[[f64; 3]], f: &[u32; 3]| {
            let (a, b, c) = (p[f[0] as usize], p[f[1] as usize], p[f[2] as usize]);
            [(a[0] + b[0] + c[0]) / 3.0, (a[1] + b[1] + c[1]) / 3.0, (a[2] + b[2] + c[2]) / 3.0]
        };
        for target in [1500, 400] {
            let (op, ot, _) = simplify(&p, &t, &opts(target)).unwrap();
            assert_closed_manifold_oriented(&op, &ot);
            for f in &ot {
                let c = centroid(&op, f);
                let n = tri_normal(op[f[0] as usize], op[f[1] as usize], op[f[2] as usize]);
                // nearest input face by centroid distance
                let g = t
                    .iter()
                    .min_by(|x, y| {
                        let (cx, cy) = (centroid(&p, x), centroid(&p, y));
                        dot(sub(cx, c), sub(cx, c)).total_cmp(&dot(sub(cy, c), sub(cy, c)))
                    })
                    .unwrap();
                let m = tri_normal(p[g[0] as usize], p[g[1] as usize], p[g[2] as usize]);
                assert!(
                    dot(n, m) > 0.0,
                    "target {target}: output face {f:?} flipped against the input surface"
                );
            }
        }
    }

    #[test]
    fn flat_plane_collapses_with_zero_error() {
        let (p, t) = grid(20, |_, _| 0.25);
        let (op, ot, rep) = simplify(&p, &t, &opts(0)).unwrap();
        assert!(ot.len() <= 8, "flat plane kept {} faces", ot.len());
        assert!(rep.max_collapse_error < 1e-12, "{}", rep.max_collapse_error);
        let h = crate::simplify::hausdorff::hausdorff((&p, &t), (&op, &ot), 10_000);
        assert!(h.symmetric < 1e-12, "hausdorff {}", h.symmetric);
        let area: f64 = ot
            .iter()
            .map(|f| 0.5 * tri_normal(op[f[0] as usize], op[f[1] as usize], op[f[2] as usize])[2])
            .sum();
        assert!((area - 1.0).abs() < 1e-12, "area {area}");
    }

    #[test]
    fn budget_above_input_returns_input_unchanged() {
        let (p, t) = grid(5, bumpy);
        let (op, ot, rep) = simplify(&p, &t, &opts(t.len() + 10)).unwrap();
        assert_eq!(op, p);
        assert_eq!(ot, t);
        assert_eq!(rep.collapses, 0);
        assert_eq!(rep.output_faces, t.len());
    }

    #[test]
    fn max_error_stops_early() {
        let (p, t) = grid(40, bumpy);
        let o = |e| SimplifyOptions { target_faces: None, max_error: Some(e), preserve_boundary: true };
        let (_, t_tight, r_tight) = simplify(&p, &t, &o(1e-4)).unwrap();
        let (_, t_loose, r_loose) = simplify(&p, &t, &o(1e-2)).unwrap();
        let (_, t_all, _) = simplify(&p, &t, &opts(0)).unwrap();
        assert!(r_tight.max_collapse_error <= 1e-4);
        assert!(r_loose.max_collapse_error <= 1e-2);
        assert!(t_tight.len() > t_loose.len(), "{} vs {}", t_tight.len(), t_loose.len());
        assert!(t_loose.len() > t_all.len(), "{} vs {}", t_loose.len(), t_all.len());
        assert!(t_tight.len() < t.len());
    }

    #[test]
    fn non_manifold_and_degenerate_input_do_not_panic() {
        let (mut p, mut t) = grid(10, bumpy);
        // a fin: third face on an interior edge (v 60 - v 72 is the diagonal of a quad)
        let (a, b) = (t[100][0], t[100][2]);
        p.push([0.5, 0.5, 1.0]);
        t.push([a, b, (p.len() - 1) as u32]);
        // degenerate faces: repeated index and zero area (collinear)
        t.push([3, 3, 4]);
        p.push([2.0, 2.0, 0.0]);
        p.push([3.0, 3.0, 0.0]);
        p.push([4.0, 4.0, 0.0]);
        let n = p.len() as u32;
        t.push([n - 3, n - 2, n - 1]);
        // duplicate face (same orientation twice)
        t.push(t[10]);
        let (op, ot, rep) = simplify(&p, &t, &opts(20)).unwrap();
        assert!(rep.locked_vertices >= 2, "locked {}", rep.locked_vertices);
        assert_eq!(rep.dropped_degenerate_faces, 1);
        assert!(!ot.is_empty());
        assert!(ot.iter().flatten().all(|&i| (i as usize) < op.len()));
        // the fin survives with its locked vertices
        assert!(op.contains(&p[a as usize]) && op.contains(&p[b as usize]));
        // all degenerate: no panic either
        let r = simplify(&[[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]], &[[0, 1, 2], [0, 0, 1]], &opts(0));
        assert!(r.is_ok());
    }

    #[test]
    fn invalid_input_is_reported() {
        let e = simplify(&[], &[], &opts(0)).unwrap_err();
        assert_eq!(e, SimplifyError::EmptyMesh);
        assert!(e.to_string().contains("empty"));
        let p = [[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let e = simplify(&p, &[[0, 1, 3]], &opts(0)).unwrap_err();
        assert_eq!(e, SimplifyError::IndexOutOfRange { face: 0, index: 3, vertex_count: 3 });
        assert!(e.to_string().contains("vertex 3"));
        let e =
            simplify(&[[0.0; 3], [f64::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]], &[[0, 1, 2]], &opts(0)).unwrap_err();
        assert_eq!(e, SimplifyError::NonFiniteCoordinate { vertex: 1 });
        assert!(e.to_string().contains("non-finite"));
    }

    #[test]
    fn deterministic() {
        let (p, t) = grid(60, bumpy);
        let a = simplify(&p, &t, &opts(500)).unwrap();
        for _ in 0..3 {
            let b = simplify(&p, &t, &opts(500)).unwrap();
            assert_eq!(a.0, b.0);
            assert_eq!(a.1, b.1);
            assert_eq!(a.2, b.2);
        }
    }

    #[test]
    fn open_grid_without_boundary_preservation_is_valid() {
        let (p, t) = grid(30, bumpy);
        let o = SimplifyOptions { target_faces: Some(100), max_error: None, preserve_boundary: false };
        let (op, ot, _) = simplify(&p, &t, &o).unwrap();
        assert!(ot.len() <= 100 && ot.len() >= 98, "{}", ot.len());
        let (und, dir) = edge_counts(&ot);
        assert!(und.values().all(|&c| c <= 2));
        assert!(dir.values().all(|&c| c == 1));
        assert!(ot.iter().flatten().all(|&i| (i as usize) < op.len()));
    }
}

//! Adaptive triangulation of a height field by greedy Delaunay insertion (a TIN).
//!
//! Garland and Heckbert, *Fast polygonal approximation of terrains and height fields* (1995): start from the
//! corners, then repeatedly insert the grid sample with the largest vertical error, until no sample is
//! farther than the tolerance from the surface. The Delaunay triangulation is `spade`'s. Every triangle made
//! by an insertion has the new point as a corner, so only the triangles around it are rescanned for their
//! worst sample; a heap keyed by error, with a version per face to skip stale entries, picks the next point.

use crate::error::{Error, ErrorKind, Result};
use crate::math::Real;
use rayon::prelude::*;
use spade::handles::FixedVertexHandle;
use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// A sample of the grid: position in cell coordinates (x = column, y = row) and height.
#[derive(Clone, Copy, Debug)]
struct Sample {
    p: Point2<f64>,
    z: f64,
}

impl HasPosition for Sample {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.p
    }
}

/// A triangulated height field: vertices in cell coordinates with their heights, triangles counter-clockwise
/// in (column, row) coordinates, and the largest remaining vertical error over all samples.
#[derive(Clone, Debug)]
pub struct Tin {
    /// `(column, row, height)` of each vertex (corners of the grid included).
    pub vertices: Vec<[f64; 3]>,
    /// Triangles, counter-clockwise with x = column, y = row.
    pub triangles: Vec<[u32; 3]>,
    /// Largest vertical distance between a sample and the surface.
    pub max_error: Real,
}

#[derive(PartialEq)]
struct Candidate {
    error: f64,
    face: usize,
    version: u32,
    at: (u32, u32),
    /// A corner of the face: where the point location of the insertion starts.
    hint: FixedVertexHandle,
}

impl Eq for Candidate {}

impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Candidate {
    fn cmp(&self, other: &Self) -> Ordering {
        self.error.total_cmp(&other.error).then_with(|| other.at.cmp(&self.at))
    }
}

/// `ceil(v)` as an index, 0 for negative values.
fn ceil_index(v: f64) -> usize {
    if v <= 0.0 {
        return 0;
    }
    let t = v as usize;
    if (t as f64) < v { t + 1 } else { t }
}

/// `floor(v)` as a signed index.
fn floor_index(v: f64) -> i64 {
    let t = v as i64;
    if (t as f64) > v { t - 1 } else { t }
}

/// The largest `|z[k] − (start + slope k)|` of a row and its index, in four independent lanes.
fn row_max_error(row: &[f64], start: f64, slope: f64) -> (f64, usize) {
    let mut m = [f64::NEG_INFINITY; 4];
    let mut at = [0usize; 4];
    let mut plane = [start, start + slope, start + 2.0 * slope, start + 3.0 * slope];
    let step = 4.0 * slope;
    let mut chunks = row.chunks_exact(4);
    let mut base = 0;
    for c in &mut chunks {
        for l in 0..4 {
            let e = (c[l] - plane[l]).abs();
            if e > m[l] {
                m[l] = e;
                at[l] = base + l;
            }
            plane[l] += step;
        }
        base += 4;
    }
    for (l, &zv) in chunks.remainder().iter().enumerate() {
        let e = (zv - plane[l]).abs();
        if e > m[l] {
            m[l] = e;
            at[l] = base + l;
        }
    }
    let mut best = (m[0], at[0]);
    for l in 1..4 {
        if m[l] > best.0 || (m[l] == best.0 && at[l] < best.1) {
            best = (m[l], at[l]);
        }
    }
    best
}

/// Twice the area of a triangle, in cells.
fn area2(t: &[Sample; 3]) -> f64 {
    ((t[1].p.x - t[0].p.x) * (t[2].p.y - t[0].p.y) - (t[1].p.y - t[0].p.y) * (t[2].p.x - t[0].p.x)).abs()
}

/// Twice the total area (in cells) above which the triangles around a new point are scanned in parallel.
const PARALLEL_AREA: f64 = 2.0e5;

/// The worst sample of a triangle: `(error, column, row)`.
fn scan(tri: [Sample; 3], width: usize, height: usize, z: &[f64]) -> Option<(f64, u32, u32)> {
    let [a, b, c] = tri;
    // Plane z = p x + q y + r through the three corners.
    let (ux, uy, uz) = (b.p.x - a.p.x, b.p.y - a.p.y, b.z - a.z);
    let (vx, vy, vz) = (c.p.x - a.p.x, c.p.y - a.p.y, c.z - a.z);
    let det = ux * vy - uy * vx;
    if det.abs() < 1e-12 {
        return None;
    }
    let p = (uz * vy - uy * vz) / det;
    let q = (ux * vz - uz * vx) / det;
    let r = a.z - p * a.p.x - q * a.p.y;
    // Walk the rows between the long edge (top to bottom vertex) and the two short ones.
    let mut v = [a.p, b.p, c.p];
    v.sort_by(|m, n| m.y.total_cmp(&n.y));
    let [v0, v1, v2] = v;
    if v2.y <= v0.y {
        return None;
    }
    let inv_long = (v2.x - v0.x) / (v2.y - v0.y);
    let inv_01 = if v1.y > v0.y { (v1.x - v0.x) / (v1.y - v0.y) } else { 0.0 };
    let inv_12 = if v2.y > v1.y { (v2.x - v1.x) / (v2.y - v1.y) } else { 0.0 };
    let y0 = ceil_index(v0.y);
    let y1 = (floor_index(v2.y).max(0) as usize).min(height - 1);
    let mut best: Option<(f64, u32, u32)> = None;
    for y in y0..=y1 {
        let yf = y as f64;
        if yf > v2.y {
            break;
        }
        let xl = v0.x + (yf - v0.y) * inv_long;
        let xs = if yf < v1.y { v0.x + (yf - v0.y) * inv_01 } else { v1.x + (yf - v1.y) * inv_12 };
        let (lo, hi) = if xl < xs { (xl, xs) } else { (xs, xl) };
        // Integer bounds without calling `floor`/`ceil` (library calls on baseline x86-64).
        let x0 = ceil_index(lo - 1e-9);
        let x1 = floor_index(hi + 1e-9);
        if x1 < 0 {
            continue;
        }
        let x1 = (x1 as usize).min(width - 1);
        if x0 > x1 {
            continue;
        }
        let row = &z[y * width + x0..=y * width + x1];
        let base = q * yf + r;
        // First the row's largest error (a branch-free reduction the compiler vectorises), then, only
        // when it beats the best so far, where it is.
        let start = p * x0 as f64 + base;
        let (row_best, at) = row_max_error(row, start, p);
        if best.is_none_or(|(b, _, _)| row_best > b) {
            best = Some((row_best, (x0 + at) as u32, y as u32));
        }
    }
    best
}

/// The greedy refinement shared by both triangulations: insert the worst sample until every sample of the
/// kept faces is within `max_error`. `scan_z` holds the samples to measure (NaN: not a sample), `z` the
/// heights given to inserted vertices. Returns the largest error left.
#[allow(clippy::too_many_arguments)]
fn refine<T>(
    t: &mut T,
    width: usize,
    height: usize,
    scan_z: &[f64],
    z: &[f64],
    max_error: Real,
    max_triangles: usize,
    keep: impl Fn(&T::Face) -> bool,
) -> Result<Real>
where
    T: Triangulation<Vertex = Sample>,
{
    let internal =
        |e: spade::InsertionError| Error::new(ErrorKind::Internal, format!("triangulation failed: {e:?}"));
    let mut versions: Vec<u32> = Vec::new();
    let mut heap = BinaryHeap::new();
    // Scratch buffers, reused by every rescan.
    let mut jobs: Vec<(usize, [Sample; 3], FixedVertexHandle)> = Vec::new();
    let mut results: Vec<Option<(f64, u32, u32)>> = Vec::new();
    let mut rescan =
        |t: &T, v: Option<FixedVertexHandle>, versions: &mut Vec<u32>, heap: &mut BinaryHeap<Candidate>| {
            jobs.clear();
            let mut push = |f: spade::handles::FixedFaceHandle<spade::handles::InnerTag>| {
                let corners = t.face(f).vertices();
                jobs.push((f.index(), corners.map(|v| *v.data()), corners[0].fix()));
            };
            match v {
                Some(v) => t
                    .vertex(v)
                    .out_edges()
                    .filter_map(|e| e.face().as_inner())
                    .filter(|f| keep(f.data()))
                    .for_each(|f| push(f.fix())),
                None => t.inner_faces().filter(|f| keep(f.data())).for_each(|f| push(f.fix())),
            }
            // Large triangles (the first insertions) are scanned in parallel.
            let area: f64 = jobs.iter().map(|(_, tri, _)| area2(tri)).sum();
            results.clear();
            if area > PARALLEL_AREA {
                jobs.par_iter()
                    .map(|(_, tri, _)| scan(*tri, width, height, scan_z))
                    .collect_into_vec(&mut results);
            } else {
                results.extend(jobs.iter().map(|(_, tri, _)| scan(*tri, width, height, scan_z)));
            }
            for (&(index, _, hint), result) in jobs.iter().zip(&results) {
                if versions.len() <= index {
                    versions.resize(index + 1, 0);
                }
                versions[index] = versions[index].wrapping_add(1);
                if let Some((error, x, y)) = *result {
                    heap.push(Candidate { error, face: index, version: versions[index], at: (x, y), hint });
                }
            }
        };
    rescan(t, None, &mut versions, &mut heap);
    let mut skipped_error: f64 = 0.0;
    while let Some(c) = heap.pop() {
        if versions.get(c.face) != Some(&c.version) {
            continue;
        }
        if c.error <= max_error {
            return Ok(c.error.max(skipped_error));
        }
        if t.num_inner_faces() >= max_triangles {
            return Err(Error::new(
                ErrorKind::InvalidOptions,
                format!(
                    "the surface needs more than {max_triangles} triangles at this error; allow a larger maximum error"
                ),
            ));
        }
        let (x, y) = (c.at.0 as usize, c.at.1 as usize);
        let before = t.num_vertices();
        let v = t
            .insert_with_hint(Sample { p: Point2::new(x as f64, y as f64), z: z[y * width + x] }, c.hint)
            .map_err(internal)?;
        if t.num_vertices() == before {
            // Already a vertex (cannot happen with exact arithmetic): keep its error, never loop on it.
            skipped_error = skipped_error.max(c.error);
            continue;
        }
        rescan(t, Some(v), &mut versions, &mut heap);
    }
    Ok(skipped_error)
}

/// Triangulates a `width × height` grid of heights (row-major) so that every sample lies within `max_error`
/// of the surface. `max_triangles` bounds the work (an error names it when reached).
pub fn triangulate(
    width: usize,
    height: usize,
    z: &[f64],
    max_error: Real,
    max_triangles: usize,
) -> Result<Tin> {
    if width < 2 || height < 2 || z.len() != width * height {
        return Err(Error::new(ErrorKind::InvalidOptions, "a height field needs at least 2 × 2 samples"));
    }
    if !(max_error.is_finite() && max_error > 0.0) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!("the maximum error {max_error} must be positive"),
        ));
    }
    let mut dt: DelaunayTriangulation<Sample> = DelaunayTriangulation::new();
    let sample = |x: usize, y: usize| Sample { p: Point2::new(x as f64, y as f64), z: z[y * width + x] };
    let internal =
        |e: spade::InsertionError| Error::new(ErrorKind::Internal, format!("triangulation failed: {e:?}"));
    for (x, y) in [(0, 0), (width - 1, 0), (width - 1, height - 1), (0, height - 1)] {
        dt.insert(sample(x, y)).map_err(internal)?;
    }
    let max_error_left = refine(&mut dt, width, height, z, z, max_error, max_triangles, |_| true)?;
    let vertices = dt.vertices().map(|v| {
        let s = v.data();
        [s.p.x, s.p.y, s.z]
    });
    let vertices: Vec<[f64; 3]> = vertices.collect();
    let triangles = dt.inner_faces().map(|f| f.vertices().map(|v| v.fix().index() as u32)).collect();
    Ok(Tin { vertices, triangles, max_error: max_error_left })
}

/// A TIN restricted to a simple polygon (cell coordinates, either orientation) whose vertices all have
/// height 0 (the flat plate around an object): the polygon's edges are constraints, samples are taken only
/// from `eligible` cells (strictly inside it), and the triangles outside are dropped.
///
/// Returns the TIN (its first `polygon.len()` vertices are the polygon's, in order) and a triangulation of
/// the polygon alone (indices into the polygon), for the back of the solid.
pub fn triangulate_polygon(
    width: usize,
    height: usize,
    z: &[f64],
    polygon: &[[f64; 2]],
    eligible: &[bool],
    max_error: Real,
    max_triangles: usize,
) -> Result<(Tin, Vec<[u32; 3]>)> {
    use spade::ConstrainedDelaunayTriangulation;
    if z.len() != width * height || eligible.len() != z.len() || polygon.len() < 3 {
        return Err(Error::new(ErrorKind::Internal, "bad polygon triangulation input"));
    }
    if !(max_error.is_finite() && max_error > 0.0) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!("the maximum error {max_error} must be positive"),
        ));
    }
    type Cdt = ConstrainedDelaunayTriangulation<Sample, (), (), bool>;
    let internal =
        |e: spade::InsertionError| Error::new(ErrorKind::Internal, format!("triangulation failed: {e:?}"));
    let mut cdt = Cdt::new();
    let handles: Vec<FixedVertexHandle> = polygon
        .iter()
        .map(|p| cdt.insert(Sample { p: Point2::new(p[0], p[1]), z: 0.0 }))
        .collect::<std::result::Result<_, _>>()
        .map_err(internal)?;
    for k in 0..handles.len() {
        let (a, b) = (handles[k], handles[(k + 1) % handles.len()]);
        if !cdt.can_add_constraint(a, b) {
            return Err(Error::new(ErrorKind::Internal, "the plate outline is not a simple polygon"));
        }
        cdt.add_constraint(a, b);
    }
    // Faces outside the polygon: reached from the outer face without crossing a constraint. Flag them.
    let mut outside: Vec<spade::handles::FixedFaceHandle<spade::handles::PossiblyOuterTag>> = Vec::new();
    let mut stack = vec![cdt.outer_face().fix()];
    let mut seen = std::collections::HashSet::new();
    while let Some(f) = stack.pop() {
        if !seen.insert(f) {
            continue;
        }
        outside.push(f);
        let face = cdt.face(f);
        let edges: Vec<_> = match face.as_inner() {
            Some(inner) => inner.adjacent_edges().to_vec(),
            // The outer face's edges: the hull, with the outer face on their left.
            None => cdt.convex_hull().collect(),
        };
        for e in edges {
            if !cdt.is_constraint_edge(e.as_undirected().fix()) {
                stack.push(e.rev().face().fix());
            }
        }
    }
    for f in &outside {
        *cdt.face_data_mut(*f) = true;
    }
    let index_of = |v: FixedVertexHandle| v.index() as u32;
    let back: Vec<[u32; 3]> =
        cdt.inner_faces().filter(|f| !*f.data()).map(|f| f.vertices().map(|v| index_of(v.fix()))).collect();
    let masked: Vec<f64> = z.iter().zip(eligible).map(|(&v, &e)| if e { v } else { f64::NAN }).collect();
    let max_error_left =
        refine(&mut cdt, width, height, &masked, z, max_error, max_triangles, |outside| !*outside)?;
    let vertices: Vec<[f64; 3]> = cdt.vertices().map(|v| [v.data().p.x, v.data().p.y, v.data().z]).collect();
    let triangles =
        cdt.inner_faces().filter(|f| !*f.data()).map(|f| f.vertices().map(|v| index_of(v.fix()))).collect();
    Ok((Tin { vertices, triangles, max_error: max_error_left }, back))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The surface height at a sample, by locating it in the triangles.
    fn surface_at(tin: &Tin, x: f64, y: f64) -> f64 {
        for t in &tin.triangles {
            let [a, b, c] = t.map(|i| tin.vertices[i as usize]);
            let det = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            let l1 = ((x - a[0]) * (c[1] - a[1]) - (y - a[1]) * (c[0] - a[0])) / det;
            let l2 = ((b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])) / det;
            let l0 = 1.0 - l1 - l2;
            if l0 >= -1e-9 && l1 >= -1e-9 && l2 >= -1e-9 {
                return l0 * a[2] + l1 * b[2] + l2 * c[2];
            }
        }
        panic!("({x}, {y}) is outside the triangulation");
    }

    #[test]
    fn every_sample_within_the_error() {
        let (w, h) = (60, 45);
        let z: Vec<f64> = (0..w * h)
            .map(|k| {
                let (x, y) = ((k % w) as f64 / 10.0, (k / w) as f64 / 10.0);
                (x * 1.3).sin() * (y * 0.7).cos() + 0.3 * (x * y).sin()
            })
            .collect();
        for e in [0.2, 0.05, 0.01] {
            let tin = triangulate(w, h, &z, e, 1 << 20).unwrap();
            assert!(tin.max_error <= e);
            for (k, &zk) in z.iter().enumerate() {
                let d = (surface_at(&tin, (k % w) as f64, (k / w) as f64) - zk).abs();
                assert!(d <= e + 1e-9, "sample {k}: {d} > {e}");
            }
        }
        // A plane needs only the corners.
        let plane: Vec<f64> = (0..w * h).map(|k| 0.1 * (k % w) as f64 - 0.2 * (k / w) as f64).collect();
        assert_eq!(triangulate(w, h, &plane, 1e-6, 1000).unwrap().triangles.len(), 2);
    }
}

//! Adaptive triangulation of a height field by greedy Delaunay insertion (a TIN).
//!
//! Garland and Heckbert, *Fast polygonal approximation of terrains and height fields* (1995): start from the
//! corners, then repeatedly insert the grid sample with the largest vertical error, until no sample is
//! farther than the tolerance from the surface. The Delaunay triangulation is `spade`'s. Every triangle made
//! by an insertion has the new point as a corner, so only the triangles around it are rescanned for their
//! worst sample (by [`super::scan`]); an indexed heap of the faces still above the tolerance, updated in
//! place, picks the next point.

use super::delaunay::Lean;
use super::scan::{ALL_ROWS, Height, Rows, ceil_index, floor_index, worse, worst_sample};
use crate::error::{Error, ErrorKind, Result};
use crate::math::Real;
use rayon::prelude::*;
use spade::handles::FixedVertexHandle;
use spade::{HasPosition, Point2, Triangulation};
use std::cmp::Ordering;

/// A sample of the grid: position in cell coordinates (x = column, y = row) and height.
#[derive(Clone, Copy, Debug)]
pub(super) struct Sample {
    pub(super) p: Point2<f64>,
    pub(super) z: f64,
}

impl Sample {
    /// Grid sample `(x, y)` of the row-major heights `z`, `width` samples a row.
    pub(super) fn at(x: usize, y: usize, width: usize, z: &[f64]) -> Sample {
        Sample { p: Point2::new(x as f64, y as f64), z: z[y * width + x] }
    }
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

/// The worst sample of a face: its error and where it is (its row-major index in the grid).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Candidate {
    error: f64,
    at: u32,
}

impl Candidate {
    /// Whether `self` comes before `other`: the larger error first, then the first sample in row-major
    /// order (as in the scan), so that the order, and with it the triangulation, never depends on how faces
    /// are numbered.
    #[inline(always)]
    fn before(&self, other: &Candidate) -> bool {
        match self.error.total_cmp(&other.error) {
            Ordering::Greater => true,
            Ordering::Less => false,
            Ordering::Equal => self.at < other.at,
        }
    }
}

/// Sentinel position of a face that is not in the queue.
const ABSENT: u32 = u32::MAX;

/// One queued face: its candidate and its index, 16 bytes, so that a node's four children share about one
/// cache line.
#[derive(Clone, Copy, Debug)]
struct Entry {
    candidate: Candidate,
    face: u32,
}

/// Children per node of the heap: four halve the depth of a binary heap, and a sift-down reads each level's
/// children from one or two cache lines.
const ARITY: usize = 4;

/// A priority queue of faces keyed by their worst sample, which can change or remove a face's entry in
/// place: a 4-ary heap plus each face's position in it (as fogleman/hmm keeps a binary one). Unlike a heap
/// with stale entries, it never holds more entries than faces, and every pop is a live face.
///
/// Only faces whose worst error is above the threshold (the tolerance) are in the heap: the others need no
/// split, and late in a fine refinement they are most faces. Every face's last error is kept aside, so the
/// largest error left is known when the heap runs empty.
struct FaceQueue {
    /// Faces with a worst error at or below this are settled and stay out of the heap.
    threshold: f64,
    /// The last worst error set for each face (−∞: no sample).
    error: Vec<f64>,
    /// Heap-ordered entries, the first candidate on top.
    heap: Vec<Entry>,
    /// Position of each face in `heap`, or [`ABSENT`].
    position: Vec<u32>,
}

impl FaceQueue {
    /// An empty queue that keeps faces with an error above `threshold`.
    fn new(threshold: f64) -> FaceQueue {
        FaceQueue { threshold, error: Vec::new(), heap: Vec::new(), position: Vec::new() }
    }

    /// Sets face `f`'s candidate (`None`: it has no sample). It is queued if its error is above the
    /// threshold, and leaves the queue otherwise.
    fn set(&mut self, f: usize, candidate: Option<Candidate>) {
        if self.position.len() <= f {
            self.error.resize(f + 1, f64::NEG_INFINITY);
            self.position.resize(f + 1, ABSENT);
        }
        self.error[f] = candidate.map_or(f64::NEG_INFINITY, |c| c.error);
        let at = self.position[f];
        match candidate.filter(|c| c.error > self.threshold) {
            None => {
                if at != ABSENT {
                    self.remove_at(at as usize);
                }
            }
            Some(c) => {
                let entry = Entry { candidate: c, face: f as u32 };
                if at == ABSENT {
                    self.heap.push(entry);
                    self.up(self.heap.len() - 1);
                } else {
                    let i = at as usize;
                    let old = self.heap[i].candidate;
                    self.heap[i] = entry;
                    if c.before(&old) {
                        self.up(i);
                    } else {
                        self.down(i);
                    }
                }
            }
        }
    }

    /// The last error set for face `f` (−∞ if it has none or was never set).
    fn error_of(&self, f: usize) -> f64 {
        self.error.get(f).copied().unwrap_or(f64::NEG_INFINITY)
    }

    /// The face at the top of the queue and its candidate.
    fn peek(&self) -> Option<(usize, Candidate)> {
        self.heap.first().map(|e| (e.face as usize, e.candidate))
    }

    /// Removes the entry at heap position `i`.
    fn remove_at(&mut self, i: usize) {
        let last = self.heap.len() - 1;
        self.heap.swap(i, last);
        let removed = self.heap.pop().expect("non-empty");
        self.position[removed.face as usize] = ABSENT;
        if i < last {
            self.position[self.heap[i].face as usize] = i as u32;
            self.down(i);
            self.up(i);
        }
    }

    /// Moves the entry at `i` up to its place (a hole moves, the entry is written once).
    fn up(&mut self, mut i: usize) {
        let entry = self.heap[i];
        while i > 0 {
            let parent = (i - 1) / ARITY;
            if !entry.candidate.before(&self.heap[parent].candidate) {
                break;
            }
            self.put(i, self.heap[parent]);
            i = parent;
        }
        self.put(i, entry);
    }

    /// Writes `entry` at heap position `i` and records its position.
    #[inline(always)]
    fn put(&mut self, i: usize, entry: Entry) {
        self.heap[i] = entry;
        self.position[entry.face as usize] = i as u32;
    }

    /// Moves the entry at `i` down to its place.
    fn down(&mut self, mut i: usize) {
        let n = self.heap.len();
        let entry = self.heap[i];
        loop {
            let first = ARITY * i + 1;
            if first >= n {
                break;
            }
            let mut child = first;
            for c in first + 1..(first + ARITY).min(n) {
                if self.heap[c].candidate.before(&self.heap[child].candidate) {
                    child = c;
                }
            }
            if !self.heap[child].candidate.before(&entry.candidate) {
                break;
            }
            self.put(i, self.heap[child]);
            i = child;
        }
        self.put(i, entry);
    }
}

/// A face's corners as `(column, row, height)`.
fn corners_of(tri: &[Sample; 3]) -> [[f64; 3]; 3] {
    tri.map(|s| [s.p.x, s.p.y, s.z])
}

/// Twice the area of a triangle, in cells.
fn area2(t: &[Sample; 3]) -> f64 {
    ((t[1].p.x - t[0].p.x) * (t[2].p.y - t[0].p.y) - (t[1].p.y - t[0].p.y) * (t[2].p.x - t[0].p.x)).abs()
}

/// Triangles whose bounding box has at most this many cells have their samples prefetched.
const PREFETCH_CELLS: f64 = 4096.0;

/// Asks the processor to start loading the samples of a small triangle's bounding box into the cache.
///
/// The insertion order jumps across the grid, so almost every row a scan reads is a cache miss, and the
/// scan waits on them one after the other. Prefetching a whole star of triangles before scanning it (and
/// the face about to be split before the insertion) lets those misses overlap.
fn prefetch_triangle<S>(tri: &[Sample; 3], width: usize, height: usize, z: &[S]) {
    let (mut lo, mut hi) = (tri[0].p, tri[0].p);
    for v in &tri[1..] {
        lo = Point2::new(lo.x.min(v.p.x), lo.y.min(v.p.y));
        hi = Point2::new(hi.x.max(v.p.x), hi.y.max(v.p.y));
    }
    if (hi.x - lo.x + 1.0) * (hi.y - lo.y + 1.0) > PREFETCH_CELLS {
        return;
    }
    let (x0, x1) = (ceil_index(lo.x), (floor_index(hi.x).max(0) as usize).min(width - 1));
    let (y0, y1) = (ceil_index(lo.y), (floor_index(hi.y).max(0) as usize).min(height - 1));
    // Eight f64 (sixteen f32) samples per 64-byte line.
    let step = (64 / std::mem::size_of::<S>()).max(1);
    for y in y0..=y1 {
        let row = y * width;
        let mut x = x0;
        while x <= x1 {
            prefetch(&z[row + x]);
            x += step;
        }
        prefetch(&z[row + x1]);
    }
}

/// A prefetch hint for the cache line holding `v`; it changes no value and never faults.
#[inline(always)]
fn prefetch<S>(v: &S) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `_mm_prefetch` is a hint: it reads no memory architecturally, and `v` is a valid reference.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>((v as *const S).cast());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = v;
}

/// Twice the total area (in cells) above which the triangles around a new point are scanned in parallel.
const PARALLEL_AREA: f64 = 2.0e4;

/// Twice the area (in cells) of a band of rows scanned as one parallel task.
const BAND_AREA: f64 = 1.0e4;

/// The compact copy is used when its rounding is at most this fraction of the tolerance.
pub(super) const COMPACT_ROUNDING: f64 = 1e-2;

/// `z` rounded to f32 (NaN stays NaN), and the largest rounding `|z − f64(z32)|` over the samples (∞ if a
/// finite height is out of f32's range).
fn compact(z: &[f64]) -> (Vec<f32>, f64) {
    let mut rounding: f64 = 0.0;
    let compact = z
        .iter()
        .map(|&h| {
            let c = h as f32;
            // NaN (no sample, or ∞ − ∞) is ignored by `max`.
            rounding = rounding.max((h - f64::from(c)).abs());
            c
        })
        .collect();
    (compact, rounding)
}

/// The greedy refinement shared by both triangulations: insert the worst sample until every sample of the
/// kept faces is within `max_error`. `scan_z` holds the samples to measure (NaN: not a sample), `z` the
/// heights given to inserted vertices. Returns the largest error left (a bound on it: see below).
///
/// The scan is bound by memory traffic, so it reads an f32 copy of `scan_z` (half the bytes) when that
/// copy's rounding δ (the largest `|z − z32|`, found exactly while copying) is small against the
/// tolerance: a sample's error measured on the copy is then within δ of its true error, so the refinement
/// runs to `max_error − δ` and reports the error left plus δ, which keeps the bound conservative.
#[allow(clippy::too_many_arguments)]
fn refine(
    t: &mut impl Refinable,
    faces: usize,
    width: usize,
    height: usize,
    scan_z: &[f64],
    z: &[f64],
    max_error: Real,
    max_triangles: usize,
) -> Result<Real> {
    let (copy, rounding) = compact(scan_z);
    let budget = Budget::new(max_triangles, faces);
    if rounding <= max_error * COMPACT_ROUNDING {
        let left = refine_on(t, width, height, &copy, z, max_error - rounding, &budget)?;
        Ok(left + rounding)
    } else {
        drop(copy);
        refine_on(t, width, height, scan_z, z, max_error, &budget)
    }
}

/// The triangle budget of a refinement, shared by the tiles of one top refined in parallel: the faces
/// made so far (an insertion makes two more) against the most allowed. The count only grows, so whether
/// it ends above the limit does not depend on the order in which the tiles ran.
pub(super) struct Budget {
    max_triangles: usize,
    faces: std::sync::atomic::AtomicUsize,
}

impl Budget {
    /// A budget of `max_triangles`, of which `faces` are already made.
    pub(super) fn new(max_triangles: usize, faces: usize) -> Budget {
        Budget { max_triangles, faces: std::sync::atomic::AtomicUsize::new(faces) }
    }

    /// Counts the two faces of one more insertion; an error once the budget is spent.
    fn take(&self) -> Result<()> {
        use std::sync::atomic::Ordering::Relaxed;
        if self.faces.fetch_add(2, Relaxed) + 2 > self.max_triangles {
            let max = self.max_triangles;
            return Err(Error::new(
                ErrorKind::InvalidOptions,
                format!(
                    "the surface needs more than {max} triangles at this error; allow a larger maximum error"
                ),
            ));
        }
        Ok(())
    }
}

/// A triangulation the greedy refinement can work on: its faces to refine (by index) and their corners,
/// and the insertion of a sample into the face that holds it, which hands back the faces around the new
/// point (every face the insertion changed).
pub(super) trait Refinable {
    /// Every face to refine, with its corners.
    fn faces(&self, out: &mut Vec<(usize, [Sample; 3])>);
    /// The corners of face `face`.
    fn corners(&self, face: usize) -> Result<[Sample; 3]>;
    /// Inserts `s` into `face`, which holds it, and puts the faces to refine around the new point into `out`;
    /// `false`, with nothing changed, if `s` is already a point.
    fn insert_in(&mut self, face: usize, s: Sample, out: &mut Vec<(usize, [Sample; 3])>) -> Result<bool>;
}

/// A `spade` triangulation and which of its faces to refine (the inside of a constrained polygon).
pub(super) struct Spade<T, K> {
    pub(super) t: T,
    pub(super) keep: K,
}

impl<T, K> Refinable for Spade<T, K>
where
    T: Triangulation<Vertex = Sample>,
    K: Fn(&T::Face) -> bool,
{
    fn faces(&self, out: &mut Vec<(usize, [Sample; 3])>) {
        let kept = self.t.inner_faces().filter(|f| (self.keep)(f.data()));
        out.extend(kept.map(|f| (f.fix().index(), f.vertices().map(|v| *v.data()))));
    }

    fn corners(&self, face: usize) -> Result<[Sample; 3]> {
        // Inner faces are numbered from 1, the outer face being 0: `nth` on this range is O(1).
        let handle = self.t.fixed_inner_faces().nth(face.wrapping_sub(1));
        let handle = handle
            .ok_or_else(|| Error::new(ErrorKind::Internal, "a queued face is not in the triangulation"))?;
        Ok(self.t.face(handle).vertices().map(|v| *v.data()))
    }

    fn insert_in(&mut self, face: usize, s: Sample, out: &mut Vec<(usize, [Sample; 3])>) -> Result<bool> {
        let handle = self.t.fixed_inner_faces().nth(face.wrapping_sub(1));
        let handle = handle
            .ok_or_else(|| Error::new(ErrorKind::Internal, "a queued face is not in the triangulation"))?;
        // The point location starts at one of the face's corners.
        let hint = self.t.face(handle).vertices()[0].fix();
        let before = self.t.num_vertices();
        let v = self
            .t
            .insert_with_hint(s, hint)
            .map_err(|e| Error::new(ErrorKind::Internal, format!("triangulation failed: {e:?}")))?;
        if self.t.num_vertices() == before {
            return Ok(false);
        }
        let star = self.t.vertex(v).out_edges().filter_map(|e| e.face().as_inner());
        let kept = star.filter(|f| (self.keep)(f.data()));
        out.extend(kept.map(|f| (f.fix().index(), f.vertices().map(|v| *v.data()))));
        Ok(true)
    }
}

impl Refinable for super::delaunay::Lean {
    fn faces(&self, out: &mut Vec<(usize, [Sample; 3])>) {
        out.extend(self.triangles().enumerate().map(|(f, c)| (f, c.map(|v| self.points[v as usize]))));
    }

    fn corners(&self, face: usize) -> Result<[Sample; 3]> {
        let c = self.corners_of(face);
        let c =
            c.ok_or_else(|| Error::new(ErrorKind::Internal, "a queued face is not in the triangulation"))?;
        Ok(c.map(|v| self.points[v as usize]))
    }

    fn insert_in(&mut self, face: usize, s: Sample, out: &mut Vec<(usize, [Sample; 3])>) -> Result<bool> {
        if !super::delaunay::Lean::insert_in(self, face, s)? {
            return Ok(false);
        }
        self.star_into(out);
        Ok(true)
    }
}

/// [`refine`] measuring the samples `scan_z` (f64, or a compact f32 copy) against `max_error`, counting
/// its insertions against `budget`.
pub(super) fn refine_on<S: Height>(
    t: &mut impl Refinable,
    width: usize,
    height: usize,
    scan_z: &[S],
    z: &[f64],
    max_error: Real,
    budget: &Budget,
) -> Result<Real> {
    if u32::try_from(width * height).is_err() {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            "a grid of more than 2³² samples cannot be triangulated",
        ));
    }
    let mut queue = FaceQueue::new(max_error);
    // Scratch buffers, reused by every rescan.
    let mut jobs: Vec<(usize, [Sample; 3])> = Vec::new();
    let mut results: Vec<Option<(f64, u32, u32)>> = Vec::new();
    let mut bands: Vec<(usize, Rows)> = Vec::new();
    let mut band_results: Vec<Option<(f64, u32, u32)>> = Vec::new();
    let mut rescan = |jobs: &[(usize, [Sample; 3])], queue: &mut FaceQueue| {
        // Large stars (the first insertions, and long slivers later) are scanned in parallel.
        let area: f64 = jobs.iter().map(|(_, tri)| area2(tri)).sum();
        results.clear();
        if area > PARALLEL_AREA {
            // In bands of rows of about the same area, so that one large face does not keep a core alone.
            bands.clear();
            for (j, (_, tri)) in jobs.iter().enumerate() {
                let (lo, hi) = tri
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v.p.y), hi.max(v.p.y)));
                let (first, last) = (ceil_index(lo), floor_index(hi).max(0) as usize);
                let rows = last.saturating_sub(first) + 1;
                let count = ((area2(tri) / BAND_AREA).ceil() as usize).clamp(1, rows);
                let step = rows.div_ceil(count);
                bands.extend((first..=last).step_by(step).map(|y| (j, (y, y + step - 1))));
            }
            bands
                .par_iter()
                .map(|&(j, rows)| worst_sample(corners_of(&jobs[j].1), rows, width, height, scan_z))
                .collect_into_vec(&mut band_results);
            results.resize(jobs.len(), None);
            for (&(j, _), &r) in bands.iter().zip(&band_results) {
                results[j] = worse(results[j], r);
            }
        } else {
            for (_, tri) in jobs {
                prefetch_triangle(tri, width, height, scan_z);
            }
            results.extend(
                jobs.iter().map(|(_, tri)| worst_sample(corners_of(tri), ALL_ROWS, width, height, scan_z)),
            );
        }
        for (&(index, _), result) in jobs.iter().zip(&results) {
            let candidate = result.map(|(error, x, y)| Candidate { error, at: y * width as u32 + x });
            queue.set(index, candidate);
        }
    };
    t.faces(&mut jobs);
    rescan(&jobs, &mut queue);
    let mut skipped_error: f64 = 0.0;
    while let Some((face, c)) = queue.peek() {
        budget.take()?;
        let (x, y) = (c.at as usize % width, c.at as usize / width);
        // A queued face is as it was scanned (every face an insertion changes is scanned again), so its
        // corners are read from the triangulation rather than kept per face.
        // The split face is most of the new star: its samples load while the insertion runs.
        prefetch_triangle(&t.corners(face)?, width, height, scan_z);
        jobs.clear();
        if !t.insert_in(face, Sample::at(x, y, width, z), &mut jobs)? {
            // Already a vertex (cannot happen with exact arithmetic): keep its error, never loop on it.
            skipped_error = skipped_error.max(c.error);
            queue.set(face, None);
            continue;
        }
        rescan(&jobs, &mut queue);
    }
    // Every face is settled: the largest error left is the largest of the kept faces' last errors.
    jobs.clear();
    t.faces(&mut jobs);
    Ok(jobs.iter().map(|&(f, _)| queue.error_of(f)).fold(skipped_error, f64::max))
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
    triangulate_seeded(width, height, z, &[], max_error, max_triangles)
}

/// [`triangulate`] with `seeds` (`(column, row)` samples) inserted after the corners, before the
/// refinement: vertices the surface must have, such as boundary points that keep the walls below it short.
pub fn triangulate_seeded(
    width: usize,
    height: usize,
    z: &[f64],
    seeds: &[(usize, usize)],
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
    if super::tiles::tiled(width, height) {
        return super::tiles::triangulate_tiled(width, height, z, seeds, max_error, max_triangles);
    }
    let sample = |x: usize, y: usize| Sample::at(x, y, width, z);
    let (r, b) = (width - 1, height - 1);
    let mut dt = Lean::rectangle([sample(0, 0), sample(r, 0), sample(r, b), sample(0, b)])?;
    for &(x, y) in seeds.iter().filter(|&&(x, y)| x < width && y < height) {
        dt.insert(sample(x, y))?;
    }
    // Run inside the thread pool, so that the parallel scans of large stars are cheap to hand out.
    let faces = dt.triangles().len();
    let max_error_left =
        rayon::scope(|_| refine(&mut dt, faces, width, height, z, z, max_error, max_triangles))?;
    let vertices = dt.points.iter().map(|s| [s.p.x, s.p.y, s.z]).collect();
    Ok(Tin { vertices, triangles: dt.triangles().collect(), max_error: max_error_left })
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
    let faces = cdt.num_inner_faces();
    let mut refinable = Spade { t: cdt, keep: |outside: &bool| !*outside };
    let max_error_left =
        rayon::scope(|_| refine(&mut refinable, faces, width, height, &masked, z, max_error, max_triangles))?;
    let cdt = refinable.t;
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
    fn the_face_queue_always_tops_with_the_best_live_face_above_its_threshold() {
        // Errors of 0 to 2 are settled, and stay out of the heap.
        let threshold = 2.0;
        let mut queue = FaceQueue::new(threshold);
        let mut model: Vec<Option<Candidate>> = vec![None; 64];
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        for step in 0..5000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let f = (state % 64) as usize;
            // Few distinct errors, so ties on the error are common and the position decides.
            let c = !(state >> 8).is_multiple_of(5);
            let candidate =
                c.then_some(Candidate { error: ((state >> 16) % 7) as f64, at: ((state >> 24) % 9) as u32 });
            queue.set(f, candidate);
            model[f] = candidate;
            let above = || {
                let queued = model.iter().enumerate().map(|(f, c)| (f, c.filter(|c| c.error > threshold)));
                queued.filter_map(|(f, c)| c.map(|c| (f, c)))
            };
            let best = above().reduce(|a, b| if b.1.before(&a.1) { b } else { a });
            let top = queue.peek();
            assert_eq!(top.map(|t| t.1), best.map(|b| b.1), "step {step}");
            assert_eq!(queue.heap.len(), above().count());
            for (f, c) in model.iter().enumerate() {
                assert_eq!(queue.error_of(f), c.map_or(f64::NEG_INFINITY, |c| c.error));
            }
            for (i, e) in queue.heap.iter().enumerate() {
                assert_eq!(queue.position[e.face as usize] as usize, i);
            }
        }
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

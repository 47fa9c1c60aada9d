//! The side walls and the back of a solid, meshed without slivers.
//!
//! A wall is a vertical planar polygon: the top's boundary chain above, the base line below, two vertical
//! edges at its ends. It is meshed in its own plane, `(u, z)` with u along the wall, by a constrained
//! Delaunay triangulation (`spade`) of the chain and of base vertices spaced by the wall's height, refined
//! with Steiner points inside (Ruppert's algorithm) to [`ANGLE_LIMIT_DEG`], none on its edges: the chain is
//! shared with the top, the vertical edges with the neighbouring walls, and the base vertices with the back.
//! The back (the polygon of all base vertices) is meshed the same way in the plane of the bed.
//! Only the input polygon's own angles (a spike of the chain, a sharp corner of a silhouette) can stay below.

use crate::error::{Error, ErrorKind, Result};
use crate::math::{Real, Vec3};
use spade::{AngleLimit, ConstrainedDelaunayTriangulation, Point2, RefinementParameters, Triangulation};

/// The smallest angle the refinement of walls and back aims for, degrees.
const ANGLE_LIMIT_DEG: f64 = 15.0;

/// Base vertices along a wall lie at most this many times the wall's local height apart.
const BASE_SPACING: f64 = 4.0;

/// The top's boundary vertices should lie at most this many times the wall's height apart: a top edge of
/// length `TOP_SPACING · H` over a wall of height `H` gives angles of at least `atan(2 / TOP_SPACING)` (11°).
pub(super) const TOP_SPACING: f64 = 10.0;

/// Steiner points and triangles over a polygon's vertices and them.
type Refined = (Vec<[f64; 2]>, Vec<[usize; 3]>);

/// A constrained Delaunay triangulation of a simple polygon (`ring`, either orientation), refined inside to
/// the angle limit without splitting its edges. Returns the Steiner points and the triangles, whose indices
/// are ring indices below `ring.len()` and Steiner points above, in the polygon's plane counter-clockwise.
fn refine_polygon(ring: &[[f64; 2]]) -> Result<Refined> {
    type Cdt = ConstrainedDelaunayTriangulation<Point2<f64>>;
    let internal =
        |what: &str| Error::new(ErrorKind::Internal, format!("meshing a wall or the back: {what}"));
    let n = ring.len();
    let mut cdt = Cdt::new();
    let mut handles = Vec::with_capacity(n);
    for p in ring {
        handles.push(cdt.insert(Point2::new(p[0], p[1])).map_err(|e| internal(&format!("{e:?}")))?);
    }
    for k in 0..n {
        let (a, b) = (handles[k], handles[(k + 1) % n]);
        if a == b || !cdt.can_add_constraint(a, b) {
            return Err(internal("the polygon is not simple"));
        }
        cdt.add_constraint(a, b);
    }
    let parameters = RefinementParameters::new()
        .with_angle_limit(AngleLimit::from_deg(ANGLE_LIMIT_DEG))
        .keep_constraint_edges()
        .exclude_outer_faces(true)
        .with_max_additional_vertices(8 * n + 64);
    let excluded: std::collections::HashSet<_> = cdt.refine(parameters).excluded_faces.into_iter().collect();
    let mut index_of = vec![usize::MAX; cdt.num_vertices()];
    for (k, h) in handles.iter().enumerate() {
        index_of[h.index()] = k;
    }
    let (mut steiner, mut triangles) = (Vec::new(), Vec::new());
    for f in cdt.inner_faces().filter(|f| !excluded.contains(&f.fix())) {
        let vs = f.vertices();
        let mut t = [0; 3];
        for (slot, v) in t.iter_mut().zip(vs) {
            let i = &mut index_of[v.fix().index()];
            if *i == usize::MAX {
                *i = n + steiner.len();
                steiner.push([v.position().x, v.position().y]);
            }
            *slot = *i;
        }
        let p = vs.map(|v| v.position());
        if (p[1].x - p[0].x) * (p[2].y - p[0].y) - (p[1].y - p[0].y) * (p[2].x - p[0].x) < 0.0 {
            t.swap(1, 2);
        }
        triangles.push(t);
    }
    Ok((steiner, triangles))
}

/// Positions along `[0, length]` for base vertices, ends included, each step at most [`BASE_SPACING`] times
/// the wall's height there (`height(u)`), spread evenly over the last one.
fn base_positions(length: f64, height: impl Fn(f64) -> f64) -> Vec<f64> {
    let mut us = vec![0.0];
    let mut u = 0.0;
    while u < length {
        u += (BASE_SPACING * height(u)).max(1e-9 * length);
        us.push(u);
    }
    let scale = length / u;
    us.iter_mut().for_each(|v| *v *= scale);
    if let Some(last) = us.last_mut() {
        *last = length;
    }
    us
}

/// Meshes one side wall: below the top's boundary `chain` (vertex ids in walking order, both corners
/// included; seen from outside, the walk runs to the right) down to `base`, between the base corners `b0`
/// (under the chain's first vertex) and `b1` (under its last), with the vertices `left` and `right` on its
/// vertical end edges (bottom to top, corners excluded; see [`vertical_splits`]). New vertices are appended
/// to `positions`, triangles (facing outwards) to `triangles`. Returns the wall's base vertices from `b0`
/// to `b1`.
pub(super) fn wall(
    chain: &[u32],
    (b0, b1): (u32, u32),
    (left, right): (&[u32], &[u32]),
    base: Real,
    positions: &mut Vec<Vec3>,
    triangles: &mut Vec<[u32; 3]>,
) -> Result<Vec<u32>> {
    let (first, last) = (positions[chain[0] as usize], positions[chain[chain.len() - 1] as usize]);
    let (dx, dy) = (last.x - first.x, last.y - first.y);
    let length = (dx * dx + dy * dy).sqrt();
    if length.is_nan() || length <= 0.0 {
        return Err(Error::new(ErrorKind::Internal, "a wall of no length"));
    }
    let (dx, dy) = (dx / length, dy / length);
    let top: Vec<[f64; 2]> = chain
        .iter()
        .map(|&i| {
            let p = positions[i as usize];
            [((p.x - first.x) * dx + (p.y - first.y) * dy).clamp(0.0, length), p.z]
        })
        .collect();
    // The chain's height above the base at u, by linear interpolation.
    let height = |u: f64| {
        let k = top.partition_point(|p| p[0] <= u).clamp(1, top.len() - 1);
        let (a, b) = (top[k - 1], top[k]);
        let t = if b[0] > a[0] { ((u - a[0]) / (b[0] - a[0])).clamp(0.0, 1.0) } else { 0.0 };
        a[1] + t * (b[1] - a[1]) - base
    };
    let mut us = base_positions(length, height);
    let (steiner, tris) = loop {
        // The ring: the chain to the right, down the right end, the base back to the left, up the left end.
        let mut ring = top.clone();
        ring.extend(right.iter().rev().map(|&i| [length, positions[i as usize].z]));
        ring.extend(us.iter().rev().map(|&u| [u, base]));
        ring.extend(left.iter().map(|&i| [0.0, positions[i as usize].z]));
        let (steiner, tris) = refine_polygon(&ring)?;
        // The base is kept whole by the refinement, which leaves a skinny triangle whose circumcentre would
        // encroach on a base segment: split those segments (as Ruppert's algorithm would) and mesh again.
        let point = |i: usize| if i < ring.len() { ring[i] } else { steiner[i - ring.len()] };
        let mut split = vec![false; us.len() - 1];
        for t in &tris {
            let [a, b, c] = t.map(&point);
            if min_angle_deg(flat(a), flat(b), flat(c)) >= 0.75 * ANGLE_LIMIT_DEG {
                continue;
            }
            let centre = circumcentre(a, b, c);
            let j = us.partition_point(|&u| u <= centre[0]).clamp(1, us.len() - 1) - 1;
            let (mid, half) = (0.5 * (us[j] + us[j + 1]), 0.5 * (us[j + 1] - us[j]));
            let inside = (centre[0] - mid).powi(2) + (centre[1] - base).powi(2) <= half * half;
            split[j] |= (inside || centre[1] < base) && half > 1e-3 * length;
        }
        if !split.contains(&true) || us.len() > 64 * (top.len() + 4) {
            break (steiner, tris);
        }
        let mut finer = Vec::with_capacity(2 * us.len());
        for (j, pair) in us.windows(2).enumerate() {
            finer.push(pair[0]);
            if split[j] {
                finer.push(0.5 * (pair[0] + pair[1]));
            }
        }
        finer.push(length);
        us = finer;
    };
    let at = |u: f64, z: f64| Vec3::new(first.x + u * dx, first.y + u * dy, z);
    let mut ids: Vec<u32> = chain.to_vec();
    let mut base_ids = vec![b0];
    for &u in &us[1..us.len() - 1] {
        base_ids.push(positions.len() as u32);
        positions.push(at(u, base));
    }
    base_ids.push(b1);
    ids.extend(right.iter().rev());
    ids.extend(base_ids.iter().rev());
    ids.extend(left);
    for p in &steiner {
        ids.push(positions.len() as u32);
        positions.push(at(p[0], p[1]));
    }
    triangles.extend(tris.iter().map(|t| t.map(|i| ids[i])));
    Ok(base_ids)
}

/// Heights at which to split the vertical edge of a wall's end, `height` above the base, between walls
/// whose shorter top edge is `shorter` long: pieces at most twice that, so that a narrow wall (a short
/// edge of a silhouette over a thick plate) is not one long sliver. Both walls at the edge get the same.
pub(super) fn vertical_splits(base: Real, height: Real, shorter: Real) -> Vec<Real> {
    let pieces = (height / (2.0 * shorter)).ceil().clamp(1.0, 64.0) as usize;
    (1..pieces).map(|i| base + height * i as Real / pieces as Real).collect()
}

/// Meshes the back: the polygon of the base vertices `ring` (counter-clockwise seen from above), facing
/// down, at height `base`. New vertices are appended to `positions`.
pub(super) fn back(
    ring: &[u32],
    base: Real,
    positions: &mut Vec<Vec3>,
    triangles: &mut Vec<[u32; 3]>,
) -> Result<()> {
    let points: Vec<[f64; 2]> =
        ring.iter().map(|&i| [positions[i as usize].x, positions[i as usize].y]).collect();
    let (steiner, tris) = refine_polygon(&points)?;
    let mut ids = ring.to_vec();
    for p in &steiner {
        ids.push(positions.len() as u32);
        positions.push(Vec3::new(p[0], p[1], base));
    }
    // Counter-clockwise seen from above is clockwise seen from below: turn them to face down.
    triangles.extend(tris.iter().map(|t| [ids[t[0]], ids[t[2]], ids[t[1]]]));
    Ok(())
}

fn flat(p: [f64; 2]) -> Vec3 {
    Vec3::new(p[0], p[1], 0.0)
}

/// The centre of the circle through three points.
fn circumcentre(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> [f64; 2] {
    let (bx, by, cx, cy) = (b[0] - a[0], b[1] - a[1], c[0] - a[0], c[1] - a[1]);
    let d = 2.0 * (bx * cy - by * cx);
    let (b2, c2) = (bx * bx + by * by, cx * cx + cy * cy);
    [a[0] + (cy * b2 - by * c2) / d, a[1] + (bx * c2 - cx * b2) / d]
}

/// The smallest angle of a triangle, degrees.
pub fn min_angle_deg(a: Vec3, b: Vec3, c: Vec3) -> Real {
    let angle = |p: Vec3, q: Vec3, r: Vec3| {
        let (u, v) = (q - p, r - p);
        u.cross(&v).norm().atan2(u.dot(&v)).to_degrees()
    };
    angle(a, b, c).min(angle(b, c, a)).min(angle(c, a, b))
}

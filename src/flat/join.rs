//! Which raised regions share an insert, and the check that no two inserts overlap.
//!
//! Each insert is its regions' relief with a flange around it for gluing behind the poster. Two regions
//! closer than their two flanges (and a clearance for cutting and placing them) would get inserts that
//! overlap behind the poster, so that one of them cannot lie flat: such regions are joined into one insert
//! over both holes, its flange running across the paper between them (a maker glues one part instead of
//! two, and the holes' distance is fixed by the print, not by hand). Trimming the flanges instead would
//! leave a sliver of flange between two holes a few millimetres apart (the eyes of a portrait), too narrow
//! to glue, and two parts to register by hand.

use crate::error::{Error, ErrorKind, Result};
use crate::heightfield::RegionCells;
use crate::math::{Real, Vec3};

/// The least distance between two cut lines' segments (in their units).
pub fn outline_distance(a: &[[Real; 2]], b: &[[Real; 2]]) -> Real {
    let mut best = Real::INFINITY;
    for i in 0..a.len() {
        let (p, q) = (a[i], a[(i + 1) % a.len()]);
        for j in 0..b.len() {
            let (r, s) = (b[j], b[(j + 1) % b.len()]);
            best = best.min(segment_distance(p, q, r, s));
        }
    }
    best
}

fn point_segment(p: [Real; 2], a: [Real; 2], b: [Real; 2]) -> Real {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 { (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0) } else { 0.0 };
    ((p[0] - a[0] - t * dx).powi(2) + (p[1] - a[1] - t * dy).powi(2)).sqrt()
}

fn cross(o: [Real; 2], a: [Real; 2], b: [Real; 2]) -> Real {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

fn segment_distance(p: [Real; 2], q: [Real; 2], r: [Real; 2], s: [Real; 2]) -> Real {
    let crosses = cross(p, q, r) * cross(p, q, s) < 0.0 && cross(r, s, p) * cross(r, s, q) < 0.0;
    if crosses {
        return 0.0;
    }
    point_segment(p, r, s).min(point_segment(q, r, s)).min(point_segment(r, p, q)).min(point_segment(s, p, q))
}

/// Groups of regions (indices into `regions`, each group ascending, groups by their first region) whose cut
/// lines (in cells) come within `reach` cells of each other, directly or through other regions of the group.
pub fn insert_groups(regions: &[RegionCells], reach: Real) -> Vec<Vec<usize>> {
    let n = regions.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut k: usize) -> usize {
        while parent[k] != k {
            parent[k] = parent[parent[k]];
            k = parent[k];
        }
        k
    }
    for a in 0..n {
        for b in a + 1..n {
            // Bounding boxes (rows, columns of cells) further apart than the reach cannot be close.
            let ([a0, a1, a2, a3], [b0, b1, b2, b3]) = (regions[a].bounds, regions[b].bounds);
            let gap_rows = (b0 as Real - a1 as Real).max(a0 as Real - b1 as Real) - 1.0;
            let gap_cols = (b2 as Real - a3 as Real).max(a2 as Real - b3 as Real) - 1.0;
            if gap_rows.max(gap_cols) > reach {
                continue;
            }
            if outline_distance(&regions[a].outline, &regions[b].outline) <= reach {
                let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
                parent[ra.max(rb)] = ra.min(rb);
            }
        }
    }
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut group_of = vec![usize::MAX; n];
    for k in 0..n {
        let r = root(&mut parent, k);
        if group_of[r] == usize::MAX {
            group_of[r] = groups.len();
            groups.push(Vec::new());
        }
        groups[group_of[r]].push(k);
    }
    groups
}

/// The cells of a `width × height` grid within `radius` cells (centre to centre) of a set of cells.
pub fn grow(cells: &[bool], width: usize, height: usize, radius: Real) -> Vec<bool> {
    let r = radius.floor() as i64;
    let r2 = radius * radius;
    let offsets: Vec<(i64, i64)> = (-r..=r)
        .flat_map(|di| (-r..=r).map(move |dj| (di, dj)))
        .filter(|&(di, dj)| ((di * di + dj * dj) as Real) <= r2)
        .collect();
    let mut out = cells.to_vec();
    let inside = |y: i64, x: i64| y >= 0 && x >= 0 && (y as usize) < height && (x as usize) < width;
    for i in 0..height as i64 {
        for j in 0..width as i64 {
            if !cells[i as usize * width + j as usize] {
                continue;
            }
            // Only cells on the set's edge reach beyond it.
            let edge = [(-1, 0), (1, 0), (0, -1), (0, 1)].iter().any(|&(di, dj)| {
                !inside(i + di, j + dj) || !cells[((i + di) as usize) * width + (j + dj) as usize]
            });
            if !edge {
                continue;
            }
            for &(di, dj) in &offsets {
                if inside(i + di, j + dj) {
                    out[((i + di) as usize) * width + (j + dj) as usize] = true;
                }
            }
        }
    }
    out
}

/// The triangles of a solid's back (every corner at `z` ≤ `tolerance`), in the solid's x and y.
pub fn back_triangles(positions: &[Vec3], triangles: &[[u32; 3]], tolerance: Real) -> Vec<[[Real; 2]; 3]> {
    triangles
        .iter()
        .filter(|t| t.iter().all(|&v| positions[v as usize].z <= tolerance))
        .map(|t| t.map(|v| [positions[v as usize].x, positions[v as usize].y]))
        .collect()
}

/// Whether two triangles' insides overlap by more than `tolerance` (separating axes: the triangles are
/// apart, or only touch, when their projections on one of the six edge normals overlap by at most
/// `tolerance`).
pub fn triangles_overlap(a: &[[Real; 2]; 3], b: &[[Real; 2]; 3], tolerance: Real) -> bool {
    for t in [a, b] {
        for k in 0..3 {
            let (p, q) = (t[k], t[(k + 1) % 3]);
            let len = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
            if len == 0.0 {
                continue;
            }
            let normal = [(p[1] - q[1]) / len, (q[0] - p[0]) / len];
            let project = |u: &[[Real; 2]; 3]| {
                u.iter()
                    .map(|v| v[0] * normal[0] + v[1] * normal[1])
                    .fold((Real::INFINITY, Real::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)))
            };
            let ((a0, a1), (b0, b1)) = (project(a), project(b));
            if a1.min(b1) - a0.max(b0) <= tolerance {
                return false;
            }
        }
    }
    true
}

/// Checks that no two footprints (each a set of triangles) overlap by more than `tolerance`: an error naming
/// the two inserts otherwise.
pub fn check_no_overlap(
    labels: &[String],
    footprints: &[Vec<[[Real; 2]; 3]>],
    tolerance: Real,
) -> Result<()> {
    let bounds = |f: &[[[Real; 2]; 3]]| {
        f.iter()
            .flatten()
            .fold([Real::INFINITY, Real::INFINITY, Real::NEG_INFINITY, Real::NEG_INFINITY], |b, p| {
                [b[0].min(p[0]), b[1].min(p[1]), b[2].max(p[0]), b[3].max(p[1])]
            })
    };
    let boxes: Vec<[Real; 4]> = footprints.iter().map(|f| bounds(f)).collect();
    for i in 0..footprints.len() {
        for j in i + 1..footprints.len() {
            let (a, b) = (boxes[i], boxes[j]);
            if a[2].min(b[2]) - a[0].max(b[0]) <= tolerance || a[3].min(b[3]) - a[1].max(b[1]) <= tolerance {
                continue;
            }
            let overlap = footprints[i]
                .iter()
                .any(|s| footprints[j].iter().any(|t| triangles_overlap(s, t, tolerance)));
            if overlap {
                return Err(Error::new(
                    ErrorKind::Internal,
                    format!(
                        "the inserts {} and {} overlap behind the poster: use a narrower --flange-mm",
                        labels[i], labels[j]
                    ),
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangles_that_touch_do_not_overlap_and_crossing_ones_do() {
        let a = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        let touching = [[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]];
        let crossing = [[0.2, 0.2], [2.0, 0.2], [0.2, 2.0]];
        let apart = [[2.0, 2.0], [3.0, 2.0], [2.0, 3.0]];
        assert!(!triangles_overlap(&a, &touching, 1e-9));
        assert!(triangles_overlap(&a, &crossing, 1e-9));
        assert!(!triangles_overlap(&a, &apart, 1e-9));
    }

    #[test]
    fn segments_measure_their_distance() {
        assert_eq!(segment_distance([0.0, 0.0], [2.0, 0.0], [1.0, -1.0], [1.0, 1.0]), 0.0);
        assert!((segment_distance([0.0, 0.0], [2.0, 0.0], [1.0, 0.5], [1.0, 1.0]) - 0.5).abs() < 1e-12);
        assert!((segment_distance([0.0, 0.0], [1.0, 0.0], [4.0, 4.0], [4.0, 5.0]) - 5.0).abs() < 1e-12);
    }
}

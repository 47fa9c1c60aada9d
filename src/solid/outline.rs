//! The silhouette outline of a backing plate: the object's mask grown by the margin, holes filled, traced
//! as a polygon through cell corners and simplified (Douglas–Peucker), kept simple.

use crate::error::{Error, ErrorKind, Result};

/// Grows a mask by a disc of `radius` cells, fills its holes and removes diagonal-only contacts, so that its
/// boundary is one simple loop. Errors when the grown mask falls into several separate pieces.
pub fn plate_region(mask: &[bool], width: usize, height: usize, radius: usize) -> Result<Vec<bool>> {
    let r = radius as i64;
    let mut region = vec![false; width * height];
    let offsets: Vec<(i64, i64)> = (-r..=r)
        .flat_map(|di| (-r..=r).map(move |dj| (di, dj)))
        .filter(|(di, dj)| di * di + dj * dj <= r * r)
        .collect();
    for i in 0..height {
        for j in 0..width {
            if !mask[i * width + j] {
                continue;
            }
            region[i * width + j] = true;
            // Only cells on the mask's edge can reach beyond it: stamp the disc there.
            let edge = [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)].iter().any(|&(di, dj)| {
                let (y, x) = (i as i64 + di, j as i64 + dj);
                y < 0
                    || x < 0
                    || y as usize >= height
                    || x as usize >= width
                    || !mask[y as usize * width + x as usize]
            });
            if !edge {
                continue;
            }
            for &(di, dj) in &offsets {
                let (y, x) = (i as i64 + di, j as i64 + dj);
                if y >= 0 && x >= 0 && (y as usize) < height && (x as usize) < width {
                    region[y as usize * width + x as usize] = true;
                }
            }
        }
    }
    loop {
        fill_holes(&mut region, width, height);
        // Two cells touching only at a corner would pinch the outline: join them.
        let mut changed = false;
        for i in 0..height.saturating_sub(1) {
            for j in 0..width.saturating_sub(1) {
                let k = i * width + j;
                let (a, b, c, d) = (region[k], region[k + 1], region[k + width], region[k + width + 1]);
                if a && d && !b && !c {
                    region[k + 1] = true;
                    region[k + width] = true;
                    changed = true;
                } else if b && c && !a && !d {
                    region[k] = true;
                    region[k + width + 1] = true;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    let pieces = count_components(&region, width, height);
    if pieces > 1 {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!(
                "the object's silhouette falls into {pieces} separate pieces at this margin: use a larger margin, or the rectangle outline"
            ),
        ));
    }
    Ok(region)
}

fn flood(region: &[bool], width: usize, height: usize, seeds: Vec<usize>, want: bool, seen: &mut [bool]) {
    let mut stack = seeds;
    while let Some(k) = stack.pop() {
        if seen[k] || region[k] != want {
            continue;
        }
        seen[k] = true;
        let (i, j) = (k / width, k % width);
        if i > 0 {
            stack.push(k - width);
        }
        if i + 1 < height {
            stack.push(k + width);
        }
        if j > 0 {
            stack.push(k - 1);
        }
        if j + 1 < width {
            stack.push(k + 1);
        }
    }
}

fn fill_holes(region: &mut [bool], width: usize, height: usize) {
    let mut outside = vec![false; region.len()];
    let border: Vec<usize> = (0..width)
        .flat_map(|j| [j, (height - 1) * width + j])
        .chain((0..height).flat_map(|i| [i * width, i * width + width - 1]))
        .collect();
    flood(region, width, height, border, false, &mut outside);
    for (r, o) in region.iter_mut().zip(&outside) {
        if !*o {
            *r = true;
        }
    }
}

fn count_components(region: &[bool], width: usize, height: usize) -> usize {
    let mut seen = vec![false; region.len()];
    let mut count = 0;
    for k in 0..region.len() {
        if region[k] && !seen[k] {
            count += 1;
            flood(region, width, height, vec![k], true, &mut seen);
        }
    }
    count
}

/// The boundary of a region (one simple loop, as [`plate_region`] makes) through cell corners, in cell
/// coordinates (x = column, y = row; cell centres at integers), clockwise on screen (counter-clockwise with
/// y up), straight runs merged.
pub fn trace(region: &[bool], width: usize, height: usize) -> Vec<[f64; 2]> {
    use std::collections::HashMap;
    let inside = |i: i64, j: i64| {
        i >= 0
            && j >= 0
            && (i as usize) < height
            && (j as usize) < width
            && region[i as usize * width + j as usize]
    };
    // Corners as integer pairs (2j − 1 … so that half-cells are exact): corner (cx, cy) = (j − ½, i − ½).
    let mut next: HashMap<(i64, i64), (i64, i64)> = HashMap::new();
    for i in 0..height as i64 {
        for j in 0..width as i64 {
            if !inside(i, j) {
                continue;
            }
            let (l, r, t, b) = (j, j + 1, i, i + 1); // corner indices: corner (c, r) sits at (c − ½, r − ½)
            if !inside(i - 1, j) {
                next.insert((l, t), (r, t));
            }
            if !inside(i, j + 1) {
                next.insert((r, t), (r, b));
            }
            if !inside(i + 1, j) {
                next.insert((r, b), (l, b));
            }
            if !inside(i, j - 1) {
                next.insert((l, b), (l, t));
            }
        }
    }
    let Some(&start) = next.keys().min() else { return Vec::new() };
    let mut loop_ = vec![start];
    let mut at = start;
    while let Some(&n) = next.get(&at) {
        if n == start || loop_.len() > next.len() {
            break;
        }
        loop_.push(n);
        at = n;
    }
    // Merge straight runs.
    let m = loop_.len();
    let corners: Vec<(i64, i64)> = (0..m)
        .filter(|&k| {
            let (a, b, c) = (loop_[(k + m - 1) % m], loop_[k], loop_[(k + 1) % m]);
            (b.0 - a.0) * (c.1 - b.1) - (b.1 - a.1) * (c.0 - b.0) != 0
        })
        .map(|k| loop_[k])
        .collect();
    corners.iter().map(|&(c, r)| [c as f64 - 0.5, r as f64 - 0.5]).collect()
}

fn segments_cross(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let orient =
        |p: [f64; 2], q: [f64; 2], r: [f64; 2]| (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
    let (d1, d2, d3, d4) = (orient(c, d, a), orient(c, d, b), orient(a, b, c), orient(a, b, d));
    ((d1 > 0.0) != (d2 > 0.0))
        && ((d3 > 0.0) != (d4 > 0.0))
        && d1 != 0.0
        && d2 != 0.0
        && d3 != 0.0
        && d4 != 0.0
}

/// True when no two non-adjacent edges of a closed polygon cross.
pub fn is_simple(poly: &[[f64; 2]]) -> bool {
    let n = poly.len();
    if n < 3 {
        return false;
    }
    for i in 0..n {
        for j in i + 2..n {
            if i == 0 && j == n - 1 {
                continue;
            }
            if segments_cross(poly[i], poly[(i + 1) % n], poly[j], poly[(j + 1) % n]) {
                return false;
            }
        }
    }
    true
}

/// Douglas–Peucker simplification of a closed polygon to `tolerance`, or the polygon itself when the
/// simplified one would not be simple.
pub fn simplify(poly: &[[f64; 2]], tolerance: f64) -> Vec<[f64; 2]> {
    let n = poly.len();
    if n <= 4 {
        return poly.to_vec();
    }
    fn dp(p: &[[f64; 2]], tol: f64, keep: &mut [bool], lo: usize, hi: usize) {
        if hi <= lo + 1 {
            return;
        }
        let (a, b) = (p[lo], p[hi]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = (dx * dx + dy * dy).sqrt().max(1e-12);
        let (mut best, mut at) = (0.0, lo);
        for (k, q) in p.iter().enumerate().take(hi).skip(lo + 1) {
            let d = ((q[0] - a[0]) * dy - (q[1] - a[1]) * dx).abs() / len;
            if d > best {
                best = d;
                at = k;
            }
        }
        if best > tol {
            keep[at] = true;
            dp(p, tol, keep, lo, at);
            dp(p, tol, keep, at, hi);
        }
    }
    // Split the loop at its first vertex and the one farthest from it.
    let far = (1..n).max_by(|&i, &j| {
        let d = |k: usize| (poly[k][0] - poly[0][0]).powi(2) + (poly[k][1] - poly[0][1]).powi(2);
        d(i).total_cmp(&d(j))
    });
    let far = far.unwrap_or(n / 2);
    let mut closed = poly.to_vec();
    closed.push(poly[0]);
    let mut keep = vec![false; n + 1];
    keep[0] = true;
    keep[far] = true;
    dp(&closed, tolerance, &mut keep, 0, far);
    dp(&closed, tolerance, &mut keep, far, n);
    let out: Vec<[f64; 2]> = (0..n).filter(|&k| keep[k]).map(|k| poly[k]).collect();
    if out.len() >= 3 && is_simple(&out) { out } else { poly.to_vec() }
}

/// Cells whose centres lie strictly inside a polygon (cell coordinates), by scanlines.
pub fn inside_cells(poly: &[[f64; 2]], width: usize, height: usize) -> Vec<bool> {
    let mut inside = vec![false; width * height];
    let n = poly.len();
    let mut xs = Vec::new();
    for i in 0..height {
        let y = i as f64;
        xs.clear();
        for k in 0..n {
            let (a, b) = (poly[k], poly[(k + 1) % n]);
            if (a[1] <= y) != (b[1] <= y) {
                xs.push(a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]));
            }
        }
        xs.sort_by(f64::total_cmp);
        for pair in xs.chunks_exact(2) {
            let from = (pair[0] + 1e-9).ceil().max(0.0) as usize;
            let to = (pair[1] - 1e-9).floor();
            if to < 0.0 {
                continue;
            }
            for j in from..=(to as usize).min(width - 1) {
                if (j as f64) > pair[0] + 1e-9 && (j as f64) < pair[1] - 1e-9 {
                    inside[i * width + j] = true;
                }
            }
        }
    }
    inside
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disc_outline_is_simple_and_covers_the_mask() {
        let (w, h) = (40, 30);
        let mask: Vec<bool> = (0..w * h)
            .map(|k| {
                let (i, j) = ((k / w) as f64 - 15.0, (k % w) as f64 - 20.0);
                (i * i + j * j).sqrt() < 8.0 && !(i.abs() < 2.0 && j.abs() < 2.0) // a ring: its hole gets filled
            })
            .collect();
        let region = plate_region(&mask, w, h, 3).unwrap();
        let poly = simplify(&trace(&region, w, h), 0.45);
        assert!(is_simple(&poly) && poly.len() >= 8);
        let inside = inside_cells(&poly, w, h);
        for k in 0..w * h {
            if mask[k] {
                assert!(inside[k], "mask cell {k} outside the outline");
            }
        }
        // Two far blobs do not make one plate.
        let two: Vec<bool> =
            (0..w * h).map(|k| k % w == 3 && k / w == 3 || k % w == 35 && k / w == 25).collect();
        assert!(plate_region(&two, w, h, 2).is_err());
    }
}

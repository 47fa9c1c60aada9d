//! The adaptive top of a large grid in tiles, refined in parallel.
//!
//! The grid is cut by a few lines of samples into tiles of about [`TILE`] cells a side. Each line is first
//! simplified on its own, in one dimension: its samples split at the worst one until every sample is within
//! the tolerance of the polyline through the kept ones (the same vertical error as the top's). The kept
//! samples are the tiles' shared boundary: each tile is then triangulated from its boundary points and
//! refined by [`super::tin`]'s greedy insertion, with the line samples left out of its scans (they are
//! within the tolerance already, on the tile's own edges), so no tile ever puts a vertex on a shared edge and
//! the tiles meet vertex to vertex. The tiles are independent, so they are refined in parallel, each over a
//! working set that fits the cache; the layout depends only on the grid's size (not on the thread count),
//! so the top is the same on every machine.
//!
//! The price is the boundary: its lines keep the vertices a 1-D fit needs, a little more than the 2-D
//! refinement would have placed near them (0.1 to 1 % more triangles on the shared height maps).

use super::delaunay::Lean;
use super::scan::Height;
use super::tin::{Budget, COMPACT_ROUNDING, Sample, Tin, refine_on};
use crate::error::{Error, ErrorKind, Result};
use crate::math::Real;
use rayon::prelude::*;
use std::collections::HashMap;

/// The side of a tile, in cells: the grid is cut into tiles when it is wider or taller than one and a half.
pub(super) const TILE: usize = 512;

/// Whether a `width × height` grid is refined in tiles.
pub(super) fn tiled(width: usize, height: usize) -> bool {
    width.max(height) > TILE + TILE / 2
}

/// Where the cutting lines of a side of `n` samples are: `0`, the inner cuts and `n − 1`, about [`TILE`]
/// apart.
fn cuts(n: usize) -> Vec<usize> {
    let tiles = (n - 1).div_ceil(TILE).max(1);
    (0..=tiles).map(|i| i * (n - 1) / tiles).collect()
}

/// The samples a line keeps: `forced` (sorted, the line's ends among them) and, between each two, the worst
/// sample of the span, recursively, until every sample of `z` (NaN: none) is within `max_error` of the
/// polyline. Returns the kept positions, sorted, and the largest error left.
fn simplify_line(z: impl Fn(usize) -> f64, forced: &[usize], max_error: Real) -> (Vec<usize>, Real) {
    let mut kept = Vec::with_capacity(forced.len());
    let mut left: Real = 0.0;
    let mut stack = Vec::new();
    for pair in forced.windows(2) {
        kept.push(pair[0]);
        // Spans still to split, right to left on the stack so that they come off in order.
        stack.push((pair[0], pair[1]));
        while let Some((a, b)) = stack.pop() {
            let (za, zb) = (z(a), z(b));
            let mut worst: Option<(Real, usize)> = None;
            for i in a + 1..b {
                let t = (i - a) as Real / (b - a) as Real;
                let e = (z(i) - (za + (zb - za) * t)).abs();
                if !e.is_nan() && worst.is_none_or(|(w, _)| e > w) {
                    worst = Some((e, i));
                }
            }
            match worst {
                Some((e, i)) if e > max_error => {
                    stack.push((i, b));
                    stack.push((a, i));
                }
                Some((e, _)) => {
                    left = left.max(e);
                    if b != pair[1] {
                        kept.push(b);
                    }
                }
                None => {
                    if b != pair[1] {
                        kept.push(b);
                    }
                }
            }
        }
    }
    kept.extend(forced.last());
    (kept, left)
}

/// The cutting lines, simplified: the rows kept on each vertical line and the columns kept on each
/// horizontal one, with the largest error left on any.
struct Lines {
    xs: Vec<usize>,
    ys: Vec<usize>,
    /// `vertical[i]`: the rows kept on column `xs[i]`.
    vertical: Vec<Vec<usize>>,
    /// `horizontal[j]`: the columns kept on row `ys[j]`.
    horizontal: Vec<Vec<usize>>,
    error: Real,
}

/// Simplifies every cutting line of the grid, with the crossings and the `seeds` on a line kept.
fn lines(width: usize, height: usize, z: &[f64], seeds: &[(usize, usize)], max_error: Real) -> Lines {
    let (xs, ys) = (cuts(width), cuts(height));
    let forced = |cross: &[usize], on: &dyn Fn(&(usize, usize)) -> Option<usize>| {
        let mut f: Vec<usize> = cross.iter().copied().chain(seeds.iter().filter_map(on)).collect();
        f.sort_unstable();
        f.dedup();
        f
    };
    let vertical: Vec<(Vec<usize>, Real)> = xs
        .par_iter()
        .map(|&x| {
            let f = forced(&ys, &|&(sx, sy)| (sx == x).then_some(sy));
            simplify_line(|y| z[y * width + x], &f, max_error)
        })
        .collect();
    let horizontal: Vec<(Vec<usize>, Real)> = ys
        .par_iter()
        .map(|&y| {
            let f = forced(&xs, &|&(sx, sy)| (sy == y).then_some(sx));
            simplify_line(|x| z[y * width + x], &f, max_error)
        })
        .collect();
    let error = vertical.iter().chain(&horizontal).map(|l| l.1).fold(0.0, Real::max);
    Lines {
        xs,
        ys,
        vertical: vertical.into_iter().map(|l| l.0).collect(),
        horizontal: horizontal.into_iter().map(|l| l.0).collect(),
        error,
    }
}

impl Lines {
    /// The boundary points of tile `(i, j)`, each once, as `(column, row)`.
    fn boundary(&self, i: usize, j: usize) -> Vec<(usize, usize)> {
        let (x0, x1, y0, y1) = (self.xs[i], self.xs[i + 1], self.ys[j], self.ys[j + 1]);
        let across = |cols: &[usize], y: usize| {
            cols.iter().filter(move |&&x| x0 <= x && x <= x1).map(move |&x| (x, y)).collect::<Vec<_>>()
        };
        let down = |rows: &[usize], x: usize| {
            rows.iter().filter(move |&&y| y0 <= y && y <= y1).map(move |&y| (x, y)).collect::<Vec<_>>()
        };
        let mut points = across(&self.horizontal[j], y0);
        points.extend(across(&self.horizontal[j + 1], y1));
        points.extend(down(&self.vertical[i], x0));
        points.extend(down(&self.vertical[i + 1], x1));
        points.sort_unstable();
        points.dedup();
        points
    }

    /// Whether `(x, y)` is on a cutting line.
    fn on_line(&self, x: usize, y: usize) -> bool {
        self.xs.binary_search(&x).is_ok() || self.ys.binary_search(&y).is_ok()
    }
}

/// `z` cast by `cast`, with the samples on the cutting lines `nan`, in parallel rows.
fn masked<S: Copy + Send + Sync>(
    z: &[f64],
    width: usize,
    lines: &Lines,
    cast: impl Fn(f64) -> S + Sync,
    nan: S,
) -> Vec<S> {
    let mut out: Vec<S> = z.par_iter().map(|&h| cast(h)).collect();
    out.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
        if lines.ys.binary_search(&y).is_ok() {
            row.fill(nan);
        } else {
            lines.xs.iter().for_each(|&x| row[x] = nan);
        }
    });
    out
}

/// One refined tile: its vertices (`(column, row, height)`)
/// and triangles (indices into them, counter-clockwise), and the largest error left.
struct TileTin {
    vertices: Vec<[f64; 3]>,
    triangles: Vec<[u32; 3]>,
    error: Real,
}

/// Triangulates tile `(i, j)` from its boundary points and the seeds inside it, then refines it on
/// `scan_z` (the cutting lines' samples NaN) to `max_error`.
#[allow(clippy::too_many_arguments)]
fn refine_tile<S: Height>(
    lines: &Lines,
    (i, j): (usize, usize),
    (width, height): (usize, usize),
    scan_z: &[S],
    z: &[f64],
    seeds: &[(usize, usize)],
    max_error: Real,
    budget: &Budget,
) -> Result<TileTin> {
    let internal =
        |what: String| Error::new(ErrorKind::Internal, format!("tile triangulation failed: {what}"));
    let (x0, x1, y0, y1) = (lines.xs[i], lines.xs[i + 1], lines.ys[j], lines.ys[j + 1]);
    let inside = seeds.iter().filter(|&&(x, y)| x0 < x && x < x1 && y0 < y && y < y1 && !lines.on_line(x, y));
    let points: Vec<(usize, usize)> = lines.boundary(i, j).into_iter().chain(inside.copied()).collect();
    let sample = |x: usize, y: usize| Sample::at(x, y, width, z);
    let mut dt = Lean::rectangle([sample(x0, y0), sample(x1, y0), sample(x1, y1), sample(x0, y1)])?;
    for &(x, y) in &points {
        dt.insert(sample(x, y))?;
    }
    if dt.points.len() != points.len() {
        return Err(internal("a boundary point was repeated or missed".into()));
    }
    let error = refine_on(&mut dt, width, height, scan_z, z, max_error, budget)?;
    Ok(TileTin {
        vertices: dt.points.iter().map(|s| [s.p.x, s.p.y, s.z]).collect(),
        triangles: dt.triangles().collect(),
        error,
    })
}

/// [`super::triangulate_seeded`] in tiles (see the module docs): the same bound on every sample.
pub(super) fn triangulate_tiled(
    width: usize,
    height: usize,
    z: &[f64],
    seeds: &[(usize, usize)],
    max_error: Real,
    max_triangles: usize,
) -> Result<Tin> {
    // The lines to a hair under the tolerance, so that no rounding of the tiles' planes along them matters.
    let lines = lines(width, height, z, seeds, max_error * (1.0 - 1e-9));
    // The scans read a compact f32 copy when its rounding is small (as `tin::refine` does), the lines NaN.
    let rounding = z.par_iter().map(|&h| (h - f64::from(h as f32)).abs()).reduce(|| 0.0, f64::max);
    let compact = rounding <= max_error * COMPACT_ROUNDING;
    let copy: Vec<f32> = if compact { masked(z, width, &lines, |h| h as f32, f32::NAN) } else { Vec::new() };
    let masked: Vec<f64> = if compact { Vec::new() } else { masked(z, width, &lines, |h| h, f64::NAN) };
    let budget = Budget::new(max_triangles, 0);
    let tiles: Vec<(usize, usize)> =
        (0..lines.ys.len() - 1).flat_map(|j| (0..lines.xs.len() - 1).map(move |i| (i, j))).collect();
    let size = (width, height);
    let refined: Vec<TileTin> = if compact {
        let tol = max_error - rounding;
        let r = tiles.par_iter().map(|&t| refine_tile(&lines, t, size, &copy, z, seeds, tol, &budget));
        let mut refined = r.collect::<Result<Vec<_>>>()?;
        refined.iter_mut().for_each(|t| t.error += rounding);
        refined
    } else {
        let r =
            tiles.par_iter().map(|&t| refine_tile(&lines, t, size, &masked, z, seeds, max_error, &budget));
        r.collect::<Result<Vec<_>>>()?
    };
    Ok(stitch(&lines, &tiles, refined))
}

/// The tiles joined into one TIN: each boundary point once (the tiles' boundary points are their first
/// vertices), the inner vertices of each tile after them.
fn stitch(lines: &Lines, tiles: &[(usize, usize)], refined: Vec<TileTin>) -> Tin {
    let mut vertices: Vec<[f64; 3]> = Vec::new();
    let mut shared: HashMap<(usize, usize), u32> = HashMap::new();
    let mut triangles = Vec::with_capacity(refined.iter().map(|t| t.triangles.len()).sum());
    let mut max_error = lines.error;
    for (&(i, j), tile) in tiles.iter().zip(refined) {
        let (x0, x1, y0, y1) = (lines.xs[i], lines.xs[i + 1], lines.ys[j], lines.ys[j + 1]);
        let mut index: Vec<u32> = Vec::with_capacity(tile.vertices.len());
        for v in &tile.vertices {
            let fresh = |vertices: &mut Vec<[f64; 3]>| {
                vertices.push(*v);
                (vertices.len() - 1) as u32
            };
            let (x, y) = (v[0] as usize, v[1] as usize);
            let id = if x == x0 || x == x1 || y == y0 || y == y1 {
                *shared.entry((x, y)).or_insert_with(|| fresh(&mut vertices))
            } else {
                fresh(&mut vertices)
            };
            index.push(id);
        }
        triangles.extend(tile.triangles.iter().map(|t| t.map(|k| index[k as usize])));
        max_error = max_error.max(tile.error);
    }
    Tin { vertices, triangles, max_error }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_keeps_what_its_error_needs() {
        // A tent: its peak must stay, the flanks need nothing else.
        let z = |i: usize| 10.0 - (i as f64 - 50.0).abs();
        let (kept, left) = simplify_line(z, &[0, 100], 0.01);
        assert_eq!(kept, vec![0, 50, 100]);
        assert!(left <= 0.01);
        // Forced points stay, in order, each once.
        let (kept, _) = simplify_line(z, &[0, 20, 50, 100], 0.01);
        assert_eq!(kept, vec![0, 20, 50, 100]);
        // Every sample of a wiggle within the error of the polyline.
        let z = |i: usize| (i as f64 * 0.37).sin() * 3.0;
        let (kept, left) = simplify_line(z, &[0, 300], 0.05);
        assert!(left <= 0.05);
        for pair in kept.windows(2) {
            for i in pair[0]..=pair[1] {
                let t = (i - pair[0]) as f64 / (pair[1] - pair[0]) as f64;
                assert!((z(i) - (z(pair[0]) + (z(pair[1]) - z(pair[0])) * t)).abs() <= 0.05 + 1e-12);
            }
        }
    }

    #[test]
    fn cuts_are_about_a_tile_apart_and_cover_the_side() {
        assert_eq!(cuts(1025), vec![0, 512, 1024]);
        let c = cuts(3000);
        assert_eq!((c[0], *c.last().unwrap()), (0, 2999));
        assert!(c.windows(2).all(|w| w[1] - w[0] <= TILE && w[1] - w[0] >= TILE / 2));
    }

    #[test]
    fn tiles_meet_vertex_to_vertex_and_every_sample_is_within_the_error() {
        let (w, h) = (1100, 830);
        assert!(tiled(w, h));
        let z: Vec<f64> = (0..w * h)
            .map(|k| {
                let (x, y) = ((k % w) as f64 / 37.0, (k / w) as f64 / 23.0);
                (x * 1.3).sin() * (y * 0.7).cos() + 0.3 * (x * y).sin() + if k % 977 == 0 { 0.5 } else { 0.0 }
            })
            .collect();
        let seeds = [(0, 100), (w - 1, 400), (500, 0), (512, 300), (700, 700)];
        let e = 0.02;
        let tin = super::super::triangulate_seeded(w, h, &z, &seeds, e, 1 << 22).unwrap();
        assert!(tin.max_error <= e);
        // Every seed is a vertex.
        for &(x, y) in &seeds {
            assert!(tin.vertices.iter().any(|v| v[0] == x as f64 && v[1] == y as f64), "seed ({x}, {y})");
        }
        // Counter-clockwise triangles covering the rectangle once, every inner edge shared by two of them.
        let mut area = 0.0;
        let mut edges: HashMap<(u32, u32), usize> = HashMap::new();
        for t in &tin.triangles {
            let [a, b, c] = t.map(|i| tin.vertices[i as usize]);
            let d = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            assert!(d > 0.0, "a triangle is not counter-clockwise");
            area += d / 2.0;
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
            }
        }
        assert!((area - ((w - 1) * (h - 1)) as f64).abs() < 1e-6);
        let on_rim =
            |v: [f64; 3]| v[0] == 0.0 || v[1] == 0.0 || v[0] == (w - 1) as f64 || v[1] == (h - 1) as f64;
        for (&(a, b), &n) in &edges {
            assert_eq!(n, 1, "an edge used twice in one direction");
            if !edges.contains_key(&(b, a)) {
                let (va, vb) = (tin.vertices[a as usize], tin.vertices[b as usize]);
                let same_side = (va[0] == vb[0] && (va[0] == 0.0 || va[0] == (w - 1) as f64))
                    || (va[1] == vb[1] && (va[1] == 0.0 || va[1] == (h - 1) as f64));
                assert!(on_rim(va) && on_rim(vb) && same_side, "an open edge inside the grid: {va:?} {vb:?}");
            }
        }
        // Every sample within the error of the triangle that holds it.
        for t in &tin.triangles {
            let [a, b, c] = t.map(|i| tin.vertices[i as usize]);
            let d = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            let (x0, x1) = (a[0].min(b[0]).min(c[0]) as usize, a[0].max(b[0]).max(c[0]) as usize);
            let (y0, y1) = (a[1].min(b[1]).min(c[1]) as usize, a[1].max(b[1]).max(c[1]) as usize);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let (px, py) = (x as f64, y as f64);
                    let l1 = ((px - a[0]) * (c[1] - a[1]) - (py - a[1]) * (c[0] - a[0])) / d;
                    let l2 = ((b[0] - a[0]) * (py - a[1]) - (b[1] - a[1]) * (px - a[0])) / d;
                    let l0 = 1.0 - l1 - l2;
                    if l0 >= -1e-12 && l1 >= -1e-12 && l2 >= -1e-12 {
                        let s = l0 * a[2] + l1 * b[2] + l2 * c[2];
                        assert!((s - z[y * w + x]).abs() <= e + 1e-9, "sample ({x}, {y})");
                    }
                }
            }
        }
        // The same top on every run (the tiles run in parallel).
        let again = super::super::triangulate_seeded(w, h, &z, &seeds, e, 1 << 22).unwrap();
        assert_eq!(again.triangles, tin.triangles);
        // The budget holds across tiles.
        let small = super::super::triangulate_seeded(w, h, &z, &seeds, e, tin.triangles.len() / 2);
        assert!(small.is_err());
    }
}

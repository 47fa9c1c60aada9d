//! The printable solid (DESIGN §4.6): the relief's top meshed adaptively, side walls, a flat back and a
//! backing plate under the lowest point, checked to be a closed, oriented 2-manifold.

mod check;
mod delaunay;
mod estimate;
mod outline;
mod scan;
mod tiles;
mod tin;
mod walls;

pub use check::{SolidChecks, check_solid};
pub use estimate::estimate_top_vertices;
pub use outline::{inside_cells, is_simple, plate_region, simplify, trace};
pub use tin::{Tin, triangulate, triangulate_polygon, triangulate_seeded};
pub use walls::min_angle_deg;

use crate::error::{Error, ErrorKind, Result};
use crate::heightfield::HeightField;
use crate::math::{Real, Vec3};

/// Options of [`build_solid`]. Lengths in the field's units (millimetres for printing).
#[non_exhaustive]
#[derive(Clone, Debug)]
pub struct SolidOptions {
    /// Largest vertical distance between the top surface and the height field at any cell.
    pub max_error: Real,
    /// Thickness of the backing plate under the lowest point of the relief.
    pub plate_thickness: Real,
    /// Flat border around the height field's grid (the plate's margin), rounded down to whole cells.
    pub margin: Real,
    /// Most triangles in the top surface (guards against a tiny error on a huge grid).
    pub max_triangles: usize,
    /// The plate's outline. Default value: [`PlateOutline::Rectangle`].
    pub outline: PlateOutline,
}

/// The shape of the backing plate seen from above.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PlateOutline {
    /// The grid's rectangle grown by the margin.
    Rectangle,
    /// The object's silhouette grown by the margin, holes filled: the outline lies at most the margin (and at
    /// least 1.5 cells) beyond the centres of the mask's outer cells.
    Silhouette,
}

impl SolidOptions {
    /// Options with a maximum error and a plate thickness, no margin, and at most 20 million triangles.
    pub fn new(max_error: Real, plate_thickness: Real) -> SolidOptions {
        SolidOptions {
            max_error,
            plate_thickness,
            margin: 0.0,
            max_triangles: 20_000_000,
            outline: PlateOutline::Rectangle,
        }
    }

    /// Sets the outline.
    pub fn with_outline(mut self, outline: PlateOutline) -> Self {
        self.outline = outline;
        self
    }

    /// Sets the margin.
    pub fn with_margin(mut self, margin: Real) -> Self {
        self.margin = margin;
        self
    }
}

/// A closed triangle solid.
#[derive(Clone, Debug)]
pub struct Solid {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Triangles, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// The point of the height field's world (its grid's x and y, heights as z) now at the origin: a
    /// vertex's world position is `position + origin`. Registers a solid with what it was cut from.
    pub origin: Vec3,
}

/// What [`build_solid`] measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SolidReport {
    /// Triangles of the adaptive top surface.
    pub top_triangle_count: usize,
    /// Triangles of the whole solid.
    pub triangle_count: usize,
    /// Largest vertical distance between the top and the height field over all cells.
    pub max_top_error: Real,
    /// Height range (max − min) of the top's vertices: 0 when the top is the flat plane.
    pub top_depth: Real,
    /// Size of the solid along x, y and z.
    pub size: [Real; 3],
    /// The checks (all hold, or the build fails).
    pub checks: SolidChecks,
}

/// Builds the solid of a height field: the top (the field inside its mask, the background plane at 0 around
/// it, plus the margin), four side walls and a flat back `plate_thickness` below the lowest point, placed
/// with its lowest corner at the origin.
pub fn build_solid(field: &HeightField, options: &SolidOptions) -> Result<(Solid, SolidReport)> {
    let g = &field.grid;
    if !(options.plate_thickness.is_finite() && options.plate_thickness > 0.0) {
        return Err(Error::new(ErrorKind::InvalidOptions, "the backing plate must be thicker than 0"));
    }
    if !(options.margin.is_finite() && options.margin >= 0.0) {
        return Err(Error::new(ErrorKind::InvalidOptions, "the margin must not be negative"));
    }
    // Whole cells, rounded down, so the solid never outgrows the size it was fitted to.
    let margin_cells = (options.margin / g.cell_size + 1e-9).floor() as usize;
    if options.outline == PlateOutline::Silhouette {
        // The outline runs through cell corners, half a cell beyond the grown mask: keep it within the margin.
        let radius = (options.margin / g.cell_size - 0.5 + 1e-9).floor().max(1.0) as usize;
        return build_silhouette_solid(field, options, radius);
    }
    let pad = margin_cells;
    let (w, h) = (g.width + 2 * pad, g.height + 2 * pad);
    let mut z = vec![0.0; w * h];
    for i in 0..g.height {
        for j in 0..g.width {
            let k = g.index(i, j);
            if field.mask[k] {
                z[(i + pad) * w + j + pad] = field.height[k];
            }
        }
    }
    let seeds = boundary_seeds(w, h, &z, options.plate_thickness, g.cell_size);
    let tin = triangulate_seeded(w, h, &z, &seeds, options.max_error, options.max_triangles)?;
    let s = g.cell_size;
    // The padded grid's cell (0, 0) in the field's world.
    let (ox, oy) = (g.origin_x - pad as Real * s, g.origin_y + pad as Real * s);
    let to_world = |v: &[f64; 3]| Vec3::new(ox + (v[0] + 0.5) * s, oy - (v[1] + 0.5) * s, v[2]);
    let mut positions: Vec<Vec3> = tin.vertices.iter().map(to_world).collect();
    // (column, row) is counter-clockwise in the TIN; y = −row flips it, so reverse.
    let mut triangles: Vec<[u32; 3]> = tin.triangles.iter().map(|t| [t[0], t[2], t[1]]).collect();
    let top_triangle_count = triangles.len();
    // The four sides of the top's boundary, each walked counter-clockwise seen from above:
    // (position along the side, vertex).
    let (wl, hl) = ((w - 1) as f64, (h - 1) as f64);
    let mut sides: [Vec<(f64, u32)>; 4] = Default::default();
    for (i, v) in tin.vertices.iter().enumerate() {
        let (c, r) = (v[0], v[1]);
        let i = i as u32;
        if r == hl {
            sides[0].push((c, i)); // front edge (min y), towards +x
        }
        if c == wl {
            sides[1].push((hl - r, i)); // right edge, towards +y
        }
        if r == 0.0 {
            sides[2].push((wl - c, i)); // back edge, towards −x
        }
        if c == 0.0 {
            sides[3].push((r, i)); // left edge, towards −y
        }
    }
    let lowest = positions.iter().map(|p| p.z).fold(0.0, Real::min);
    let base = lowest - options.plate_thickness;
    // Base corners below the top's corners, in the same counter-clockwise order: front-left, front-right,
    // back-right, back-left.
    let (min_x, max_x) = (ox + 0.5 * s, ox + (wl + 0.5) * s);
    let (min_y, max_y) = (oy - (hl + 0.5) * s, oy - 0.5 * s);
    let n = positions.len() as u32;
    for (x, y) in [(min_x, min_y), (max_x, min_y), (max_x, max_y), (min_x, max_y)] {
        positions.push(Vec3::new(x, y, base));
    }
    let chains: Vec<Vec<u32>> = sides
        .iter_mut()
        .map(|side| {
            side.sort_by(|a, b| a.0.total_cmp(&b.0));
            side.iter().map(|&(_, i)| i).collect()
        })
        .collect();
    let ring = walls_around(&chains, n, base, &mut positions, &mut triangles)?;
    walls::back(&ring, base, &mut positions, &mut triangles)?;
    // Place the solid on the bed: lowest corner at the origin.
    finish(positions, triangles, top_triangle_count, tin.max_error, s)
}

/// Points on the boundary of a `w × h` grid of heights `z` that the top must have so that no boundary edge
/// is longer than [`walls::TOP_SPACING`] times the wall below it (at least `plate` high, plus the height
/// where it is above the plane), in cells of size `cell`.
fn boundary_seeds(w: usize, h: usize, z: &[f64], plate: Real, cell: Real) -> Vec<(usize, usize)> {
    let mut seeds = Vec::new();
    // Each side from one corner to the next: (start, step, length).
    let sides = [((0, 0), (1, 0), w), ((0, h - 1), (1, 0), w), ((0, 0), (0, 1), h), ((w - 1, 0), (0, 1), h)];
    for ((x0, y0), (dx, dy), len) in sides {
        let mut t = 0;
        loop {
            let (x, y) = (x0 + t * dx, y0 + t * dy);
            let wall = plate + z[y * w + x].max(0.0);
            let step = ((walls::TOP_SPACING * wall / cell).floor() as usize).max(1);
            // Spread the last steps evenly rather than leave a short one at the corner.
            let left = len - 1 - t;
            if left <= step {
                break;
            }
            t += if left < 2 * step { left / 2 } else { step };
            seeds.push((x0 + t * dx, y0 + t * dy));
        }
    }
    seeds
}

/// The walls around a top: `chains[k]` is the top's boundary from its corner `k` to corner `k + 1`
/// (counter-clockwise seen from above), and the base vertex under corner `k` is `first_base + k`. Returns
/// the base vertices all around, in the same order.
fn walls_around(
    chains: &[Vec<u32>],
    first_base: u32,
    base: Real,
    positions: &mut Vec<Vec3>,
    triangles: &mut Vec<[u32; 3]>,
) -> Result<Vec<u32>> {
    let n = chains.len();
    let length = |c: &Vec<u32>| {
        let (a, b) = (positions[c[0] as usize], positions[c[c.len() - 1] as usize]);
        (a.xy() - b.xy()).norm()
    };
    let lengths: Vec<Real> = chains.iter().map(length).collect();
    // The vertical edge at each corner, split where a wall beside it is narrow.
    let mut verticals: Vec<Vec<u32>> = Vec::with_capacity(n);
    for k in 0..n {
        let top = positions[chains[k][0] as usize];
        let shorter = lengths[k].min(lengths[(k + n - 1) % n]);
        let heights = walls::vertical_splits(base, top.z - base, shorter);
        verticals.push((positions.len() as u32..).take(heights.len()).collect());
        positions.extend(heights.iter().map(|&z| Vec3::new(top.x, top.y, z)));
    }
    let mut ring = Vec::new();
    for (k, chain) in chains.iter().enumerate() {
        let corners = (first_base + k as u32, first_base + ((k + 1) % n) as u32);
        let ends = (verticals[k].as_slice(), verticals[(k + 1) % n].as_slice());
        let base_chain = walls::wall(chain, corners, ends, base, positions, triangles)?;
        ring.extend_from_slice(&base_chain[..base_chain.len() - 1]);
    }
    Ok(ring)
}

/// Puts a solid on the bed (its lowest corner at the origin), checks it and reports it. A solid that fails
/// a check is a bug.
fn finish(
    mut positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    top_triangle_count: usize,
    max_top_error: Real,
    cell_size: Real,
) -> Result<(Solid, SolidReport)> {
    let (lo, hi) = positions
        .iter()
        .fold((Vec3::repeat(Real::INFINITY), Vec3::repeat(Real::NEG_INFINITY)), |(lo, hi), p| {
            (lo.inf(p), hi.sup(p))
        });
    for p in &mut positions {
        *p -= lo;
    }
    let size = [hi.x - lo.x, hi.y - lo.y, hi.z - lo.z];
    let checks = check_solid(&positions, &triangles, 1e-12 * cell_size * cell_size);
    if !checks.is_valid() {
        return Err(Error::new(ErrorKind::Internal, format!("the solid failed its checks: {checks:?}")));
    }
    let top = triangles[..top_triangle_count].iter().flatten().map(|&i| positions[i as usize].z);
    let (top_lo, top_hi) = top.fold((Real::INFINITY, Real::NEG_INFINITY), |(l, h), z| (l.min(z), h.max(z)));
    let report = SolidReport {
        top_triangle_count,
        triangle_count: triangles.len(),
        max_top_error,
        top_depth: (top_hi - top_lo).max(0.0),
        size,
        checks,
    };
    Ok((Solid { positions, triangles, origin: lo }, report))
}

/// The solid with a silhouette-shaped plate: the top inside the outline polygon, walls along it, the back.
fn build_silhouette_solid(
    field: &HeightField,
    options: &SolidOptions,
    radius: usize,
) -> Result<(Solid, SolidReport)> {
    let g = &field.grid;
    let pad = radius + 1;
    let (w, h) = (g.width + 2 * pad, g.height + 2 * pad);
    let mut z = vec![0.0; w * h];
    let mut mask = vec![false; w * h];
    for i in 0..g.height {
        for j in 0..g.width {
            let k = g.index(i, j);
            if field.mask[k] {
                z[(i + pad) * w + j + pad] = field.height[k];
                mask[(i + pad) * w + j + pad] = true;
            }
        }
    }
    if !mask.iter().any(|&m| m) {
        return Err(Error::new(
            ErrorKind::InvalidMesh,
            "the relief is empty: there is no silhouette to follow",
        ));
    }
    let region = outline::plate_region(&mask, w, h, radius)?;
    // The outline lies `radius` cells from the object: simplifying it by a tenth of that keeps it clear and smooth.
    let polygon = outline::simplify(&outline::trace(&region, w, h), (0.1 * radius as f64).max(0.45));
    let eligible = outline::inside_cells(&polygon, w, h);
    // Long outline edges are split, so that the walls under them stay short.
    let polygon = subdivide(&polygon, walls::TOP_SPACING * options.plate_thickness / g.cell_size);
    let (tin, _) =
        triangulate_polygon(w, h, &z, &polygon, &eligible, options.max_error, options.max_triangles)?;
    let s = g.cell_size;
    let (ox, oy) = (g.origin_x - pad as Real * s, g.origin_y + pad as Real * s);
    let to_world = |v: &[f64; 3]| Vec3::new(ox + (v[0] + 0.5) * s, oy - (v[1] + 0.5) * s, v[2]);
    let mut positions: Vec<Vec3> = tin.vertices.iter().map(to_world).collect();
    let up = |t: &[u32; 3], p: &[Vec3]| {
        let [a, b, c] = t.map(|i| p[i as usize]);
        (b - a).cross(&(c - a)).z
    };
    let mut triangles: Vec<[u32; 3]> = tin
        .triangles
        .iter()
        .map(|t| if up(t, &positions) >= 0.0 { *t } else { [t[0], t[2], t[1]] })
        .collect();
    let top_triangle_count = triangles.len();
    // The outline, counter-clockwise seen from above.
    let n = polygon.len();
    let mut ring: Vec<u32> = (0..n as u32).collect();
    let area: f64 = (0..n)
        .map(|k| {
            let (a, b) = (positions[k], positions[(k + 1) % n]);
            a.x * b.y - b.x * a.y
        })
        .sum();
    if area < 0.0 {
        ring.reverse();
    }
    let lowest = positions.iter().map(|p| p.z).fold(0.0, Real::min);
    let base = lowest - options.plate_thickness;
    let first_base = positions.len() as u32;
    for k in 0..n {
        let p = positions[k];
        positions.push(Vec3::new(p.x, p.y, base));
    }
    // The base vertices in the ring's order.
    let mut reordered = positions[..first_base as usize].to_vec();
    reordered.extend(ring.iter().map(|&k| positions[first_base as usize + k as usize]));
    positions = reordered;
    let chains: Vec<Vec<u32>> = (0..n).map(|k| vec![ring[k], ring[(k + 1) % n]]).collect();
    let base_ring = walls_around(&chains, first_base, base, &mut positions, &mut triangles)?;
    walls::back(&base_ring, base, &mut positions, &mut triangles)?;
    finish(positions, triangles, top_triangle_count, tin.max_error, s)
}

/// A closed polygon with its edges longer than `longest` split evenly.
fn subdivide(polygon: &[[f64; 2]], longest: f64) -> Vec<[f64; 2]> {
    let n = polygon.len();
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let (a, b) = (polygon[k], polygon[(k + 1) % n]);
        let length = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let pieces = (length / longest.max(1.0)).ceil().max(1.0) as usize;
        for i in 0..pieces {
            let t = i as f64 / pieces as f64;
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::heightfield::Grid;

    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// A random field: smooth hills (some below the plane), a mask made of blobs with holes, islands and
    /// one-cell specks, on a random grid.
    fn random_field(rng: &mut Rng) -> HeightField {
        let (w, h) = (3 + (rng.next() * 40.0) as usize, 3 + (rng.next() * 40.0) as usize);
        let s = 0.1 + rng.next();
        let grid = Grid { width: w, height: h, cell_size: s, origin_x: 0.0, origin_y: 0.0 };
        let mut f = HeightField::empty(grid);
        let blobs: Vec<[f64; 4]> = (0..1 + (rng.next() * 4.0) as usize)
            .map(|_| {
                [
                    rng.next() * w as f64,
                    rng.next() * h as f64,
                    1.0 + rng.next() * 12.0,
                    rng.next() * 6.0 - 2.0,
                ]
            })
            .collect();
        for i in 0..h {
            for j in 0..w {
                let k = grid.index(i, j);
                let mut inside = false;
                let mut z = 0.0;
                for b in &blobs {
                    let d = ((j as f64 - b[0]).powi(2) + (i as f64 - b[1]).powi(2)).sqrt();
                    if d < b[2] {
                        inside = !inside || d < 0.3 * b[2]; // overlapping rings make holes
                        z += b[3] * (1.0 - d / b[2]);
                    }
                }
                if rng.next() < 0.02 {
                    inside = !inside; // specks and pinholes
                }
                f.mask[k] = inside;
                f.height[k] = if inside { z } else { 0.0 };
            }
        }
        f
    }

    #[test]
    fn random_fields_give_valid_solids_within_the_error() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        for case in 0..300 {
            let f = random_field(&mut rng);
            let e = 0.001 + rng.next() * 0.5;
            let options =
                SolidOptions::new(e, 0.2 + rng.next() * 3.0).with_margin(rng.next() * 2.0 * f.grid.cell_size);
            let (solid, report) =
                build_solid(&f, &options).unwrap_or_else(|err| panic!("case {case}: {err}"));
            assert!(report.checks.is_valid(), "case {case}: {:?}", report.checks);
            assert!(report.max_top_error <= e);
            assert_eq!(report.triangle_count, solid.triangles.len());
            assert!(
                solid.positions.iter().all(|p| p.x >= -1e-9 && p.y >= -1e-9 && p.z >= -1e-9),
                "case {case}: on the bed"
            );
        }
    }

    #[test]
    fn silhouette_plates_are_valid_solids() {
        let mut rng = Rng(0x1234_5678_9abc_def1);
        let mut built = 0;
        for case in 0..120 {
            let f = random_field(&mut rng);
            let e = 0.001 + rng.next() * 0.5;
            let margin = f.grid.cell_size * (1.0 + rng.next() * 6.0);
            let options = SolidOptions::new(e, 0.5 + rng.next() * 2.0)
                .with_margin(margin)
                .with_outline(PlateOutline::Silhouette);
            match build_solid(&f, &options) {
                Ok((_, report)) => {
                    built += 1;
                    assert!(report.checks.is_valid(), "case {case}: {:?}", report.checks);
                    assert!(report.max_top_error <= e);
                }
                // Far-apart islands make separate plates; an empty mask has no silhouette. Both are errors.
                Err(err) => assert!(err.is_bad_input(), "case {case}: {err}"),
            }
        }
        assert!(built > 60, "only {built} of 120 silhouettes built");
    }

    /// The smallest angle of the walls and the back (the triangles after the top's).
    fn min_wall_angle(solid: &Solid, top: usize) -> f64 {
        let p = |i: u32| solid.positions[i as usize];
        solid.triangles[top..].iter().map(|t| min_angle_deg(p(t[0]), p(t[1]), p(t[2]))).fold(90.0, f64::min)
    }

    #[test]
    fn walls_and_back_have_no_slivers() {
        // A long boundary with steep hills and flat stretches, under a thin and a thick plate.
        let grid = Grid { width: 300, height: 70, cell_size: 0.5, origin_x: 0.0, origin_y: 0.0 };
        let mut f = HeightField::empty(grid);
        for k in 0..grid.cell_count() {
            let (i, j) = ((k / 300) as f64, (k % 300) as f64);
            f.mask[k] = true;
            f.height[k] = if j < 100.0 { 0.0 } else { 3.0 * (j * 0.21).sin() * (i * 0.13).cos() + 0.02 * j };
        }
        for (plate, outline) in [(0.5, PlateOutline::Rectangle), (4.0, PlateOutline::Rectangle)] {
            let options = SolidOptions::new(0.01, plate).with_outline(outline).with_margin(1.0);
            let (solid, report) = build_solid(&f, &options).unwrap();
            let angle = min_wall_angle(&solid, report.top_triangle_count);
            assert!(angle >= 5.0, "plate {plate}: {angle}°");
        }
        let mut rng = Rng(0x5eed);
        for case in 0..40 {
            let f = random_field(&mut rng);
            let margin = f.grid.cell_size * (1.0 + rng.next() * 6.0);
            let plate = 0.5 + rng.next() * 2.0;
            let options =
                SolidOptions::new(0.05, plate).with_margin(margin).with_outline(PlateOutline::Silhouette);
            if let Ok((solid, report)) = build_solid(&f, &options) {
                let angle = min_wall_angle(&solid, report.top_triangle_count);
                assert!(angle >= 5.0, "case {case}: {angle}°");
            }
        }
    }

    #[test]
    fn flat_field_is_a_box() {
        let grid = Grid { width: 10, height: 6, cell_size: 1.0, origin_x: 0.0, origin_y: 0.0 };
        let f = HeightField::empty(grid);
        let (solid, report) = build_solid(&f, &SolidOptions::new(0.01, 2.0)).unwrap();
        assert_eq!(report.top_triangle_count, 2);
        assert!(solid.triangles.len() <= 40, "{} triangles", solid.triangles.len());
        assert!(min_wall_angle(&solid, report.top_triangle_count) >= 5.0);
        assert!((report.checks.volume - 9.0 * 5.0 * 2.0).abs() < 1e-9);
        assert_eq!(report.size, [9.0, 5.0, 2.0]);
    }
}

//! Orthographic rasterization of a mesh into a height field (DESIGN §4.2).
//!
//! The mesh is seen from +Z along −Z. Each cell centre takes the front-most (largest z) surface point,
//! found by a z-buffer over the triangles, with barycentric interpolation of z, the motion weight and the
//! albedo (texture, vertex colour or material colour).

use rayon::prelude::*;

use super::{Grid, HeightField};
use crate::error::{Error, ErrorKind, Result, Warning};
use crate::math::{Mat3, Real, Vec3};
use crate::mesh::Mesh;

/// Options of [`rasterize`].
#[non_exhaustive]
#[derive(Clone, Debug)]
pub struct RasterOptions {
    /// Cells along the longer side of the grid, margins included. Default value: [`RasterOptions::DEFAULT_RESOLUTION`].
    pub resolution: usize,
    /// Empty cells kept around the object on every side. Default value: [`RasterOptions::DEFAULT_MARGIN`].
    pub margin: usize,
    /// Rotation applied to the mesh before it is seen from +Z, for meshes that face elsewhere. Default value: identity.
    pub view_rotation: Mat3,
    /// Enclosed gaps of the raster (cells no triangle covers, surrounded by covered ones) whose mean width
    /// (twice their area over their outline) is at most this fraction of the object's longer side are
    /// covered, their heights, weights and colours carried in from their rim: the pinholes and slits of a
    /// mesh's cracks or nearly closed lips. Left open, each would be pinned to the background plane and
    /// pull the relief down into a pit there, deeper on finer grids. 0 keeps every gap. Default value:
    /// [`RasterOptions::DEFAULT_MAX_HOLE_WIDTH`].
    pub max_hole_width: Real,
}

impl RasterOptions {
    /// Default resolution.
    pub const DEFAULT_RESOLUTION: usize = 1024;
    /// Default margin, in cells.
    pub const DEFAULT_MARGIN: usize = 2;
    /// Default largest gap covered: 1 % of the object's size (1.8 mm on a face 180 mm tall; a real opening,
    /// such as the space between a handle and a cup, is wider).
    pub const DEFAULT_MAX_HOLE_WIDTH: Real = 0.01;
    /// Largest resolution accepted (a 16384² grid needs several GiB).
    pub const MAX_RESOLUTION: usize = 16384;

    /// Sets the resolution.
    pub fn with_resolution(mut self, resolution: usize) -> Self {
        self.resolution = resolution;
        self
    }

    /// Sets the largest gap covered ([`RasterOptions::max_hole_width`]).
    pub fn with_max_hole_width(mut self, fraction: Real) -> Self {
        self.max_hole_width = fraction;
        self
    }

    /// Sets the view rotation.
    pub fn with_view_rotation(mut self, rotation: Mat3) -> Self {
        self.view_rotation = rotation;
        self
    }
}

impl Default for RasterOptions {
    fn default() -> Self {
        RasterOptions {
            resolution: Self::DEFAULT_RESOLUTION,
            margin: Self::DEFAULT_MARGIN,
            view_rotation: Mat3::identity(),
            max_hole_width: Self::DEFAULT_MAX_HOLE_WIDTH,
        }
    }
}

/// What [`rasterize`] measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RasterReport {
    /// Grid columns.
    pub width: usize,
    /// Grid rows.
    pub height: usize,
    /// Cell size, in the mesh's units.
    pub cell_size: Real,
    /// Cells covered by the mesh.
    pub covered_cells: usize,
    /// Height range of the visible surface, in the mesh's units.
    pub depth: Real,
    /// Fraction of the covered cells whose visible triangle faces away from the viewer.
    pub back_facing_fraction: Real,
    /// The z (after the view rotation) of the background plane: a visible point at z stands `z − base_z`
    /// above the plane.
    pub base_z: Real,
    /// Enclosed gaps covered ([`RasterOptions::max_hole_width`]).
    pub holes_filled: usize,
    /// Their cells (not in `covered_cells`).
    pub hole_cells_filled: usize,
}

/// The grid that [`rasterize`] uses for a mesh (its cell count is what the stages after it allocate).
///
/// # Errors
/// The resolution out of range, or a mesh with no extent seen from the viewer.
pub fn raster_grid(mesh: &Mesh, options: &RasterOptions) -> Result<Grid> {
    Ok(grid_and_positions(mesh, options)?.0)
}

/// The raster grid and the mesh's positions turned to the view.
fn grid_and_positions(mesh: &Mesh, options: &RasterOptions) -> Result<(Grid, Vec<Vec3>)> {
    let margin = options.margin;
    if options.resolution < 2 * margin + 2 || options.resolution > RasterOptions::MAX_RESOLUTION {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!(
                "resolution {} is out of range: use {} to {}",
                options.resolution,
                2 * margin + 2,
                RasterOptions::MAX_RESOLUTION
            ),
        ));
    }
    let p: Vec<Vec3> = mesh.positions().iter().map(|v| options.view_rotation * v).collect();
    let mut lo = Vec3::repeat(Real::INFINITY);
    let mut hi = Vec3::repeat(Real::NEG_INFINITY);
    for t in mesh.triangles() {
        for &i in t {
            lo = lo.inf(&p[i as usize]);
            hi = hi.sup(&p[i as usize]);
        }
    }
    let (lx, ly) = (hi.x - lo.x, hi.y - lo.y);
    let longest = lx.max(ly);
    if longest <= 0.0 || !longest.is_finite() {
        return Err(Error::new(
            ErrorKind::InvalidMesh,
            "the mesh has no extent seen from the viewer (+Z): it is a point or a line in x and y",
        ));
    }
    let inner = (options.resolution - 2 * margin) as Real;
    let s = longest / inner;
    let cells = |l: Real| ((l / s - 1e-9).ceil().max(1.0) as usize).min(options.resolution - 2 * margin);
    let grid = Grid {
        width: cells(lx) + 2 * margin,
        height: cells(ly) + 2 * margin,
        cell_size: s,
        origin_x: 0.0,
        origin_y: 0.0,
    };
    let grid = Grid {
        origin_x: lo.x - (grid.width as Real * s - lx) / 2.0,
        origin_y: hi.y + (grid.height as Real * s - ly) / 2.0,
        ..grid
    };
    Ok((grid, p))
}

/// Rasterizes a mesh with one weight per vertex into a height field.
///
/// Heights are `z − z_min` of the visible surface (so the visible surface stands on the plane), 0 outside
/// the mask. Errors when the resolution is out of range or the mesh has no extent seen from the viewer.
pub fn rasterize(
    mesh: &Mesh,
    weights: &[Real],
    options: &RasterOptions,
) -> Result<(HeightField, RasterReport, Vec<Warning>)> {
    if weights.len() != mesh.vertex_count() {
        return Err(Error::new(
            ErrorKind::InvalidWeights,
            format!("{} weights for {} vertices", weights.len(), mesh.vertex_count()),
        ));
    }
    let (grid, p) = grid_and_positions(mesh, options)?;
    let n = grid.cell_count();
    let (depth, owner, bary) = zbuffer(&grid, &p, mesh.triangles());
    let zmin = depth.iter().copied().filter(|z| z.is_finite()).fold(Real::INFINITY, Real::min);
    let mut field = HeightField::empty(grid);
    let mut albedo = mesh.has_albedo().then(|| vec![[0.0f32; 3]; n]);
    let mut covered = 0usize;
    let mut back = 0usize;
    let mut zmax = zmin;
    for k in 0..n {
        if owner[k] == u32::MAX {
            continue;
        }
        covered += 1;
        let t = owner[k] as usize;
        let tri = mesh.triangles()[t];
        let b = [bary[k][0], bary[k][1], 1.0 - bary[k][0] - bary[k][1]];
        field.mask[k] = true;
        field.height[k] = depth[k] - zmin;
        zmax = zmax.max(depth[k]);
        field.weight[k] =
            (0..3).map(|c| b[c] as Real * weights[tri[c] as usize]).sum::<Real>().clamp(0.0, 1.0);
        if let Some(albedo) = albedo.as_mut() {
            albedo[k] = mesh.albedo_at(t, b).unwrap_or([0.8; 3]);
        }
        let [a, bb, c] = tri.map(|i| p[i as usize]);
        if (bb - a).cross(&(c - a)).z < 0.0 {
            back += 1;
        }
    }
    field.albedo = albedo;
    if covered == 0 {
        return Err(Error::new(
            ErrorKind::InvalidMesh,
            "the mesh covers no cell seen from the viewer (+Z): it is seen edge-on",
        ));
    }
    let (holes_filled, hole_cells_filled) = fill_pinholes(&mut field, options.max_hole_width);
    let mut warnings = Vec::new();
    let back_facing_fraction = if covered > 0 { back as Real / covered as Real } else { 0.0 };
    if back_facing_fraction > 0.5 {
        warnings.push(Warning::new(
            "raster",
            format!(
                "{:.0} % of the visible surface faces away from the viewer: the mesh may face -Z (rotate it so it faces +Z) or have inverted triangles",
                100.0 * back_facing_fraction
            ),
        ));
    }
    let report = RasterReport {
        width: grid.width,
        height: grid.height,
        cell_size: grid.cell_size,
        covered_cells: covered,
        depth: if covered > 0 { zmax - zmin } else { 0.0 },
        back_facing_fraction,
        base_z: if covered > 0 { zmin } else { 0.0 },
        holes_filled,
        hole_cells_filled,
    };
    Ok((field, report, warnings))
}

/// Covers the enclosed gaps of the field's mask whose mean width is at most `max_width` times the object's
/// longer side (in cells), carrying the heights, weights and colours in from their rims. Returns the gaps
/// and the cells covered.
fn fill_pinholes(field: &mut HeightField, max_width: Real) -> (usize, usize) {
    let g = field.grid;
    let (w, h) = (g.width, g.height);
    let (mut r0, mut r1, mut c0, mut c1) = (usize::MAX, 0, usize::MAX, 0);
    for (k, _) in field.mask.iter().enumerate().filter(|(_, m)| **m) {
        (r0, r1, c0, c1) = (r0.min(k / w), r1.max(k / w), c0.min(k % w), c1.max(k % w));
    }
    if r0 > r1 || max_width.is_nan() || max_width <= 0.0 {
        return (0, 0);
    }
    let limit = max_width * ((r1 - r0 + 1).max(c1 - c0 + 1)) as Real;
    let mask = &field.mask;
    let holes: Vec<_> = super::holes::enclosed_holes(w, h, |c| !mask[c], |_| false)
        .into_iter()
        .filter(|hole| hole.mean_width() <= limit)
        .collect();
    let mut known = std::mem::take(&mut field.mask);
    let (height, weight, albedo) = (&mut field.height, &mut field.weight, &mut field.albedo);
    for hole in &holes {
        super::holes::fill_from_rim(w, h, &mut known, &hole.cells, |c, from| {
            let mean = |v: &[Real]| from.iter().map(|&n| v[n]).sum::<Real>() / from.len() as Real;
            height[c] = mean(height);
            weight[c] = mean(weight);
            if let Some(albedo) = albedo.as_mut() {
                let mut sum = [0.0f32; 3];
                for &n in from {
                    sum.iter_mut().zip(albedo[n]).for_each(|(s, a)| *s += a);
                }
                albedo[c] = sum.map(|s| s / from.len() as f32);
            }
        });
    }
    field.mask = known;
    (holes.len(), holes.iter().map(|h| h.cells.len()).sum())
}

/// The front-most z of triangles at every cell centre of a grid (`−∞` where none covers it), with the
/// triangle seen and its first two barycentric coordinates. Positions are already in the grid's world.
fn zbuffer(grid: &Grid, p: &[Vec3], triangles: &[[u32; 3]]) -> (Vec<Real>, Vec<u32>, Vec<[f32; 2]>) {
    let n = grid.cell_count();
    let mut depth = vec![Real::NEG_INFINITY; n];
    let mut owner = vec![u32::MAX; n];
    let mut bary = vec![[0.0f32; 2]; n];
    for (t, tri) in triangles.iter().enumerate() {
        scan_triangle(grid, p, tri, 0..grid.height, |k, z, w0, w1| {
            if z > depth[k] {
                depth[k] = z;
                owner[k] = t as u32;
                bary[k] = [w0 as f32, w1 as f32];
            }
        });
    }
    (depth, owner, bary)
}

/// Calls `hit(cell, z, w0, w1)` for every cell centre of the rows `rows` that lies in the triangle `tri`
/// (either orientation), with its interpolated z and its barycentric weights of the first two corners.
#[inline(always)]
fn scan_triangle(
    grid: &Grid,
    p: &[Vec3],
    tri: &[u32; 3],
    rows: std::ops::Range<usize>,
    mut hit: impl FnMut(usize, Real, Real, Real),
) {
    let [a, b, c] = tri.map(|i| p[i as usize]);
    let to = |v: &Vec3| grid.to_cell(v.x, v.y); // (row, col)
    let (ra, ca) = to(&a);
    let (rb, cb) = to(&b);
    let (rc, cc) = to(&c);
    let area = (cb - ca) * (rc - ra) - (rb - ra) * (cc - ca);
    if area.abs() < 1e-14 {
        return;
    }
    let r0 = (ra.min(rb).min(rc).ceil().max(0.0) as usize).max(rows.start);
    let r1 = (ra.max(rb).max(rc).floor() as i64).min(grid.height as i64 - 1).min(rows.end as i64 - 1);
    let c0 = ca.min(cb).min(cc).ceil().max(0.0) as usize;
    let c1 = (ca.max(cb).max(cc).floor() as i64).min(grid.width as i64 - 1);
    if r1 < r0 as i64 || c1 < c0 as i64 {
        return;
    }
    let inv = 1.0 / area;
    for row in r0..=r1 as usize {
        let y = row as Real;
        for col in c0..=c1 as usize {
            let x = col as Real;
            // Barycentric coordinates of the cell centre (signed areas, either orientation).
            let w0 = ((cb - x) * (rc - y) - (rb - y) * (cc - x)) * inv;
            let w1 = ((cc - x) * (ra - y) - (rc - y) * (ca - x)) * inv;
            let w2 = 1.0 - w0 - w1;
            if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                continue;
            }
            hit(grid.index(row, col), w0 * a.z + w1 * b.z + w2 * c.z, w0, w1);
        }
    }
}

/// Renders triangles orthographically onto a given grid: the front-most z at each cell centre, `−∞` where
/// no triangle covers it (the empty z-buffer). Positions are in the grid's world (x, y) with z towards the
/// viewer.
///
/// Bands of rows are rendered in parallel, each over every triangle in order: the same result as one pass.
pub fn depth_onto(grid: &Grid, positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Real> {
    const BAND_ROWS: usize = 32;
    let mut depth = vec![Real::NEG_INFINITY; grid.cell_count()];
    if grid.width > 0 && grid.height > 0 {
        // Each triangle goes to the bands its rows span, in triangle order.
        let bands = grid.height.div_ceil(BAND_ROWS);
        let mut binned: Vec<Vec<u32>> = vec![Vec::new(); bands];
        for (t, tri) in triangles.iter().enumerate() {
            let rows = tri.map(|i| grid.to_cell(positions[i as usize].x, positions[i as usize].y).0);
            let (lo, hi) = (rows[0].min(rows[1]).min(rows[2]), rows[0].max(rows[1]).max(rows[2]));
            if !(hi >= 0.0 && lo <= (grid.height - 1) as Real) {
                continue;
            }
            let first = (lo.max(0.0) as usize / BAND_ROWS).min(bands - 1);
            let last = (hi.min((grid.height - 1) as Real) as usize / BAND_ROWS).min(bands - 1);
            for band in &mut binned[first..=last] {
                band.push(t as u32);
            }
        }
        depth.par_chunks_mut(BAND_ROWS * grid.width).zip(&binned).enumerate().for_each(
            |(band, (cells, tris))| {
                let first = band * BAND_ROWS;
                let rows = first..(first + BAND_ROWS).min(grid.height);
                let offset = first * grid.width;
                for &t in tris {
                    scan_triangle(grid, positions, &triangles[t as usize], rows.clone(), |k, z, _, _| {
                        let d = &mut cells[k - offset];
                        if z > *d {
                            *d = z;
                        }
                    });
                }
            },
        );
    }
    depth
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::MeshParts;

    // A square tilted in z: h = x, weight = y, on [0, 1]².
    fn ramp() -> Mesh {
        let positions = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        Mesh::new(MeshParts { positions, triangles: vec![[0, 1, 2], [0, 2, 3]], ..Default::default() })
            .unwrap()
    }

    /// A 10 × 10 plate of quads, z = x / 10, with a slit 0.03 wide and 4 long (a crack) and a 2 × 2 hole
    /// (an opening) left out.
    fn plate_with_gaps() -> Mesh {
        let xs = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 5.03, 6.0, 7.0, 8.0, 9.0, 10.0];
        let mut positions = Vec::new();
        for y in 0..=10 {
            for &x in &xs {
                positions.push(Vec3::new(x, y as Real, x / 10.0));
            }
        }
        let row = xs.len() as u32;
        let mut triangles = Vec::new();
        for r in 0..10u32 {
            for c in 0..row - 1 {
                let slit = c == 5 && (3..7).contains(&r);
                let opening = (1..3).contains(&c) && (6..8).contains(&r);
                if slit || opening {
                    continue;
                }
                let a = r * row + c;
                triangles.push([a, a + 1, a + row + 1]);
                triangles.push([a, a + row + 1, a + row]);
            }
        }
        Mesh::new(MeshParts { positions, triangles, ..Default::default() }).unwrap()
    }

    #[test]
    fn a_crack_is_covered_and_an_opening_kept() {
        let mesh = plate_with_gaps();
        let weights: Vec<Real> = mesh.positions().iter().map(|p| p.x / 10.0).collect();
        let options = RasterOptions::default().with_resolution(404);
        let (field, report, _) = rasterize(&mesh, &weights, &options).unwrap();
        let g = field.grid;
        let at = |x: Real, y: Real| {
            let (r, c) = g.to_cell(x, y);
            g.index(r.round() as usize, c.round() as usize)
        };
        // The slit's cells are covered (a cell wide or less, it falls apart into pieces), with the heights
        // and weights of the plate around them.
        assert!(report.holes_filled >= 1 && report.hole_cells_filled > 100, "{report:?}");
        for y in [3.5, 5.0, 6.5] {
            let k = at(5.015, y);
            assert!(field.mask[k], "the crack at y = {y} is covered");
            assert!((field.height[k] - 0.5015).abs() < 0.01, "height {}", field.height[k]);
            assert!((field.weight[k] - 0.5015).abs() < 0.01, "weight {}", field.weight[k]);
        }
        // The opening stays open.
        assert!(!field.mask[at(2.0, 7.0)]);
        // With the option off, the crack stays too.
        let keep = RasterOptions { max_hole_width: 0.0, ..options };
        let (field, report, _) = rasterize(&mesh, &weights, &keep).unwrap();
        assert!(!field.mask[at(5.015, 5.0)]);
        assert_eq!((report.holes_filled, report.hole_cells_filled), (0, 0));
    }

    #[test]
    fn ramp_is_interpolated() {
        let options = RasterOptions::default().with_resolution(36);
        let (field, report, warnings) = rasterize(&ramp(), &[0.0, 0.0, 1.0, 1.0], &options).unwrap();
        assert!(warnings.is_empty());
        assert_eq!((report.width, report.height), (36, 36));
        assert_eq!(report.covered_cells, 32 * 32);
        let g = field.grid;
        for i in 0..g.height {
            for j in 0..g.width {
                let k = g.index(i, j);
                if field.mask[k] {
                    let (x, y) = g.center(i, j);
                    // Heights start at the lowest visible point, the first covered column.
                    let x0 = g.center(0, 2).0;
                    assert!((field.height[k] - (x - x0)).abs() < 1e-9 && (field.weight[k] - y).abs() < 1e-9);
                } else {
                    assert_eq!(field.height[k], 0.0);
                }
            }
        }
    }

    #[test]
    fn depth_onto_is_the_single_pass_z_buffer() {
        // Overlapping tilted triangles over a grid whose rows are no multiple of the bands.
        let grid = Grid { width: 53, height: 75, cell_size: 0.1, origin_x: 0.0, origin_y: 7.5 };
        let positions: Vec<Vec3> = (0..40)
            .map(|k| {
                let t = k as Real;
                Vec3::new(
                    5.3 * (0.5 + 0.45 * (1.7 * t).sin()),
                    7.5 * (0.5 + 0.45 * (1.3 * t).cos()),
                    (0.9 * t).sin(),
                )
            })
            .collect();
        let triangles: Vec<[u32; 3]> = (0..38).map(|k| [k, k + 1, (k + 7) % 40]).collect();
        let (depth, _, _) = zbuffer(&grid, &positions, &triangles);
        assert!(depth.iter().filter(|z| z.is_finite()).count() > 1000);
        assert!(depth.iter().all(|&z| z.is_finite() || z == Real::NEG_INFINITY));
        assert_eq!(depth_onto(&grid, &positions, &triangles), depth);
    }

    #[test]
    fn front_most_surface_wins() {
        // Two parallel squares, z = 0 and z = 2: the upper one is seen.
        let mut positions: Vec<Vec3> = ramp().positions().iter().map(|p| Vec3::new(p.x, p.y, 0.0)).collect();
        positions.extend(positions.clone().iter().map(|p| Vec3::new(p.x, p.y, 2.0)));
        let triangles = vec![[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]];
        let mesh = Mesh::new(MeshParts { positions, triangles, ..Default::default() }).unwrap();
        let w = [0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0];
        let (field, _, _) = rasterize(&mesh, &w, &RasterOptions::default().with_resolution(20)).unwrap();
        assert!(field.weight.iter().zip(&field.mask).all(|(&w, &m)| !m || w == 1.0));
    }

    #[test]
    fn bad_options_and_meshes() {
        let err = rasterize(&ramp(), &[0.0; 4], &RasterOptions::default().with_resolution(3)).unwrap_err();
        assert_eq!(err.kind(), ErrorKind::InvalidOptions);
        // A triangle in the y–z plane is seen edge-on and covers no cell.
        let positions = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 1.0), Vec3::new(0.0, 0.0, 2.0)];
        let flat = Mesh::new(MeshParts {
            positions: vec![positions[0], Vec3::new(0.0, 1.0, 0.0), positions[1]],
            triangles: vec![[0, 1, 2]],
            ..Default::default()
        })
        .unwrap();
        let err = rasterize(&flat, &[0.0; 3], &RasterOptions::default()).unwrap_err();
        assert_eq!(err.kind(), ErrorKind::InvalidMesh);
    }
}

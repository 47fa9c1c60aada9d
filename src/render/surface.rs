//! A height field drawn at any resolution: an error-bounded decimation of its grid, shaded from the grid.
//!
//! The decimation is the adaptive top of the solid ([`crate::solid::triangulate`]: greedy insertion of the
//! worst sample into a Delaunay triangulation until every cell centre lies within the error of the
//! surface), over the whole grid, the background plane included. The preview renders it, and the browser
//! viewer ships it; both read the shading from the grid at each point seen (the normal from central
//! differences and the colour of the cells, interpolated over the grid's own two triangles per cell, as
//! [`super::RenderMesh::from_height_field`] has them), so only the geometry is approximated: a point's
//! height is within the error, and with it where a ray meets the surface.

use super::{BOARD, CLAY};
use crate::error::{Error, ErrorKind, Result};
use crate::heightfield::HeightField;
use crate::math::{Real, Vec3};

/// Options of [`decimate_height_field`].
#[non_exhaustive]
#[derive(Clone, Copy, Debug)]
pub struct DecimateOptions {
    /// Largest vertical distance between a cell centre and the surface, in the field's units.
    pub max_error: Real,
    /// The most triangles the decimation may have: the error is raised (by half, repeatedly) until the
    /// surface fits. Default value: unbounded (the grid's two per cell).
    pub max_triangles: usize,
}

impl DecimateOptions {
    /// Options with the error bound and no triangle bound.
    pub fn new(max_error: Real) -> DecimateOptions {
        DecimateOptions { max_error, max_triangles: usize::MAX }
    }

    /// Sets the triangle bound.
    pub fn with_max_triangles(mut self, max_triangles: usize) -> Self {
        self.max_triangles = max_triangles;
        self
    }
}

/// An error-bounded triangulation of a height field's grid.
#[derive(Clone, Debug)]
pub struct Decimation {
    /// `(column, row)` of each vertex: every vertex is a cell centre.
    pub cells: Vec<[u32; 2]>,
    /// World positions of the vertices (the cell centre's `x`, `y` and its height).
    pub positions: Vec<[f32; 3]>,
    /// Triangles, indices into the vertices.
    pub triangles: Vec<[u32; 3]>,
    /// The error asked for, in the field's units.
    pub asked_error: Real,
    /// The error used (larger than asked when the triangle bound raised it).
    pub used_error: Real,
    /// The largest vertical distance left between a cell centre and the surface.
    pub max_error: Real,
}

/// Each raise of the error multiplies it by this when the surface would need more triangles than allowed.
const ERROR_STEP: Real = 1.5;

/// Decimates a height field (its heights, 0 on the plane around the mask) to an error bound.
///
/// Errors: a grid of fewer than 2 × 2 cells, or a non-positive error.
pub fn decimate_height_field(field: &HeightField, options: &DecimateOptions) -> Result<Decimation> {
    let g = field.grid;
    if g.width < 2 || g.height < 2 {
        return Err(Error::new(ErrorKind::InvalidOptions, "a height field needs at least 2 × 2 cells"));
    }
    if !(options.max_error.is_finite() && options.max_error > 0.0) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!("the decimation's error {} must be positive", options.max_error),
        ));
    }
    // The field's heights are 0 outside its mask (the plane), as the triangulation needs them.
    let z = &field.height;
    let cap = options.max_triangles.max(2);
    // The estimate of the vertices (a triangulation has about twice as many triangles) skips the errors
    // that cannot fit; a triangulation that still outgrows the bound is tried again at a larger error.
    let mut error = options.max_error;
    while 2 * crate::solid::estimate_top_vertices(field, error) > cap && error < 1e30 {
        error *= ERROR_STEP;
    }
    let tin = loop {
        match crate::solid::triangulate(g.width, g.height, z, error, cap) {
            Ok(tin) => break tin,
            Err(e) if e.kind() == ErrorKind::InvalidOptions && error < 1e30 => error *= ERROR_STEP,
            Err(e) => return Err(e),
        }
    };
    let cells: Vec<[u32; 2]> = tin.vertices.iter().map(|v| [v[0] as u32, v[1] as u32]).collect();
    let positions = cells
        .iter()
        .zip(&tin.vertices)
        .map(|(c, v)| {
            let (x, y) = g.center(c[1] as usize, c[0] as usize);
            [x as f32, y as f32, v[2] as f32]
        })
        .collect();
    Ok(Decimation {
        cells,
        positions,
        triangles: tin.triangles,
        asked_error: options.max_error,
        used_error: error,
        max_error: tin.max_error,
    })
}

/// The unit normal of the grid's surface at cell `(row, column)`, from central differences (one-sided at
/// the grid's edges); the plane around the mask is at height 0, as the field stores it.
pub fn cell_normal(field: &HeightField, row: usize, column: usize) -> [f32; 3] {
    let g = field.grid;
    let (w, h, s) = (g.width, g.height, g.cell_size);
    let at = |i: usize, j: usize| field.height[g.index(i, j)];
    let (i, j) = (row, column);
    // dz/dx and dz/dy (y grows upwards, rows downwards).
    let dx = (at(i, (j + 1).min(w - 1)) - at(i, j.saturating_sub(1)))
        / (s * ((j + 1).min(w - 1) - j.saturating_sub(1)).max(1) as Real);
    let dy = (at(i.saturating_sub(1), j) - at((i + 1).min(h - 1), j))
        / (s * ((i + 1).min(h - 1) - i.saturating_sub(1)).max(1) as Real);
    super::unit(Vec3::new(-dx, -dy, 1.0))
}

/// The colour of cell `k`: its albedo where masked (clay without one), the board colour on the plane.
pub fn cell_color(field: &HeightField, k: usize) -> [f32; 3] {
    match (&field.albedo, field.mask[k]) {
        (_, false) => BOARD,
        (Some(a), true) => a[k],
        (None, true) => CLAY,
    }
}

/// The grid's cell triangle under world `(x, y)` (clamped to the grid): its three cells' indices and the
/// point's barycentric weights, with the triangles of [`super::Triangles::Grid`] between the cell centres.
fn grid_triangle(field: &HeightField, x: f32, y: f32) -> ([usize; 3], [f32; 3]) {
    let g = field.grid;
    let (w, h) = (g.width, g.height);
    if w < 2 || h < 2 {
        let (r, c) = g.to_cell(x as Real, y as Real);
        let i = (r.max(0.0) as usize).min(h - 1);
        let j = (c.max(0.0) as usize).min(w - 1);
        return ([g.index(i, j); 3], [1.0, 0.0, 0.0]);
    }
    let (r, c) = g.to_cell(x as Real, y as Real);
    let r = r.clamp(0.0, (h - 1) as Real);
    let c = c.clamp(0.0, (w - 1) as Real);
    let i = (r.floor() as usize).min(h - 2);
    let j = (c.floor() as usize).min(w - 2);
    let (fr, fc) = ((r - i as Real) as f32, (c - j as Real) as f32);
    // The cell's upper left centre a, its right b, lower c and lower right d neighbours.
    let a = g.index(i, j);
    let (b, c, d) = (a + 1, a + w, a + w + 1);
    if fr >= fc {
        // [a, c, d]: below the diagonal from a to d.
        ([a, c, d], [1.0 - fr, fr - fc, fc])
    } else {
        // [a, d, b].
        ([a, d, b], [1.0 - fc, fr, fc - fr])
    }
}

/// The normal (interpolated, not normalised) and colour of the grid's surface at world `(x, y)`, as the full
/// grid's mesh has them there.
pub(super) fn shade_at(field: &HeightField, x: f32, y: f32) -> ([f32; 3], [f32; 3]) {
    let (cells, b) = grid_triangle(field, x, y);
    let mut n = [0.0f32; 3];
    let mut c = [0.0f32; 3];
    for (k, &cell) in cells.iter().enumerate() {
        let g = field.grid;
        let (nk, ck) = (cell_normal(field, cell / g.width, cell % g.width), cell_color(field, cell));
        for a in 0..3 {
            n[a] += b[k] * nk[a];
            c[a] += b[k] * ck[a];
        }
    }
    (n, c)
}

/// Every cell's normal ([`cell_normal`]), row-major.
pub fn cell_normals(field: &HeightField) -> Vec<[f32; 3]> {
    use rayon::prelude::*;
    let g = field.grid;
    (0..g.cell_count()).into_par_iter().map(|k| cell_normal(field, k / g.width, k % g.width)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::heightfield::Grid;

    fn field(w: usize, h: usize, f: impl Fn(usize, usize) -> Real) -> HeightField {
        let grid = Grid { width: w, height: h, cell_size: 0.5, origin_x: -3.0, origin_y: 2.0 };
        let mut field = HeightField::empty(grid);
        for k in 0..w * h {
            field.mask[k] = (k % w) > 2;
            field.height[k] = if field.mask[k] { f(k / w, k % w) } else { 0.0 };
        }
        field
    }

    #[test]
    fn every_cell_within_the_error_and_the_bound_raises_it() {
        let f = field(80, 60, |i, j| (i as Real * 0.2).sin() * (j as Real * 0.13).cos());
        let d = decimate_height_field(&f, &DecimateOptions::new(0.01)).unwrap();
        assert!(d.max_error <= 0.01 && d.used_error == 0.01);
        assert!(d.triangles.len() < 2 * 79 * 59);
        for (c, p) in d.cells.iter().zip(&d.positions) {
            let k = f.grid.index(c[1] as usize, c[0] as usize);
            let (x, y) = f.grid.center(c[1] as usize, c[0] as usize);
            assert_eq!(*p, [x as f32, y as f32, f.height[k] as f32]);
        }
        let few = decimate_height_field(&f, &DecimateOptions::new(0.001).with_max_triangles(300)).unwrap();
        assert!(few.triangles.len() <= 300 && few.used_error > 0.001, "{}", few.triangles.len());
    }

    #[test]
    fn the_shading_at_a_cell_centre_is_the_cells() {
        let f = field(20, 10, |i, j| (i * j) as Real * 0.05);
        let normals = cell_normals(&f);
        for (i, j) in [(0, 0), (3, 7), (9, 19), (5, 2)] {
            let (x, y) = f.grid.center(i, j);
            let (n, c) = shade_at(&f, x as f32, y as f32);
            let k = f.grid.index(i, j);
            for a in 0..3 {
                assert!((n[a] - normals[k][a]).abs() < 1e-5 && (c[a] - cell_color(&f, k)[a]).abs() < 1e-5);
            }
        }
    }
}

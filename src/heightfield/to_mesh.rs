//! A height field as a triangle mesh of its masked cells (for viewing and exchange; the printable solid
//! is meshed adaptively by its own stage).

use super::HeightField;
use crate::error::{Error, ErrorKind, Result};
use crate::math::Vec3;
use crate::mesh::{Mesh, MeshParts};

/// Options of [`grid_to_mesh`].
#[non_exhaustive]
#[derive(Clone, Debug)]
pub struct GridMeshOptions {
    /// Most samples along the longer side; the grid is subsampled to this (0 = every cell).
    /// Default value: [`GridMeshOptions::DEFAULT_MAX_RESOLUTION`].
    pub max_resolution: usize,
}

impl GridMeshOptions {
    /// Default sampling: 256 along the longer side (about 100 000 triangles for a full grid).
    pub const DEFAULT_MAX_RESOLUTION: usize = 256;

    /// Sets the sampling.
    pub fn with_max_resolution(mut self, n: usize) -> Self {
        self.max_resolution = n;
        self
    }
}

impl Default for GridMeshOptions {
    fn default() -> Self {
        GridMeshOptions { max_resolution: Self::DEFAULT_MAX_RESOLUTION }
    }
}

/// Triangulates the masked cells of a field, one vertex per sampled cell centre at its height.
///
/// Triangles are counter-clockwise seen from +Z. Each corner gets the texture coordinate of its cell in
/// an image of the whole grid (u to the right, v up), so the field's albedo image maps onto it.
pub fn grid_to_mesh(field: &HeightField, options: &GridMeshOptions) -> Result<Mesh> {
    let g = &field.grid;
    let longest = g.width.max(g.height);
    let step = if options.max_resolution == 0 { 1 } else { longest.div_ceil(options.max_resolution).max(1) };
    let rows: Vec<usize> = (0..g.height).step_by(step).collect();
    let cols: Vec<usize> = (0..g.width).step_by(step).collect();
    let mut id = vec![u32::MAX; rows.len() * cols.len()];
    let mut positions = Vec::new();
    let mut uv = Vec::new();
    for (si, &i) in rows.iter().enumerate() {
        for (sj, &j) in cols.iter().enumerate() {
            let k = g.index(i, j);
            if field.mask[k] {
                id[si * cols.len() + sj] = positions.len() as u32;
                let (x, y) = g.center(i, j);
                positions.push(Vec3::new(x, y, field.height[k]));
                uv.push([(j as f32 + 0.5) / g.width as f32, 1.0 - (i as f32 + 0.5) / g.height as f32]);
            }
        }
    }
    let mut triangles = Vec::new();
    for si in 0..rows.len().saturating_sub(1) {
        for sj in 0..cols.len().saturating_sub(1) {
            let at = |r: usize, c: usize| id[r * cols.len() + c];
            let (a, b, c, d) = (at(si, sj), at(si, sj + 1), at(si + 1, sj), at(si + 1, sj + 1));
            let present = [a, b, c, d].map(|v| v != u32::MAX);
            match present {
                [true, true, true, true] => {
                    triangles.push([a, c, d]);
                    triangles.push([a, d, b]);
                }
                [false, true, true, true] => triangles.push([c, d, b]),
                [true, false, true, true] => triangles.push([a, c, d]),
                [true, true, false, true] => triangles.push([a, d, b]),
                [true, true, true, false] => triangles.push([a, c, b]),
                _ => {}
            }
        }
    }
    let corner_uv = triangles.iter().flat_map(|t| t.map(|v| uv[v as usize])).collect();
    Mesh::new(MeshParts { positions, triangles, corner_uv, ..Default::default() }).map_err(|e| {
        Error::with_source(ErrorKind::InvalidMesh, "the relief is too small to mesh at this sampling", e)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::heightfield::Grid;

    #[test]
    fn full_grid_faces_the_viewer() {
        let grid = Grid { width: 4, height: 3, cell_size: 1.0, origin_x: 0.0, origin_y: 3.0 };
        let mut field = HeightField::empty(grid);
        field.mask.iter_mut().for_each(|m| *m = true);
        let mesh = grid_to_mesh(&field, &GridMeshOptions::default()).unwrap();
        assert_eq!((mesh.vertex_count(), mesh.triangle_count()), (12, 12));
        for t in mesh.triangles() {
            let [a, b, c] = t.map(|i| mesh.positions()[i as usize]);
            assert!((b - a).cross(&(c - a)).z > 0.0);
        }
    }
}

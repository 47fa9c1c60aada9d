//! Height fields on a regular grid, and the grid's mapping to the world.
//!
//! Conventions (DESIGN §3): row-major, row 0 at the top (max y), column 0 at the left (min x); cell
//! `(i, j)` has its centre at `origin + ((j + 0.5) s, −(i + 0.5) s)` with square cells of size `s`.
//! Heights stand on the background plane: `h = 0` outside the mask.

pub(crate) mod holes;
mod raster;
mod regions;
mod to_mesh;

pub use raster::{RasterOptions, RasterReport, depth_onto, raster_grid, rasterize};
pub use regions::{RegionCells, find_regions, polygon_area, region_label};
pub use to_mesh::{GridMeshOptions, grid_to_mesh};

use crate::math::Real;

/// A regular grid of square cells placed in the world (the x–y plane seen from +Z).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Grid {
    /// Number of columns.
    pub width: usize,
    /// Number of rows.
    pub height: usize,
    /// Side of a cell, in world units (the mesh's units, or mm once fitted to a profile).
    pub cell_size: Real,
    /// World x of the grid's left edge.
    pub origin_x: Real,
    /// World y of the grid's top edge.
    pub origin_y: Real,
}

impl Grid {
    /// Number of cells.
    pub fn cell_count(&self) -> usize {
        self.width * self.height
    }

    /// Index of cell `(row, column)`.
    pub fn index(&self, row: usize, column: usize) -> usize {
        row * self.width + column
    }

    /// World `(x, y)` of the centre of cell `(row, column)`.
    pub fn center(&self, row: usize, column: usize) -> (Real, Real) {
        (
            self.origin_x + (column as Real + 0.5) * self.cell_size,
            self.origin_y - (row as Real + 0.5) * self.cell_size,
        )
    }

    /// Continuous `(row, column)` of a world point, cell centres at integers.
    pub fn to_cell(&self, x: Real, y: Real) -> (Real, Real) {
        ((self.origin_y - y) / self.cell_size - 0.5, (x - self.origin_x) / self.cell_size - 0.5)
    }
}

/// A height field with its mask, per-cell motion weight and optional albedo.
///
/// Every per-cell vector has [`Grid::cell_count`] entries; `height` is 0 where `mask` is false.
#[derive(Clone, Debug, PartialEq)]
pub struct HeightField {
    /// The grid.
    pub grid: Grid,
    /// Height above the background plane, in world units.
    pub height: Vec<Real>,
    /// True for cells covered by the object.
    pub mask: Vec<bool>,
    /// Motion weight in [0, 1] per cell (0 outside the mask).
    pub weight: Vec<Real>,
    /// RGB albedo in [0, 1] per cell, when the source has colour.
    pub albedo: Option<Vec<[f32; 3]>>,
}

impl HeightField {
    /// A flat, empty field (no cell masked) on a grid.
    pub fn empty(grid: Grid) -> HeightField {
        let n = grid.cell_count();
        HeightField { grid, height: vec![0.0; n], mask: vec![false; n], weight: vec![0.0; n], albedo: None }
    }

    /// True when every per-cell vector has the grid's cell count.
    pub fn is_consistent(&self) -> bool {
        let n = self.grid.cell_count();
        self.height.len() == n
            && self.mask.len() == n
            && self.weight.len() == n
            && self.albedo.as_ref().is_none_or(|a| a.len() == n)
    }

    /// Number of masked cells.
    pub fn masked_count(&self) -> usize {
        self.mask.iter().filter(|&&m| m).count()
    }

    /// `(min, max)` of the height over the masked cells, `(0, 0)` if none.
    pub fn height_range(&self) -> (Real, Real) {
        let mut range = (Real::INFINITY, Real::NEG_INFINITY);
        for (&h, &m) in self.height.iter().zip(&self.mask) {
            if m {
                range = (range.0.min(h), range.1.max(h));
            }
        }
        if range.0 > range.1 { (0.0, 0.0) } else { range }
    }

    /// The largest slope (unitless) between two neighbouring masked cells.
    pub fn max_slope(&self) -> Real {
        let g = &self.grid;
        let mut max: Real = 0.0;
        for i in 0..g.height {
            for j in 0..g.width {
                let a = g.index(i, j);
                if !self.mask[a] {
                    continue;
                }
                if j + 1 < g.width && self.mask[a + 1] {
                    max = max.max((self.height[a + 1] - self.height[a]).abs());
                }
                if i + 1 < g.height && self.mask[a + g.width] {
                    max = max.max((self.height[a + g.width] - self.height[a]).abs());
                }
            }
        }
        max / g.cell_size
    }
}

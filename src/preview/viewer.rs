//! What the browser viewer shows, pure: a relief decimated for the screen, its textures (albedo, normals
//! from the grid, heat maps of w and λ), the source animation's poses, the print's real size and the
//! viewing guide. `io::viewer_html` writes it as one self-contained page.

use super::guide::{GuideInput, ViewingGuide, viewing_guide};

use super::{OcclusionReport, PreviewOptions, field_bounds, pose_row};
use crate::error::{Error, ErrorKind, Result};
use crate::heatmap::{ColorScale, heat_map};
use crate::heightfield::{Grid, HeightField};
use crate::io::image::RgbImage;
use crate::math::{Real, Vec3};
use crate::mesh::Animation;
use crate::relief::Relief;
use crate::render::{
    Camera, DecimateOptions, Decimation, Light, Projection, cell_color, cell_normal, decimate_height_field,
};

/// Options of [`viewer_scene`].
#[non_exhaustive]
#[derive(Clone, Debug)]
pub struct ViewerOptions {
    /// The print's size: the object's height in mm, as `print --height-mm` sizes it (the mask's extent,
    /// cropped to the object). Default value: 100 mm (the demo's print).
    pub size: RealSize,
    /// The most triangles of the decimated relief. Default value: 300,000.
    pub max_triangles: usize,
    /// The decimation's error as a share of the relief's larger side (half a pixel of a 2048-pixel view).
    /// Default value: 1/4096.
    pub error_share: Real,
    /// The largest side of a texture in pixels (larger grids are averaged down). Default value: 2048.
    pub max_texture: usize,
    /// Thumbnails of the source animation's poses, in pixels. Default value: 160.
    pub pose_size: usize,
    /// The light (its frame is the viewer's toggle). Default value: [`Light::default_preview`].
    pub light: Light,
}

/// How the real size of a piece is given.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum RealSize {
    /// The object's height, in mm.
    HeightMm(Real),
    /// The object's width, in mm.
    WidthMm(Real),
}

impl Default for ViewerOptions {
    fn default() -> Self {
        ViewerOptions {
            size: RealSize::HeightMm(100.0),
            max_triangles: 300_000,
            error_share: 1.0 / 4096.0,
            max_texture: 2048,
            pose_size: 160,
            light: Light::default_preview(),
        }
    }
}

impl ViewerOptions {
    /// Sets the real size.
    pub fn with_size(mut self, size: RealSize) -> Self {
        self.size = size;
        self
    }

    /// Sets the triangle bound.
    pub fn with_max_triangles(mut self, max_triangles: usize) -> Self {
        self.max_triangles = max_triangles;
        self
    }
}

/// The viewer's figures, for the preview report.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ViewerReport {
    /// The real size asked for.
    pub size: RealSize,
    /// Millimetres per unit of the relief.
    pub mm_per_unit: Real,
    /// The object's width, height and depth at print size, in mm.
    pub object_mm: [Real; 3],
    /// Vertices and triangles of the decimated relief.
    pub vertex_count: usize,
    /// Triangles of the decimated relief.
    pub triangle_count: usize,
    /// The largest vertical distance left between a cell centre and the decimated surface, in mm.
    pub max_error_mm: Real,
    /// The textures' size in pixels.
    pub texture_size: [usize; 2],
    /// The vertical field of view of the viewer's camera, in degrees.
    pub fov_degrees: Real,
}

/// Everything the viewer page holds.
#[derive(Clone, Debug)]
pub struct ViewerScene {
    /// The relief's grid (units of the relief).
    pub grid: Grid,
    /// The decimated relief (units of the relief).
    pub decimation: Decimation,
    /// Millimetres per unit of the relief.
    pub scale: Real,
    /// Lowest and highest vertex height, in mm.
    pub z_range_mm: [Real; 2],
    /// The camera's target (the centre of the surface's bounds), in mm.
    pub target_mm: Vec3,
    /// Half the diagonal of the bounds, in mm.
    pub radius_mm: Real,
    /// Cells averaged into a texel along each axis.
    pub texel_cells: usize,
    /// Albedo (the board colour around the object), one texel per `texel_cells²` cells.
    pub albedo: RgbImage,
    /// Normals from the grid, `(n + 1) / 2` in RGB.
    pub normal: RgbImage,
    /// Heat map of w.
    pub heat_w: RgbImage,
    /// Heat map of λ.
    pub heat_lambda: RgbImage,
    /// The source animation's rest and poses, named.
    pub poses: Vec<(String, RgbImage)>,
    /// The viewing guide.
    pub guide: ViewingGuide,
    /// The light.
    pub light: Light,
    /// The vertical field of view, in degrees.
    pub fov_degrees: Real,
    /// The figures.
    pub report: ViewerReport,
}

impl ViewerScene {
    /// The software renderer's camera that sees what the viewer shows at `#yaw=…&pitch=…&dist=…` (in the
    /// relief's units), for a square picture.
    pub fn camera(&self, yaw_degrees: Real, pitch_degrees: Real, distance_m: Real) -> Camera {
        let distance = distance_m * 1000.0 / self.scale;
        Camera {
            yaw_degrees,
            pitch_degrees,
            target: self.target_mm / self.scale,
            half_height: distance * (0.5 * self.fov_degrees).to_radians().tan(),
            projection: Projection::Perspective { fov_degrees: self.fov_degrees },
        }
    }
}

/// The mask's extent in cells: `(columns, rows)`, at least 1 each.
fn object_cells(field: &HeightField) -> (usize, usize) {
    let g = field.grid;
    let (mut c0, mut c1, mut r0, mut r1) = (usize::MAX, 0, usize::MAX, 0);
    for (k, _) in field.mask.iter().enumerate().filter(|(_, m)| **m) {
        let (r, c) = (k / g.width, k % g.width);
        (c0, c1, r0, r1) = (c0.min(c), c1.max(c), r0.min(r), r1.max(r));
    }
    if c0 > c1 { (g.width.max(1), g.height.max(1)) } else { (c1 - c0 + 1, r1 - r0 + 1) }
}

/// Millimetres per unit of a relief at a real size, and the object's width, height and depth in mm there.
pub fn real_size(field: &HeightField, size: RealSize) -> Result<(Real, [Real; 3])> {
    let s = field.grid.cell_size;
    let (cols, rows) = object_cells(field);
    let scale = match size {
        RealSize::HeightMm(mm) => mm / (rows as Real * s),
        RealSize::WidthMm(mm) => mm / (cols as Real * s),
    };
    if !(scale.is_finite() && scale > 0.0) {
        return Err(Error::new(ErrorKind::InvalidOptions, "the real size must be a positive length in mm"));
    }
    let (lo, hi) = field.height_range();
    Ok((scale, [cols as Real * s * scale, rows as Real * s * scale, (hi - lo) * scale]))
}

/// The viewing guide of a relief at a real size, from its occlusion onsets when known: the area onsets
/// (the angles at which a share of the visible area is hidden), which do not depend on the grid's
/// resolution as the single-cell onsets do.
pub fn relief_guide(
    field: &HeightField,
    size: RealSize,
    occlusion: Option<&OcclusionReport>,
) -> Result<ViewingGuide> {
    let (_, object_mm) = real_size(field, size)?;
    Ok(viewing_guide(&GuideInput {
        width_mm: object_mm[0],
        height_mm: object_mm[1],
        depth_mm: object_mm[2],
        yaw_onset_degrees: occlusion.map(|o| o.yaw_area_onset_degrees),
        pitch_onset_degrees: occlusion.map(|o| o.pitch_area_onset_degrees),
    }))
}

/// A per-cell picture averaged over `f × f` blocks (the last ones partial).
fn shrink(grid: &Grid, f: usize, cell: impl Fn(usize) -> [f32; 3] + Sync) -> RgbImage {
    use rayon::prelude::*;
    let (w, h) = (grid.width.div_ceil(f), grid.height.div_ceil(f));
    let pixels = (0..w * h)
        .into_par_iter()
        .map(|t| {
            let (ty, tx) = (t / w, t % w);
            let mut sum = [0.0f32; 3];
            let mut n = 0.0f32;
            for i in ty * f..((ty + 1) * f).min(grid.height) {
                for j in tx * f..((tx + 1) * f).min(grid.width) {
                    let c = cell(grid.index(i, j));
                    for a in 0..3 {
                        sum[a] += c[a];
                    }
                    n += 1.0;
                }
            }
            sum.map(|v| ((v / n).clamp(0.0, 1.0) * 255.0).round() as u8)
        })
        .collect();
    RgbImage { width: w, height: h, pixels }
}

/// A heat map's picture as per-cell colours in [0, 1].
fn rgb_cells(image: &RgbImage) -> impl Fn(usize) -> [f32; 3] + Sync + '_ {
    move |k| image.pixels[k].map(|v| v as f32 / 255.0)
}

/// The viewer's scene of a relief: its decimation at `options.error_share` of its larger side within
/// `options.max_triangles`, textures, the poses of `animation` when given, and the guide (from the
/// occlusion onsets when given).
pub fn viewer_scene(
    relief: &Relief,
    animation: Option<&Animation>,
    occlusion: Option<&OcclusionReport>,
    options: &ViewerOptions,
) -> Result<ViewerScene> {
    let field = &relief.field;
    let g = field.grid;
    if g.width < 2 || g.height < 2 || g.width > 65535 || g.height > 65535 {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!("the viewer needs a grid of 2 to 65535 cells a side, not {} × {}", g.width, g.height),
        ));
    }
    let (scale, object_mm) = real_size(field, options.size)?;
    let (lo, hi) = field_bounds(field);
    let side = (hi.x - lo.x).max(hi.y - lo.y).max(g.cell_size);
    let decimation = decimate_height_field(
        field,
        &DecimateOptions::new(options.error_share * side).with_max_triangles(options.max_triangles),
    )?;
    let (zlo, zhi) = decimation
        .positions
        .iter()
        .fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), p| (a.min(p[2] as Real), b.max(p[2] as Real)));
    let guide = relief_guide(field, options.size, occlusion)?;
    let f = g.width.max(g.height).div_ceil(options.max_texture.max(1));
    let albedo = shrink(&g, f, |k| cell_color(field, k));
    let normal = shrink(&g, f, |k| cell_normal(field, k / g.width, k % g.width).map(|v| 0.5 * (v + 1.0)));
    let w = heat_map(&g, &field.weight, &field.mask, ColorScale::Sequential, 0.0, 1.0);
    let l = heat_map(&g, &relief.lambda, &field.mask, ColorScale::Diverging, -1.0, 1.0);
    let (heat_w, heat_lambda) = (shrink(&g, f, rgb_cells(&w)), shrink(&g, f, rgb_cells(&l)));
    let poses = match animation {
        Some(a) => pose_row(a, &PreviewOptions::default().with_sheet_cell(options.pose_size)),
        None => Vec::new(),
    };
    // A field of view that shows the piece with a margin at the nearest distance of the guide.
    let object_half = 0.5 * object_mm[0].max(object_mm[1]);
    let fov_degrees = 2.0 * (1.25 * object_half / (guide.nearest_m * 1000.0)).atan().to_degrees();
    let report = ViewerReport {
        size: options.size,
        mm_per_unit: scale,
        object_mm,
        vertex_count: decimation.positions.len(),
        triangle_count: decimation.triangles.len(),
        max_error_mm: decimation.max_error * scale,
        texture_size: [albedo.width, albedo.height],
        fov_degrees,
    };
    Ok(ViewerScene {
        grid: g,
        scale,
        z_range_mm: [zlo * scale, zhi * scale],
        target_mm: (lo + hi) * 0.5 * scale,
        radius_mm: 0.5 * (hi - lo).norm() * scale,
        texel_cells: f,
        albedo,
        normal,
        heat_w,
        heat_lambda,
        poses,
        guide,
        light: options.light,
        fov_degrees,
        decimation,
        report,
    })
}

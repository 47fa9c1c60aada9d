//! A small software renderer: z-buffer, orthographic and perspective cameras, Lambert shading with a
//! movable light, albedo from textures, vertex colours or a uniform colour, supersampled anti-aliasing.
//!
//! Pure: a mesh and a camera in, an image out. It is also the instrument of the tests of the hollow-face
//! identity (DESIGN §1) and of self-occlusion.
//!
//! The rasterizer is deferred: triangles are binned into horizontal bands of samples, and the bands are
//! rasterized in parallel, each into a small G-buffer of its own (depth, triangle, barycentric coordinates)
//! whose samples are then shaded once and averaged into the band's pixel rows; no G-buffer of the whole frame
//! is held. Perspective-correct interpolation is used for perspective cameras.

mod camera;
mod rasterizer;
mod surface;

pub use camera::{Camera, Projection};
pub use surface::{
    DecimateOptions, Decimation, cell_color, cell_normal, cell_normals, decimate_height_field,
};

use crate::heightfield::HeightField;
use crate::io::image::RgbImage;
use crate::math::{Real, Vec3};
use crate::mesh::Mesh;
use rayon::prelude::*;
use std::borrow::Cow;

/// Where the albedo of each surface point comes from.
#[derive(Clone, Debug)]
pub enum Albedo<'a> {
    /// One colour (RGB in [0, 1]) everywhere.
    Uniform([f32; 3]),
    /// One colour per vertex, interpolated.
    PerVertex(Vec<[f32; 3]>),
    /// The mesh's own albedo ([`Mesh::albedo_at`]: texture, vertex colours, material colours); the render
    /// mesh's triangles must be the mesh's, in order. Points without albedo use the default clay colour.
    Mesh(&'a Mesh),
}

/// The colour of unpainted surfaces: a light clay.
pub const CLAY: [f32; 3] = [0.86, 0.82, 0.76];

/// The colour of the background plane around a relief: a light grey board.
pub const BOARD: [f32; 3] = [0.78, 0.78, 0.80];

/// The triangles of a [`RenderMesh`]: listed, or those of a grid of vertices, formed when they are needed.
#[derive(Clone, Debug)]
pub enum Triangles<'a> {
    /// Vertex indices of each triangle, borrowed from a mesh or owned.
    List(Cow<'a, [[u32; 3]]>),
    /// The grid of `width × height` vertices (row-major) cut into two triangles per cell, cells in row-major
    /// order: with `a` a cell's upper left vertex, `b` its right, `c` its lower and `d` its lower right
    /// neighbour, `[a, c, d]` then `[a, d, b]`. Nothing is stored per triangle.
    Grid {
        /// Vertices per row.
        width: usize,
        /// Rows of vertices.
        height: usize,
    },
}

impl Triangles<'_> {
    /// The number of triangles.
    pub fn len(&self) -> usize {
        match self {
            Triangles::List(list) => list.len(),
            Triangles::Grid { width, height } => 2 * width.saturating_sub(1) * height.saturating_sub(1),
        }
    }

    /// Whether there is no triangle.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The vertex indices of triangle `t` (below [`Triangles::len`]).
    #[inline]
    pub fn get(&self, t: usize) -> [u32; 3] {
        match self {
            Triangles::List(list) => list[t],
            Triangles::Grid { width, .. } => {
                let cell = t / 2;
                let (i, j) = (cell / (width - 1), cell % (width - 1));
                let a = (i * width + j) as u32;
                let (b, c, d) = (a + 1, a + *width as u32, a + *width as u32 + 1);
                if t.is_multiple_of(2) { [a, c, d] } else { [a, d, b] }
            }
        }
    }
}

/// A triangle mesh ready to render: positions, unit vertex normals, triangles and an albedo source.
#[derive(Clone, Debug)]
pub struct RenderMesh<'a> {
    /// Vertex positions, world units.
    pub positions: Vec<[f32; 3]>,
    /// Unit vertex normals.
    pub normals: Vec<[f32; 3]>,
    /// Triangles (any orientation: surfaces are lit on both sides).
    pub triangles: Triangles<'a>,
    /// The albedo.
    pub albedo: Albedo<'a>,
    /// The height field the mesh approximates, whose shading is read at each point seen instead of the
    /// vertices' normals and the albedo (see [`RenderMesh::from_decimation`]); `None` for other meshes.
    pub surface: Option<&'a HeightField>,
}

impl<'a> RenderMesh<'a> {
    /// A mesh with smooth (area-weighted) vertex normals and its own albedo, or clay without one.
    pub fn from_mesh(mesh: &'a Mesh) -> RenderMesh<'a> {
        Self::from_positions(mesh, mesh.positions())
    }

    /// A mesh's triangles and albedo at other vertex positions (a pose).
    ///
    /// `positions` must have the mesh's vertex count.
    pub fn from_positions(mesh: &'a Mesh, positions: &[Vec3]) -> RenderMesh<'a> {
        let mut normals = vec![Vec3::zeros(); positions.len()];
        for t in mesh.triangles() {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            let n = (b - a).cross(&(c - a));
            for &i in t {
                normals[i as usize] += n;
            }
        }
        RenderMesh {
            positions: positions.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect(),
            normals: normals.iter().map(|n| unit(*n)).collect(),
            triangles: Triangles::List(Cow::Borrowed(mesh.triangles())),
            albedo: if mesh.has_albedo() { Albedo::Mesh(mesh) } else { Albedo::Uniform(CLAY) },
            surface: None,
        }
    }

    /// A height field as a surface over its whole grid: masked cells at their height, the rest as the flat
    /// background plane, one vertex per cell centre, normals from central differences, and the grid's
    /// triangles ([`Triangles::Grid`], not stored).
    ///
    /// Colours: the field's albedo where it has one, clay elsewhere on the object, and the board colour on
    /// the plane.
    pub fn from_height_field(field: &HeightField) -> RenderMesh<'static> {
        let g = field.grid;
        let (w, h) = (g.width, g.height);
        let mut positions = Vec::with_capacity(w * h);
        let mut normals = Vec::with_capacity(w * h);
        let mut colors = Vec::with_capacity(w * h);
        for i in 0..h {
            for j in 0..w {
                let (x, y) = g.center(i, j);
                let k = g.index(i, j);
                positions.push([x as f32, y as f32, field.height[k] as f32]);
                normals.push(cell_normal(field, i, j));
                colors.push(cell_color(field, k));
            }
        }
        RenderMesh {
            positions,
            normals,
            triangles: Triangles::Grid { width: w, height: h },
            albedo: Albedo::PerVertex(colors),
            surface: None,
        }
    }

    /// A decimation of a height field ([`decimate_height_field`]) shaded from the field: each point seen
    /// takes the normal and colour the full grid's mesh ([`RenderMesh::from_height_field`]) has at its
    /// `(x, y)`, so the two renders differ only where the decimation moves the surface (within its error).
    pub fn from_decimation(decimation: &'a Decimation, field: &'a HeightField) -> RenderMesh<'a> {
        let g = field.grid;
        let normals = decimation.cells.iter().map(|c| cell_normal(field, c[1] as usize, c[0] as usize));
        RenderMesh {
            positions: decimation.positions.clone(),
            normals: normals.collect(),
            triangles: Triangles::List(Cow::Borrowed(&decimation.triangles)),
            albedo: Albedo::PerVertex(
                decimation
                    .cells
                    .iter()
                    .map(|c| cell_color(field, g.index(c[1] as usize, c[0] as usize)))
                    .collect(),
            ),
            surface: Some(field),
        }
    }

    /// The axis-aligned bounds `(min, max)` of the vertices.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::repeat(Real::INFINITY);
        let mut hi = Vec3::repeat(Real::NEG_INFINITY);
        for p in &self.positions {
            let v = Vec3::new(p[0] as Real, p[1] as Real, p[2] as Real);
            lo = lo.inf(&v);
            hi = hi.sup(&v);
        }
        (lo, hi)
    }
}

pub(crate) fn unit(n: Vec3) -> [f32; 3] {
    let l = n.norm();
    if l > 0.0 { [(n.x / l) as f32, (n.y / l) as f32, (n.z / l) as f32] } else { [0.0, 0.0, 1.0] }
}

/// Which frame a light's direction is given in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LightFrame {
    /// Fixed in the room: the object is lit the same way whatever the viewer's angle.
    World,
    /// Fixed to the viewer (camera axes: x right, y up, z towards the viewer), as in the paper's analysis.
    Camera,
}

/// A directional light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    /// Direction towards the light (need not be unit).
    pub direction: Vec3,
    /// The frame of `direction`.
    pub frame: LightFrame,
    /// Ambient fraction in [0, 1]: shade = albedo · (ambient + (1 − ambient) · max(0, n · l)).
    pub ambient: Real,
}

impl Light {
    /// The default preview light: from the upper left, in front, fixed in the room, 15 % ambient.
    pub fn default_preview() -> Light {
        Light { direction: Vec3::new(-0.35, 0.55, 1.0), frame: LightFrame::World, ambient: 0.15 }
    }
}

/// Options of [`render`].
#[non_exhaustive]
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// Image width in pixels. Default value: 512.
    pub width: usize,
    /// Image height in pixels. Default value: 512.
    pub height: usize,
    /// Samples per pixel along each axis (anti-aliasing: 2 gives 4 samples per pixel). Default value: 2.
    pub supersampling: usize,
    /// The light. Default value: [`Light::default_preview`].
    pub light: Light,
    /// Background colour (RGB in [0, 1]). Default value: white.
    pub background: [f32; 3],
}

impl RenderOptions {
    /// Sets the image size.
    pub fn with_size(mut self, width: usize, height: usize) -> Self {
        self.width = width;
        self.height = height;
        self
    }

    /// Sets the light.
    pub fn with_light(mut self, light: Light) -> Self {
        self.light = light;
        self
    }

    /// Sets the supersampling factor.
    pub fn with_supersampling(mut self, s: usize) -> Self {
        self.supersampling = s;
        self
    }
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width: 512,
            height: 512,
            supersampling: 2,
            light: Light::default_preview(),
            background: [1.0, 1.0, 1.0],
        }
    }
}

/// A rendered image and the fraction of each pixel covered by the surface.
#[derive(Clone, Debug)]
pub struct Render {
    /// The picture.
    pub image: RgbImage,
    /// Coverage per pixel in [0, 1] (row-major), for silhouette measurements.
    pub coverage: Vec<f32>,
}

/// Renders a mesh seen by a camera. Width, height and supersampling are clamped to at least 1.
pub fn render(mesh: &RenderMesh, camera: &Camera, options: &RenderOptions) -> Render {
    let s = options.supersampling.max(1);
    let (w, h) = (options.width.max(1), options.height.max(1));
    let (sw, sh) = (w * s, h * s);
    let frame = camera.frame();
    let band = rasterizer::band_rows(s);
    let raster = rasterizer::Raster::new(mesh, camera, &frame, sw, sh, band);
    let light_world = match options.light.frame {
        LightFrame::World => options.light.direction,
        LightFrame::Camera => frame * options.light.direction,
    };
    let l = light_world.try_normalize(1e-12).unwrap_or(Vec3::z());
    let l = [l.x as f32, l.y as f32, l.z as f32];
    let ambient = options.light.ambient.clamp(0.0, 1.0) as f32;
    let eye = camera.target + camera.view_direction() * camera.distance().min(1e30);
    let view = camera.view_direction();
    let perspective = matches!(camera.projection, Projection::Perspective { .. });
    let background = options.background;
    let shade = |g: &rasterizer::BandBuffer, k: usize| -> Option<[f32; 3]> {
        let t = g.triangle[k];
        if t == u32::MAX {
            return None;
        }
        let tri = mesh.triangles.get(t as usize);
        let b = raster.bary(g, k, &tri);
        let mut n = [0.0f32; 3];
        let mut p = [0.0f32; 3];
        for c in 0..3 {
            let v = tri[c] as usize;
            for a in 0..3 {
                n[a] += b[c] * mesh.normals[v][a];
                p[a] += b[c] * mesh.positions[v][a];
            }
        }
        let surface = mesh.surface.map(|field| surface::shade_at(field, p[0], p[1]));
        if let Some((normal, _)) = surface {
            n = normal;
        }
        let v = if perspective {
            let d = Vec3::new(eye.x - p[0] as Real, eye.y - p[1] as Real, eye.z - p[2] as Real);
            d.try_normalize(1e-12).unwrap_or(view)
        } else {
            view
        };
        let mut dot_v = n[0] * v.x as f32 + n[1] * v.y as f32 + n[2] * v.z as f32;
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().max(1e-12);
        dot_v /= len;
        let sign = if dot_v < 0.0 { -1.0 } else { 1.0 } / len;
        let lambert = (sign * (n[0] * l[0] + n[1] * l[1] + n[2] * l[2])).max(0.0);
        let albedo = match (&mesh.albedo, surface) {
            (_, Some((_, colour))) => colour,
            (Albedo::Uniform(c), None) => *c,
            (Albedo::PerVertex(colors), None) => {
                let mut c = [0.0f32; 3];
                for k in 0..3 {
                    for a in 0..3 {
                        c[a] += b[k] * colors[tri[k] as usize][a];
                    }
                }
                c
            }
            (Albedo::Mesh(m), None) => m.albedo_at(t as usize, b).unwrap_or(CLAY),
        };
        let f = ambient + (1.0 - ambient) * lambert;
        Some(albedo.map(|a| a * f))
    };
    // Scan each band and shade and average its pixels' samples, bands in parallel, each band's G-buffer
    // reused for the next band its thread takes.
    let mut pixels = vec![[0u8; 3]; w * h];
    let mut coverage = vec![0.0f32; w * h];
    let chunk = band / s * w;
    debug_assert_eq!(raster.band_count(), pixels.len().div_ceil(chunk));
    pixels.par_chunks_mut(chunk).zip(coverage.par_chunks_mut(chunk)).enumerate().for_each_init(
        rasterizer::BandBuffer::default,
        |g, (b, (rows, cov))| {
            raster.scan(b, g);
            for (y, (row, cov)) in rows.chunks_mut(w).zip(cov.chunks_mut(w)).enumerate() {
                for x in 0..w {
                    let mut sum = [0.0f32; 3];
                    let mut hits = 0usize;
                    for sy in 0..s {
                        for sx in 0..s {
                            let k = (y * s + sy) * sw + x * s + sx;
                            match shade(g, k) {
                                Some(c) => {
                                    hits += 1;
                                    for a in 0..3 {
                                        sum[a] += c[a];
                                    }
                                }
                                None => {
                                    for a in 0..3 {
                                        sum[a] += background[a];
                                    }
                                }
                            }
                        }
                    }
                    let n = (s * s) as f32;
                    row[x] = sum.map(|v| ((v / n).clamp(0.0, 1.0) * 255.0).round() as u8);
                    cov[x] = hits as f32 / n;
                }
            }
        },
    );
    Render { image: RgbImage { width: w, height: h, pixels }, coverage }
}

#[cfg(test)]
mod render_tests;

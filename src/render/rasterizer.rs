//! The z-buffer rasterizer behind [`super::render`]: vertex transform, binning into bands of sample rows, and
//! the scan of one band into that band's G-buffer of depth, triangle and barycentric coordinates.
//!
//! No G-buffer of the whole frame is ever held: [`Raster`] keeps the transformed vertices and the bins, and
//! [`Raster::scan`] fills a band's buffer, which the caller shades before it scans the next band into it.

use super::{Camera, Projection, RenderMesh};
use crate::math::{Mat3, Real};
use rayon::prelude::*;

/// The smallest number of sample rows per band (the unit of parallel work); bands hold a whole number of
/// pixel rows, so with `s` samples per pixel along each axis they are `s · ⌈16 / s⌉` rows high.
const MIN_BAND: usize = 16;

/// Sample rows per band for a supersampling factor `s`.
pub(super) fn band_rows(s: usize) -> usize {
    let s = s.max(1);
    s * MIN_BAND.div_ceil(s)
}

/// The results of the visibility pass on one band of sample rows (reused from band to band).
#[derive(Default)]
pub(super) struct BandBuffer {
    key: Vec<f32>,
    /// Nearest triangle per sample of the band, `u32::MAX` for background.
    pub triangle: Vec<u32>,
    b1: Vec<f32>,
    b2: Vec<f32>,
}

/// A mesh transformed for one camera and binned by bands, ready to scan band by band.
pub(super) struct Raster<'m, 'a> {
    mesh: &'m RenderMesh<'a>,
    /// Screen position (in samples) and depth key (larger is nearer) of each vertex, NaN behind the eye.
    screen: Vec<[f32; 3]>,
    /// 1/w per vertex for perspective-correct interpolation; empty for orthographic cameras (where it is 1).
    inv_w: Vec<f32>,
    /// The triangles of band `b` are `ids[start[b]..start[b + 1]]`, in the mesh's order.
    start: Vec<usize>,
    ids: Vec<u32>,
    sw: usize,
    sh: usize,
    band: usize,
}

/// Screen position (in samples) and depth key (larger is nearer) of each vertex, NaN behind the eye, and 1/w
/// of each vertex for perspective cameras (empty for orthographic ones).
fn transform(
    mesh: &RenderMesh,
    camera: &Camera,
    frame: &Mat3,
    sw: usize,
    sh: usize,
) -> (Vec<[f32; 3]>, Vec<f32>) {
    let scale = sh as Real / (2.0 * camera.half_height.max(Real::MIN_POSITIVE));
    let to_camera = frame.transpose();
    let distance = camera.distance();
    let perspective = matches!(camera.projection, Projection::Perspective { .. });
    let (cx, cy) = (0.5 * sw as Real, 0.5 * sh as Real);
    let to_screen = |p: &[f32; 3]| {
        let d = crate::math::Vec3::new(p[0] as Real, p[1] as Real, p[2] as Real) - camera.target;
        let c = to_camera * d;
        if perspective {
            let depth = distance - c.z;
            if depth <= 1e-6 * distance {
                return ([f32::NAN; 3], 0.0);
            }
            let f = scale * distance / depth;
            ([(cx + c.x * f) as f32, (cy - c.y * f) as f32, (1.0 / depth) as f32], (1.0 / depth) as f32)
        } else {
            ([(cx + c.x * scale) as f32, (cy - c.y * scale) as f32, c.z as f32], 1.0)
        }
    };
    if perspective {
        mesh.positions.par_iter().map(to_screen).unzip()
    } else {
        (mesh.positions.par_iter().map(|p| to_screen(p).0).collect(), Vec::new())
    }
}

impl<'m, 'a> Raster<'m, 'a> {
    /// Transforms the vertices for a `sw × sh` sample grid and bins the triangles into bands of `band`
    /// sample rows.
    pub fn new(
        mesh: &'m RenderMesh<'a>,
        camera: &Camera,
        frame: &Mat3,
        sw: usize,
        sh: usize,
        band: usize,
    ) -> Self {
        let (screen, inv_w) = transform(mesh, camera, frame, sw, sh);
        let band_count = sh.div_ceil(band);
        // Bin the triangles by the bands of sample rows they may cover: a counting sort that keeps the
        // triangles' order within each band (the counts in parallel; each triangle's band range is formed
        // again when it is placed, rather than kept for every triangle).
        let range = |t: usize| -> (u32, u32) {
            let [a, b, c] = mesh.triangles.get(t).map(|i| screen[i as usize]);
            if a[0].is_nan() || b[0].is_nan() || c[0].is_nan() {
                return (1, 0);
            }
            let (ymin, ymax) = (a[1].min(b[1]).min(c[1]), a[1].max(b[1]).max(c[1]));
            let (xmin, xmax) = (a[0].min(b[0]).min(c[0]), a[0].max(b[0]).max(c[0]));
            let r0 = (ymin - 0.5).ceil().max(0.0);
            let r1 = (ymax - 0.5).floor().min(sh as f32 - 1.0);
            let c0 = (xmin - 0.5).ceil().max(0.0);
            let c1 = (xmax - 0.5).floor().min(sw as f32 - 1.0);
            if r0 <= r1 && c0 <= c1 { (r0 as u32 / band as u32, r1 as u32 / band as u32) } else { (1, 0) }
        };
        let count = |mut counts: Vec<usize>, t: usize| {
            let (b0, b1) = range(t);
            for b in b0..=b1.min(band_count as u32 - 1) {
                counts[b as usize + 1] += 1;
            }
            counts
        };
        let add = |mut a: Vec<usize>, b: Vec<usize>| {
            a.iter_mut().zip(&b).for_each(|(a, b)| *a += b);
            a
        };
        let zeros = || vec![0usize; band_count + 1];
        let triangle_count = mesh.triangles.len();
        let mut start = (0..triangle_count).into_par_iter().fold(zeros, count).reduce(zeros, add);
        for b in 0..band_count {
            start[b + 1] += start[b];
        }
        let mut fill = start.clone();
        let mut ids = vec![0u32; start[band_count]];
        for t in 0..triangle_count {
            let (b0, b1) = range(t);
            for b in b0..=b1.min(band_count as u32 - 1) {
                ids[fill[b as usize]] = t as u32;
                fill[b as usize] += 1;
            }
        }
        Raster { mesh, screen, inv_w, start, ids, sw, sh, band }
    }

    /// The number of bands.
    pub fn band_count(&self) -> usize {
        self.start.len() - 1
    }

    /// Scans band `band` into `g` (resized to the band's samples, row-major from its first row).
    pub fn scan(&self, band: usize, g: &mut BandBuffer) {
        let sw = self.sw;
        let row0 = band * self.band;
        let rows = self.band.min(self.sh - row0);
        let n = rows * sw;
        for (buffer, value) in [(&mut g.key, f32::NEG_INFINITY), (&mut g.b1, 0.0), (&mut g.b2, 0.0)] {
            buffer.clear();
            buffer.resize(n, value);
        }
        g.triangle.clear();
        g.triangle.resize(n, u32::MAX);
        let BandBuffer { key, triangle, b1, b2 } = g;
        for &t in &self.ids[self.start[band]..self.start[band + 1]] {
            let [a, b, c] = self.mesh.triangles.get(t as usize).map(|i| self.screen[i as usize]);
            let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            if area.abs() < 1e-12 {
                continue;
            }
            let inv = 1.0 / area;
            let ymin = a[1].min(b[1]).min(c[1]);
            let ymax = a[1].max(b[1]).max(c[1]);
            let xmin = a[0].min(b[0]).min(c[0]);
            let xmax = a[0].max(b[0]).max(c[0]);
            let r0 = ((ymin - 0.5).ceil().max(row0 as f32) as usize).max(row0);
            let r1 = ((ymax - 0.5).floor() as i64).min((row0 + rows) as i64 - 1);
            let c0 = (xmin - 0.5).ceil().max(0.0) as usize;
            let c1 = ((xmax - 0.5).floor() as i64).min(sw as i64 - 1);
            if (r1 as i128) < r0 as i128 || c1 < c0 as i64 {
                continue;
            }
            // Samples on a shared edge are kept by both triangles (the depth test decides), so no pinholes
            // open between neighbours.
            const EPS: f32 = -1e-6;
            for r in r0..=r1 as usize {
                let py = r as f32 + 0.5;
                let base = (r - row0) * sw;
                for col in c0..=c1 as usize {
                    let px = col as f32 + 0.5;
                    let w0 = ((c[0] - b[0]) * (py - b[1]) - (c[1] - b[1]) * (px - b[0])) * inv;
                    let w1 = ((a[0] - c[0]) * (py - c[1]) - (a[1] - c[1]) * (px - c[0])) * inv;
                    let w2 = 1.0 - w0 - w1;
                    if w0 < EPS || w1 < EPS || w2 < EPS {
                        continue;
                    }
                    let z = w0 * a[2] + w1 * b[2] + w2 * c[2];
                    let k = base + col;
                    if z > key[k] {
                        key[k] = z;
                        triangle[k] = t;
                        b1[k] = w1;
                        b2[k] = w2;
                    }
                }
            }
        }
    }

    /// Perspective-correct barycentric coordinates of the triangle seen at sample `k` of a scanned band.
    pub fn bary(&self, g: &BandBuffer, k: usize, tri: &[u32; 3]) -> [f32; 3] {
        let s = [1.0 - g.b1[k] - g.b2[k], g.b1[k], g.b2[k]];
        let q = if self.inv_w.is_empty() { s } else { [0, 1, 2].map(|c| s[c] * self.inv_w[tri[c] as usize]) };
        let sum = q[0] + q[1] + q[2];
        if sum > 0.0 { q.map(|v| v / sum) } else { s }
    }
}

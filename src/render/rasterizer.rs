//! The z-buffer rasterizer behind [`super::render`]: vertex transform, binning into bands, and a parallel
//! scan of each band into a G-buffer of depth, triangle and barycentric coordinates.

use super::{Camera, Projection, RenderMesh};
use crate::math::{Mat3, Real};
use rayon::prelude::*;

/// Rows of samples per band (the unit of parallel work).
const BAND: usize = 16;

/// Per-sample results of the visibility pass.
pub(super) struct GBuffer {
    /// Nearest triangle per sample, `u32::MAX` for background.
    pub triangle: Vec<u32>,
    b1: Vec<f32>,
    b2: Vec<f32>,
    /// 1/w per vertex for perspective-correct interpolation; empty for orthographic cameras (where it is 1).
    inv_w: Vec<f32>,
}

impl GBuffer {
    /// Perspective-correct barycentric coordinates of the triangle seen at sample `k`.
    pub fn bary(&self, k: usize, tri: &[u32; 3]) -> [f32; 3] {
        let s = [1.0 - self.b1[k] - self.b2[k], self.b1[k], self.b2[k]];
        let q = if self.inv_w.is_empty() { s } else { [0, 1, 2].map(|c| s[c] * self.inv_w[tri[c] as usize]) };
        let sum = q[0] + q[1] + q[2];
        if sum > 0.0 { q.map(|v| v / sum) } else { s }
    }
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

/// Runs the visibility pass on a `sw × sh` sample grid.
pub(super) fn rasterize(mesh: &RenderMesh, camera: &Camera, frame: &Mat3, sw: usize, sh: usize) -> GBuffer {
    let (screen, inv_w) = transform(mesh, camera, frame, sw, sh);
    let band_count = sh.div_ceil(BAND);
    // Bin the triangles by the bands of sample rows they may cover: a counting sort that keeps the
    // triangles' order within each band (the counts in parallel; each triangle's band range is formed again
    // when it is placed, rather than kept for every triangle).
    let range = |tri: &[u32; 3]| -> (u32, u32) {
        let [a, b, c] = tri.map(|i| screen[i as usize]);
        if a[0].is_nan() || b[0].is_nan() || c[0].is_nan() {
            return (1, 0);
        }
        let (ymin, ymax) = (a[1].min(b[1]).min(c[1]), a[1].max(b[1]).max(c[1]));
        let (xmin, xmax) = (a[0].min(b[0]).min(c[0]), a[0].max(b[0]).max(c[0]));
        let r0 = (ymin - 0.5).ceil().max(0.0);
        let r1 = (ymax - 0.5).floor().min(sh as f32 - 1.0);
        let c0 = (xmin - 0.5).ceil().max(0.0);
        let c1 = (xmax - 0.5).floor().min(sw as f32 - 1.0);
        if r0 <= r1 && c0 <= c1 { (r0 as u32 / BAND as u32, r1 as u32 / BAND as u32) } else { (1, 0) }
    };
    let count = |mut counts: Vec<usize>, tri: &[u32; 3]| {
        let (b0, b1) = range(tri);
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
    let mut start = mesh.triangles.par_iter().fold(zeros, count).reduce(zeros, add);
    for b in 0..band_count {
        start[b + 1] += start[b];
    }
    let mut fill = start.clone();
    let mut ids = vec![0u32; start[band_count]];
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let (b0, b1) = range(tri);
        for b in b0..=b1.min(band_count as u32 - 1) {
            ids[fill[b as usize]] = t as u32;
            fill[b as usize] += 1;
        }
    }
    let bins: Vec<&[u32]> = (0..band_count).map(|b| &ids[start[b]..start[b + 1]]).collect();
    let n = sw * sh;
    let mut key = vec![f32::NEG_INFINITY; n];
    let mut triangle = vec![u32::MAX; n];
    let mut b1 = vec![0.0f32; n];
    let mut b2 = vec![0.0f32; n];
    let chunk = BAND * sw;
    key.par_chunks_mut(chunk)
        .zip(triangle.par_chunks_mut(chunk))
        .zip(b1.par_chunks_mut(chunk).zip(b2.par_chunks_mut(chunk)))
        .zip(bins.par_iter())
        .enumerate()
        .for_each(|(band, (((key, triangle), (b1, b2)), bin))| {
            let row0 = band * BAND;
            let rows = key.len() / sw;
            for &t in bin.iter() {
                let tri = mesh.triangles[t as usize];
                let [a, b, c] = tri.map(|i| screen[i as usize]);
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
                // Samples on a shared edge are kept by both triangles (the depth test decides), so no
                // pinholes open between neighbours.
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
        });
    GBuffer { triangle, b1, b2, inv_w }
}

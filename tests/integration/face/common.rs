//! Shared test helpers: a hand-written `.npy` reader and the data location.
#![allow(dead_code)]

use std::path::PathBuf;

/// The SFM data folder, or `None` (with a printed reason) when it is absent.
pub fn sfm_dir() -> Option<PathBuf> {
    // `$SFM_DIR`, else `sfm/` of the shared test data (`$HOLLOWFACE_SHARED_DATA` or `../shared/data`).
    let shared = std::env::var_os("HOLLOWFACE_SHARED_DATA").map(PathBuf::from).unwrap_or_else(|| {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join("shared").join("data")
    });
    let d = std::env::var_os("SFM_DIR").map(PathBuf::from).unwrap_or_else(|| shared.join("sfm"));
    if d.join("sfm_shape_3448.bin").is_file() {
        Some(d)
    } else {
        println!("SKIP: Surrey Face Model data not found at {} (set SFM_DIR)", d.display());
        None
    }
}

/// The Surrey face model with its expression blendshapes, or `None` (with a printed reason) when the data is
/// absent.
pub fn surrey_space() -> Option<hollowface::face::FaceSpace> {
    let dir = sfm_dir()?;
    let (shape, blendshapes) = (dir.join("sfm_shape_3448.bin"), dir.join("expression_blendshapes_3448.bin"));
    Some(hollowface::io::face_space::load_face_space(&shape, Some(&blendshapes)).unwrap())
}

#[derive(Debug, Clone, PartialEq)]
pub enum NpyData {
    F32(Vec<f32>),
    F64(Vec<f64>),
    I32(Vec<i32>),
    I64(Vec<i64>),
}

#[derive(Debug, Clone)]
pub struct Npy {
    pub shape: Vec<usize>,
    pub data: NpyData,
}

fn header_value<'a>(h: &'a str, key: &str) -> Result<&'a str, String> {
    let k = format!("'{key}':");
    let i = h.find(&k).ok_or_else(|| format!("npy header has no {key}"))? + k.len();
    Ok(h[i..].trim_start())
}

/// Parses a little-endian, C-order `.npy` (format 1.0/2.0/3.0) of `<f4 <f8 <i4 <i8`.
pub fn parse_npy(b: &[u8]) -> Result<Npy, String> {
    if b.len() < 10 || &b[..6] != b"\x93NUMPY" {
        return Err("not an npy file".into());
    }
    let major = b[6];
    let (hlen, start) = match major {
        1 => (u16::from_le_bytes([b[8], b[9]]) as usize, 10),
        2 | 3 => {
            if b.len() < 12 {
                return Err("short".into());
            }
            (u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize, 12)
        }
        v => return Err(format!("npy version {v}")),
    };
    let h =
        std::str::from_utf8(b.get(start..start + hlen).ok_or("short header")?).map_err(|e| e.to_string())?;
    let descr = header_value(h, "descr")?;
    let descr = descr.trim_start_matches('\'');
    let descr = &descr[..descr.find('\'').ok_or("bad descr")?];
    if !header_value(h, "fortran_order")?.starts_with("False") {
        return Err("fortran order not supported".into());
    }
    let shp = header_value(h, "shape")?;
    let shp = &shp[1..shp.find(')').ok_or("bad shape")?];
    let shape: Vec<usize> = shp
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse().map_err(|_| s.to_string()))
        .collect::<Result<_, _>>()?;
    let n: usize = shape.iter().product();
    let d = &b[start + hlen..];
    let need = |sz: usize| {
        if d.len() == n * sz { Ok(()) } else { Err(format!("data {} bytes, want {}", d.len(), n * sz)) }
    };
    let data = match descr {
        "<f4" => {
            need(4)?;
            NpyData::F32(d.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect())
        }
        "<f8" => {
            need(8)?;
            NpyData::F64(d.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect())
        }
        "<i4" => {
            need(4)?;
            NpyData::I32(d.chunks_exact(4).map(|c| i32::from_le_bytes(c.try_into().unwrap())).collect())
        }
        "<i8" => {
            need(8)?;
            NpyData::I64(d.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect())
        }
        other => return Err(format!("dtype {other} not supported")),
    };
    Ok(Npy { shape, data })
}

pub fn load_npy(path: &std::path::Path) -> Npy {
    parse_npy(&std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

impl Npy {
    pub fn f32(&self) -> &[f32] {
        match &self.data {
            NpyData::F32(v) => v,
            d => panic!("expected f32, got {d:?}"),
        }
    }
    pub fn f64(&self) -> &[f64] {
        match &self.data {
            NpyData::F64(v) => v,
            _ => panic!("expected f64"),
        }
    }
    pub fn i32(&self) -> &[i32] {
        match &self.data {
            NpyData::I32(v) => v,
            _ => panic!("expected i32"),
        }
    }
}

// ------------------------------------------------------------------ random numbers

pub struct Rng(pub u64);
impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

// ------------------------------------------------------------------ small generated model

use hollowface::face::{Blendshape, Expression, FaceSpace, PcaModel};
use nalgebra::DMatrix;

/// A dome-shaped grid "face" (nx × ny vertices over 80 × 100 units) with `m` smooth,
/// mostly-z PCA components (Gram–Schmidt orthonormalised) and decreasing variances.
pub fn synthetic_model(nx: usize, ny: usize, m: usize, seed: u64) -> FaceSpace {
    let mut rng = Rng(seed);
    let n = nx * ny;
    let mut mean = Vec::with_capacity(3 * n);
    for j in 0..ny {
        for i in 0..nx {
            let x = -40.0 + 80.0 * i as f64 / (nx - 1) as f64;
            let y = -50.0 + 100.0 * j as f64 / (ny - 1) as f64;
            let g = |cx: f64, cy: f64, s: f64| (-((x - cx).powi(2) + (y - cy).powi(2)) / (2.0 * s * s)).exp();
            // Dome, nose, eye sockets, mouth, chin and an asymmetric cheek: no sliding symmetry.
            let z = 30.0 * (-(x * x) / 1600.0 - (y * y) / 2500.0).exp() + 10.0 * g(0.0, -2.0, 5.0)
                - 6.0 * g(-16.0, 14.0, 6.0)
                - 6.0 * g(16.0, 14.0, 6.0)
                + 3.0 * g(0.0, -25.0, 4.0)
                + 4.0 * g(0.0, -42.0, 7.0)
                + 3.0 * g(24.0, -10.0, 9.0)
                + 0.05 * x;
            mean.extend_from_slice(&[x, y, z]);
        }
    }
    let mut tris = Vec::new();
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            let a = (j * nx + i) as u32;
            let b = a + 1;
            let c = a + nx as u32;
            let d = c + 1;
            tris.push([a, b, d]);
            tris.push([a, d, c]);
        }
    }
    let mut cols: Vec<Vec<f64>> = Vec::new();
    while cols.len() < m {
        let bumps: Vec<[f64; 6]> = (0..3)
            .map(|_| {
                [
                    rng.range(-35.0, 35.0),
                    rng.range(-45.0, 45.0),
                    rng.range(8.0, 25.0),
                    rng.normal(),
                    0.2 * rng.normal(),
                    0.2 * rng.normal(),
                ]
            })
            .collect();
        let mut v = vec![0.0; 3 * n];
        for k in 0..n {
            let (x, y) = (mean[3 * k], mean[3 * k + 1]);
            for b in &bumps {
                let g = (-((x - b[0]).powi(2) + (y - b[1]).powi(2)) / (2.0 * b[2] * b[2])).exp();
                v[3 * k] += b[4] * g;
                v[3 * k + 1] += b[5] * g;
                v[3 * k + 2] += b[3] * g;
            }
        }
        for _ in 0..2 {
            for c in &cols {
                let d: f64 = v.iter().zip(c).map(|(a, b)| a * b).sum();
                v.iter_mut().zip(c).for_each(|(a, b)| *a -= d * b);
            }
        }
        let nrm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        if nrm > 1e-6 {
            v.iter_mut().for_each(|a| *a /= nrm);
            cols.push(v);
        }
    }
    let basis = DMatrix::from_fn(3 * n, m, |r, c| cols[c][r]);
    let eigenvalues = (0..m).map(|k| n as f64 * (3.0 / (1.0 + 0.35 * k as f64)).powi(2)).collect();
    FaceSpace::from_pca(PcaModel { mean, orthonormal_basis: basis, eigenvalues, triangles: tris })
}

/// A small model exercising every optional field (blendshape expression, colour, landmarks,
/// texcoords, texture triangles); values are f32-exact.
pub fn tiny_full_model(pca_expression: bool) -> FaceSpace {
    let mut fs = synthetic_model(3, 3, 2, 7);
    let q = |v: &mut Vec<f64>| v.iter_mut().for_each(|x| *x = *x as f32 as f64);
    q(&mut fs.mean);
    fs.orthonormal_basis.iter_mut().for_each(|x| *x = *x as f32 as f64);
    q(&mut fs.eigenvalues);
    let d = fs.mean.len();
    let mut colour = fs.shape_model();
    colour.mean.iter_mut().for_each(|x| *x = 0.5);
    colour.triangles.truncate(1);
    fs.colour = Some(colour);
    fs.expression = Some(if pca_expression {
        let mut e = fs.shape_model();
        e.mean = vec![0.25; d];
        e.triangles.clear();
        Expression::Pca(e)
    } else {
        Expression::Blendshapes(vec![
            Blendshape { name: "smile".into(), deformation: (0..d).map(|i| i as f64 * 0.5).collect() },
            Blendshape { name: "ö ü".into(), deformation: vec![-1.0; d] },
        ])
    });
    fs.landmarks = Some([("chin".to_string(), 1u32), ("nose tip".to_string(), 4)].into_iter().collect());
    let nt = fs.triangles.len();
    fs.texcoords = Some((0..nt * 3).map(|i| [i as f64 / 64.0, 1.0 - i as f64 / 128.0]).collect());
    fs.texture_triangles = Some((0..nt as u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect());
    fs
}

// ------------------------------------------------------------------ height field by rasterising

pub struct HeightGrid {
    pub x0: f64,
    pub y0: f64,
    pub h: f64,
    pub w: usize,
    pub ht: usize,
    pub z: Vec<f64>, // NaN = empty
}

impl HeightGrid {
    /// Rasterises the triangles (top-most z wins) on a grid of spacing `h` covering the mesh.
    pub fn rasterise(v: &[[f64; 3]], tris: &[[u32; 3]], h: f64) -> HeightGrid {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in v {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let (x0, y0) = (lo[0] - h, lo[1] - h);
        let w = ((hi[0] - x0) / h) as usize + 3;
        let ht = ((hi[1] - y0) / h) as usize + 3;
        let mut z = vec![f64::NAN; w * ht];
        for t in tris {
            let [a, b, c] = t.map(|i| v[i as usize]);
            let det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
            if det.abs() < 1e-12 {
                continue;
            }
            let minx = ((a[0].min(b[0]).min(c[0]) - x0) / h).floor().max(0.0) as usize;
            let maxx = (((a[0].max(b[0]).max(c[0]) - x0) / h).ceil() as usize).min(w - 1);
            let miny = ((a[1].min(b[1]).min(c[1]) - y0) / h).floor().max(0.0) as usize;
            let maxy = (((a[1].max(b[1]).max(c[1]) - y0) / h).ceil() as usize).min(ht - 1);
            for gy in miny..=maxy {
                for gx in minx..=maxx {
                    let (px, py) = (x0 + gx as f64 * h, y0 + gy as f64 * h);
                    let l1 = ((b[0] - px) * (c[1] - py) - (c[0] - px) * (b[1] - py)) / det;
                    let l2 = ((c[0] - px) * (a[1] - py) - (a[0] - px) * (c[1] - py)) / det;
                    let l3 = 1.0 - l1 - l2;
                    if l1 < -1e-9 || l2 < -1e-9 || l3 < -1e-9 {
                        continue;
                    }
                    let zz = l1 * a[2] + l2 * b[2] + l3 * c[2];
                    let cell = &mut z[gy * w + gx];
                    if cell.is_nan() || zz > *cell {
                        *cell = zz;
                    }
                }
            }
        }
        HeightGrid { x0, y0, h, w, ht, z }
    }
    /// Bilinear sample; `None` unless all four nodes are set.
    pub fn sample(&self, x: f64, y: f64) -> Option<f64> {
        let fx = (x - self.x0) / self.h;
        let fy = (y - self.y0) / self.h;
        if !(fx >= 0.0 && fy >= 0.0) {
            return None;
        }
        let (i, j) = (fx.floor() as usize, fy.floor() as usize);
        if i + 1 >= self.w || j + 1 >= self.ht {
            return None;
        }
        let (u, v) = (fx - i as f64, fy - j as f64);
        let g = |a: usize, b: usize| self.z[b * self.w + a];
        let (z00, z10, z01, z11) = (g(i, j), g(i + 1, j), g(i, j + 1), g(i + 1, j + 1));
        let r = (1.0 - v) * ((1.0 - u) * z00 + u * z10) + v * ((1.0 - u) * z01 + u * z11);
        r.is_finite().then_some(r)
    }
}

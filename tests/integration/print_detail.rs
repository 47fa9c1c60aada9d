//! The printed top keeps what makes the illusion work, the shading detail: the STL written at the default
//! tolerance is sampled back onto a grid and compared with a print of the same relief at 0.001 mm, at the
//! scale a printer reproduces (features from its nozzle up), and nothing of the flat background is raised.

use crate::util::{TempDir, hollowface, shared_data};
use std::path::Path;

/// An STL's top surface (its upward-facing triangles) sampled at the centres of square cells.
struct Top {
    z: Vec<f64>,
    w: usize,
    h: usize,
    /// The plane the relief stands on: the lowest point of the top.
    plane: f64,
    triangles: usize,
}

fn read_top(stl: &Path, cell: f64) -> Top {
    let mut file = std::fs::File::open(stl).unwrap();
    let mesh = stl_io::read_stl(&mut file).unwrap();
    let p = |i: usize| mesh.vertices[i].0.map(f64::from);
    let tops: Vec<[[f64; 3]; 3]> = mesh
        .faces
        .iter()
        .map(|f| f.vertices.map(p))
        .filter(|[a, b, c]| (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) > 1e-12)
        .collect();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for v in tops.iter().flatten() {
        (lo[0], lo[1], hi[0], hi[1]) = (lo[0].min(v[0]), lo[1].min(v[1]), hi[0].max(v[0]), hi[1].max(v[1]));
    }
    let (w, h) = (((hi[0] - lo[0]) / cell) as usize, ((hi[1] - lo[1]) / cell) as usize);
    let mut z = vec![f64::NAN; w * h];
    for [a, b, c] in &tops {
        let det = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        let cx = |x: f64| ((x - lo[0]) / cell - 0.5).max(0.0);
        let cy = |y: f64| ((y - lo[1]) / cell - 0.5).max(0.0);
        let (i0, i1) = (cx(a[0].min(b[0]).min(c[0])).ceil() as usize, cx(a[0].max(b[0]).max(c[0])) as usize);
        let (j0, j1) = (cy(a[1].min(b[1]).min(c[1])).ceil() as usize, cy(a[1].max(b[1]).max(c[1])) as usize);
        for j in j0..=j1.min(h - 1) {
            for i in i0..=i1.min(w - 1) {
                let (x, y) = (lo[0] + (i as f64 + 0.5) * cell, lo[1] + (j as f64 + 0.5) * cell);
                let l1 = ((x - a[0]) * (c[1] - a[1]) - (y - a[1]) * (c[0] - a[0])) / det;
                let l2 = ((b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])) / det;
                if l1 >= -1e-9 && l2 >= -1e-9 && l1 + l2 <= 1.0 + 1e-9 {
                    let v = a[2] + l1 * (b[2] - a[2]) + l2 * (c[2] - a[2]);
                    let k = j * w + i;
                    z[k] = if z[k].is_nan() { v } else { z[k].max(v) };
                }
            }
        }
    }
    assert!(z.iter().all(|v| v.is_finite()), "{}: the top leaves cells uncovered", stl.display());
    let plane = z.iter().copied().fold(f64::INFINITY, f64::min);
    Top { z, w, h, plane, triangles: tops.len() }
}

/// A separable Gaussian blur (σ in cells, clamped at the borders).
fn blur(z: &[f64], w: usize, h: usize, sigma: f64) -> Vec<f64> {
    let r = (3.0 * sigma).ceil() as isize;
    let k: Vec<f64> = (-r..=r).map(|d| (-(d * d) as f64 / (2.0 * sigma * sigma)).exp()).collect();
    let sum: f64 = k.iter().sum();
    let pass = |src: &[f64], along_x: bool| -> Vec<f64> {
        let mut out = vec![0.0; w * h];
        for j in 0..h {
            for i in 0..w {
                let mut acc = 0.0;
                for (t, kv) in k.iter().enumerate() {
                    let d = t as isize - r;
                    let (ii, jj) = if along_x {
                        ((i as isize + d).clamp(0, w as isize - 1) as usize, j)
                    } else {
                        (i, (j as isize + d).clamp(0, h as isize - 1) as usize)
                    };
                    acc += kv * src[jj * w + ii];
                }
                out[j * w + i] = acc / sum;
            }
        }
        out
    };
    pass(&pass(z, true), false)
}

/// How much of the reference's detail the print keeps, on the cells away from the edge: the band-pass
/// detail retained (between σ1 and 4 σ1: one less the energy of the print's error in that band over the
/// reference's energy in it, so 1 is all of it and 0 no better than none) and the correlation of the
/// Laplacians at σ1.
fn detail(print: &Top, reference: &Top, sigma_cells: f64) -> (f64, f64) {
    let (w, h) = (reference.w, reference.h);
    assert_eq!((print.w, print.h), (w, h), "the two prints differ in size");
    let band = |t: &Top| {
        let (a, b) = (blur(&t.z, w, h, sigma_cells), blur(&t.z, w, h, 4.0 * sigma_cells));
        let lap: Vec<f64> = (0..w * h)
            .map(|k| {
                let (i, j) = (k % w, k / w);
                if i == 0 || j == 0 || i == w - 1 || j == h - 1 {
                    0.0
                } else {
                    a[k - 1] + a[k + 1] + a[k - w] + a[k + w] - 4.0 * a[k]
                }
            })
            .collect();
        (a.iter().zip(&b).map(|(x, y)| x - y).collect::<Vec<_>>(), lap)
    };
    let ((bp, lp), (br, lr)) = (band(print), band(reference));
    let border = (12.0 * sigma_cells).ceil() as usize;
    let inner: Vec<usize> = (0..w * h)
        .filter(|&k| (border..w - border).contains(&(k % w)) && (border..h - border).contains(&(k / w)))
        .collect();
    let dot = |x: &[f64], y: &[f64]| inner.iter().map(|&k| x[k] * y[k]).sum::<f64>();
    let err: Vec<f64> = bp.iter().zip(&br).map(|(p, r)| p - r).collect();
    let retained = 1.0 - dot(&err, &err) / dot(&br, &br);
    let mean = |x: &[f64]| inner.iter().map(|&k| x[k]).sum::<f64>() / inner.len() as f64;
    let (mp, mr) = (mean(&lp), mean(&lr));
    let c: Vec<[f64; 2]> = inner.iter().map(|&k| [lp[k] - mp, lr[k] - mr]).collect();
    let (sxy, sxx, syy) =
        c.iter().fold((0.0, 0.0, 0.0), |(a, b, d), [x, y]| (a + x * y, b + x * x, d + y * y));
    (retained, sxy / (sxx * syy).sqrt())
}

/// Prints `input` with `extra` options at the default tolerance and at 0.001 mm; checks the detail kept,
/// and that the background stays within the tolerance of the plane.
fn check_detail(tmp: &TempDir, input: &str, extra: &[&str], cell: f64, sigma_mm: f64) -> (f64, f64, usize) {
    let run = |name: &str, more: &[&str]| {
        let mut args = vec!["--json", "print", input, "-o", name];
        args.extend(extra);
        args.extend(more);
        let out = hollowface(tmp.path(), &args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        (read_top(&tmp.join(name), cell), report["print"]["max_error_mm"].as_f64().unwrap())
    };
    let (fine, _) = run("fine.stl", &["--max-error-mm", "0.001"]);
    let (default, tolerance) = run("default.stl", &[]);
    let (retained, lap) = detail(&default, &fine, sigma_mm / cell);
    // the background: where the fine print lies on the plane, the default one may not rise above the tolerance
    let raised = (0..fine.z.len())
        .filter(|&k| fine.z[k] <= fine.plane + 0.001 && default.z[k] > default.plane + tolerance + 1e-6)
        .count();
    println!(
        "{input}: tolerance {tolerance:.4} mm, {} top triangles (fine: {}); band-pass retained {retained:.3}, Laplacian correlation {lap:.3}; {raised} background cells raised",
        default.triangles, fine.triangles
    );
    assert_eq!(raised, 0, "{input}: background raised by more than the tolerance");
    (retained, lap, default.triangles)
}

#[test]
fn the_default_top_keeps_the_demo_reliefs_shading_detail() {
    let tmp = TempDir::new("print-detail-demo");
    let out = hollowface(tmp.path(), &["demo", "-q", "--angles", "0", "-o", "d"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (retained, lap, _) = check_detail(&tmp, "d", &["--profile", "prusa-mk4"], 0.1, 0.4);
    assert!(retained >= 0.9 && lap >= 0.9, "band-pass {retained:.3}, Laplacian {lap:.3}");
}

#[test]
fn the_default_top_keeps_a_fine_height_maps_detail() {
    let Some(dir) = shared_data("relief/det1024.png") else { return };
    let tmp = TempDir::new("print-detail-det");
    let input = dir.join("relief/det1024.png");
    let (retained, lap, _) =
        check_detail(&tmp, input.to_str().unwrap(), &["--profile", "prusa-mk4"], 0.2, 0.4);
    assert!(retained >= 0.9 && lap >= 0.9, "band-pass {retained:.3}, Laplacian {lap:.3}");
}

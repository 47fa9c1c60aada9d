//! Depth compression that keeps detail (issue 18, item 2): at the same depth the detail method keeps at
//! least 1.5 times the band-pass detail of linear scaling and more than eq. 8 on the demo relief, the Surrey
//! smile relief and a detailed height map; on a synthetic dome with a hollow and ripples (whose band-pass
//! energy is mostly the curvature of its rim and hollow, which are base, not detail) more than both, and the
//! hollow stays hollow; the command line takes the method and reports what it kept.

use crate::util::{TempDir, hollowface, shared_data};
use hollowface::compress::{CompressOptions, CompressReport, CompressionMethod, compress_to_depth};
use hollowface::heightfield::{Grid, HeightField};
use hollowface::print::{PrintDepth, PrintOptions, PrintSize, fit_to_printer};
use hollowface::relief::{Relief, ReliefMode};
use hollowface::solver::PoissonSolver;
use std::path::Path;

/// A 100 × 75 mm relief (0.5 mm cells) about 40 mm deep: an elliptic dome, tilted, with a hollow (w = 1,
/// λ = −1, negative heights) sunk into one side, and fine ripples (2.5 and 5 mm wavelengths, 0.3 mm) over
/// all of it, fading to 0 at the rim like a solved relief.
fn rippled_relief() -> Relief {
    let (w, h) = (200, 150);
    let grid = Grid { width: w, height: h, cell_size: 0.5, origin_x: 0.0, origin_y: 75.0 };
    let mut field = HeightField::empty(grid);
    let tau = std::f64::consts::TAU;
    for i in 0..h {
        for j in 0..w {
            let (x, y) = ((j as f64 - 99.5) / 90.0, (i as f64 - 74.5) / 65.0);
            let e = 1.0 - x * x - y * y;
            if e <= 0.0 {
                continue;
            }
            let (xm, ym) = (j as f64 * 0.5, i as f64 * 0.5);
            let hollow = 45.0 * (-((xm - 65.0).powi(2) + (ym - 35.0).powi(2)) / (2.0 * 9.0f64.powi(2))).exp();
            let ripples =
                0.3 * ((tau * xm / 5.0).sin() * (tau * ym / 5.0).sin() + (tau * (xm + ym) / 2.5).sin());
            let k = i * w + j;
            field.mask[k] = true;
            field.height[k] = e * (30.0 * (1.0 + 0.3 * x) - hollow + ripples);
            field.weight[k] = if hollow > 20.0 { 1.0 } else { 0.0 };
        }
    }
    let lambda =
        field.weight.iter().zip(&field.mask).map(|(&w, &m)| if m { 1.0 - 2.0 * w } else { 0.0 }).collect();
    Relief { field, lambda, mode: ReliefMode::Object }
}

fn compress(relief: &Relief, method: CompressionMethod, depth: f64) -> (Relief, CompressReport) {
    let options = CompressOptions::new(depth).with_method(method);
    compress_to_depth(relief, &options, &mut PoissonSolver::new()).unwrap()
}

/// Compresses with each method to `depth` and checks what the issue asks of the detail method.
fn check_beats_linear_and_eq8(name: &str, relief: &Relief, depth: f64, at_least: f64) -> CompressReport {
    let (linear, lr) = compress(relief, CompressionMethod::Linear, depth);
    let (_, log) = compress(relief, CompressionMethod::Log, depth);
    let (detail, dr) = compress(relief, CompressionMethod::Detail, depth);
    eprintln!(
        "{name}: detail retained (over linear's at {depth} mm): log {:.3}, detail {:.3} (gain {:.2}, β {:.3e}, \
         {} solves); base slopes reversed: log {:.2} %, detail {:.2} %",
        log.detail_retained,
        dr.detail_retained,
        dr.detail_gain,
        dr.beta,
        dr.solves,
        100.0 * log.base_reversed_share,
        100.0 * dr.base_reversed_share
    );
    // The measure is linear (its blurs in f32): linear scaling keeps exactly its share, and every slope.
    assert!((lr.detail_retained - 1.0).abs() < 1e-4, "linear: {}", lr.detail_retained);
    assert!(lr.reversed_slopes == 0 && lr.plane_crossings == 0);
    let (llo, lhi) = linear.field.height_range();
    assert!(((lhi - llo) - depth).abs() < 1e-9 * depth);
    let (lo, hi) = detail.field.height_range();
    assert!(
        ((hi - lo) - depth).abs() <= 0.02 * depth && (dr.depth - (hi - lo)).abs() < 1e-12,
        "{name}: depth {}",
        hi - lo
    );
    assert!(
        dr.detail_retained >= at_least,
        "{name}: the detail method keeps {:.3} of linear's detail",
        dr.detail_retained
    );
    assert!(
        dr.detail_retained > log.detail_retained,
        "{name}: detail {:.3}, eq. 8 {:.3}",
        dr.detail_retained,
        log.detail_retained
    );
    // Outside the object the plane stays at 0.
    let f = &relief.field;
    assert!((0..f.mask.len()).all(|k| f.mask[k] || detail.field.height[k] == 0.0));
    dr
}

#[test]
fn the_detail_method_keeps_more_detail_than_linear_scaling_and_eq8_and_the_hollow_stays_hollow() {
    let relief = rippled_relief();
    let (lo, hi) = relief.field.height_range();
    assert!(lo < -5.0 && hi - lo > 35.0, "the test relief has a hollow: {lo} .. {hi}");
    let report = check_beats_linear_and_eq8("rippled dome", &relief, 3.0, 1.2);
    let (detail, _) = compress(&relief, CompressionMethod::Detail, 3.0);
    // The hollow is still a hollow: its bottom well below the dome around it, as in the relief.
    let g = relief.field.grid;
    let at = |r: &Relief, xm: f64, ym: f64| r.field.height[g.index((ym / 0.5) as usize, (xm / 0.5) as usize)];
    for r in [&relief, &detail] {
        let (bottom, rim) = (at(r, 65.0, 35.0), [at(r, 40.0, 35.0), at(r, 65.0, 55.0), at(r, 85.0, 35.0)]);
        let depth = r.field.height_range();
        assert!(
            rim.iter().all(|&v| v - bottom > 0.2 * (depth.1 - depth.0)),
            "bottom {bottom}, around {rim:?}"
        );
    }
    // The large shape keeps its orientation (λ's sign on the parts) as eq. 8 keeps it.
    assert!(report.base_reversed_share < 0.05, "base slopes reversed: {}", report.base_reversed_share);
}

/// A 100 × 75 mm plane (0.5 mm cells, all of it the object) with raised bars 1.5 to 6 mm wide and 5 to 20 mm
/// tall, like a logo or lettering: its depth is all in steps narrower than the base width.
fn steps_relief() -> Relief {
    let (w, h) = (200, 150);
    let grid = Grid { width: w, height: h, cell_size: 0.5, origin_x: 0.0, origin_y: 75.0 };
    let mut field = HeightField::empty(grid);
    field.mask.iter_mut().for_each(|m| *m = true);
    for bar in 0..12usize {
        let (j0, width, i0, length) = (8 + 15 * bar, 3 + bar % 4 * 3, 10 + bar % 3 * 20, 60 + bar % 2 * 40);
        for i in i0..(i0 + length).min(h) {
            for j in j0..(j0 + width).min(w) {
                field.height[i * w + j] = 5.0 + (bar % 4) as f64 * 5.0;
            }
        }
    }
    let lambda = vec![1.0; w * h];
    Relief { field, lambda, mode: ReliefMode::Object }
}

#[test]
fn the_detail_method_reaches_the_depth_of_a_relief_made_of_narrow_steps() {
    // The base (blurred at 4 mm) of narrow bars is shallow: with the detail scaled by its gain over linear
    // scaling, even the whole base can stay under a deep target, where the search ended in an error (and
    // eq. 8's factor rounded to 0 for β d under 1e-16). The detail's scale is raised instead.
    let relief = steps_relief();
    let mut kept = Vec::new();
    for depth in [2.5, 6.0, 15.0] {
        let (out, report) = compress(&relief, CompressionMethod::Detail, depth);
        let (lo, hi) = out.field.height_range();
        assert!(((hi - lo) - depth).abs() <= 0.02 * depth, "{depth}: {lo} .. {hi}, {report:?}");
        assert!(report.detail_retained > 0.5 && report.plane_crossings == 0, "{report:?}");
        eprintln!(
            "narrow steps at {depth} mm: β {:.3e}, detail gain {:.2}, kept {:.3}",
            report.beta, report.detail_gain, report.detail_retained
        );
        kept.push(report.detail_retained);
    }
    // Such a relief keeps less than linear scaling at a shallow depth: the print says so and what to do.
    assert!(kept[0] < 1.0, "{kept:?}");
    let Ok(hollowface::profile::Profile::Printer(printer)) =
        hollowface::io::profile::find_profile("prusa-mk4")
    else {
        panic!("prusa-mk4 is a printer")
    };
    let options = PrintOptions::new(PrintSize::Height(75.0), PrintDepth::Millimetres(2.5));
    let print = fit_to_printer(&relief, &printer, &options, &mut PoissonSolver::new()).unwrap();
    let warned = print.report.warnings.iter().any(|w| w.message.contains("try --compression linear"));
    assert!(warned, "{:?}", print.report.warnings);
}

/// A relief folder scaled so that its object is `height_mm` tall (as `print --height-mm` would).
fn scaled_relief(dir: &Path, height_mm: f64) -> Relief {
    let (mut r, _) = hollowface::io::relief_dir::load_relief(dir).unwrap();
    let g = r.field.grid;
    let rows = (0..g.height).filter(|&i| (0..g.width).any(|j| r.field.mask[g.index(i, j)])).count();
    let scale = height_mm / (rows.max(2) - 1) as f64 / g.cell_size;
    r.field.grid.cell_size *= scale;
    r.field.height.iter_mut().for_each(|h| *h *= scale);
    r.field.albedo = None;
    r
}

#[test]
fn the_detail_method_beats_linear_scaling_on_the_demo_relief() {
    let tmp = TempDir::new("compress-demo");
    let out = hollowface(tmp.path(), &["demo", "-q", "--angles", "0", "-o", "d"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // The relief keeps the bunny's steep but continuous rims (slopes 5 to 50): 1.30 before their steps went
    // to the base (`DetailOptions::rim`).
    check_beats_linear_and_eq8("demo", &scaled_relief(&tmp.join("d"), 100.0), 2.5, 1.5);
}

#[test]
fn the_detail_method_beats_linear_scaling_on_a_detailed_height_map() {
    let Some(data) = shared_data("the detail method on det1024.png") else { return };
    let bytes = std::fs::read(data.join("relief/det1024.png")).unwrap();
    let image = hollowface::io::image::decode_grey(&bytes).unwrap();
    let cell = 100.0 / (image.width - 1) as f64;
    let relief =
        hollowface::print::height_map_relief(&image.samples, image.width, image.height, 65535.0, 25.0, cell)
            .unwrap();
    check_beats_linear_and_eq8("det1024", &relief, 2.5, 1.5);
}

#[test]
fn the_detail_method_beats_linear_scaling_on_the_surrey_smile() {
    let Some(data) = shared_data("the detail method on the Surrey smile") else { return };
    let sfm = data.join("sfm");
    let tmp = TempDir::new("compress-smile");
    let (shape, blend) = (sfm.join("sfm_shape_3448.bin"), sfm.join("expression_blendshapes_3448.bin"));
    let steps: [&[&str]; 5] = [
        &[
            "face-space",
            shape.to_str().unwrap(),
            "--blendshapes",
            blend.to_str().unwrap(),
            "-o",
            "sfm.hfs",
            "-q",
        ],
        &["face-space", "sfm.hfs", "--obj", "mean.obj", "-q"],
        &["face-space", "sfm.hfs", "--expression", "happiness=1", "--obj", "smile.obj", "-q"],
        &["face-space", "sfm.hfs", "--expression", "sadness=1", "--obj", "sad.obj", "-q"],
        &[
            "relief",
            "--mesh",
            "mean.obj",
            "--pose",
            "smile.obj",
            "--pose",
            "sad.obj",
            "--face-space",
            "sfm.hfs",
            "-o",
            "smile",
            "-q",
        ],
    ];
    for args in steps {
        let out = hollowface(tmp.path(), args);
        assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    }
    check_beats_linear_and_eq8("Surrey smile", &scaled_relief(&tmp.join("smile"), 100.0), 2.5, 1.5);
}

#[test]
fn the_print_command_takes_the_method_and_reports_the_detail_kept() {
    let tmp = TempDir::new("compress-cli");
    crate::util::small_relief(&tmp);
    let mut kept = Vec::new();
    for method in ["detail", "log", "linear"] {
        let stl = format!("{method}.stl");
        let out = hollowface(
            tmp.path(),
            &[
                "print",
                "d",
                "--profile",
                "prusa-mk4",
                "--height-mm",
                "60",
                "--compression",
                method,
                "-o",
                &stl,
                "-q",
            ],
        );
        assert!(out.status.success(), "{method}: {}", String::from_utf8_lossy(&out.stderr));
        let report: serde_json::Value =
            serde_json::from_slice(&std::fs::read(tmp.join(&format!("{method}.json"))).unwrap()).unwrap();
        let c = &report["print"]["compression"];
        assert_eq!(c["method"], method, "{report}");
        kept.push(c["detail_retained"].as_f64().unwrap());
    }
    assert!((kept[2] - 1.0).abs() < 1e-4 && kept[0] > kept[2], "detail, log, linear: {kept:?}");
    for bad in [["--detail-gain", "-1"], ["--detail-width-mm", "0"]] {
        let flag = format!("{}={}", bad[0], bad[1]);
        let args = ["print", "d", "--profile", "prusa-mk4", &flag, "-o", "bad.stl", "-q"];
        let out = hollowface(tmp.path(), &args);
        assert_eq!(out.status.code(), Some(1), "{bad:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(bad[0]), "{bad:?}: {err}");
        assert!(!tmp.join("bad.stl").exists());
    }
}

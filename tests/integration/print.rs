//! Printing: watertight solids checked by admesh, depth on target, footprint on the bed, bad input.

use super::util::{TempDir, check_admesh, hollowface, shared_data};
use hollowface::heightfield::{RasterOptions, rasterize};
use hollowface::io::profile::find_profile;
use hollowface::print::{PrintDepth, PrintOptions, PrintSize, fit_to_printer};
use hollowface::profile::Profile;
use hollowface::relief::{ReliefOptions, make_relief};
use hollowface::solver::PoissonSolver;
use std::path::Path;

fn mk4() -> hollowface::profile::PrinterProfile {
    match find_profile("prusa-mk4").unwrap() {
        Profile::Printer(p) => p,
        _ => unreachable!(),
    }
}

fn bunny_relief(resolution: usize) -> hollowface::relief::Relief {
    let animation = hollowface::demo::bunny_animation().unwrap();
    let w: Vec<f64> = animation.rest().positions().iter().map(hollowface::demo::head_weight).collect();
    let (field, _, _) =
        rasterize(animation.rest(), &w, &RasterOptions::default().with_resolution(resolution)).unwrap();
    make_relief(&field, &ReliefOptions::default(), &mut PoissonSolver::new()).unwrap().0
}

#[test]
fn depth_lands_on_target_and_the_solid_fits_the_bed() {
    let relief = bunny_relief(200);
    let printer = mk4();
    for (size, depth, expected) in [
        (PrintSize::Height(100.0), PrintDepth::Ratio(1.0 / 40.0), 2.5),
        (PrintSize::Width(150.0), PrintDepth::Millimetres(4.0), 4.0),
        (PrintSize::FitBed, PrintDepth::Millimetres(1.0), 1.0),
    ] {
        let print =
            fit_to_printer(&relief, &printer, &PrintOptions::new(size, depth), &mut PoissonSolver::new())
                .unwrap();
        let r = &print.report;
        assert!(
            (r.depth_mm - expected).abs() <= 0.02 * expected,
            "{size:?}: depth {} for {expected}",
            r.depth_mm
        );
        let c = r.compression.as_ref().unwrap();
        assert!(c.beta > 0.0 && c.depth == r.depth_mm);
        assert!(r.solid.checks.is_valid());
        let [bx, by, bz] = printer.build_volume_mm;
        for p in &print.solid.positions {
            assert!(
                p.x >= -1e-9 && p.y >= -1e-9 && p.z >= -1e-9 && p.x <= bx && p.y <= by && p.z <= bz,
                "{p:?} off the bed"
            );
        }
        assert!(r.solid.max_top_error <= 0.49 * printer.layer_height_mm.default + 1e-12);
    }
}

#[test]
fn printed_stls_pass_admesh() {
    let tmp = TempDir::new("print");
    let out = hollowface(
        tmp.path(),
        &["demo", "-q", "--resolution", "160", "--size", "64", "--angles", "0", "-o", "d"],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    check_admesh(&tmp.join("d").join("bunny_prusa-mk4.stl"));
    // The relief folder printed on a resin printer, and as a colour print.
    let out = hollowface(
        tmp.path(),
        &[
            "print",
            "d",
            "--profile",
            "elegoo-mars4-ultra",
            "--height-mm",
            "60",
            "-o",
            "resin/bunny.stl",
            "-q",
        ],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    check_admesh(&tmp.join("resin").join("bunny.stl"));
    // The plate following the silhouette.
    let out = hollowface(
        tmp.path(),
        &[
            "print",
            "d",
            "--profile",
            "prusa-mk4",
            "--height-mm",
            "90",
            "--outline",
            "silhouette",
            "--margin-mm",
            "4",
            "-o",
            "silhouette.stl",
            "-q",
        ],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    check_admesh(&tmp.join("silhouette.stl"));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.join("resin").join("bunny.json")).unwrap()).unwrap();
    assert!((report["print"]["object_mm"][1].as_f64().unwrap() - 60.0).abs() < 1e-6);
    let out = hollowface(
        tmp.path(),
        &["print", "d", "--profile", "hp-jet-fusion-580", "--height-mm", "80", "-o", "colour.stl", "-q"],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for name in ["colour.stl", "colour.obj", "colour.mtl", "colour.png", "colour.json"] {
        assert!(tmp.join(name).is_file(), "missing {name}");
    }
    let (mesh, warnings) = hollowface::io::obj::load_obj(&tmp.join("colour.obj")).unwrap();
    assert!(warnings.is_empty() && mesh.has_texture(), "{warnings:?}");
    // A greyscale height map, as lithophane tools take them.
    let png = hollowface::io::image::encode_grey8(4, 3, &[0, 50, 100, 150, 200, 250, 0, 0, 255, 255, 10, 90])
        .unwrap();
    std::fs::write(tmp.join("tiny.png"), png).unwrap();
    let out = hollowface(
        tmp.path(),
        &[
            "print",
            "tiny.png",
            "--profile",
            "bambu-a1",
            "--width-mm",
            "30",
            "--depth-mm",
            "3",
            "-o",
            "tiny.stl",
            "-q",
        ],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    check_admesh(&tmp.join("tiny.stl"));
    let mesh =
        hollowface::io::stl::decode_stl(&std::fs::read(tmp.join("tiny.stl")).unwrap(), "tiny.stl").unwrap();
    let (lo, hi) = mesh.bounds();
    assert!(((hi - lo).x - 30.0).abs() < 1e-4, "width {}", (hi - lo).x);
}

#[test]
fn random_solids_pass_admesh() {
    // Masks with holes, islands and specks, relief below the plane: written and read back by admesh.
    let tmp = TempDir::new("random-solids");
    let mut seed = 12345u64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for case in 0..12 {
        let n = 8 + (next() * 40.0) as usize;
        let grid = hollowface::heightfield::Grid {
            width: n,
            height: n + 3,
            cell_size: 0.5,
            origin_x: 0.0,
            origin_y: 0.0,
        };
        let mut f = hollowface::heightfield::HeightField::empty(grid);
        for k in 0..grid.cell_count() {
            let (i, j) = (k / n, k % n);
            let r = ((i as f64 - n as f64 / 2.0).powi(2) + (j as f64 - n as f64 / 2.0).powi(2)).sqrt();
            f.mask[k] = (r < n as f64 / 2.5 && r > n as f64 / 8.0) || next() < 0.03;
            f.height[k] = if f.mask[k] { (next() - 0.4) * 3.0 } else { 0.0 };
        }
        let (solid, _) = hollowface::solid::build_solid(
            &f,
            &hollowface::solid::SolidOptions::new(0.05, 1.0).with_margin(1.0),
        )
        .unwrap();
        let path = tmp.join(&format!("case{case}.stl"));
        std::fs::write(&path, hollowface::io::stl::encode_stl(&solid).unwrap()).unwrap();
        check_admesh(&path);
    }
}

#[test]
fn bad_print_input_is_reported_clearly() {
    let tmp = TempDir::new("print-bad");
    let out = hollowface(
        tmp.path(),
        &["demo", "-q", "--resolution", "96", "--size", "32", "--angles", "0", "-o", "d"],
    );
    assert!(out.status.success());
    let mut bad =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/prusa-mk4.toml"))
            .unwrap();
    bad = bad.replace("[250.0, 210.0, 220.0]", "[-250.0, 210.0, 220.0]");
    std::fs::write(tmp.join("negative.toml"), bad).unwrap();
    for (args, needle) in [
        (
            vec!["print", "d", "--profile", "no-such-printer", "-o", "x.stl"],
            "unknown profile `no-such-printer`",
        ),
        (vec!["print", "d", "--profile", "negative.toml", "-o", "x.stl"], "build_volume_mm (x)"),
        (vec!["print", "d", "--profile", "prusa-mini", "--height-mm", "500", "-o", "x.stl"], "does not fit"),
        (
            vec![
                "print",
                "d",
                "--profile",
                "prusa-mk4",
                "--height-mm",
                "100",
                "--depth-mm",
                "0.02",
                "-o",
                "x.stl",
            ],
            "below one layer",
        ),
        (vec!["print", "nowhere", "--profile", "prusa-mk4", "-o", "x.stl"], "nowhere"),
    ] {
        let out = hollowface(tmp.path(), &args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: `{stderr}` lacks `{needle}`");
        assert!(!tmp.join("x.stl").exists() && !tmp.join("x.json").exists(), "{args:?} wrote output");
    }
}

#[test]
fn hm_benchmark_maps_beat_the_reference_triangle_counts() {
    // fogleman/hmm with a base on the shared height maps (../shared/data/README.md): at most these triangles.
    let Some(data) = shared_data("hm_benchmark_maps_beat_the_reference_triangle_counts") else { return };
    let bytes = std::fs::read(data.join("relief").join("hm1024.png")).unwrap();
    let image = hollowface::io::image::decode_grey(&bytes).unwrap();
    let relief =
        hollowface::print::height_map_relief(&image.samples, image.width, image.height, 65535.0, 10.0, 0.2)
            .unwrap();
    let (lo, hi) = relief.field.height_range();
    let options = hollowface::solid::SolidOptions::new(0.001 * (hi - lo), 2.0);
    let (_, report) = hollowface::solid::build_solid(&relief.field, &options).unwrap();
    assert!(report.triangle_count <= 30_460, "{} triangles", report.triangle_count);
    assert!(report.max_top_error <= 0.001 * (hi - lo));
}

//! Printing: watertight solids checked by admesh, depth on target, footprint on the bed, bad input.

use super::util::{TempDir, check_admesh, hollowface, shared_data, small_relief};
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

/// The height (extent along y) of a printed relief's raised part: where its top (the triangles facing up)
/// is more than `tolerance` off the plane around the object (the most common height of the top's
/// vertices), the crossings of that level interpolated along the top's edges.
fn raised_height(stl: &Path, tolerance: f64) -> f64 {
    let mesh = hollowface::io::stl::decode_stl(&std::fs::read(stl).unwrap(), "print").unwrap();
    let p = mesh.positions();
    let top: Vec<[hollowface::math::Vec3; 3]> = mesh
        .triangles()
        .iter()
        .map(|t| t.map(|i| p[i as usize]))
        .filter(|[a, b, c]| (b - a).cross(&(c - a)).normalize().z > 1e-3)
        .collect();
    let mut counts = std::collections::HashMap::new();
    top.iter().flatten().for_each(|v| *counts.entry((v.z * 1e5).round() as i64).or_insert(0) += 1);
    let plane = *counts.iter().max_by_key(|(_, n)| **n).unwrap().0 as f64 * 1e-5;
    let off = |v: &hollowface::math::Vec3| (v.z - plane).abs() - tolerance;
    let (mut y0, mut y1) = (f64::MAX, f64::MIN);
    for v in &top {
        for k in 0..3 {
            let (a, b) = (v[k], v[(k + 1) % 3]);
            let (da, db) = (off(&a), off(&b));
            let mut extend = |y: f64| (y0, y1) = (y0.min(y), y1.max(y));
            if da > 0.0 {
                extend(a.y);
            }
            if (da > 0.0) != (db > 0.0) {
                extend(a.y + (b.y - a.y) * da / (da - db));
            }
        }
    }
    y1 - y0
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
    // The raised part (the top off the plane by more than the tolerance) has the asked size, on the
    // written STLs; the outline (the mask, whose rim is within the tolerance of the plane) is a little larger.
    for (stl, json, asked) in
        [("resin/bunny.stl", "resin/bunny.json", 60.0), ("silhouette.stl", "silhouette.json", 90.0)]
    {
        let report: serde_json::Value =
            serde_json::from_slice(&std::fs::read(tmp.join(json)).unwrap()).unwrap();
        let r = &report["print"];
        let tolerance = r["max_error_mm"].as_f64().unwrap();
        let (raised, cell) =
            (raised_height(&tmp.join(stl), tolerance), r["object_mm"][1].as_f64().unwrap() / 159.0);
        assert!((r["visible_mm"].as_f64().unwrap() - asked).abs() < 1e-6, "{stl}: {r}");
        let object = r["object_mm"][1].as_f64().unwrap();
        assert!(
            (asked * 0.95..=asked * 1.05).contains(&object),
            "{stl}: outline {object} mm for {asked} mm asked"
        );
        // The top's error bound holds at the samples; between them a triangle from the plate to the relief may
        // rise above the tolerance up to about a cell out at each end (at 160 cells a cell is 0.38 mm).
        assert!(
            (raised - asked).abs() <= 2.5 * cell,
            "{stl}: the raised part is {raised:.3} mm tall for {asked} mm asked"
        );
    }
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
    small_relief(&tmp);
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

/// The smallest angle of the walls (vertical triangles) and the back (on the bed) of an STL as written.
fn min_wall_and_back_angle(mesh: &hollowface::mesh::Mesh) -> (f64, usize) {
    let p = mesh.positions();
    let (mut angle, mut count) = (90.0f64, 0);
    for t in mesh.triangles() {
        let [a, b, c] = t.map(|i| p[i as usize]);
        let n = (b - a).cross(&(c - a));
        let on_bed = [a, b, c].iter().all(|v| v.z.abs() < 1e-4);
        if on_bed || n.z.abs() < 1e-6 * n.norm() {
            angle = angle.min(hollowface::solid::min_angle_deg(a, b, c));
            count += 1;
        }
    }
    (angle, count)
}

#[test]
fn walls_and_back_of_a_long_boundary_have_no_slivers() {
    // A height map with hills, cliffs and flat stretches all along its boundary, printed thin and thick.
    let tmp = TempDir::new("print-walls");
    let (w, h) = (400, 300);
    let samples: Vec<u16> = (0..w * h)
        .map(|k| {
            let (i, j) = ((k / w) as f64, (k % w) as f64);
            let v = if j < 80.0 { 0.0 } else { 0.5 + 0.5 * (j * 0.11).sin() * (i * 0.07).cos() };
            let cliff = if (i as usize / 37).is_multiple_of(2) { 0.3 } else { 0.0 };
            ((v * 0.7 + cliff) * 65535.0) as u16
        })
        .collect();
    let png = hollowface::io::image::encode_grey16(w, h, &samples).unwrap();
    std::fs::write(tmp.join("hills.png"), png).unwrap();
    for plate in ["0.6", "2", "8"] {
        let args = [
            "print",
            "hills.png",
            "--profile",
            "bambu-a1",
            "--width-mm",
            "200",
            "--depth-mm",
            "6",
            "--max-error-mm",
            "0.01",
            "--plate-mm",
            plate,
            "-o",
            "hills.stl",
            "-q",
        ];
        let out = hollowface(tmp.path(), &args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        check_admesh(&tmp.join("hills.stl"));
        let mesh =
            hollowface::io::stl::decode_stl(&std::fs::read(tmp.join("hills.stl")).unwrap(), "hills").unwrap();
        let (angle, count) = min_wall_and_back_angle(&mesh);
        assert!(angle >= 5.0 && count > 20, "plate {plate} mm: {count} triangles, smallest angle {angle}°");
    }
}

#[test]
fn silhouette_plates_fit_every_printer_at_the_default_size() {
    let tmp = TempDir::new("print-silhouette");
    small_relief(&tmp);
    for profile in hollowface::io::profile::builtin_profiles().unwrap() {
        let Profile::Printer(printer) = profile else { continue };
        let id = printer.id.as_str();
        let out = hollowface(
            tmp.path(),
            &["print", "d", "--profile", id, "--outline", "silhouette", "-o", "s.stl", "-q"],
        );
        assert!(out.status.success(), "{id}: {}", String::from_utf8_lossy(&out.stderr));
        let mesh = hollowface::io::stl::decode_stl(&std::fs::read(tmp.join("s.stl")).unwrap(), "s").unwrap();
        let (lo, hi) = mesh.bounds();
        let [bx, by, bz] = printer.build_volume_mm;
        let size = hi - lo;
        assert!(size.x <= bx + 1e-3 && size.y <= by + 1e-3 && size.z <= bz, "{id}: {size:?} on {bx} × {by}");
        assert!(size.x > 0.9 * bx || size.y > 0.9 * by, "{id}: {size:?} does not fill the bed");
        let (angle, _) = min_wall_and_back_angle(&mesh);
        assert!(angle >= 5.0, "{id}: {angle}°");
    }
}

#[test]
fn the_canvas_depth_cap_holds_at_the_default_size() {
    let tmp = TempDir::new("print-canvas");
    small_relief(&tmp);
    let out = hollowface(tmp.path(), &["print", "d", "--profile", "canvas-oil", "-o", "c.stl"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("capped at 10 mm"), "{stderr}");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.join("c.json")).unwrap()).unwrap();
    let depth = report["print"]["depth_mm"].as_f64().unwrap();
    assert!((9.5..=10.0 + 1e-9).contains(&depth), "depth {depth}");
    assert!(report["print"]["warnings"][0]["message"].as_str().unwrap().contains("capped"));
    // Asked in mm, a depth beyond the cap is an error.
    let out =
        hollowface(tmp.path(), &["print", "d", "--profile", "canvas-oil", "--depth-mm", "12", "-o", "x.stl"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("at most 10 mm"));
}

#[test]
fn textures_stay_registered_on_turned_prints() {
    // A tall relief (it fits the 332 × 190 mm bed only turned) with an albedo that differs everywhere.
    let tmp = TempDir::new("print-texture");
    let (w, h) = (24, 61);
    let grid =
        hollowface::heightfield::Grid { width: w, height: h, cell_size: 1.0, origin_x: 5.0, origin_y: 70.0 };
    let mut field = hollowface::heightfield::HeightField::empty(grid);
    let mut albedo = vec![[0.0; 3]; w * h];
    for i in 0..h {
        for j in 0..w {
            let k = grid.index(i, j);
            field.mask[k] = true;
            field.height[k] = 2.0 + (j as f64 * 0.4).sin() + (i as f64 * 0.2).cos();
            albedo[k] = [j as f32 / (w - 1) as f32, i as f32 / (h - 1) as f32, 0.5];
        }
    }
    field.albedo = Some(albedo);
    let relief = hollowface::relief::Relief {
        lambda: vec![1.0; w * h],
        field,
        mode: hollowface::relief::ReliefMode::Object,
    };
    std::fs::create_dir_all(tmp.join("r")).unwrap();
    let files = hollowface::io::relief_dir::encode_relief(
        &relief,
        "mm",
        serde_json::json!({}),
        serde_json::json!({}),
    )
    .unwrap();
    for (name, bytes) in files {
        std::fs::write(tmp.join("r").join(name), bytes).unwrap();
    }
    let out = hollowface(
        tmp.path(),
        &["print", "r", "--profile", "hp-jet-fusion-580", "--margin-mm", "0", "-o", "t.stl", "-q"],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.join("t.json")).unwrap()).unwrap();
    assert_eq!(report["print"]["rotated"], true);
    let s = report["print"]["scale"].as_f64().unwrap();
    let (mesh, _) = hollowface::io::obj::load_obj(&tmp.join("t.obj")).unwrap();
    let uv = mesh.corner_uv().unwrap();
    let base = mesh.bounds().0.z + 1e-6;
    let mut checked = 0;
    for (c, &v) in mesh.triangles().iter().flatten().enumerate() {
        let p = mesh.positions()[v as usize];
        if p.z <= base + report["print"]["plate_mm"].as_f64().unwrap() {
            continue; // walls and back
        }
        // Turned by 90°: the relief's columns run along y, its rows along x (row 0 at x = 0).
        let (row, col) = (p.x / s, p.y / s);
        let [u, v] = uv[c];
        let (texel_col, texel_row) = (u as f64 * w as f64 - 0.5, (1.0 - v as f64) * h as f64 - 0.5);
        assert!(
            (texel_col - col).abs() < 0.01 && (texel_row - row).abs() < 0.01,
            "vertex at cell ({row}, {col}) textured from texel ({texel_row}, {texel_col})"
        );
        checked += 1;
    }
    assert!(checked > 50, "{checked} corners checked");
}

#[test]
fn depths_that_print_flat_or_cannot_be_reached_are_warned_about() {
    let tmp = TempDir::new("print-depth-warnings");
    small_relief(&tmp);
    for (depth, needle) in [("0.2", "print almost flat"), ("250", "cannot be reached")] {
        let args = [
            "print",
            "d",
            "--profile",
            "prusa-mk4",
            "--height-mm",
            "100",
            "--depth-mm",
            depth,
            "-o",
            "w.stl",
        ];
        let out = hollowface(tmp.path(), &args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{depth}: {stderr}");
        assert!(stderr.contains(needle), "{depth}: `{stderr}` lacks `{needle}`");
        let report: serde_json::Value =
            serde_json::from_slice(&std::fs::read(tmp.join("w.json")).unwrap()).unwrap();
        let warnings = report["print"]["warnings"].as_array().unwrap();
        assert!(
            warnings.iter().any(|w| w["message"].as_str().unwrap().contains(needle)),
            "{depth}: {warnings:?}"
        );
    }
    // Nothing of the relief would remain: an error.
    let args =
        ["print", "d", "--profile", "prusa-mk4", "--height-mm", "100", "--depth-mm", "0.07", "-o", "x.stl"];
    let out = hollowface(tmp.path(), &args);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nothing of it would remain"));
    assert!(!tmp.join("x.stl").exists());
}

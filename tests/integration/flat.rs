//! Flat prints: exactly planar where nothing moves, the raised regions found, watertight inserts registered
//! to their cut lines, true-size posters and sheets, bad input.

use super::util::{TempDir, check_admesh, hollowface};
use hollowface::flat::{FlatOptions, PosterSize, make_flat, polygon_area};
use hollowface::heightfield::{Grid, HeightField, RasterOptions, rasterize};
use hollowface::io::image::png_dpi;
use hollowface::io::profile::find_profile;
use hollowface::profile::{PaperProfile, PrinterProfile, Profile};
use hollowface::relief::{ReliefMode, ReliefOptions, make_relief};
use hollowface::solver::PoissonSolver;

fn a4() -> PaperProfile {
    match find_profile("a4").unwrap() {
        Profile::Paper(p) => p,
        _ => panic!("a4 is a paper profile"),
    }
}

fn printer(id: &str) -> PrinterProfile {
    match find_profile(id).unwrap() {
        Profile::Printer(p) => p,
        _ => panic!("{id} is a printer profile"),
    }
}

/// A face-like dome on a 60 × 40 mm plane (0.1 mm cells) with two disc-shaped weight blobs (the eyes) of
/// radius 6 mm centred at (18, 20) and (42, 20) mm.
fn two_eyes() -> (HeightField, [[f64; 2]; 2], f64) {
    let grid = Grid { width: 600, height: 400, cell_size: 0.1, origin_x: 0.0, origin_y: 40.0 };
    let mut f = HeightField::empty(grid);
    let eyes = [[18.0, 20.0], [42.0, 20.0]];
    let radius = 6.0;
    for i in 0..grid.height {
        for j in 0..grid.width {
            let (x, y) = grid.center(i, j);
            let k = grid.index(i, j);
            f.mask[k] = true;
            let (dx, dy) = ((x - 30.0) / 30.0, (y - 20.0) / 20.0);
            f.height[k] = 8.0 * (1.0 - 0.5 * (dx * dx + dy * dy)) + 0.3 * (x * 0.7).sin();
            if eyes.iter().any(|e| (x - e[0]).powi(2) + (y - e[1]).powi(2) <= radius * radius) {
                f.weight[k] = 1.0;
            }
        }
    }
    (f, eyes, radius)
}

#[test]
fn still_cells_are_exactly_planar_and_the_two_eyes_are_found() {
    let (field, _, radius) = two_eyes();
    let options = ReliefOptions::default().with_mode(ReliefMode::Flat);
    let (relief, _) = make_relief(&field, &options, &mut PoissonSolver::new()).unwrap();
    let mut moved = 0;
    for k in 0..field.grid.cell_count() {
        if field.weight[k] == 0.0 {
            assert_eq!(relief.field.height[k], 0.0, "cell {k} does not move but left the plane");
        } else if relief.field.height[k] != 0.0 {
            moved += 1;
        }
    }
    assert!(moved > 0, "the eyes must leave the plane");
    // At the size of the source (60 mm wide) on A4: the regions' areas are the discs'.
    let mut flat_options = FlatOptions::default();
    flat_options.size = PosterSize::Width(60.0);
    let flat =
        make_flat(&relief, &a4(), &printer("prusa-mk4"), &flat_options, &mut PoissonSolver::new()).unwrap();
    let r = &flat.report;
    assert_eq!(r.regions.len(), 2, "two eyes, two regions");
    let disc = std::f64::consts::PI * radius * radius;
    for region in &r.regions {
        assert!(
            (region.area_mm2 - disc).abs() < 0.02 * disc,
            "region area {} vs disc {disc}",
            region.area_mm2
        );
    }
    let fraction = 2.0 * disc / (60.0 * 40.0);
    assert!(
        (r.non_planar_fraction - fraction).abs() < 0.02 * fraction,
        "{} vs {fraction}",
        r.non_planar_fraction
    );
    // Still exactly planar after sizing and thickness compression.
    for k in 0..field.grid.cell_count() {
        if field.weight[k] == 0.0 {
            assert_eq!(flat.relief.field.height[k], 0.0);
        }
    }
    let target = 0.025 * 40.0;
    assert!((r.depth_mm - target).abs() <= 0.02 * target, "depth {} vs {target}", r.depth_mm);
}

#[test]
fn inserts_are_watertight_and_sit_on_their_cut_lines() {
    let (field, eyes, radius) = two_eyes();
    let options = ReliefOptions::default().with_mode(ReliefMode::Flat);
    let (relief, _) = make_relief(&field, &options, &mut PoissonSolver::new()).unwrap();
    let mut flat_options = FlatOptions::default();
    flat_options.size = PosterSize::Width(60.0);
    let flat =
        make_flat(&relief, &a4(), &printer("prusa-mk4"), &flat_options, &mut PoissonSolver::new()).unwrap();
    let tmp = TempDir::new("flat-inserts");
    // Twelve mm apart, the eyes' flanges (5 mm each) and the clearance (1 mm) leave room for two inserts.
    assert_eq!(flat.inserts.len(), 2);
    for (insert, region) in flat.inserts.iter().zip(&flat.report.regions) {
        assert_eq!(insert.label, region.label);
        assert_eq!(region.insert, region.label);
        assert!(insert.report.checks.is_valid(), "{:?}", insert.report.checks);
        let path = tmp.join(&format!("insert-{}.stl", insert.label));
        std::fs::write(&path, hollowface::io::stl::encode_stl(&insert.solid).unwrap()).unwrap();
        check_admesh(&path);
        // Every vertex of the insert's relief (off the poster's plane) lies inside the cut line, 0.1 mm slack,
        // and the raised part spans the cut line's extent to 0.1 mm: the insert is registered to its hole.
        // The report's cut line is in the STL's frame (y up from the poster's bottom edge).
        let cut = &region.outline_mm;
        assert!(polygon_area(cut) > 0.0, "counter-clockwise with y up");
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &insert.solid.positions {
            // The relief's vertices: off the plane (the flange) and above the back (z = 0).
            if (p.z - insert.plane_z_mm).abs() > 1e-9 && p.z > 1e-9 {
                let q = [p.x, p.y];
                assert!(
                    inside(cut, q) || distance_to_polygon(cut, q) <= 0.1,
                    "insert {} vertex {q:?} is {} mm outside its cut line",
                    insert.label,
                    distance_to_polygon(cut, q)
                );
                lo = [lo[0].min(q[0]), lo[1].min(q[1])];
                hi = [hi[0].max(q[0]), hi[1].max(q[1])];
            }
        }
        let [x0, y0, x1, y1] = bounds(cut);
        assert!(lo[0] >= x0 - 0.1 && lo[1] >= y0 - 0.1 && hi[0] <= x1 + 0.1 && hi[1] <= y1 + 0.1);
        assert_eq!(region.bounds_mm, [x0, y0, x1, y1], "the bounds are the cut line's, in the same frame");
        // Registration: the insert's deepest point lies over the relief's deepest cell of the region.
        let deepest =
            insert.solid.positions.iter().filter(|p| p.z > 1e-9).min_by(|a, b| a.z.total_cmp(&b.z)).unwrap();
        let g = flat.relief.field.grid;
        let (mut best, mut at) = (f64::INFINITY, [0.0; 2]);
        for i in 0..g.height {
            for j in 0..g.width {
                let (x, y) = g.center(i, j);
                let h = flat.relief.field.height[g.index(i, j)];
                if inside(cut, [x, y]) && h < best {
                    (best, at) = (h, [x, y]);
                }
            }
        }
        // Within one cell: the top is error-bounded, so its deepest vertex may be a neighbour of the deepest
        // cell whose depth is within the error of it.
        let d = ((deepest.x - at[0]).powi(2) + (deepest.y - at[1]).powi(2)).sqrt();
        assert!(
            d <= g.cell_size + 1e-9,
            "insert {}: deepest vertex ({}, {}) is {d} mm from the deepest cell {at:?}",
            insert.label,
            deepest.x,
            deepest.y
        );
        assert!((insert.plane_z_mm - deepest.z + best).abs() <= insert.report.max_top_error + 1e-9);
        // The cut line is the disc, at its place on the poster (y up from the bottom, as the source's y).
        let centre = [(x0 + x1) / 2.0, (y0 + y1) / 2.0];
        assert!(eyes.iter().any(|e| (e[0] - centre[0]).abs() < 0.1 && (e[1] - centre[1]).abs() < 0.1));
        assert!(((x1 - x0) / 2.0 - radius).abs() < 0.1);
        // The flange: the solid reaches the flange width beyond the cut line.
        let sx = insert.report.size[0];
        assert!(sx >= 2.0 * (radius + flat_options.flange_mm) - 0.2, "{sx}");
        assert!(polygon_area(cut).abs() > 0.0);
    }
}

/// Two discs of radius 4 mm whose holes are 3 mm apart (centres at 20 and 31 mm) on the two-eye plane.
fn close_eyes() -> HeightField {
    let (mut f, _, _) = two_eyes();
    let g = f.grid;
    for i in 0..g.height {
        for j in 0..g.width {
            let (x, y) = g.center(i, j);
            let k = g.index(i, j);
            let near = [20.0, 31.0].iter().any(|cx| (x - cx).powi(2) + (y - 20.0).powi(2) <= 16.0);
            f.weight[k] = if near { 1.0 } else { 0.0 };
        }
    }
    f
}

#[test]
fn close_regions_share_one_insert_whose_footprint_overlaps_nothing() {
    let options = ReliefOptions::default().with_mode(ReliefMode::Flat);
    let (relief, _) = make_relief(&close_eyes(), &options, &mut PoissonSolver::new()).unwrap();
    let mut flat_options = FlatOptions::default();
    flat_options.size = PosterSize::Width(60.0);
    let flat =
        make_flat(&relief, &a4(), &printer("prusa-mk4"), &flat_options, &mut PoissonSolver::new()).unwrap();
    let report = &flat.report;
    assert_eq!(report.regions.len(), 2, "two holes");
    // 3 mm apart, two 5 mm flanges would overlap by 7 mm: one insert behind both holes.
    assert_eq!(flat.inserts.len(), 1);
    let insert = &flat.inserts[0];
    assert_eq!(insert.label, "A+B");
    assert_eq!(insert.regions, ["A", "B"]);
    assert_eq!(report.insert_labels, ["A+B"]);
    assert!(report.regions.iter().all(|r| r.insert == "A+B"));
    assert!(insert.report.checks.is_valid(), "{:?}", insert.report.checks);
    let tmp = TempDir::new("flat-joined");
    let path = tmp.join("insert-A+B.stl");
    std::fs::write(&path, hollowface::io::stl::encode_stl(&insert.solid).unwrap()).unwrap();
    check_admesh(&path);
    // The written STL's bounding box, read back, against the report's bounds (the same frame): both cut
    // lines inside it with the flange around them (to a cell and a half, where the outline is traced).
    let stl = std::fs::read(&path).unwrap();
    let (lo, hi) = stl_bounds(&stl);
    let union = report
        .regions
        .iter()
        .map(|r| r.bounds_mm)
        .fold([f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY], |a, b| {
            [a[0].min(b[0]), a[1].min(b[1]), a[2].max(b[2]), a[3].max(b[3])]
        });
    let flange = flat_options.flange_mm;
    let cell = flat.relief.field.grid.cell_size;
    for (got, want) in [
        (lo[0], union[0] - flange),
        (lo[1], union[1] - flange),
        (hi[0], union[2] + flange),
        (hi[1], union[3] + flange),
    ] {
        assert!(
            (got - want).abs() <= 1.5 * cell + 0.05,
            "STL box {lo:?}–{hi:?} vs bounds {union:?} ± flange"
        );
    }
    // Each hole's relief lies inside its own cut line, in the STL's frame.
    for p in insert.solid.positions.iter().filter(|p| (p.z - insert.plane_z_mm).abs() > 1e-9 && p.z > 1e-9) {
        let q = [p.x, p.y];
        assert!(
            report
                .regions
                .iter()
                .any(|r| inside(&r.outline_mm, q) || distance_to_polygon(&r.outline_mm, q) <= 0.1),
            "vertex {q:?} outside both cut lines"
        );
    }
    // The paper between the holes is covered by the insert's back (one solid behind both).
    let back = hollowface::flat::back_triangles(&insert.solid.positions, &insert.solid.triangles, 1e-9);
    let mid = [25.5, 20.0];
    assert!(back.iter().any(|t| in_triangle(t, mid)), "the bridge between the holes");
}

/// The bounding box of a binary STL's vertices.
fn stl_bounds(bytes: &[u8]) -> ([f64; 3], [f64; 3]) {
    let n = u32::from_le_bytes(bytes[80..84].try_into().unwrap()) as usize;
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for t in 0..n {
        for v in 0..3 {
            for a in 0..3 {
                let at = 84 + t * 50 + 12 + v * 12 + a * 4;
                let x = f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as f64;
                lo[a] = lo[a].min(x);
                hi[a] = hi[a].max(x);
            }
        }
    }
    (lo, hi)
}

fn in_triangle(t: &[[f64; 2]; 3], p: [f64; 2]) -> bool {
    let side = |a: [f64; 2], b: [f64; 2]| (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
    let (d0, d1, d2) = (side(t[0], t[1]), side(t[1], t[2]), side(t[2], t[0]));
    (d0 >= 0.0 && d1 >= 0.0 && d2 >= 0.0) || (d0 <= 0.0 && d1 <= 0.0 && d2 <= 0.0)
}

fn inside(poly: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut c = false;
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) && p[0] < a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]) {
            c = !c;
        }
    }
    c
}

fn distance_to_polygon(poly: &[[f64; 2]], p: [f64; 2]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let t =
                (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy).max(1e-300)).clamp(0.0, 1.0);
            ((a[0] + t * dx - p[0]).powi(2) + (a[1] + t * dy - p[1]).powi(2)).sqrt()
        })
        .fold(f64::INFINITY, f64::min)
}

fn bounds(poly: &[[f64; 2]]) -> [f64; 4] {
    poly.iter().fold([f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY], |b, p| {
        [b[0].min(p[0]), b[1].min(p[1]), b[2].max(p[0]), b[3].max(p[1])]
    })
}

#[test]
fn the_bunny_is_planar_where_its_weights_are_zero() {
    let animation = hollowface::demo::bunny_animation().unwrap();
    let weights: Vec<f64> = animation.rest().positions().iter().map(hollowface::demo::head_weight).collect();
    let (field, _, _) =
        rasterize(animation.rest(), &weights, &RasterOptions::default().with_resolution(256)).unwrap();
    let options = ReliefOptions::default().with_mode(ReliefMode::Flat);
    let (relief, _) = make_relief(&field, &options, &mut PoissonSolver::new()).unwrap();
    let t = options.weight_threshold;
    let still = (0..field.grid.cell_count()).filter(|&k| field.mask[k] && field.weight[k] <= t).count();
    assert!(still > 1000, "the bunny's body does not move");
    for k in 0..field.grid.cell_count() {
        if field.weight[k] <= t {
            assert_eq!(relief.field.height[k], 0.0);
        }
    }
    let flat =
        make_flat(&relief, &a4(), &printer("prusa-mk4"), &FlatOptions::default(), &mut PoissonSolver::new())
            .unwrap();
    assert_eq!(flat.report.regions.len(), 1, "only the head leaves the plane");
    for k in 0..field.grid.cell_count() {
        if field.weight[k] <= t {
            assert_eq!(flat.relief.field.height[k], 0.0);
        }
    }
}

/// A flat relief folder of the two eyes, written by the library as the relief command would.
fn write_two_eyes(dir: &std::path::Path, still: bool) {
    let (mut field, _, _) = two_eyes();
    if still {
        field.weight.iter_mut().for_each(|w| *w = 0.0);
    }
    let options = ReliefOptions::default().with_mode(ReliefMode::Flat);
    let (relief, _) = make_relief(&field, &options, &mut PoissonSolver::new()).unwrap();
    let files = hollowface::io::relief_dir::encode_relief(
        &relief,
        "mm",
        serde_json::Value::Null,
        serde_json::Value::Null,
    )
    .unwrap();
    std::fs::create_dir_all(dir).unwrap();
    for (name, bytes) in files {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
}

fn svg_page_mm(svg: &str) -> [f64; 2] {
    let doc = roxmltree::Document::parse(svg).expect("the SVG is well-formed XML");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg");
    let get = |a: &str| -> f64 {
        let v = root.attribute(a).unwrap_or_else(|| panic!("no {a}"));
        v.strip_suffix("mm").unwrap_or_else(|| panic!("{a}={v} is not in mm")).parse().unwrap()
    };
    let view: Vec<f64> = root.attribute("viewBox").unwrap().split(' ').map(|v| v.parse().unwrap()).collect();
    assert_eq!(view, vec![0.0, 0.0, get("width"), get("height")], "the viewBox is in mm");
    for id in ["poster", "cut", "labels", "registration"] {
        assert!(doc.descendants().any(|n| n.attribute("id") == Some(id)), "no group `{id}`");
    }
    [get("width"), get("height")]
}

#[test]
fn the_command_writes_a_true_size_poster_sheets_and_inserts() {
    let tmp = TempDir::new("flat-cli");
    write_two_eyes(&tmp.join("eyes"), false);
    let out = hollowface(tmp.path(), &["flat", "eyes", "--paper", "a4", "--height-mm", "250", "-o", "out"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let files = tmp.files();
    for f in [
        "out/poster.png",
        "out/insert-A.stl",
        "out/insert-B.stl",
        "out/report.json",
        "out/insert-A-decal.png",
    ] {
        assert!(files.contains(&f.to_string()), "{f} missing in {files:?}");
    }
    // 250 mm tall, 375 mm wide: larger than A4's printable area, so tiled.
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.join("out/report.json")).unwrap()).unwrap();
    let sheets = report["sheets"].as_array().unwrap();
    assert!(sheets.len() >= 2, "a 375 mm poster is tiled on A4: {}", sheets.len());
    let poster = std::fs::read(tmp.join("out/poster.png")).unwrap();
    let dpi = png_dpi(&poster).unwrap().expect("the poster says its dpi");
    assert!((dpi[0] - 300.0).abs() < 0.01 && (dpi[1] - 300.0).abs() < 0.01, "{dpi:?}");
    let decoded = hollowface::io::image::decode_png_rgb8(&poster).unwrap();
    let printed_h = decoded.height as f64 / 300.0 * 25.4;
    assert!((printed_h - 250.0).abs() <= 0.001 * 250.0, "printed height {printed_h} mm");
    let printed_w = decoded.width as f64 / 300.0 * 25.4;
    assert!((printed_w - 375.0).abs() <= 0.001 * 375.0, "printed width {printed_w} mm");
    for s in sheets {
        let label = s["label"].as_str().unwrap();
        let svg = std::fs::read_to_string(tmp.join(&format!("out/sheet-{label}.svg"))).unwrap();
        let page = svg_page_mm(&svg);
        let portrait = [210.0, 297.0];
        assert!(page == portrait || page == [297.0, 210.0], "{page:?}");
        let png = std::fs::read(tmp.join(&format!("out/sheet-{label}.png"))).unwrap();
        let image = hollowface::io::image::decode_png_rgb8(&png).unwrap();
        assert_eq!([image.width, image.height], page.map(|v| (v / 25.4 * 300.0).round() as usize));
        assert!(png_dpi(&png).unwrap().is_some());
    }
    // The sheets cover the poster with their overlap.
    let union_w = sheets.iter().map(|s| s["poster_rect_mm"][2].as_f64().unwrap()).fold(0.0, f64::max);
    assert!((union_w - 375.0).abs() < 1e-6);
    for f in ["out/insert-A.stl", "out/insert-B.stl"] {
        check_admesh(&tmp.join(f));
    }
}

#[test]
fn a_still_relief_gives_the_poster_only_and_bad_input_is_refused() {
    let tmp = TempDir::new("flat-bad");
    write_two_eyes(&tmp.join("still"), true);
    let out = hollowface(tmp.path(), &["flat", "still", "-o", "poster-only"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no moving region"));
    let files = tmp.files();
    assert!(files.contains(&"poster-only/poster.png".to_string()));
    assert!(files.contains(&"poster-only/sheet-1.svg".to_string()));
    assert!(!files.iter().any(|f| f.contains("insert")), "{files:?}");
    // A region larger than the printer: the eyes of a 600 mm poster do not fit a Prusa MINI.
    write_two_eyes(&tmp.join("eyes"), false);
    let out = hollowface(
        tmp.path(),
        &["flat", "eyes", "--height-mm", "600", "--printer", "prusa-mini", "--paper", "a3", "-o", "huge"],
    );
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("region A") && err.contains("Prusa MINI"), "{err}");
    assert!(!tmp.join("huge").exists(), "no half-written output");
    // An object-mode relief, a printer given as paper.
    let (field, _, _) = two_eyes();
    let (relief, _) = make_relief(&field, &ReliefOptions::default(), &mut PoissonSolver::new()).unwrap();
    let files = hollowface::io::relief_dir::encode_relief(
        &relief,
        "mm",
        serde_json::Value::Null,
        serde_json::Value::Null,
    )
    .unwrap();
    std::fs::create_dir_all(tmp.join("object")).unwrap();
    for (name, bytes) in files {
        std::fs::write(tmp.join("object").join(name), bytes).unwrap();
    }
    let out = hollowface(tmp.path(), &["flat", "object", "-o", "x"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--mode flat"));
    let out = hollowface(tmp.path(), &["flat", "eyes", "--paper", "prusa-mk4", "-o", "x"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("is a printer profile"));
}

//! The papercraft stage and command: a relief made low-poly and unfolded, the simplification's faithfulness,
//! the files (SVG pages in mm, a JSON net that agrees with them), bad input.

use super::common::*;
use crate::util::{TempDir, hollowface};
use hollowface::heightfield::{RasterOptions, rasterize};
use hollowface::papercraft::{PapercraftOptions, TextureMapping, make_papercraft, relief_surface};
use hollowface::relief::{ReliefOptions, make_relief};
use hollowface::solver::PoissonSolver;

/// The bunny's relief (object mode) at 256 cells: a real relief, with its steep rim and hollow head.
fn bunny_relief() -> hollowface::relief::Relief {
    let animation = hollowface::demo::bunny_animation().unwrap();
    let weights: Vec<f64> = animation.rest().positions().iter().map(hollowface::demo::head_weight).collect();
    let (field, _, _) =
        rasterize(animation.rest(), &weights, &RasterOptions::default().with_resolution(256)).unwrap();
    make_relief(&field, &ReliefOptions::default(), &mut PoissonSolver::new()).unwrap().0
}

#[test]
fn a_relief_becomes_a_faithful_low_poly_net_without_overlaps() {
    let relief = bunny_relief();
    let g = relief.field.grid;
    let size = g.width.max(g.height) as f64 * g.cell_size;
    let (p, t) = relief_surface(&relief.field, 1e-3 * size).unwrap();
    let mut options = PapercraftOptions::new([210.0, 297.0], 5.0);
    options.faces = Some(500);
    options.size_mm = Some(150.0);
    let craft = make_papercraft(&p, &t, &TextureMapping::None, &options).unwrap();
    let r = &craft.report;
    assert!(craft.triangles.len() <= 502, "{} faces", craft.triangles.len());
    // Faithful: the low-poly relief stays within 3 % of the diagonal of the surface it came from
    // (measured 2.60 %, 1.97 % before the relief kept the bunny's steep continuous rims: its faces are at
    // least 4.5 mm tall, so that their 2 mm numbers fit).
    let h = r.hausdorff_relative.unwrap();
    assert!(h < 0.03, "Hausdorff {:.3} % of the diagonal", 100.0 * h);
    assert!((r.size_mm.iter().cloned().fold(0.0, f64::max) - 150.0).abs() < 1e-6);
    // Every check of the net, on the mesh that was unfolded.
    let mesh = (craft.positions.clone(), craft.triangles.clone());
    check_geometry(&mesh, &craft.net);
    check_annotations(&mesh, &craft.net, &r.net);
    assert_eq!(geo_overlaps(&craft.net), 0);
    assert_eq!(r.net.overlaps, 0);
    for page in 0..craft.net.pages {
        check_svg(
            &craft.net,
            page,
            &hollowface::io::net_svg::page_svg(&craft.net, page, None, "test", false),
        );
    }
}

#[test]
fn the_relief_surface_has_a_smooth_outline_on_the_plane() {
    let relief = bunny_relief();
    let g = relief.field.grid;
    let (p, t) = relief_surface(&relief.field, 1e-3 * g.width as f64 * g.cell_size).unwrap();
    // An open surface: its boundary edges lie on the background plane (z = 0), and there are far fewer of
    // them than the raster outline's cell edges.
    let mut count = std::collections::HashMap::new();
    for tri in &t {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    let boundary: Vec<_> = count.iter().filter(|(_, n)| **n == 1).map(|(e, _)| *e).collect();
    assert!(!boundary.is_empty() && count.values().all(|&n| n <= 2));
    for (a, b) in &boundary {
        assert_eq!(p[*a as usize][2], 0.0);
        assert_eq!(p[*b as usize][2], 0.0);
    }
    let raster_edges: usize = (0..g.height)
        .flat_map(|i| (0..g.width).map(move |j| (i, j)))
        .filter(|&(i, j)| relief.field.mask[g.index(i, j)])
        .map(|(i, j)| {
            let inside = |di: i64, dj: i64| {
                let (a, b) = (i as i64 + di, j as i64 + dj);
                a >= 0
                    && b >= 0
                    && (a as usize) < g.height
                    && (b as usize) < g.width
                    && relief.field.mask[g.index(a as usize, b as usize)]
            };
            [(0, 1), (0, -1), (1, 0), (-1, 0)].iter().filter(|(di, dj)| !inside(*di, *dj)).count()
        })
        .sum();
    assert!(
        boundary.len() * 3 < raster_edges,
        "{} boundary edges vs {raster_edges} raster edges",
        boundary.len()
    );
}

#[test]
fn the_command_writes_pages_in_mm_and_a_net_that_agrees() {
    let tmp = TempDir::new("papercraft-cli");
    let cube = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
                f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
    std::fs::write(tmp.join("cube.obj"), cube).unwrap();
    let out = hollowface(
        tmp.path(),
        &["papercraft", "cube.obj", "--paper", "letter", "--size-mm", "60", "-o", "nets"],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let net: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.join("nets/net.json")).unwrap()).unwrap();
    let pages = net["net"]["pages"].as_u64().unwrap() as usize;
    assert!(pages >= 1);
    assert_eq!(net["mesh"]["triangles"].as_array().unwrap().len(), 12);
    let faces: usize =
        net["net"]["pieces"].as_array().unwrap().iter().map(|p| p["faces"].as_array().unwrap().len()).sum();
    assert_eq!(faces, 12, "every face once");
    for page in 1..=pages {
        let svg = std::fs::read_to_string(tmp.join(&format!("nets/page-{page:02}.svg"))).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let root = doc.root_element();
        assert_eq!(root.attribute("width"), Some("215.9mm"));
        assert_eq!(root.attribute("height"), Some("279.4mm"));
    }
    assert!(!tmp.join(&format!("nets/page-{:02}.svg", pages + 1)).exists());
    // Edges are 60 mm: the JSON's 2-D edges have their 3-D lengths.
    let piece = &net["net"]["pieces"][0]["faces"][0]["corners"];
    let c: Vec<[f64; 2]> =
        (0..3).map(|k| [piece[k][0].as_f64().unwrap(), piece[k][1].as_f64().unwrap()]).collect();
    let d = ((c[0][0] - c[1][0]).powi(2) + (c[0][1] - c[1][1]).powi(2)).sqrt();
    assert!((d - 60.0).abs() < 1e-6 || (d - 60.0 * 2f64.sqrt()).abs() < 1e-6, "{d}");
    // Every page names the model and its number, and carries the 50 mm scale bar.
    let svg = std::fs::read_to_string(tmp.join("nets/page-01.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let texts: Vec<&str> = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text())
        .map(str::trim)
        .collect();
    assert!(texts.contains(&format!("cube · page 1 of {pages}").as_str()), "{texts:?}");
    let bar: f64 = doc
        .descendants()
        .find(|n| n.attribute("id") == Some("scale-bar"))
        .unwrap()
        .children()
        .filter_map(|n| n.attribute("width"))
        .map(|w| w.parse::<f64>().unwrap())
        .sum();
    assert_eq!(bar, 50.0);
    assert!(tmp.join("nets/overview.svg").is_file());
    check_pdf(&tmp.join("nets/nets.pdf"), pages, [215.9, 279.4]);
    // A re-run with fewer pages leaves exactly its own pages.
    let out = hollowface(
        tmp.path(),
        &["papercraft", "cube.obj", "--paper", "letter", "--size-mm", "150", "-o", "nets"],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(tmp.join("nets/page-02.svg").is_file(), "the cube at 150 mm needs more than one letter page");
    let out = hollowface(
        tmp.path(),
        &["papercraft", "cube.obj", "--paper", "letter", "--size-mm", "20", "-o", "nets"],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let files = tmp.files();
    let pages: Vec<&String> = files.iter().filter(|f| f.starts_with("nets/page-")).collect();
    assert_eq!(pages, ["nets/page-01.dxf", "nets/page-01.svg"], "{files:?}");
}

#[test]
fn bad_meshes_and_sizes_are_clear_errors() {
    let tmp = TempDir::new("papercraft-bad");
    // Three faces on one edge.
    std::fs::write(
        tmp.join("fin.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n",
    )
    .unwrap();
    let out = hollowface(tmp.path(), &["papercraft", "fin.obj", "-o", "x"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("fin.obj") && err.contains("non-manifold"), "{err}");
    // A face larger than the page: the message says the largest size that fits.
    std::fs::write(tmp.join("tri.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let out = hollowface(tmp.path(), &["papercraft", "tri.obj", "--size-mm", "2000", "-o", "x"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("the largest model that fits"), "{err}");
    // A degenerate face is repaired (dropped) and reported.
    std::fs::write(tmp.join("sliver.obj"), "v 0 0 0\nv 10 0 0\nv 0 10 0\nv 5 0 0\nf 1 2 3\nf 1 4 2\n")
        .unwrap();
    let out = hollowface(tmp.path(), &["papercraft", "sliver.obj", "--json", "-o", "ok"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["papercraft"]["removed_degenerate_faces"], 1);
    assert!(!tmp.join("x").exists(), "no half-written output");
}

#[test]
fn an_error_bound_simplifies_as_far_as_it_allows() {
    let relief = bunny_relief();
    let g = relief.field.grid;
    let (p, t) = relief_surface(&relief.field, 1e-3 * g.width as f64 * g.cell_size).unwrap();
    let faces = |error_mm: f64| {
        let mut options = PapercraftOptions::new([297.0, 420.0], 5.0);
        options.max_error_mm = Some(error_mm);
        options.size_mm = Some(150.0);
        let craft = make_papercraft(&p, &t, &TextureMapping::None, &options).unwrap();
        let r = craft.report.simplify.expect("simplified");
        assert!(r.max_collapse_error * craft.report.scale <= error_mm * (1.0 + 1e-9), "{r:?}");
        assert_eq!(craft.report.net.overlaps, 0);
        craft.triangles.len()
    };
    let (fine, coarse) = (faces(0.2), faces(2.0));
    println!("{} faces in, {fine} at 0.2 mm, {coarse} at 2 mm", t.len());
    assert!(coarse < fine && fine < t.len(), "{coarse} {fine} {}", t.len());
}

/// The PDF holds the overview and one page per SVG page (`pages`), each at the paper's size: counted in the
/// file, and read back page by page by poppler's `pdfinfo` when it is installed (`.ci/run` installs it).
fn check_pdf(pdf: &std::path::Path, pages: usize, size_mm: [f64; 2]) {
    let bytes = std::fs::read(pdf).unwrap();
    assert!(bytes.starts_with(b"%PDF-") && bytes.trim_ascii_end().ends_with(b"%%EOF"));
    let count = |needle: &[u8]| bytes.windows(needle.len()).filter(|w| *w == needle).count();
    assert_eq!(count(b"/Type /Page") - count(b"/Type /Pages"), pages + 1, "the overview and the pages");
    let last = (pages + 1).to_string();
    let Ok(out) = std::process::Command::new("pdfinfo").args(["-f", "1", "-l", &last]).arg(pdf).output()
    else {
        eprintln!(
            "skipping the pdfinfo check of {}: pdfinfo is not installed (apt-get install poppler-utils)",
            pdf.display()
        );
        return;
    };
    let info = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "pdfinfo: {}", String::from_utf8_lossy(&out.stderr));
    let field = |name: &str| {
        info.lines().find_map(|l| l.strip_prefix(name)).map(str::trim).unwrap_or_default().to_string()
    };
    assert_eq!(field("Pages:"), last);
    // `Page    1 size: 612 x 792 pts (letter)`, one line per page.
    let sizes: Vec<Vec<f64>> = info
        .lines()
        .filter(|l| l.starts_with("Page ") && l.contains(" size:"))
        .map(|l| {
            l.split(" size:").nth(1).unwrap().split_whitespace().filter_map(|w| w.parse().ok()).collect()
        })
        .collect();
    assert_eq!(sizes.len(), pages + 1, "{info}");
    for pt in &sizes {
        assert_eq!(pt.len(), 2, "{info}");
        for (got, mm) in pt.iter().zip(size_mm) {
            assert!((got - mm * 72.0 / 25.4).abs() < 0.01, "{info}");
        }
    }
}

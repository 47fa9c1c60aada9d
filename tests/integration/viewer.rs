//! The preview at any resolution and the browser viewer: the decimated preview against the full grid's, the
//! viewer page's size and contents, the page in a real headless browser (Debian's `chromium`) against the
//! software renderer, and the viewing guide in the reports.

use super::util::{TempDir, hollowface};
use hollowface::heightfield::{RasterOptions, rasterize};
use hollowface::io::image::{RgbImage, decode_picture};
use hollowface::io::viewer_html::encode_viewer;
use hollowface::preview::viewer::{ViewerOptions, viewer_scene};
use hollowface::preview::{PreviewOptions, occlusion_onset, preview_relief};
use hollowface::relief::{Relief, ReliefOptions, make_relief};
use hollowface::render::{RenderMesh, RenderOptions, render};
use hollowface::solver::PoissonSolver;
use hollowface::weights::{WeightsOptions, solve_weights};
use std::path::Path;
use std::process::Command;

/// The demo's relief (the built-in bunny, its head turn) at a resolution, and its animation.
fn bunny_relief(resolution: usize) -> (Relief, hollowface::mesh::Animation) {
    let animation = hollowface::demo::bunny_animation().unwrap();
    let w = solve_weights(&animation, &WeightsOptions::default()).unwrap().values;
    let options = RasterOptions::default().with_resolution(resolution);
    let (field, _, _) = rasterize(animation.rest(), &w, &options).unwrap();
    let (relief, _) = make_relief(&field, &ReliefOptions::default(), &mut PoissonSolver::new()).unwrap();
    (relief, animation)
}

/// A textured relief: the test quad with its texture and weights.
fn textured_relief(resolution: usize) -> Relief {
    let (mesh, _) = hollowface::io::obj::load_obj(Path::new(&super::obj_path("quad_textured.obj"))).unwrap();
    let text = std::fs::read_to_string(super::obj_path("quad_weights.txt")).unwrap();
    let w = hollowface::io::weights::decode_weights(&text, "quad_weights.txt").unwrap();
    let options = RasterOptions::default().with_resolution(resolution);
    let (field, _, _) = rasterize(&mesh, &w, &options).unwrap();
    make_relief(&field, &ReliefOptions::default(), &mut PoissonSolver::new()).unwrap().0
}

/// Per-pixel differences between two pictures of the same size: the mean over the channels, the share of
/// pixels with a channel more than `levels` apart, and the largest difference.
fn differences(a: &RgbImage, b: &RgbImage, levels: u8) -> (f64, f64, u8) {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let (mut sum, mut over, mut max) = (0u64, 0usize, 0u8);
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        let d = (0..3).map(|c| p[c].abs_diff(q[c])).max().unwrap();
        sum += (0..3).map(|c| p[c].abs_diff(q[c]) as u64).sum::<u64>();
        over += usize::from(d > levels);
        max = max.max(d);
    }
    (sum as f64 / (3 * a.pixels.len()) as f64, over as f64 / a.pixels.len() as f64, max)
}

#[test]
fn the_decimated_preview_matches_the_full_grid() {
    let (bunny, _) = bunny_relief(640);
    let textured = textured_relief(320);
    for (name, relief, size) in
        [("bunny", &bunny, 256), ("bunny", &bunny, 160), ("textured quad", &textured, 200)]
    {
        let options =
            PreviewOptions::default().with_angles(vec![-30.0, -10.0, 0.0, 15.0, 30.0]).with_size(size);
        let full = preview_relief(relief, None, &options.clone().with_decimation(None)).unwrap();
        let fast = preview_relief(relief, None, &options).unwrap();
        let d = fast.report.decimation.expect("a grid this fine is decimated");
        let cells = d.grid_triangle_count;
        assert_eq!(full.report.triangle_count, cells);
        assert!(
            fast.report.triangle_count * 4 < cells,
            "{name}: {} triangles of {cells}",
            fast.report.triangle_count
        );
        assert!(d.max_error <= d.asked_error);
        for (a, b) in full.frames.iter().zip(&fast.frames) {
            let (mean, share, max) = differences(&a.image, &b.image, 3);
            eprintln!(
                "{name} at {size} px, {}°: mean {mean:.3}, share over 3 levels {share:.5}, max {max}",
                a.angle_degrees
            );
            // The decimation moves silhouettes and creases by a fraction of a pixel: a few pixels along
            // them differ, the rest within a grey level.
            assert!(mean < 0.25, "{name}, {}°: mean difference {mean} levels", a.angle_degrees);
            assert!(
                share < 0.01,
                "{name}, {}°: {share} of the pixels differ by more than 3",
                a.angle_degrees
            );
        }
    }
}

/// The viewer page of a relief, as the preview command writes it.
fn viewer_page(relief: &Relief, animation: Option<&hollowface::mesh::Animation>) -> (Vec<u8>, usize) {
    let occlusion = occlusion_onset(&relief.field);
    let scene = viewer_scene(relief, animation, Some(&occlusion), &ViewerOptions::default()).unwrap();
    (encode_viewer(&scene, "test").unwrap(), scene.report.triangle_count)
}

#[test]
fn the_viewer_page_is_self_contained_and_small() {
    let (relief, animation) = bunny_relief(1024);
    let (page, triangles) = viewer_page(&relief, Some(&animation));
    let text = String::from_utf8(page.clone()).unwrap();
    // Nothing is fetched: no URL but data URIs, no external script.
    for needle in ["http://", "https://", "<script src", "<link", "@import", "fetch("] {
        assert!(!text.contains(needle), "the page contains {needle}");
    }
    assert!(text.contains("Close one eye"));
    // The rest pose and the three head turns, side by side.
    assert_eq!(text.matches("<figure>").count(), 4);
    assert!(triangles <= 300_000 && triangles > 1000, "{triangles} triangles");
    // The mesh is binary (6 bytes a vertex, 12 a triangle, base64): at 1024², with textures of 1024², the
    // page is well under a quarter of the 20 MB allowed at 4096² (whose textures are 2048², four times as
    // many texels, and whose triangles are capped at the same 300,000).
    assert!(page.len() < 5_000_000, "{} bytes", page.len());
    let scene_json = text.split("<script id=\"scene\" type=\"application/json\">").nth(1).unwrap();
    let scene: serde_json::Value =
        serde_json::from_str(scene_json.split("</script>").next().unwrap()).unwrap();
    let guide = &scene["guide"];
    assert!(guide["nearest_m"].as_f64().unwrap() < guide["farthest_m"].as_f64().unwrap());
    assert_eq!(scene["report"]["triangle_count"].as_u64().unwrap() as usize, triangles);
}

/// `chromium` on the PATH, or `None` with a printed reason.
fn chromium(test: &str) -> Option<&'static str> {
    for name in ["chromium", "chromium-browser", "google-chrome"] {
        if Command::new(name).arg("--version").output().is_ok_and(|o| o.status.success()) {
            return Some(name);
        }
    }
    eprintln!("skipping {test}: no chromium on the PATH (Debian: apt-get install chromium)");
    None
}

/// Runs headless chromium on a page with a fragment: `--dump-dom` (returns the DOM) or a screenshot of
/// `size²` pixels (returns the picture), and its stderr.
fn run_chromium(
    browser: &str,
    dir: &Path,
    page: &Path,
    fragment: &str,
    size: usize,
    shot: bool,
) -> (String, String) {
    let url = format!("file://{}#{fragment}", page.display());
    let shot_path = dir.join("shot.png");
    let _ = std::fs::remove_file(&shot_path);
    let mut command = Command::new(browser);
    command.args([
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--enable-unsafe-swiftshader",
        "--use-angle=swiftshader",
        "--enable-logging=stderr",
        "--v=0",
        "--hide-scrollbars",
        "--force-device-scale-factor=1",
        "--virtual-time-budget=10000",
        &format!("--user-data-dir={}", dir.join("profile").display()),
        &format!("--window-size={size},{size}"),
    ]);
    if shot {
        command.arg(format!("--screenshot={}", shot_path.display()));
    } else {
        command.arg("--dump-dom");
    }
    let out = command.arg(url).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "chromium failed: {stderr}");
    (String::from_utf8_lossy(&out.stdout).into_owned(), stderr)
}

#[test]
fn the_viewer_in_headless_chromium_matches_the_software_renderer() {
    let Some(browser) = chromium("the_viewer_in_headless_chromium_matches_the_software_renderer") else {
        return;
    };
    let (relief, animation) = bunny_relief(384);
    let occlusion = occlusion_onset(&relief.field);
    let scene = viewer_scene(&relief, Some(&animation), Some(&occlusion), &ViewerOptions::default()).unwrap();
    let tmp = TempDir::new("viewer-chromium");
    let page = tmp.join("viewer.html");
    std::fs::write(&page, encode_viewer(&scene, "test").unwrap()).unwrap();
    // It loads: the status element says "ready", and nothing went wrong.
    let (dom, stderr) = run_chromium(browser, tmp.path(), &page, "", 800, false);
    assert!(dom.contains("<div id=\"status\" class=\"ready\">ready</div>"), "not ready: {dom:.2000}");
    for line in stderr.lines().filter(|l| l.contains("CONSOLE")) {
        assert!(!line.contains("Uncaught") && !line.contains("rror"), "console: {line}");
    }
    // Two walking positions against the software renderer at the same camera, on the full grid.
    let size = 400;
    let distance = scene.guide.recommended_m;
    let full = RenderMesh::from_height_field(&relief.field);
    for (yaw, pitch) in [(-12.0, 0.0), (8.0, 5.0)] {
        let fragment = format!("yaw={yaw}&pitch={pitch}&dist={distance}&ui=0");
        let (_, stderr) = run_chromium(browser, tmp.path(), &page, &fragment, size, true);
        let bytes = std::fs::read(tmp.join("shot.png")).unwrap_or_else(|_| panic!("no screenshot: {stderr}"));
        let shot = decode_picture(&bytes).unwrap();
        let camera = scene.camera(yaw, pitch, distance);
        let expected = render(&full, &camera, &RenderOptions::default().with_size(size, size)).image;
        let name = format!("viewer_yaw{yaw}_pitch{pitch}");
        if std::env::var_os("HOLLOWFACE_KEEP_SHOTS").is_some() {
            let keep = Path::new(env!("CARGO_MANIFEST_DIR")).join("target").join("viewer-shots");
            std::fs::create_dir_all(&keep).unwrap();
            std::fs::write(keep.join(format!("{name}_chromium.png")), &bytes).unwrap();
            let software = hollowface::io::image::encode_rgb8(&expected).unwrap();
            std::fs::write(keep.join(format!("{name}_software.png")), software).unwrap();
        }
        let (mean, share, max) = differences(&shot, &expected, 12);
        eprintln!("{name}: mean {mean:.2}, share over 12 levels {share:.4}, max {max}");
        assert!(mean < 2.0, "{name}: mean difference {mean} levels");
        // Along the steep rims the relief keeps (issue 21's jump rule) the decimation moves silhouettes by
        // under a pixel: 1.005 % of the pixels were over 12 levels apart in one run.
        assert!(share < 0.015, "{name}: {share} of the pixels differ by more than 12 levels");
    }
}

#[test]
fn the_preview_command_writes_the_viewer_and_the_guide() {
    let tmp = TempDir::new("preview-html");
    let out = hollowface(
        tmp.path(),
        &[
            "relief",
            "--mesh",
            &super::obj_path("quad_textured.obj"),
            "--weights",
            &super::obj_path("quad_weights.txt"),
            "--resolution",
            "96",
            "-q",
            "-o",
            "r",
        ],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = hollowface(
        tmp.path(),
        &[
            "preview",
            "r",
            "--angles",
            "-20:20:20",
            "--size",
            "64",
            "--html",
            "--height-mm",
            "150",
            "-o",
            "p",
            "-q",
        ],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let page = std::fs::read_to_string(tmp.join("p").join("viewer.html")).unwrap();
    assert!(page.contains("Close one eye") && page.contains("Hill, H. and Bruce, V. (1993)"));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.join("p").join("preview.json")).unwrap()).unwrap();
    let guide = &report["preview"]["guide"];
    assert_eq!(guide["input"]["height_mm"].as_f64().unwrap().round(), 150.0);
    let (near, far) = (guide["nearest_m"].as_f64().unwrap(), guide["farthest_m"].as_f64().unwrap());
    assert!(0.0 < near && near <= far, "{near} to {far} m");
    assert_eq!(report["viewer"]["bytes"].as_u64().unwrap() as usize, page.len());
    // A mesh has no viewer: a clear error, nothing written.
    let out = hollowface(tmp.path(), &["preview", &super::obj_path("tetra.obj"), "--html", "-o", "m", "-q"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--html needs a relief folder"));
    assert!(!tmp.join("m").exists());
}

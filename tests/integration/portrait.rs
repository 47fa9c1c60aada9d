//! Portraits: the Mona Lisa with its landmarks (reprojection, the painting's colours on the colour solid, the
//! smile's λ at the mouth corners, the canvas depth), and bad input. The fit's synthetic recovery tests
//! (camera and shape from projected landmarks) sit beside the fit in `src/face/fit2d.rs`.
//! Needs `../shared/data/sfm` (non-commercial, never copied here) and `../shared/data/portrait`.

use super::util::{TempDir, hollowface, shared_data};
use hollowface::face::align::{parse_landmark_map, parse_model_contours};
use hollowface::face::fit2d::LandmarkFitOptions;
use hollowface::heightfield::{RasterOptions, rasterize};
use hollowface::io::face_space::load_face_space;
use hollowface::io::image::decode_picture;
use hollowface::io::landmarks::decode_landmarks;
use hollowface::mesh::Texture;
use hollowface::portrait::{PortraitPoses, fit_portrait, portrait_scene};
use hollowface::relief::{ReliefOptions, make_relief};
use hollowface::solver::PoissonSolver;
use hollowface::weights::{WeightsOptions, solve_weights};
use std::path::PathBuf;

fn data() -> Option<PathBuf> {
    let dir = shared_data("portrait tests")?;
    if dir.join("sfm/sfm_shape_3448.bin").is_file() && dir.join("portrait/monalisa.jpg").is_file() {
        Some(dir)
    } else {
        eprintln!("skipping the portrait tests: ../shared/data/sfm or ../shared/data/portrait is absent");
        None
    }
}

#[test]
fn the_mona_lisa_smiles_in_her_own_colours() {
    let Some(d) = data() else { return };
    let picture = decode_picture(&std::fs::read(d.join("portrait/monalisa.jpg")).unwrap()).unwrap();
    let points =
        decode_landmarks(&std::fs::read_to_string(d.join("portrait/monalisa.pts")).unwrap(), "pts").unwrap();
    let space = load_face_space(
        &d.join("sfm/sfm_shape_3448.bin"),
        Some(&d.join("sfm/expression_blendshapes_3448.bin")),
    )
    .unwrap();
    let map = parse_landmark_map(&std::fs::read_to_string(d.join("sfm/ibug_to_sfm.txt")).unwrap()).unwrap();
    let contours =
        parse_model_contours(&std::fs::read_to_string(d.join("sfm/sfm_model_contours.json")).unwrap())
            .unwrap();
    let poses = PortraitPoses {
        expressions: vec![("happiness".into(), 1.0), ("sadness".into(), 1.0)],
        eye_angle_deg: None,
    };
    let (w, h) = (picture.width, picture.height);
    let pf = fit_portrait(
        &space,
        &map,
        Some((&contours.0, &contours.1)),
        &points,
        h,
        &poses,
        &LandmarkFitOptions::default(),
    )
    .unwrap();
    // The fit: mean reprojection error at most 3 % of the inter-ocular distance.
    let relative = pf.fit.reprojection_mean_px / pf.inter_ocular_px;
    println!(
        "reprojection {:.2} px = {:.2} % of {:.1} px",
        pf.fit.reprojection_mean_px,
        100.0 * relative,
        pf.inter_ocular_px
    );
    assert!(relative <= 0.03, "{relative}");
    // The scene and its relief.
    let texture = Texture::new(w, h, picture.pixels.clone()).unwrap();
    let scene = portrait_scene(&texture, &pf.face, &space.triangles, pf.poses.clone()).unwrap();
    let weights = solve_weights(&scene.animation, &WeightsOptions::default()).unwrap();
    let (field, _, _) =
        rasterize(scene.animation.rest(), &weights.values, &RasterOptions::default().with_resolution(400))
            .unwrap();
    let (relief, _) = make_relief(&field, &ReliefOptions::default(), &mut PoissonSolver::new()).unwrap();
    let g = field.grid;
    let cell = |p: [f64; 2]| {
        // Picture pixels (y down) to the grid: the scene has y up from the bottom edge.
        let (r, c) = g.to_cell(p[0], h as f64 - p[1]);
        g.index(r.round() as usize, c.round() as usize)
    };
    // The colours are the painting's at the eye and mouth corners (iBUG 37, 40, 43, 46, 49, 55): the cell
    // there shows the picture's colour at the cell's centre (the face is textured by projection).
    let albedo = relief.field.albedo.as_ref().expect("the relief has the picture's colours");
    for ib in [37, 40, 43, 46, 49, 55] {
        let k = cell(points[ib - 1]);
        let (x, y) = g.center(k / g.width, k % g.width);
        let (u, v) = ((x / w as f64) as f32, (y / h as f64) as f32);
        let painting = texture.sample(u, v);
        let px = picture.pixels[(h as f64 - y).floor() as usize * w + x.floor() as usize];
        for ch in 0..3 {
            assert!(
                (albedo[k][ch] - painting[ch]).abs() < 0.02,
                "landmark {ib}: {:?} vs the painting's {painting:?}",
                albedo[k]
            );
            assert!(
                (albedo[k][ch] - px[ch] as f32 / 255.0).abs() < 0.15,
                "landmark {ib}: {:?} vs the pixel {px:?}",
                albedo[k]
            );
        }
    }
    // The smile moves the mouth corners: λ < 0 there.
    for ib in [49, 55] {
        let k = cell(points[ib - 1]);
        assert!(relief.lambda[k] < 0.0, "landmark {ib}: λ = {}", relief.lambda[k]);
    }
    // The painting around the face stays as it is: λ = 1 and no motion in a corner of the picture.
    let corner = cell([10.0, h as f64 - 10.0]);
    assert_eq!(relief.lambda[corner], 1.0);
}

#[test]
fn the_command_reaches_the_canvas_depth_and_writes_everything() {
    let Some(d) = data() else { return };
    let tmp = TempDir::new("portrait");
    let s = |p: &str| d.join(p).display().to_string();
    let out = hollowface(
        tmp.path(),
        &[
            "portrait",
            &s("portrait/monalisa.jpg"),
            "--landmarks",
            &s("portrait/monalisa.pts"),
            "--face-space",
            &s("sfm/sfm_shape_3448.bin"),
            "--blendshapes",
            &s("sfm/expression_blendshapes_3448.bin"),
            "--landmark-map",
            &s("sfm/ibug_to_sfm.txt"),
            "--contours",
            &s("sfm/sfm_model_contours.json"),
            "--smile",
            "--eyes",
            "--resolution",
            "256",
            "-o",
            "ml",
        ],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.join("ml/report.json")).unwrap()).unwrap();
    let depth = report["canvas"]["print"]["depth_mm"].as_f64().unwrap();
    let target = report["canvas"]["target_depth_mm"].as_f64().unwrap();
    assert!((depth - target).abs() <= 0.02 * target, "depth {depth} vs {target}");
    assert!(report["fit"]["reprojection_mean_relative"].as_f64().unwrap() <= 0.03);
    // The picture's own expression, fitted with the identity, is named in the report and the summary
    // (the Mona Lisa: anger 1.04; the smile and the sadness are added on top of it).
    let shown = &report["fit"]["rest_expression"][0];
    let weight = shown["weight"].as_f64().unwrap();
    assert!(shown["name"] == "anger" && (0.9..1.2).contains(&weight), "{}", report["fit"]);
    let shows = format!("anger {weight:.2}");
    assert_eq!(report["fit"]["shows"], shows.as_str(), "{}", report["fit"]);
    let summary = String::from_utf8_lossy(&out.stderr);
    assert!(summary.contains(&format!("the picture shows {shows}")), "{summary}");
    // The eyes are the flat print's two raised regions. A few millimetres apart, their flanges would
    // overlap behind the poster (by 75.7 mm² at 1024², with an insert each): they share one insert.
    assert_eq!(report["flat"]["regions"].as_array().unwrap().len(), 2, "{}", report["flat"]);
    assert_eq!(report["flat"]["insert_labels"], serde_json::json!(["A+B"]), "{}", report["flat"]);
    // The report's bounds are in the STL's frame: both holes lie inside the insert's footprint.
    let stl = hollowface::io::stl::decode_stl(
        &std::fs::read(tmp.join("ml/flat/insert-A+B.stl")).unwrap(),
        "insert",
    )
    .unwrap();
    let (lo, hi) =
        stl.positions().iter().fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), p| {
            ([lo[0].min(p.x), lo[1].min(p.y)], [hi[0].max(p.x), hi[1].max(p.y)])
        });
    for region in report["flat"]["regions"].as_array().unwrap() {
        let b: Vec<f64> =
            region["bounds_mm"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        assert!(b[0] > lo[0] && b[1] > lo[1] && b[2] < hi[0] && b[3] < hi[1], "{b:?} outside {lo:?}–{hi:?}");
        assert_eq!(region["insert"], "A+B");
    }
    // The memory estimate made before the raster is within 25 % of the run's measured peak.
    let memory = &report["memory"];
    if let (Some(estimate), Some(peak)) = (memory["estimate_bytes"].as_f64(), memory["peak_bytes"].as_f64()) {
        let ratio = estimate / peak;
        assert!((0.75..=1.25).contains(&ratio), "estimate {estimate} vs peak {peak}: {ratio:.3}");
    }
    let files = tmp.files();
    for f in [
        "ml/portrait_canvas.stl",
        "ml/portrait_canvas.obj",
        "ml/portrait_canvas.png",
        "ml/relief/relief.json",
        "ml/flat/poster.png",
        "ml/flat/insert-A+B.stl",
        "ml/preview/contact_sheet.png",
    ] {
        assert!(files.contains(&f.to_string()), "{f} missing");
    }
    super::util::check_admesh(&tmp.join("ml/portrait_canvas.stl"));
    super::util::check_admesh(&tmp.join("ml/flat/insert-A+B.stl"));
}

#[test]
fn bad_portrait_input_is_refused_clearly() {
    let Some(d) = data() else { return };
    let tmp = TempDir::new("portrait-bad");
    let pts = std::fs::read_to_string(d.join("portrait/monalisa.pts")).unwrap();
    // 67 points, a point outside the picture, a picture that cannot be decoded.
    let mut lines: Vec<&str> = pts.lines().collect();
    lines.remove(3);
    std::fs::write(tmp.join("short.pts"), lines.join("\n").replace("n_points: 68", "n_points: 67")).unwrap();
    std::fs::write(tmp.join("outside.pts"), pts.replacen("186.850 178.792", "986.850 178.792", 1)).unwrap();
    std::fs::write(tmp.join("broken.jpg"), b"not a picture").unwrap();
    let s = |p: &str| d.join(p).display().to_string();
    let run = |image: &str, landmarks: &str| {
        hollowface(
            tmp.path(),
            &[
                "portrait",
                image,
                "--landmarks",
                landmarks,
                "--face-space",
                &s("sfm/sfm_shape_3448.bin"),
                "--landmark-map",
                &s("sfm/ibug_to_sfm.txt"),
                "--eyes",
                "-o",
                "out",
            ],
        )
    };
    let image = s("portrait/monalisa.jpg");
    for (img, lm, needle) in [
        (image.as_str(), "short.pts", "67 points"),
        (image.as_str(), "outside.pts", "outside the 518 × 799 picture"),
        ("broken.jpg", &s("portrait/monalisa.pts"), "broken.jpg"),
    ] {
        let out = run(img, lm);
        assert_eq!(out.status.code(), Some(1), "{needle}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "`{err}` lacks `{needle}`");
        assert!(!tmp.join("out").exists());
    }
}

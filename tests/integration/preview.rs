//! Previews: the hollow-mask identity on rendered images, self-occlusion onset, reference images, the command.

use super::golden::check_png;
use super::util::{TempDir, hollowface};
use hollowface::gradient::GradientOptions;
use hollowface::heightfield::{Grid, HeightField, RasterOptions, rasterize};
use hollowface::io::image::RgbImage;
use hollowface::preview::{PreviewOptions, occlusion_onset, preview_relief};
use hollowface::relief::{ReliefOptions, make_relief};
use hollowface::render::{Camera, Light, LightFrame, RenderMesh, RenderOptions, render};
use hollowface::solver::PoissonSolver;
use hollowface::weights::{WeightsOptions, solve_weights};

/// A bump of compact support (max slope below 1) with a ripple, on a square grid, all cells masked.
fn bump_field(n: usize, sign: f64) -> HeightField {
    let grid = Grid { width: n, height: n, cell_size: 2.0 / n as f64, origin_x: -1.0, origin_y: 1.0 };
    let mut f = HeightField::empty(grid);
    for i in 0..n {
        for j in 0..n {
            let (x, y) = grid.center(i, j);
            let k = grid.index(i, j);
            let r2 = (x * x + y * y) / 0.6;
            f.mask[k] = true;
            if r2 < 1.0 {
                f.height[k] =
                    sign * 0.25 * (1.0 - r2).powi(3) * (1.0 + 0.2 * (6.0 * x).sin() * (4.0 * y).cos());
            }
        }
    }
    f
}

fn mean_abs_difference(a: &RgbImage, b: &RgbImage) -> f64 {
    let total: u64 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| (0..3).map(|c| p[c].abs_diff(q[c]) as u64).sum::<u64>())
        .sum();
    total as f64 / (3 * a.pixels.len()) as f64
}

#[test]
fn hollow_mask_identity() {
    // DESIGN §1: the hollow relief seen from +r under light l renders as the source seen from −r under the
    // light mirrored in x and y (light fixed to the viewer, orthographic).
    let convex = bump_field(160, 1.0);
    let hollow = bump_field(160, -1.0);
    let (a, b) = (RenderMesh::from_height_field(&hollow), RenderMesh::from_height_field(&convex));
    let onset = occlusion_onset(&convex).yaw_onset_degrees;
    for r in [5.0, 10.0, 15.0, 20.0] {
        assert!(r < onset, "the test scene must stay free of self-occlusion");
        for l in [[0.4, 0.5, 1.0], [-0.6, 0.2, 0.9], [0.1, -0.7, 0.8]] {
            let light = |x: f64, y: f64| Light {
                direction: hollowface::math::Vec3::new(x, y, l[2]),
                frame: LightFrame::Camera,
                ambient: 0.1,
            };
            let options = RenderOptions::default().with_size(120, 120);
            let camera = Camera::orthographic(hollowface::math::Vec3::zeros(), 1.1);
            let hollow_image =
                render(&a, &camera.with_angles(r, 0.0), &options.clone().with_light(light(l[0], l[1]))).image;
            let convex_image =
                render(&b, &camera.with_angles(-r, 0.0), &options.with_light(light(-l[0], -l[1]))).image;
            let d = mean_abs_difference(&hollow_image, &convex_image);
            assert!(d < 0.5, "r = {r}°, light {l:?}: mean difference {d} levels");
            // And it is not trivially true: the hollow relief seen from the same side differs.
            let same_side = render(
                &b,
                &camera.with_angles(r, 0.0),
                &RenderOptions::default().with_size(120, 120).with_light(light(l[0], l[1])),
            )
            .image;
            assert!(mean_abs_difference(&hollow_image, &same_side) > 2.0);
        }
    }
}

#[test]
fn self_occlusion_onset_is_atan_of_the_inverse_slope() {
    for slope in [0.5, 1.0, 2.0, 4.0] {
        // h = a sin(k x) over the whole grid: largest slope a k.
        let n = 400;
        let grid = Grid { width: n, height: n / 4, cell_size: 0.01, origin_x: 0.0, origin_y: 1.0 };
        let mut f = HeightField::empty(grid);
        let k = 3.0;
        for i in 0..grid.height {
            for j in 0..n {
                let (x, _) = grid.center(i, j);
                let c = grid.index(i, j);
                f.mask[c] = true;
                f.height[c] = slope / k * (k * x).sin();
            }
        }
        let report = occlusion_onset(&f);
        let expected = (1.0 / slope).atan().to_degrees();
        assert!(
            (report.yaw_onset_degrees - expected).abs() < 0.5,
            "slope {slope}: {} vs {expected}",
            report.yaw_onset_degrees
        );
        assert!((report.max_slope - slope).abs() < 0.01 * slope);
        assert_eq!(report.pitch_onset_degrees, 90.0, "nothing rises along y");
    }
}

#[test]
fn the_area_onset_of_the_bunny_does_not_depend_on_the_resolution() {
    // The single-cell onset is one steep edge (an outline step whose slope grows as the cells shrink); the
    // angle at which 0.5 % of the object's visible area hides is a property of the shape (the object's own
    // area in mm², the background plane hidden behind a raised outline not counted).
    let animation = hollowface::demo::bunny_animation().unwrap();
    let w = solve_weights(&animation, &WeightsOptions::default()).unwrap().values;
    let onsets = |resolution: usize, options: &ReliefOptions| {
        let raster = RasterOptions::default().with_resolution(resolution);
        let (field, _, _) = rasterize(animation.rest(), &w, &raster).unwrap();
        let (relief, _) = make_relief(&field, options, &mut PoissonSolver::new()).unwrap();
        occlusion_onset(&relief.field)
    };
    // With every steep edge flattened (the plain threshold) the relief's shape is the same at both sizes:
    // so is the area onset, each way (22.7°, 22.6°, 22.5° about the vertical axis at 1024², 2048², 4096²,
    // where the single-cell onset falls from 9.2° to 4.6°).
    let mut plain = ReliefOptions::default();
    plain.gradient = GradientOptions::default().with_continuation_ratio(1.0);
    let (a, b) = (onsets(512, &plain), onsets(1024, &plain));
    for (x, y, what) in [
        (a.yaw_positive_area_degrees, b.yaw_positive_area_degrees, "yaw +"),
        (a.yaw_negative_area_degrees, b.yaw_negative_area_degrees, "yaw −"),
        (a.pitch_positive_area_degrees, b.pitch_positive_area_degrees, "pitch +"),
        (a.pitch_negative_area_degrees, b.pitch_negative_area_degrees, "pitch −"),
    ] {
        assert!((x - y).abs() <= 1.0, "{what}: {x:.2}° at 512², {y:.2}° at 1024²");
        assert!(x < 90.0, "{what}: the bunny hides 0.5 % somewhere below 90°");
    }
    assert_eq!(a.hidden_share, 0.005);
    // The default relief keeps its steep rims, which hide more: its onsets about both axes agree from
    // 1024² to 2048² too (13.2° and 12.8° about the vertical axis, 15.7° and 15.3° about the horizontal;
    // 12.5° and 15.5° at 4096²).
    let (a, b) = (onsets(1024, &ReliefOptions::default()), onsets(2048, &ReliefOptions::default()));
    for (x, y, what) in [
        (a.yaw_area_onset_degrees, b.yaw_area_onset_degrees, "yaw"),
        (a.pitch_area_onset_degrees, b.pitch_area_onset_degrees, "pitch"),
    ] {
        assert!((x - y).abs() <= 1.0, "{what}: {x:.2}° at 1024², {y:.2}° at 2048²");
        assert!(y >= b.yaw_onset_degrees.min(b.pitch_onset_degrees), "after the single-cell onset: {b:?}");
    }
}

/// The bunny example at a small size, for reference images.
fn bunny_preview() -> hollowface::preview::Preview {
    let animation = hollowface::demo::bunny_animation().unwrap();
    let w = solve_weights(&animation, &WeightsOptions::default()).unwrap().values;
    let (field, _, _) =
        rasterize(animation.rest(), &w, &RasterOptions::default().with_resolution(128)).unwrap();
    let (relief, _) = make_relief(&field, &ReliefOptions::default(), &mut PoissonSolver::new()).unwrap();
    let options =
        PreviewOptions::default().with_angles(vec![-20.0, 0.0, 20.0]).with_size(128).with_sheet_cell(96);
    preview_relief(&relief, Some(&animation), &options).unwrap()
}

#[test]
fn bunny_reference_images() {
    let preview = bunny_preview();
    for frame in &preview.frames {
        check_png("preview", &format!("bunny_{}", frame.angle_degrees as i64), &frame.image, 0.005);
    }
    check_png("preview", "bunny_contact_sheet", &preview.contact_sheet, 0.005);
    // The views differ with the angle: the head turns.
    assert!(mean_abs_difference(&preview.frames[0].image, &preview.frames[2].image) > 1.0);
    let occlusion = preview.report.occlusion.unwrap();
    assert!(occlusion.yaw_onset_degrees > 0.0 && occlusion.yaw_onset_degrees <= 90.0);
}

#[test]
fn preview_command_on_a_relief_folder_and_a_mesh() {
    let tmp = TempDir::new("preview");
    let out = hollowface(
        tmp.path(),
        &[
            "relief",
            "--mesh",
            &super::obj_path("quad_textured.obj"),
            "--weights",
            &super::obj_path("quad_weights.txt"),
            "--resolution",
            "64",
            "-q",
            "-o",
            "r",
        ],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = hollowface(
        tmp.path(),
        &["preview", "r", "--angles", "-20:20:10", "--size", "64", "-o", "p", "--json"],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["frames"].as_array().unwrap().len(), 5);
    for name in
        ["relief_-20.png", "relief_0.png", "relief_+20.png", "contact_sheet.png", "sweep.gif", "preview.json"]
    {
        assert!(tmp.join("p").join(name).is_file(), "missing {name}");
    }
    let gif = std::fs::read(tmp.join("p").join("sweep.gif")).unwrap();
    assert!(gif.starts_with(b"GIF89a"));
    let out = hollowface(
        tmp.path(),
        &["preview", &super::obj_path("tetra.obj"), "--angles", "-45,0,45", "--size", "48", "-o", "m", "-q"],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(tmp.join("m").join("mesh_+45.png").is_file());
    // Bad input: a missing input and bad angles, with nothing written.
    for (args, needle) in [
        (vec!["preview", "nothing-here", "-o", "x"], "nothing-here"),
        (vec!["preview", "r", "--angles", "30:-30:5", "-o", "x"], "angles"),
        (vec!["preview", "r", "--angles", "-100:0:10", "-o", "x"], "angles"),
    ] {
        let out = hollowface(tmp.path(), &args);
        assert_eq!(out.status.code(), Some(1));
        assert!(String::from_utf8_lossy(&out.stderr).contains(needle));
        assert!(!tmp.join("x").exists());
    }
}

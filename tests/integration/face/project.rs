//! Projection: recover known coefficients from 3-D points and from a height field.

use super::common::{HeightGrid, Rng};
use hollowface::face::FaceSpace;
use hollowface::face::align::Similarity;
use hollowface::face::project::*;
use nalgebra::{Rotation3, Vector3};

/// First ten coefficients nonzero, |α| in [0.7, 2] (σ units), random signs; the rest 0.
fn known_coefficients(m: usize, seed: u64) -> Vec<f64> {
    let mut r = Rng(seed);
    (0..m)
        .map(|j| if j < 10 { r.range(0.7, 2.0) * if r.uniform() < 0.5 { -1.0 } else { 1.0 } } else { 0.0 })
        .collect()
}

fn rel_errors(got: &[f64], want: &[f64]) -> Vec<f64> {
    (0..10).map(|j| (got[j] - want[j]).abs() / want[j].abs()).collect()
}

fn pose() -> Similarity {
    Similarity {
        scale: 1.1,
        rotation: Rotation3::from_euler_angles(0.05, -0.08, 0.03).into_inner(),
        translation: Vector3::new(3.0, -2.0, 40.0),
    }
}

fn points_case(fs: &FaceSpace, noise: f64, what: &str) {
    let alpha = known_coefficients(fs.num_components(), 21);
    let t = pose();
    let mut rng = Rng(5);
    let inst = fs.instance(&alpha, &[]).unwrap();
    let targets: Vec<(usize, [f64; 3])> = inst
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let p = t.apply(v);
            (i, [p[0] + noise * rng.normal(), p[1] + noise * rng.normal(), p[2] + noise * rng.normal()])
        })
        .collect();
    // Known frame: one linear solve.
    let opts = FitOptions { eta: noise * noise, ..Default::default() };
    let a = fit_points(fs, &targets, &t, &opts).unwrap();
    let e = rel_errors(&a, &alpha);
    let emax = e.iter().cloned().fold(0.0, f64::max);
    println!("{what}, 3-D points, known pose: max rel error (first 10) {emax:.2e}");
    assert!(emax <= 0.05, "{what}: {e:?}");
    // Unknown pose: alternate Umeyama and fit.
    let t0 = std::time::Instant::now();
    let r = fit_face_space_points(fs, &targets, &FitOptions { iterations: 50, ..opts }).unwrap();
    let e = rel_errors(&r.coefficients, &alpha);
    let emax = e.iter().cloned().fold(0.0, f64::max);
    println!(
        "{what}, 3-D points, pose fitted: max rel error {emax:.2e}, scale err {:.1e}, rms {:.3} -> {:.4} in {} iterations ({:?})",
        (r.transform.scale - t.scale).abs() / t.scale,
        r.rms_before,
        r.rms_after,
        r.iterations,
        t0.elapsed()
    );
    assert!(emax <= 0.05, "{what}: {e:?}");
    assert!(r.rms_after < r.rms_before && r.rms_after < 2.0 * noise);
}

#[test]
fn points_recover_coefficients_synthetic() {
    points_case(&super::common::synthetic_model(30, 38, 15, 9), 0.05, "synthetic");
}

#[test]
fn points_recover_coefficients_sfm() {
    let Some(d) = super::common::sfm_dir() else { return };
    let fs =
        hollowface::face::eos::read_morphable_model(&std::fs::read(d.join("sfm_shape_3448.bin")).unwrap())
            .unwrap();
    points_case(&fs, 0.1, "SFM");
}

fn heights_case(fs: &FaceSpace, spacing: f64, noise: f64, opts: FitOptions, what: &str) -> Vec<f64> {
    let alpha = known_coefficients(fs.num_components(), 33);
    let t = pose();
    let inst = t.apply_all(&fs.instance(&alpha, &[]).unwrap());
    let mut grid = HeightGrid::rasterise(&inst, &fs.triangles, spacing);
    let mut rng = Rng(77);
    grid.z.iter_mut().for_each(|z| *z += noise * rng.normal());
    // Start from a perturbed pose.
    let start = Similarity {
        scale: 1.0,
        rotation: Rotation3::from_euler_angles(0.02, 0.02, -0.01).into_inner(),
        translation: Vector3::new(0.5, -0.5, 1.0),
    }
    .compose(&t);
    let t0 = std::time::Instant::now();
    let r = fit_face_space(fs, |x, y| grid.sample(x, y), &start, &opts).unwrap();
    let e = rel_errors(&r.coefficients, &alpha);
    let emax = e.iter().cloned().fold(0.0, f64::max);
    println!(
        "{what}, heights: max rel error {emax:.2e} (per coefficient {:?}), scale err {:.1e}, translation err {:.2e}, \
         rms {:.3} -> {:.4}, {} iterations, {} vertices, {:?}",
        e.iter().map(|x| format!("{x:.3}")).collect::<Vec<_>>(),
        (r.transform.scale - t.scale).abs() / t.scale,
        (r.transform.translation - t.translation).norm(),
        r.rms_before,
        r.rms_after,
        r.iterations,
        r.vertices_used,
        t0.elapsed()
    );
    assert!(r.rms_after < r.rms_before);
    e
}

#[test]
fn heights_recover_coefficients_synthetic() {
    let fs = super::common::synthetic_model(30, 38, 15, 9);
    let opts = FitOptions { eta: 0.01, iterations: 30, ..Default::default() };
    let e = heights_case(&fs, 0.25, 0.01, opts, "synthetic");
    assert!(e.iter().all(|&x| x <= 0.05), "{e:?}");
}

#[test]
fn heights_recover_coefficients_sfm() {
    let Some(d) = super::common::sfm_dir() else { return };
    let fs =
        hollowface::face::eos::read_morphable_model(&std::fs::read(d.join("sfm_shape_3448.bin")).unwrap())
            .unwrap();
    let opts = FitOptions { eta: 0.01, iterations: 30, ..Default::default() };
    let e = heights_case(&fs, 0.25, 0.01, opts, "SFM");
    assert!(e.iter().all(|&x| x <= 0.05), "{e:?}");
}

#[test]
fn heights_with_default_options_sfm() {
    let Some(d) = super::common::sfm_dir() else { return };
    let fs =
        hollowface::face::eos::read_morphable_model(&std::fs::read(d.join("sfm_shape_3448.bin")).unwrap())
            .unwrap();
    // Default η = 1 (prior stronger than the 0.01 noise): still close.
    let e = heights_case(&fs, 0.25, 0.01, FitOptions::default(), "SFM, default options");
    assert!(e.iter().all(|&x| x <= 0.10), "{e:?}");
}

#[test]
fn bad_arguments_are_errors() {
    let fs = super::common::synthetic_model(6, 6, 4, 1);
    let id = Similarity::identity();
    let o = FitOptions::default();
    assert!(fit_points(&fs, &[(36, [0.0; 3])], &id, &o).is_err());
    assert!(fit_points(&fs, &[(0, [f64::NAN, 0.0, 0.0])], &id, &o).is_err());
    assert!(
        fit_points(&fs, &[(0, [0.0; 3])], &id, &FitOptions { num_coefficients: Some(5), ..o.clone() })
            .is_err()
    );
    assert!(fit_points(&fs, &[(0, [0.0; 3])], &id, &FitOptions { eta: -1.0, ..o.clone() }).is_err());
    assert!(
        fit_points(&fs, &[(0, [0.0; 3])], &id, &FitOptions { vertex_mask: Some(vec![true; 3]), ..o.clone() })
            .is_err()
    );
    // No footprint: an error, not a fit.
    assert!(fit_face_space(&fs, |_, _| None, &id, &o).is_err());
    // Fewer coefficients than the model: fits the first K only.
    let inst = fs.instance(&[1.0, -1.0], &[]).unwrap();
    let t: Vec<(usize, [f64; 3])> = inst.into_iter().enumerate().collect();
    let a = fit_points(&fs, &t, &id, &FitOptions { num_coefficients: Some(2), eta: 0.0, ..o }).unwrap();
    assert!((a[0] - 1.0).abs() < 1e-9 && (a[1] + 1.0).abs() < 1e-9, "{a:?}");
}

/// Heights with the shape held (`FitOptions::shape`, no free coefficients) and a bend of degree 4
/// (`FitOptions::trend_degree`): a known face bent by a quartic bowl is fitted to within a small fraction
/// of the bend, which a quadratic bend cannot follow.
#[test]
fn a_held_shape_and_a_quartic_bend_fit_a_bent_face() {
    let fs = super::common::synthetic_model(30, 38, 15, 9);
    let alpha = known_coefficients(fs.num_components(), 33);
    let t = pose();
    let inst = t.apply_all(&fs.instance(&alpha, &[]).unwrap());
    let grid = HeightGrid::rasterise(&inst, &fs.triangles, 0.25);
    let n = inst.len() as f64;
    let (cx, cy) = inst.iter().fold((0.0, 0.0), |(x, y), p| (x + p[0] / n, y + p[1] / n));
    let size = inst.iter().map(|p| (p[0] - cx).hypot(p[1] - cy)).fold(0.0, f64::max);
    // A bowl of depth 0.1 of the face's size at its rim, quartic with a saddle term.
    let bend = |x: f64, y: f64| {
        let (u, v) = ((x - cx) / size, (y - cy) / size);
        0.1 * size * (u.powi(4) + 0.5 * u * u * v * v + 0.8 * v.powi(4) - 0.3 * u.powi(3))
    };
    let heights = |x: f64, y: f64| grid.sample(x, y).map(|z| z + bend(x, y));
    let held = FitOptions {
        eta: 0.01,
        num_coefficients: Some(0),
        shape: alpha.clone(),
        trend: true,
        iterations: 30,
        ..Default::default()
    };
    let rms = |degree: i32| {
        let r =
            fit_face_space(&fs, heights, &t, &FitOptions { trend_degree: degree, ..held.clone() }).unwrap();
        assert!(r.coefficients.is_empty(), "{:?}", r.coefficients);
        let trend = r.trend.expect("a trend");
        assert_eq!(
            (trend.degree, trend.coefficients.len()),
            (degree, (3..=degree + 1).sum::<i32>() as usize)
        );
        println!(
            "degree {degree}: rms {:.4} -> {:.4}, scale {:.4} (true {:.4})",
            r.rms_before, r.rms_after, r.transform.scale, t.scale
        );
        r.rms_after
    };
    let (quadratic, quartic) = (rms(2), rms(4));
    assert!(quartic < 0.25 * quadratic, "quartic {quartic} against quadratic {quadratic}");
    // A degree outside 2 to 8 is refused.
    assert!(fit_face_space(&fs, heights, &t, &FitOptions { trend_degree: 1, ..held.clone() }).is_err());
    assert!(fit_face_space(&fs, heights, &t, &FitOptions { trend_degree: 9, ..held }).is_err());
}

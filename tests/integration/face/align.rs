//! Similarity alignment: Umeyama exact, ICP from a bounding-box start, landmark maps.

use super::common::Rng;
use hollowface::face::align::*;
use nalgebra::{Rotation3, Vector3};

fn known() -> Similarity {
    let axis = Vector3::new(0.3, -0.8, 0.5).normalize();
    Similarity {
        scale: 1.37,
        rotation: Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), 0.9).into_inner(),
        translation: Vector3::new(12.0, -5.0, 30.0),
    }
}

/// (relative scale error, rotation error (Frobenius), translation error relative to `size`).
fn errors(a: &Similarity, b: &Similarity, size: f64) -> (f64, f64, f64) {
    (
        (a.scale - b.scale).abs() / b.scale,
        (a.rotation - b.rotation).norm(),
        (a.translation - b.translation).norm() / size,
    )
}

fn random_points(n: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut r = Rng(seed);
    (0..n).map(|_| [r.range(-50.0, 50.0), r.range(-60.0, 60.0), r.range(-30.0, 10.0)]).collect()
}

#[test]
fn umeyama_recovers_known_similarity_exactly() {
    let t = known();
    let src = random_points(50, 1);
    let dst = t.apply_all(&src);
    let e = errors(&umeyama(&src, &dst, None, true).unwrap(), &t, 100.0);
    println!("umeyama errors (scale, rotation, translation): {e:?}");
    assert!(e.0 < 1e-9 && e.1 < 1e-9 && e.2 < 1e-9, "{e:?}");
    // Weighted: outliers with weight 0 do not matter; equal weights change nothing.
    let mut dst2 = dst.clone();
    let mut w = vec![1.0; 50];
    for i in 0..10 {
        dst2[i] = [1e3, -1e3, 5e2];
        w[i] = 0.0;
    }
    let e = errors(&umeyama(&src, &dst2, Some(&w), true).unwrap(), &t, 100.0);
    assert!(e.0 < 1e-9 && e.1 < 1e-9 && e.2 < 1e-9, "weighted {e:?}");
    // Rigid: scale 1 exactly.
    let rigid = Similarity { scale: 1.0, ..t };
    let e = errors(&umeyama(&src, &rigid.apply_all(&src), None, false).unwrap(), &rigid, 100.0);
    assert!(e.0 == 0.0 && e.1 < 1e-9 && e.2 < 1e-9, "rigid {e:?}");
    // A mirrored target still gives a proper rotation.
    let mirrored: Vec<[f64; 3]> = src.iter().map(|p| [-p[0], p[1], p[2]]).collect();
    let m = umeyama(&src, &mirrored, None, true).unwrap();
    assert!((m.rotation.determinant() - 1.0).abs() < 1e-12);
    // Inverse and compose.
    let id = t.compose(&t.inverse());
    assert!(errors(&id, &Similarity::identity(), 1.0).1 < 1e-12);
    // Degenerate input is an error.
    assert!(umeyama(&src[..2], &dst[..2], None, true).is_err());
    let line: Vec<[f64; 3]> = (0..10).map(|i| [i as f64, 2.0 * i as f64, 0.0]).collect();
    assert!(umeyama(&line, &t.apply_all(&line), None, true).is_err());
    assert!(umeyama(&src, &dst[..10], None, true).is_err());
}

#[test]
fn grid_nearest_is_exact() {
    let pts = random_points(2000, 3);
    let g = PointGrid::new(&pts).unwrap();
    let q = random_points(500, 4);
    for p in q.iter().chain([[500.0, 500.0, 500.0], [-1e3, 0.0, 0.0]].iter()) {
        let (i, d) = g.nearest(*p);
        let best = pts
            .iter()
            .map(|a| (0..3).map(|k| (a[k] - p[k]).powi(2)).sum::<f64>())
            .fold(f64::INFINITY, f64::min);
        assert_eq!(d, best, "query {p:?} -> {i}");
    }
}

fn icp_check(source: &[[f64; 3]], t: &Similarity, size: f64, what: &str) {
    let target = t.apply_all(source);
    let start = bounding_box_start(source, &target).unwrap();
    let e0 = errors(&start, t, size);
    let r = icp(source, &target, &IcpOptions::default()).unwrap();
    let e = errors(&r.transform, t, size);
    println!(
        "{what}: ICP from bbox start (scale, rot, transl) {e0:.3?} -> ({:.1e}, {:.1e}, {:.1e}), rms {:.3} -> {:.2e}, {} iterations, converged {}",
        e.0, e.1, e.2, r.initial_rms, r.rms, r.iterations, r.converged
    );
    assert!(e.0 < 1e-3 && e.1 < 1e-3 && e.2 < 1e-3, "{what}: {e:?}");
}

fn moderate() -> Similarity {
    Similarity {
        scale: 1.25,
        rotation: Rotation3::from_euler_angles(0.12, -0.15, 0.08).into_inner(),
        translation: Vector3::new(20.0, -8.0, 150.0),
    }
}

#[test]
fn icp_recovers_similarity_on_synthetic_mesh() {
    let fs = super::common::synthetic_model(40, 50, 5, 5);
    icp_check(&fs.mean_vertices(), &moderate(), 100.0, "synthetic dome");
}

#[test]
fn icp_recovers_similarity_on_sfm_mean() {
    let Some(d) = super::common::sfm_dir() else { return };
    let fs =
        hollowface::face::eos::read_morphable_model(&std::fs::read(d.join("sfm_shape_3448.bin")).unwrap())
            .unwrap();
    icp_check(&fs.mean_vertices(), &moderate(), 188.0, "SFM mean");
}

#[test]
fn landmark_map_parses_and_aligns() {
    let Some(d) = super::common::sfm_dir() else { return };
    let text = std::fs::read_to_string(d.join("ibug_to_sfm.txt")).unwrap();
    let map = parse_landmark_map(&text).unwrap();
    // SPEC.md §2 says 57; the file and eos-py's export both hold 50 (68 − 16 contour − 2 inner mouth corners).
    assert_eq!(map.mappings.len(), 50);
    assert_eq!(map.vertex(9), Some(33));
    assert_eq!(map.vertex(31), Some(114));
    assert_eq!(map.vertex(49), Some(398));
    assert_eq!(map.vertex(55), Some(812));
    for unmapped in (1..=8).chain(10..=17).chain([61, 65]) {
        assert_eq!(map.vertex(unmapped), None);
    }
    assert_eq!(map.right_contour, (1..=8).collect::<Vec<u32>>());
    assert_eq!(map.left_contour, (10..=17).collect::<Vec<u32>>());
    // Same as eos-py's export.
    let json = std::fs::read_to_string(d.join("export/ibug_to_sfm.json")).unwrap();
    for (ib, v) in &map.mappings {
        assert!(
            json.contains(&format!("\"{ib}\": {v},")) || json.contains(&format!("\"{ib}\": {v}\n")),
            "{ib} -> {v}"
        );
    }
    let (r, l) =
        parse_model_contours(&std::fs::read_to_string(d.join("sfm_model_contours.json")).unwrap()).unwrap();
    assert_eq!((r.len(), l.len(), r[0], l[0], r[16], l[16]), (17, 17, 380, 795, 22, 465));
    // Landmark alignment of the mean onto transformed landmarks.
    let fs =
        hollowface::face::eos::read_morphable_model(&std::fs::read(d.join("sfm_shape_3448.bin")).unwrap())
            .unwrap();
    let t = known();
    let v = fs.mean_vertices();
    let lms: Vec<(u32, [f64; 3])> =
        (1..=68).map(|ib| (ib, t.apply(v[map.vertex(ib).unwrap_or(0) as usize]))).collect();
    let e = errors(&align_landmarks(&v, &map, &lms, true).unwrap(), &t, 100.0);
    assert!(e.0 < 1e-9 && e.1 < 1e-9 && e.2 < 1e-9, "{e:?}");
}

#[test]
fn landmark_map_errors() {
    assert!(parse_landmark_map("[landmark_mappings]\n9 = x\n").is_err());
    assert!(parse_landmark_map("[landmark_mappings]\n9 = 1\n9 = 2\n").is_err());
    assert!(parse_landmark_map("[landmark_mappings]\n9 1\n").is_err());
    assert!(parse_landmark_map("# nothing\n").is_err());
    assert!(parse_landmark_map("[landmark_mappings]\n9 = 1\n[contour_landmarks]\nright = [1,\n2\n").is_err());
    let m = parse_landmark_map(
        "[landmark_mappings]\n 9 = 33 # chin\n\"10\" = 7\n[contour_landmarks]\nleft = [3, 4]\n",
    )
    .unwrap();
    assert_eq!(m.mappings, vec![(9, 33), (10, 7)]);
    assert_eq!(m.left_contour, vec![3, 4]);
    assert!(parse_model_contours("{}").is_err());
}

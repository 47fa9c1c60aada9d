//! Unit tests of the weights stage on small point blocks.
use super::*;
use crate::math::rotation;
use crate::mesh::{Mesh, MeshParts, Pose};

// A 6 × 6 × 3 point block: the left part is fixed, the right part turns, with a smooth band between.
fn block() -> (Vec<Vec3>, Vec<Real>) {
    let mut p = Vec::new();
    let mut w = Vec::new();
    for i in 0..6 {
        for j in 0..6 {
            for k in 0..3 {
                let v = Vec3::new(i as Real, j as Real * 0.7, k as Real * 0.5);
                w.push(crate::math::smoothstep(1.5, 3.5, v.x));
                p.push(v);
            }
        }
    }
    (p, w)
}

fn check(angles: &[Real]) {
    let (rest, truth) = block();
    let triangles = vec![[0, 1, 6 * 3]];
    let mesh = Mesh::new(MeshParts { positions: rest.clone(), triangles, ..Default::default() }).unwrap();
    let pivot = Vec3::new(3.0, 1.0, 0.5);
    let poses = angles
        .iter()
        .map(|&a| {
            let r = rotation(Vec3::new(0.1, 1.0, 0.2), a.to_radians());
            let positions =
                rest.iter().zip(&truth).map(|(v, &w)| v + (r * (v - pivot) + pivot - v) * w).collect();
            Pose { name: format!("{a}"), positions }
        })
        .collect();
    let weights = solve_weights(&Animation::new(mesh, poses).unwrap(), &WeightsOptions::default()).unwrap();
    let rms = (weights.values.iter().zip(&truth).map(|(a, b)| (a - b).powi(2)).sum::<Real>()
        / truth.len() as Real)
        .sqrt();
    assert!(rms < 1e-3, "weights rms {rms}");
    for (m, &a) in weights.report.poses.iter().zip(angles) {
        // The reported angle is in [0, 180] with the axis carrying the sign.
        let signed = m.angle_degrees * m.axis[1].signum();
        assert!((signed - a).abs() < 0.05, "angle {signed} vs {a}");
    }
    assert!(weights.report.relative_residual < 1e-3, "{}", weights.report.relative_residual);
}

#[test]
fn recovers_synthetic_weights_and_angles() {
    check(&[10.0, 20.0, 30.0]);
    check(&[-15.0]);
}

#[test]
fn kabsch_recovers_rotation() {
    let x: Vec<Vec3> = (0..10).map(|i| Vec3::new(i as Real, (i * i % 7) as Real, (i % 3) as Real)).collect();
    let r = rotation(Vec3::new(1.0, 2.0, 3.0), 0.4);
    let t = Vec3::new(1.0, -2.0, 0.5);
    let y: Vec<Vec3> = x.iter().map(|p| r * p + t).collect();
    let (r2, t2) = fit_rigid(&x, &y, &[1.0; 10]).unwrap();
    assert!((r2 - r).norm() < 1e-10 && (t2 - t).norm() < 1e-9);
}

#[test]
fn still_poses_are_an_error() {
    let (rest, _) = block();
    let mesh =
        Mesh::new(MeshParts { positions: rest.clone(), triangles: vec![[0, 1, 18]], ..Default::default() })
            .unwrap();
    let anim = Animation::new(mesh, vec![Pose { name: "p".into(), positions: rest }]).unwrap();
    let err = solve_weights(&anim, &WeightsOptions::default()).unwrap_err();
    assert!(err.to_string().contains("nothing moves"));
}

#[test]
fn given_weights_are_checked() {
    assert!(check_weights(&[0.0, 1.0], 2, "w.txt").is_ok());
    assert!(check_weights(&[0.0], 2, "w.txt").unwrap_err().to_string().contains("1 weights for a mesh of 2"));
    assert!(check_weights(&[0.0, 1.5], 2, "w.txt").unwrap_err().to_string().contains("vertex 2"));
}

// A 5-vertex strip (a path of triangles' edges): data only at the ends, 0 and 1; the Laplacian term fills the
// middle with the straight ramp between them, and the bounds hold.
#[test]
fn smoothing_fills_where_the_data_says_nothing() {
    let triangles = [[0, 1, 1], [1, 2, 2], [2, 3, 3], [3, 4, 4]];
    let adjacency = smooth::Adjacency::new(5, &triangles);
    assert_eq!(adjacency.of(2), &[1, 3]);
    let mut data = vec![smooth::DataTerm::default(); 5];
    data[0] = smooth::DataTerm { a: 1e6, b: 0.0 };
    data[4] = smooth::DataTerm { a: 1e6, b: 1e6 };
    let mut w = vec![0.5; 5];
    smooth::smooth_weights(&adjacency, &data, (1.0, [0.0, 1.0]), &[false; 5], &mut w);
    for (k, x) in w.iter().enumerate() {
        assert!((x - k as Real / 4.0).abs() < 1e-4, "vertex {k}: {x}");
    }
    // Data beyond the bounds is held at them.
    data[4] = smooth::DataTerm { a: 1e6, b: 3e6 };
    smooth::smooth_weights(&adjacency, &data, (1e-3, [0.0, 1.0]), &[false; 5], &mut w);
    assert!(w.iter().all(|x| (0.0..=1.0).contains(x)) && w[4] == 1.0, "{w:?}");
}

#[test]
fn bad_options_are_errors() {
    let (rest, truth) = block();
    let mesh =
        Mesh::new(MeshParts { positions: rest.clone(), triangles: vec![[0, 1, 18]], ..Default::default() })
            .unwrap();
    let pose = Pose {
        name: "p".into(),
        positions: rest.iter().zip(&truth).map(|(v, w)| v + Vec3::x() * *w).collect(),
    };
    let anim = Animation::new(mesh, vec![pose]).unwrap();
    let err = solve_weights(&anim, &WeightsOptions::default().with_max_parts(0)).unwrap_err();
    assert!(err.to_string().contains("at least 1"), "{err}");
    let err = solve_weights(&anim, &WeightsOptions::default().with_smoothness(-1.0)).unwrap_err();
    assert!(err.to_string().contains("smoothness -1"), "{err}");
}

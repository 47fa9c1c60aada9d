//! FaceSpace helpers.

use hollowface::face::{Blendshape, Expression, FaceSpace};

#[test]
fn instance_is_mean_plus_rescaled_basis_and_projection_inverts_it() {
    let fs = super::common::synthetic_model(8, 9, 6, 3);
    assert_eq!((fs.vertex_count(), fs.num_components()), (72, 6));
    fs.validate().unwrap();
    let a = [0.5, -1.0, 2.0, 0.0, 0.25];
    let flat = fs.instance_flat(&a, &[]).unwrap();
    let r = fs.rescaled_basis();
    for (i, v) in flat.iter().enumerate() {
        let want = fs.mean[i] + (0..5).map(|k| r[(i, k)] * a[k]).sum::<f64>();
        assert!((v - want).abs() < 1e-12);
    }
    let back = fs.project_shape(&flat).unwrap();
    for k in 0..6 {
        assert!((back[k] - a.get(k).copied().unwrap_or(0.0)).abs() < 1e-9, "{back:?}");
    }
    assert_eq!(fs.instance(&[], &[]).unwrap(), fs.mean_vertices());
    // Orthonormal columns; rescaled column norms are √λ.
    let g = fs.orthonormal_basis.transpose() * &fs.orthonormal_basis;
    assert!((g - nalgebra::DMatrix::identity(6, 6)).norm() < 1e-9);
    for k in 0..6 {
        assert!((r.column(k).norm() - fs.eigenvalues[k].sqrt()).abs() < 1e-9);
    }
    // Too many coefficients is an error.
    assert!(fs.instance(&[0.0; 7], &[]).is_err());
    assert!(fs.instance(&[], &[1.0]).is_err());
}

#[test]
fn blendshape_expression_adds_offsets() {
    let mut fs = super::common::synthetic_model(4, 4, 2, 3);
    let d = fs.mean.len();
    fs.expression = Some(Expression::Blendshapes(vec![
        Blendshape { name: "a".into(), deformation: vec![1.0; d] },
        Blendshape { name: "b".into(), deformation: vec![2.0; d] },
    ]));
    let v = fs.instance_flat(&[], &[0.5, 0.25]).unwrap();
    assert!(v.iter().zip(&fs.mean).all(|(v, m)| (v - m - 1.0).abs() < 1e-12));
    assert!(fs.instance(&[], &[0.0; 3]).is_err());
    assert_eq!(fs.num_expression_coefficients(), 2);
}

#[test]
fn validate_catches_inconsistencies() {
    let good = super::common::tiny_full_model(false);
    good.validate().unwrap();
    let mut f = good.clone();
    f.eigenvalues.pop();
    assert!(f.validate().is_err());
    let mut f = good.clone();
    f.triangles[0][0] = 9;
    assert!(f.validate().is_err());
    let mut f = good.clone();
    f.texture_triangles.as_mut().unwrap().pop();
    assert!(f.validate().is_err());
    let mut f = good.clone();
    f.landmarks.as_mut().unwrap().insert("x".into(), 9);
    assert!(f.validate().is_err());
    let mut f: FaceSpace = good.clone();
    if let Some(Expression::Blendshapes(b)) = &mut f.expression {
        b[0].deformation.pop();
    }
    assert!(f.validate().is_err());
}

//! Scalars, vectors and the named tolerances shared by every stage.
//!
//! All geometry is computed in `f64` ([`Real`]); images and textures are stored in `f32` or `u8`.

/// The scalar type of all geometry.
pub type Real = f64;

/// A 3-D vector or point (right-handed, Y up, the viewer on +Z).
pub type Vec3 = nalgebra::Vector3<Real>;

/// A 3 × 3 matrix, used for rotations.
pub type Mat3 = nalgebra::Matrix3<Real>;

/// Relative area below which a triangle counts as degenerate.
///
/// The threshold is relative to the square of the mesh's bounding-box diagonal, so it does not depend on the units.
pub const DEGENERATE_AREA_EPSILON: Real = 1e-14;

/// Smooth Hermite step: 0 below `edge0`, 1 above `edge1`, `3t² − 2t³` between.
pub fn smoothstep(edge0: Real, edge1: Real, x: Real) -> Real {
    let t = ((x - edge0) / (edge1 - edge0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The rotation by `angle` radians about the unit `axis` (right-hand rule).
pub fn rotation(axis: Vec3, angle: Real) -> Mat3 {
    *nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle).matrix()
}

/// Angle (radians, in [0, π]) and unit axis of a rotation matrix.
///
/// The axis is +Y for the identity, where any axis would do.
pub fn angle_axis(r: &Mat3) -> (Real, Vec3) {
    let rot = nalgebra::Rotation3::from_matrix_unchecked(*r);
    match rot.axis_angle() {
        Some((axis, angle)) => (angle, axis.into_inner()),
        None => (0.0, Vec3::y()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angle_axis_inverts_rotation() {
        let axis = Vec3::new(0.2, 1.0, -0.3).normalize();
        let (angle, got) = angle_axis(&rotation(axis, 0.7));
        assert!((angle - 0.7).abs() < 1e-12);
        assert!((got - axis).norm() < 1e-12);
    }

    #[test]
    fn smoothstep_ends() {
        assert_eq!(smoothstep(0.0, 1.0, -1.0), 0.0);
        assert_eq!(smoothstep(0.0, 1.0, 2.0), 1.0);
        assert!((smoothstep(0.0, 1.0, 0.5) - 0.5).abs() < 1e-15);
    }
}

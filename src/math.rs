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
///
/// The angle is `atan2(sin, cos)` from the antisymmetric part and the trace (clamped), so a fitted rotation
/// a rounding away from the identity (its trace just above 3, where `acos` gives NaN) has angle 0.
pub fn angle_axis(r: &Mat3) -> (Real, Vec3) {
    let cos = ((r.trace() - 1.0) / 2.0).clamp(-1.0, 1.0);
    let sin = 0.5 * Vec3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]);
    let angle = sin.norm().atan2(cos);
    if angle.is_nan() || angle <= 1e-12 {
        return (0.0, Vec3::y());
    }
    if sin.norm() > 1e-6 {
        return (angle, sin.normalize());
    }
    // Near a half turn the antisymmetric part vanishes: the axis from the symmetric part.
    let rot = nalgebra::Rotation3::from_matrix_unchecked(*r);
    (angle, rot.axis_angle().map_or(Vec3::y(), |(axis, _)| axis.into_inner()))
}

/// A bracket of a root for regula falsi, Illinois variant: two points `(x, f(x))` where `f` has opposite
/// signs, in either order on `x`. [`Illinois::guess`] is the secant's zero; [`Illinois::update`] replaces the
/// end on the new value's side and, when the same end is replaced twice in a row, halves the other end's
/// `f`, which keeps the convergence superlinear where plain regula falsi would stall on one side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Illinois {
    /// The end whose `f` has the first point's sign, and its `f`.
    pub first: (Real, Real),
    /// The other end.
    pub second: (Real, Real),
    repeated: i32,
}

impl Illinois {
    /// The bracket of two points; `f` must differ in sign between them (the first's sign, strictly, marks
    /// its side: a later zero goes to the second's).
    pub fn new(first: (Real, Real), second: (Real, Real)) -> Illinois {
        Illinois { first, second, repeated: 0 }
    }

    /// The secant's zero between the ends, or their midpoint where the secant leaves the bracket.
    pub fn guess(&self) -> Real {
        let ((a, fa), (b, fb)) = (self.first, self.second);
        let x = (a * fb - b * fa) / (fb - fa);
        if x.is_finite() && x > a.min(b) && x < a.max(b) { x } else { 0.5 * (a + b) }
    }

    /// Takes `f(x)`: `x` replaces the end on its side.
    pub fn update(&mut self, x: Real, fx: Real) {
        let first_side = if self.first.1 > 0.0 { fx > 0.0 } else { fx < 0.0 };
        if first_side {
            self.first = (x, fx);
            if self.repeated == 1 {
                self.second.1 /= 2.0;
            }
            self.repeated = 1;
        } else {
            self.second = (x, fx);
            if self.repeated == -1 {
                self.first.1 /= 2.0;
            }
            self.repeated = -1;
        }
    }

    /// The distance between the ends.
    pub fn width(&self) -> Real {
        (self.first.0 - self.second.0).abs()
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
    fn a_rotation_a_rounding_from_the_identity_has_angle_zero() {
        // Trace just above 3: acos would give NaN.
        let mut r = Mat3::identity();
        r[(0, 0)] += 4e-16;
        r[(1, 0)] = 1e-17;
        let (angle, _) = angle_axis(&r);
        assert_eq!(angle, 0.0);
        // A half turn keeps its axis.
        let axis = Vec3::new(0.0, 0.6, 0.8);
        let (angle, got) = angle_axis(&rotation(axis, std::f64::consts::PI));
        assert!((angle - std::f64::consts::PI).abs() < 1e-9);
        assert!((got.dot(&axis).abs() - 1.0).abs() < 1e-9, "{got:?}");
    }

    #[test]
    fn illinois_finds_a_root_from_either_side() {
        // f(x) = x³ − 2 from (0, −2) and (2, 6), and −f from the ends swapped: the same root.
        for (sign, first, second) in [(1.0, 0.0, 2.0), (-1.0, 2.0, 0.0)] {
            let f = |x: Real| sign * (x * x * x - 2.0);
            let mut b = Illinois::new((first, f(first)), (second, f(second)));
            let mut steps = 0;
            while b.width() > 1e-12 && steps < 60 {
                let x = b.guess();
                b.update(x, f(x));
                steps += 1;
            }
            let root = (2.0 as Real).cbrt();
            assert!((b.first.0 - root).abs() < 1e-9 || (b.second.0 - root).abs() < 1e-9, "{b:?}");
            // Superlinear: plain regula falsi takes far more steps here.
            assert!(steps < 20, "{steps} steps");
        }
    }

    #[test]
    fn smoothstep_ends() {
        assert_eq!(smoothstep(0.0, 1.0, -1.0), 0.0);
        assert_eq!(smoothstep(0.0, 1.0, 2.0), 1.0);
        assert!((smoothstep(0.0, 1.0, 0.5) - 0.5).abs() < 1e-15);
    }
}

//! The built-in example: the Stanford bunny turning its head.
//!
//! The low-resolution Stanford bunny (public domain, from the npm package `bunny` 1.0.1) is embedded in the
//! binary. Its three poses are made the same way as the shared test fixture: the head turns 10, 20 and 30
//! degrees about the vertical axis through the neck (pivot `(−1.8, 5.0, 0)`), blended by smooth per-vertex
//! weights, `v + w (R (v − p) + p − v)`.

use crate::error::Result;
use crate::math::{Real, Vec3, rotation, smoothstep};
use crate::mesh::{Animation, Pose};

/// The embedded bunny OBJ (1839 vertices, 3674 triangles, Y up, facing +Z in profile).
pub const BUNNY_OBJ: &[u8] = include_bytes!("../assets/bunny.obj");

/// The neck pivot of the head turn.
pub const PIVOT: [Real; 3] = [-1.8, 5.0, 0.0];

/// The head-turn angles of the poses, in degrees.
pub const ANGLES_DEGREES: [Real; 3] = [10.0, 20.0, 30.0];

/// The smooth head weight of a bunny vertex: a smoothstep across the neck, along the direction that points
/// from the body to the head (42° between −x and +y), 0 on the body and 1 on the head.
pub fn head_weight(v: &Vec3) -> Real {
    let angle: Real = 42.0_f64.to_radians();
    let along = Vec3::new(-angle.cos(), angle.sin(), 0.0);
    let pivot = Vec3::from(PIVOT);
    smoothstep(-1.7, 0.8, along.dot(&(v - pivot)))
}

/// A pose: every vertex moved by its weight towards the rigid turn of `angle_degrees` about the neck.
pub fn head_turn(rest: &[Vec3], weights: &[Real], angle_degrees: Real) -> Vec<Vec3> {
    let r = rotation(Vec3::y(), angle_degrees.to_radians());
    let p = Vec3::from(PIVOT);
    rest.iter().zip(weights).map(|(v, &w)| v + (r * (v - p) + p - v) * w).collect()
}

/// The bunny and its three head-turn poses.
pub fn bunny_animation() -> Result<Animation> {
    let (mesh, _) = crate::io::obj::decode_obj(BUNNY_OBJ, "bunny.obj (built in)", &|_| {
        Err(std::io::ErrorKind::NotFound.into())
    })?;
    let weights: Vec<Real> = mesh.positions().iter().map(head_weight).collect();
    let poses = ANGLES_DEGREES
        .iter()
        .map(|&a| Pose {
            name: format!("head turn {a}°"),
            positions: head_turn(mesh.positions(), &weights, a),
        })
        .collect();
    Animation::new(mesh, poses).map_err(|e| crate::Error::new(crate::ErrorKind::Internal, e.to_string()))
}

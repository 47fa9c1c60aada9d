//! Cameras that orbit a target: the viewer walks around the object about the vertical axis (yaw) and may
//! look from above or below (pitch).

use crate::math::{Real, Vec3, rotation};

/// How points are projected onto the image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// Parallel projection (the paper's analysis assumes it).
    Orthographic,
    /// Pinhole projection with the given vertical field of view, in degrees.
    Perspective {
        /// Vertical field of view, in degrees, in (0, 180).
        fov_degrees: Real,
    },
}

/// A camera looking at `target` from the direction given by yaw and pitch.
///
/// With yaw = pitch = 0 the camera sits on +Z and looks along −Z, Y up (the DESIGN convention). A positive
/// yaw moves the viewer towards +X (a turn about +Y), a positive pitch moves the viewer up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Turn of the viewer about the vertical axis through the target, in degrees.
    pub yaw_degrees: Real,
    /// Elevation of the viewer, in degrees.
    pub pitch_degrees: Real,
    /// The point looked at (the centre of the image).
    pub target: Vec3,
    /// Half the height of the world window seen at the target's depth, in world units.
    pub half_height: Real,
    /// The projection.
    pub projection: Projection,
}

impl Camera {
    /// An orthographic camera that frames a box of half-size `half_height` around `target` from the front.
    pub fn orthographic(target: Vec3, half_height: Real) -> Camera {
        Camera {
            yaw_degrees: 0.0,
            pitch_degrees: 0.0,
            target,
            half_height,
            projection: Projection::Orthographic,
        }
    }

    /// The same camera turned to other angles.
    pub fn with_angles(mut self, yaw_degrees: Real, pitch_degrees: Real) -> Camera {
        self.yaw_degrees = yaw_degrees;
        self.pitch_degrees = pitch_degrees;
        self
    }

    /// The rotation from camera axes (right, up, towards the viewer) to world axes.
    pub fn frame(&self) -> crate::math::Mat3 {
        rotation(Vec3::y(), self.yaw_degrees.to_radians())
            * rotation(Vec3::x(), -self.pitch_degrees.to_radians())
    }

    /// The unit direction from the target towards the viewer, in world axes.
    pub fn view_direction(&self) -> Vec3 {
        self.frame() * Vec3::z()
    }

    /// Distance from the target to the eye of a perspective camera (∞ for orthographic).
    pub fn distance(&self) -> Real {
        match self.projection {
            Projection::Orthographic => Real::INFINITY,
            Projection::Perspective { fov_degrees } => {
                self.half_height / (0.5 * fov_degrees.clamp(1e-3, 179.0).to_radians()).tan()
            }
        }
    }
}

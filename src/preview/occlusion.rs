//! Where a careful viewer sees through the illusion: the smallest viewing angle at which the relief hides
//! part of itself.
//!
//! For a viewer turned by θ towards +x, a surface point is hidden when the surface between it and the viewer
//! rises faster than `cot θ`: `(h(q) − h(p)) / (x_q − x_p) > cot θ` for some `q` on the viewer's side. On the
//! rendered surface (piecewise linear between cell centres) the largest such secant slope is the largest
//! slope between neighbouring cells in that direction (mean value theorem), so the onset angle is
//! `atan(1 / S)` with `S` the largest rising slope towards the viewer. The background plane (height 0
//! around the object) is part of the surface, so hollow parts below it count too.

use crate::heightfield::HeightField;
use crate::math::Real;

/// Onset angles of self-occlusion, in degrees in (0, 90]; 90 means never (the surface does not rise
/// towards that side).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct OcclusionReport {
    /// Viewer turned towards +x (positive yaw).
    pub yaw_positive_degrees: Real,
    /// Viewer turned towards −x (negative yaw).
    pub yaw_negative_degrees: Real,
    /// Viewer raised (positive pitch, towards +y).
    pub pitch_positive_degrees: Real,
    /// Viewer lowered (negative pitch).
    pub pitch_negative_degrees: Real,
    /// The smaller of the two yaw onsets: turn the view further than this about the vertical axis and part of
    /// the relief hides behind itself.
    pub yaw_onset_degrees: Real,
    /// The smaller of the two pitch onsets.
    pub pitch_onset_degrees: Real,
    /// The largest slope (unitless) between neighbouring cells of the surface, background included.
    pub max_slope: Real,
}

fn onset(slope: Real) -> Real {
    if slope > 0.0 { (1.0 / slope).atan().to_degrees() } else { 90.0 }
}

/// The self-occlusion onsets of a height field seen with its background plane.
pub fn occlusion_onset(field: &HeightField) -> OcclusionReport {
    let g = &field.grid;
    let h = |k: usize| if field.mask[k] { field.height[k] } else { 0.0 };
    let (mut right, mut left, mut up, mut down) = (0.0 as Real, 0.0 as Real, 0.0 as Real, 0.0 as Real);
    for i in 0..g.height {
        for j in 0..g.width {
            let a = g.index(i, j);
            if j + 1 < g.width {
                let d = h(a + 1) - h(a);
                right = right.max(d);
                left = left.max(-d);
            }
            if i + 1 < g.height {
                // Row i + 1 is below row i: rising upwards is h(i) − h(i + 1).
                let d = h(a) - h(a + g.width);
                up = up.max(d);
                down = down.max(-d);
            }
        }
    }
    let s = g.cell_size;
    let (right, left, up, down) = (right / s, left / s, up / s, down / s);
    let report = OcclusionReport {
        yaw_positive_degrees: onset(right),
        yaw_negative_degrees: onset(left),
        pitch_positive_degrees: onset(up),
        pitch_negative_degrees: onset(down),
        yaw_onset_degrees: 0.0,
        pitch_onset_degrees: 0.0,
        max_slope: right.max(left).max(up).max(down),
    };
    OcclusionReport {
        yaw_onset_degrees: report.yaw_positive_degrees.min(report.yaw_negative_degrees),
        pitch_onset_degrees: report.pitch_positive_degrees.min(report.pitch_negative_degrees),
        ..report
    }
}

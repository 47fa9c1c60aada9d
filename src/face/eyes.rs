//! Eye-rotation poses: turn the eye regions of a face mesh about estimated eyeball centres.
//!
//! Model frame as the Surrey Face Model: millimetres (or any unit: sizes scale with the
//! inter-ocular distance), +x = the subject's left, +y = up, the face looks along +z.
//!
//! For each eye (its six iBUG landmark vertices, 37–42 or 43–48, in iBUG order round the eye):
//!
//! * **Region**, seen from +z: the landmarks' hexagon grown by [`EYE_FULL_MARGIN_MM`] (weight 1),
//!   then a smoothstep falloff to 0 over [`EYE_RIM_WIDTH_MM`] of xy distance from the hexagon
//!   (both scaled by `IOD / 63 mm`). The weight is multiplied by a depth smoothstep, 0 one eyeball
//!   radius behind the eyeball centre and 1 at the centre's depth, so the back of the head behind
//!   an eye never moves.
//! * **Eyeball centre**: the mean of the six landmarks moved back along −z by the eyeball radius
//!   `12 mm × IOD / 63 mm` (IOD = distance between the two landmark means; 63 mm is a typical adult
//!   inter-ocular distance, 12 mm a typical eyeball radius).
//! * **Pose**: `p' = centre + R_y(w · θ) (p − centre)` — the angle, not the position, is blended,
//!   so the rim follows a smooth weight and the mesh stays continuous.
//!
//! Positive θ turns +z towards +x: the eyes look to the subject's left (the viewer's right).

use nalgebra::{Rotation3, Vector2, Vector3};

use crate::face::error::FaceSpaceError;

/// Margin round the landmark hexagon (seen from +z) inside which an eye vertex turns fully, mm at
/// [`TYPICAL_IOD_MM`].
pub const EYE_FULL_MARGIN_MM: f64 = 1.5;
/// Width of the smooth falloff outside that margin, mm at [`TYPICAL_IOD_MM`].
pub const EYE_RIM_WIDTH_MM: f64 = 12.0;
/// Typical eyeball radius, mm, at [`TYPICAL_IOD_MM`].
pub const EYEBALL_RADIUS_MM: f64 = 12.0;
/// Typical inter-ocular distance (between eye centres), mm.
pub const TYPICAL_IOD_MM: f64 = 63.0;

fn err(s: impl Into<String>) -> FaceSpaceError {
    FaceSpaceError::Argument(s.into())
}

/// The two poses of [`eye_poses`].
#[derive(Debug, Clone, PartialEq)]
pub struct EyePoses {
    /// All vertices, eyes turned by `+angle` about +y (looking to the subject's left).
    pub positive: Vec<[f64; 3]>,
    /// All vertices, eyes turned by `−angle`.
    pub negative: Vec<[f64; 3]>,
    /// Eyeball centres: `[right eye (iBUG 37–42), left eye (43–48)]`.
    pub centres: [[f64; 3]; 2],
    /// Per vertex: the weight of the rotation (0 = fixed, 1 = turns fully).
    pub weights: Vec<f64>,
    /// Per vertex: which eye moves it (0 = right, 1 = left), `None` for fixed vertices.
    pub eye_of: Vec<Option<u8>>,
}

struct Eye {
    c2: Vector2<f64>,
    hex: [Vector2<f64>; 6], // relative to c2
    centre: Vector3<f64>,
}

impl Eye {
    /// Distance (xy) from the hexagon: 0 inside, else to the nearest edge.
    fn outside_distance(&self, p: Vector2<f64>) -> f64 {
        let d = p - self.c2;
        let mut inside = false;
        let mut best = f64::INFINITY;
        for i in 0..6 {
            let (a, b) = (self.hex[i], self.hex[(i + 1) % 6]);
            if (a.y > d.y) != (b.y > d.y) && d.x < a.x + (d.y - a.y) * (b.x - a.x) / (b.y - a.y) {
                inside = !inside;
            }
            let e = b - a;
            let t = ((d - a).dot(&e) / e.norm_squared().max(1e-300)).clamp(0.0, 1.0);
            best = best.min((d - (a + e * t)).norm());
        }
        if inside { 0.0 } else { best }
    }
}

fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Two poses of a mesh with its eyes turned by `±angle_deg` about the vertical axis (see the
/// module documentation). `eye_landmarks`: the vertex indices of iBUG 37–42 (right eye) and 43–48
/// (left eye), in iBUG order round each eye.
pub fn eye_poses(
    vertices: &[[f64; 3]],
    eye_landmarks: ([usize; 6], [usize; 6]),
    angle_deg: f64,
) -> Result<EyePoses, FaceSpaceError> {
    if !angle_deg.is_finite() {
        return Err(err(format!("eye angle {angle_deg} is not finite")));
    }
    if let Some(i) = vertices.iter().position(|p| !p.iter().all(|x| x.is_finite())) {
        return Err(err(format!("vertex {i} is not finite")));
    }
    let idx = [eye_landmarks.0, eye_landmarks.1];
    if let Some(&v) = idx.iter().flatten().find(|&&v| v >= vertices.len()) {
        return Err(err(format!("eye landmark vertex {v} ≥ vertex count {}", vertices.len())));
    }
    let means: Vec<Vector3<f64>> = idx
        .iter()
        .map(|e| e.iter().map(|&v| Vector3::from(vertices[v])).sum::<Vector3<f64>>() / 6.0)
        .collect();
    let iod = (means[1] - means[0]).norm();
    if iod.is_nan() || iod <= 0.0 {
        return Err(err("degenerate eyes: the two eye centres coincide"));
    }
    let unit = iod / TYPICAL_IOD_MM;
    let (radius, full, rim) = (EYEBALL_RADIUS_MM * unit, EYE_FULL_MARGIN_MM * unit, EYE_RIM_WIDTH_MM * unit);
    let mut eyes = Vec::new();
    for (k, e) in idx.iter().enumerate() {
        let c2 = Vector2::new(means[k].x, means[k].y);
        let hex = e.map(|v| Vector2::new(vertices[v][0], vertices[v][1]) - c2);
        let area2: f64 = (0..6).map(|i| hex[i].perp(&hex[(i + 1) % 6])).sum();
        let span = hex.iter().map(|h| h.norm()).fold(0.0, f64::max);
        if area2.abs() <= 1e-9 * span * span || span == 0.0 {
            return Err(err(format!("degenerate eye {k}: its landmarks enclose no area seen from +z")));
        }
        eyes.push(Eye { c2, hex, centre: means[k] - Vector3::z() * radius });
    }
    let n = vertices.len();
    let (mut weights, mut eye_of) = (vec![0.0; n], vec![None; n]);
    for (i, p) in vertices.iter().enumerate() {
        for (k, e) in eyes.iter().enumerate() {
            let dist = e.outside_distance(Vector2::new(p[0], p[1]));
            let w_xy = 1.0 - smoothstep((dist - full) / rim);
            let w_z = smoothstep((p[2] - (e.centre.z - radius)) / radius);
            let w = w_xy * w_z;
            if w > 0.0 && w > weights[i] {
                weights[i] = w;
                eye_of[i] = Some(k as u8);
            }
        }
    }
    let pose = |sign: f64| -> Vec<[f64; 3]> {
        vertices
            .iter()
            .enumerate()
            .map(|(i, &p)| match eye_of[i] {
                Some(k) => {
                    let c = eyes[k as usize].centre;
                    let r = Rotation3::from_axis_angle(
                        &Vector3::y_axis(),
                        sign * weights[i] * angle_deg.to_radians(),
                    );
                    let q = c + r * (Vector3::from(p) - c);
                    [q.x, q.y, q.z]
                }
                None => p,
            })
            .collect()
    };
    let c = |k: usize| [eyes[k].centre.x, eyes[k].centre.y, eyes[k].centre.z];
    Ok(EyePoses { positive: pose(1.0), negative: pose(-1.0), centres: [c(0), c(1)], weights, eye_of })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face::align::umeyama;
    use crate::face::eos::read_morphable_model;

    const RIGHT: [usize; 6] = [177, 172, 191, 181, 173, 174];
    const LEFT: [usize; 6] = [614, 624, 605, 610, 607, 606];

    type Mesh = (Vec<[f64; 3]>, Vec<[u32; 3]>);

    fn mean_face() -> Option<Mesh> {
        let c = [
            std::env::var_os("HOLLOWFACE_SHARED_DATA").map(std::path::PathBuf::from),
            Some(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data")),
            Some("/work/shared/data".into()),
        ];
        let Some(f) = c.into_iter().flatten().map(|d| d.join("sfm/sfm_shape_3448.bin")).find(|f| f.is_file())
        else {
            println!("SKIP: Surrey Face Model data not found (set HOLLOWFACE_SHARED_DATA)");
            return None;
        };
        let fs = read_morphable_model(&std::fs::read(f).unwrap()).unwrap();
        Some((fs.mean_vertices(), fs.triangles.clone()))
    }

    fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
        (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt()
    }

    #[test]
    fn eyes_turn_and_the_rest_stays() {
        let Some((v, tris)) = mean_face() else { return };
        let angle = 12.0;
        let p = eye_poses(&v, (RIGHT, LEFT), angle).unwrap();
        println!("eyeball centres {:?}", p.centres);
        let full: Vec<usize> = (0..v.len()).filter(|&i| p.weights[i] == 1.0).collect();
        let moving = p.eye_of.iter().filter(|e| e.is_some()).count();
        println!("{} vertices turn fully, {moving} move", full.len());
        assert!(full.len() >= 12, "too few full-weight eye vertices");
        // Far vertices (nose tip, chin, mouth corners, ears) do not move at all.
        for far in [114usize, 33, 398, 812, 380, 795] {
            assert_eq!(p.positive[far], v[far]);
            assert_eq!(p.negative[far], v[far]);
        }
        let eye_c = |e: &[usize; 6]| {
            let s = e.iter().fold([0.0; 3], |a, &i| [a[0] + v[i][0], a[1] + v[i][1], a[2] + v[i][2]]);
            [s[0] / 6.0, s[1] / 6.0, s[2] / 6.0]
        };
        let (cr, cl) = (eye_c(&RIGHT), eye_c(&LEFT));
        for (i, (&a, &b)) in v.iter().zip(&p.positive).enumerate() {
            if dist(a, cr).min(dist(a, cl)) > 40.0 {
                assert_eq!(a, b, "vertex {i} far from the eyes moved");
            }
        }
        // The eye landmarks move.
        for &i in RIGHT.iter().chain(&LEFT) {
            assert!(dist(p.positive[i], v[i]) > 0.5, "landmark vertex {i} did not move");
        }
        // The angle is recovered from the full-weight vertices of each eye, with sign.
        for k in 0..2u8 {
            let ids: Vec<usize> = full.iter().copied().filter(|&i| p.eye_of[i] == Some(k)).collect();
            let src: Vec<[f64; 3]> = ids.iter().map(|&i| v[i]).collect();
            for (pose, sign) in [(&p.positive, 1.0), (&p.negative, -1.0)] {
                let dst: Vec<[f64; 3]> = ids.iter().map(|&i| pose[i]).collect();
                let t = umeyama(&src, &dst, None, false).unwrap();
                let r = t.rotation;
                let got = r[(0, 2)].atan2(r[(0, 0)]).to_degrees();
                let tilt = ((r.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees();
                println!("eye {k}, sign {sign}: recovered {got:.6}° (total angle {tilt:.6}°)");
                assert!((got - sign * angle).abs() < 1e-6, "eye {k}: {got} vs {}", sign * angle);
                assert!((tilt - angle).abs() < 1e-6);
                // It turns about the eyeball centre: that point is fixed by the transform.
                let c = p.centres[k as usize];
                assert!(dist(t.apply(c), c) < 1e-6);
            }
        }
        // Smooth falloff: no edge stretches much (a hard region cut-off gave 2.9 mm here at 12°).
        let mut worst: f64 = 0.0;
        for t in &tris {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                let (a, b) = (a as usize, b as usize);
                let l0 = dist(v[a], v[b]);
                let l1 = dist(p.positive[a], p.positive[b]);
                worst = worst.max((l1 - l0).abs());
            }
        }
        println!("largest edge-length change {worst:.3} mm");
        assert!(worst < 2.0, "the falloff is too abrupt: an edge changed by {worst} mm");
    }

    #[test]
    fn eye_poses_refuse_bad_input() {
        let v = vec![[0.0, 0.0, 0.0]; 10];
        let e = eye_poses(&v, ([0, 1, 2, 3, 4, 5], [6, 7, 8, 9, 0, 11]), 10.0).unwrap_err();
        assert!(e.to_string().contains("11"), "{e}");
        let e = eye_poses(&v, ([0, 1, 2, 3, 4, 5], [4, 5, 6, 7, 8, 9]), 10.0).unwrap_err();
        assert!(e.to_string().contains("coincide"), "{e}");
        let e = eye_poses(&v, ([0, 1, 2, 3, 4, 5], [4, 5, 6, 7, 8, 9]), f64::NAN).unwrap_err();
        assert!(e.to_string().contains("not finite"), "{e}");
        // Collinear landmarks: no area.
        let mut w: Vec<[f64; 3]> = (0..12).map(|i| [i as f64, 0.0, 0.0]).collect();
        w[11] = [30.0, 0.0, 0.0];
        let e = eye_poses(&w, ([0, 1, 2, 3, 4, 5], [6, 7, 8, 9, 10, 11]), 10.0).unwrap_err();
        assert!(e.to_string().contains("no area"), "{e}");
    }
}

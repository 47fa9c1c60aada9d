//! Portraits (the paper's Fig. 1 and §5: "where 3D models are unavailable, 2D pictures can be used"): a
//! face space fitted to a picture's landmarks becomes a textured face standing on the picture's plane, and
//! its expressions (and eye turns) become the example poses of the usual pipeline.
//!
//! Coordinates: the scene is in picture pixels, x to the right from the picture's left edge, y up from its
//! bottom edge, z towards the viewer; the picture itself is the background plane.

use crate::error::{Error, ErrorKind, Result};
use crate::face::align::LandmarkMap;
use crate::face::eyes::eye_poses;
use crate::face::fit2d::{LandmarkFit, LandmarkFitOptions, fit_landmarks};
use crate::face::{Expression, FaceSpace};
use crate::math::{Real, Vec3};
use crate::mesh::{Animation, Material, Mesh, MeshParts, Pose, Texture};

/// Which example poses a portrait gets.
#[derive(Clone, Debug, PartialEq)]
pub struct PortraitPoses {
    /// Expressions added to the fitted face, each a pose: `(name, weight)` (the smile is `happiness`). The
    /// weight is added to the picture's own (fitted) expression: `happiness +1` on a face fitted with
    /// anger 1.04 is that anger with the smile on top.
    pub expressions: Vec<(String, Real)>,
    /// Eyes that follow you: two poses with the eyes turned by ± this angle about their centres, degrees.
    pub eye_angle_deg: Option<Real>,
}

/// One expression of the face space and its fitted weight in the picture.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FittedExpression {
    /// The expression's name (a PCA expression model's components are named by their index).
    pub name: String,
    /// Its coefficient (a blendshape weight ≥ 0, or a PCA coefficient in standard deviations).
    pub weight: Real,
}

/// Rest-expression weights below this (in absolute value) are not named as what the picture shows.
pub const SHOWN_EXPRESSION_MIN: Real = 0.05;

/// A face space fitted to a picture and placed in its frame.
#[derive(Clone, Debug)]
pub struct PortraitFit {
    /// The landmark fit (camera, coefficients, reprojection errors in pixels).
    pub fit: LandmarkFit,
    /// The rest expression, what the picture shows: the expressions the fit gave a weight of at least
    /// [`SHOWN_EXPRESSION_MIN`] in absolute value, the largest first (fitted jointly with the identity,
    /// `fit.expression`). The poses add their expressions on top of it.
    pub rest_expression: Vec<FittedExpression>,
    /// The fitted face's vertices in the picture's frame (pixels, y up, z towards the viewer).
    pub face: Vec<Vec3>,
    /// The poses' faces in the same frame, with their names.
    pub poses: Vec<(String, Vec<Vec3>)>,
    /// The eye poses alone (for a flat print with only the eyes raised), when asked for.
    pub eye_poses: Vec<(String, Vec<Vec3>)>,
    /// Distance between the eye centres (iBUG 37–42 and 43–48) in the picture, pixels.
    pub inter_ocular_px: Real,
    /// Millimetres of the face space per picture pixel.
    pub mm_per_px: Real,
}

/// Fits the face space to 68 iBUG landmarks of a `width × height` picture (pixels, y down) and builds the
/// poses' faces in the picture's frame.
#[allow(clippy::too_many_arguments)]
pub fn fit_portrait(
    space: &FaceSpace,
    map: &LandmarkMap,
    contours: Option<(&[u32], &[u32])>,
    points: &[[Real; 2]],
    height: usize,
    poses: &PortraitPoses,
    options: &LandmarkFitOptions,
) -> Result<PortraitFit> {
    let face_err = |what: &str, e: crate::face::FaceSpaceError| {
        Error::new(ErrorKind::InvalidOptions, format!("{what}: {e}"))
    };
    let fit = fit_landmarks(space, map, contours, points, options)
        .map_err(|e| face_err("fitting the face to the landmarks", e))?;
    let cam = &fit.camera;
    let h = height as Real;
    // Image u = s (R p).x + tx, v = ty − s (R p).y; the frame has y up from the bottom edge: y = h − v.
    let place = |p: &[Real; 3]| {
        let q = cam.rotation * nalgebra::Vector3::new(p[0], p[1], p[2]) * cam.scale;
        Vec3::new(q.x + cam.tx, q.y + h - cam.ty, q.z)
    };
    let instance =
        |beta: &[Real]| space.instance(&fit.shape, beta).map_err(|e| face_err("the fitted face", e));
    let base = instance(&fit.expression)?;
    let face: Vec<Vec3> = base.iter().map(place).collect();
    let names: Vec<String> = match &space.expression {
        Some(Expression::Blendshapes(b)) => b.iter().map(|s| s.name.clone()).collect(),
        Some(Expression::Pca(p)) => (0..p.num_components()).map(|k| k.to_string()).collect(),
        None => Vec::new(),
    };
    let rest_expression = shown_expressions(&names, &fit.expression);
    let mut out = Vec::new();
    for (name, weight) in &poses.expressions {
        let k = names.iter().position(|n| n == name).ok_or_else(|| {
            Error::new(
                ErrorKind::InvalidOptions,
                if names.is_empty() {
                    format!(
                        "the expression `{name}` needs a face space with expressions (give --blendshapes)"
                    )
                } else {
                    format!("the face space has no expression `{name}`: use one of {}", names.join(", "))
                },
            )
        })?;
        let mut beta = fit.expression.clone();
        beta.resize(names.len(), 0.0);
        beta[k] += weight;
        out.push((format!("{name} {weight:+}"), instance(&beta)?.iter().map(place).collect()));
    }
    let mut eyes = Vec::new();
    if let Some(angle) = poses.eye_angle_deg {
        let vertex = |ib: usize| {
            fit.landmark_vertices.get(ib - 1).copied().flatten().map(|v| v as usize).ok_or_else(|| {
                Error::new(
                    ErrorKind::InvalidOptions,
                    format!("the landmark map has no vertex for eye landmark {ib}"),
                )
            })
        };
        let mut right = [0usize; 6];
        let mut left = [0usize; 6];
        for k in 0..6 {
            right[k] = vertex(37 + k)?;
            left[k] = vertex(43 + k)?;
        }
        let e = eye_poses(&base, (right, left), angle).map_err(|e| face_err("turning the eyes", e))?;
        for (name, v) in
            [(format!("eyes {angle:+}°"), e.positive), (format!("eyes {:+}°", -angle), e.negative)]
        {
            eyes.push((name, v.iter().map(place).collect::<Vec<Vec3>>()));
        }
        out.extend(eyes.iter().cloned());
    }
    if out.is_empty() {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            "a portrait needs at least one pose: the smile (--smile), another expression, or the eyes (--eyes)",
        ));
    }
    let centre = |r: std::ops::Range<usize>| {
        let n = r.len() as Real;
        r.fold([0.0, 0.0], |a, k| [a[0] + points[k][0] / n, a[1] + points[k][1] / n])
    };
    let (a, b) = (centre(36..42), centre(42..48));
    let inter_ocular_px = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    Ok(PortraitFit {
        mm_per_px: 1.0 / cam.scale,
        fit,
        rest_expression,
        face,
        poses: out,
        eye_poses: eyes,
        inter_ocular_px,
    })
}

/// The named expressions with a weight of at least [`SHOWN_EXPRESSION_MIN`] in absolute value, the
/// largest first (ties in the face space's order).
fn shown_expressions(names: &[String], weights: &[Real]) -> Vec<FittedExpression> {
    let mut shown: Vec<FittedExpression> = names
        .iter()
        .zip(weights)
        .filter(|(_, w)| w.abs() >= SHOWN_EXPRESSION_MIN)
        .map(|(name, &weight)| FittedExpression { name: name.clone(), weight })
        .collect();
    shown.sort_by(|a, b| b.weight.abs().total_cmp(&a.weight.abs()));
    shown
}

/// What a fitted rest expression shows, in words: `anger 1.04`, `anger 1.04 and sadness 0.20`, or
/// `no expression` (every weight under [`SHOWN_EXPRESSION_MIN`]).
pub fn describe_expression(shown: &[FittedExpression]) -> String {
    let parts: Vec<String> = shown.iter().map(|e| format!("{} {:.2}", e.name, e.weight)).collect();
    match parts.as_slice() {
        [] => "no expression".to_string(),
        [one] => one.clone(),
        [first @ .., last] => format!("{} and {last}", first.join(", ")),
    }
}

/// A portrait's scene: the textured face on the picture's plane, and its poses.
#[derive(Clone, Debug)]
pub struct PortraitScene {
    /// The rest mesh (the face's vertices first, then the 4 corners of the picture) and the poses.
    pub animation: Animation,
    /// Vertices of the face (the first ones of the mesh, in the face space's order).
    pub face_vertex_count: usize,
    /// Height of the background plane (the picture) in the scene.
    pub plane_z: Real,
}

/// Builds the scene: `face` and each pose's face are the face space's vertices already placed in the
/// picture's frame (pixels, y up, z towards the viewer), `triangles` the face space's. The picture is a
/// rectangle just behind the face, so the face rises from the painting; both are textured with the picture
/// by projection (the face is seen exactly as the camera saw it).
pub fn portrait_scene(
    picture: &Texture,
    face: &[Vec3],
    triangles: &[[u32; 3]],
    poses: Vec<(String, Vec<Vec3>)>,
) -> Result<PortraitScene> {
    let n = face.len();
    let (w, h) = (picture.width() as Real, picture.height() as Real);
    if triangles.iter().any(|t| t.iter().any(|&i| i as usize >= n)) {
        return Err(Error::new(ErrorKind::InvalidMesh, "the face's triangles name missing vertices"));
    }
    // The picture lies just behind the whole face, so that no part of the face sinks into it (a turned or
    // tilted face reaches further back at its rim on one side).
    let plane_z = face.iter().map(|p| p.z).fold(Real::INFINITY, Real::min);
    let mut positions = face.to_vec();
    positions.extend([
        Vec3::new(0.0, 0.0, plane_z),
        Vec3::new(w, 0.0, plane_z),
        Vec3::new(w, h, plane_z),
        Vec3::new(0.0, h, plane_z),
    ]);
    let mut all = triangles.to_vec();
    let c = n as u32;
    all.push([c, c + 1, c + 2]);
    all.push([c, c + 2, c + 3]);
    // Texture coordinates by projection (OBJ convention: v = 0 at the bottom, which is y = 0 here).
    let uv = |p: &Vec3| [(p.x / w) as f32, (p.y / h) as f32];
    let corner_uv = all.iter().flat_map(|t| t.map(|i| uv(&positions[i as usize]))).collect();
    let material = Material { name: "picture".into(), diffuse: [0.8; 3], texture: Some(picture.clone()) };
    let rest = Mesh::new(MeshParts {
        positions,
        triangles: all.clone(),
        corner_uv,
        triangle_materials: vec![0; all.len()],
        materials: vec![material],
        ..MeshParts::default()
    })
    .map_err(|e| Error::new(ErrorKind::InvalidMesh, format!("the portrait's mesh: {e}")))?;
    let mut out = Vec::new();
    for (name, p) in poses {
        if p.len() != n {
            return Err(Error::new(ErrorKind::Internal, "a portrait pose has another vertex count"));
        }
        let mut positions = p;
        positions.extend_from_slice(&rest.positions()[n..]);
        out.push(Pose { name, positions });
    }
    let animation =
        Animation::new(rest, out).map_err(|e| Error::new(ErrorKind::PoseMismatch, e.to_string()))?;
    Ok(PortraitScene { animation, face_vertex_count: n, plane_z })
}

/// Checks landmarks against a picture: the count, finite values, inside the picture.
pub fn check_landmarks(
    points: &[[Real; 2]],
    width: usize,
    height: usize,
    expected: usize,
    name: &str,
) -> Result<()> {
    if points.len() != expected {
        return Err(Error::new(
            ErrorKind::Parse,
            format!(
                "{name} has {} points but the iBUG layout has {expected} (points 1 to {expected} of a face)",
                points.len()
            ),
        ));
    }
    for (k, p) in points.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite())
            || p[0] < 0.0
            || p[1] < 0.0
            || p[0] > width as Real
            || p[1] > height as Real
        {
            return Err(Error::new(
                ErrorKind::Parse,
                format!(
                    "{name}: point {} ({}, {}) lies outside the {width} × {height} picture: are the landmarks for another image?",
                    k + 1,
                    p[0],
                    p[1]
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_face_stands_on_the_textured_picture() {
        let picture = Texture::new(4, 2, vec![[10, 20, 30]; 8]).unwrap();
        // A small tent: a rim at z = 1, a peak at z = 3.
        let face = vec![
            Vec3::new(1.0, 0.5, 1.0),
            Vec3::new(3.0, 0.5, 1.0),
            Vec3::new(2.0, 1.5, 1.0),
            Vec3::new(2.0, 0.8, 3.0),
        ];
        let tris = [[0, 1, 3], [1, 2, 3], [2, 0, 3]];
        let moved: Vec<Vec3> = face.iter().map(|p| p + Vec3::new(0.0, 0.0, 0.1)).collect();
        let scene = portrait_scene(&picture, &face, &tris, vec![("up".into(), moved)]).unwrap();
        assert_eq!(scene.plane_z, 1.0);
        let lower: Vec<Vec3> = face.iter().map(|p| p - Vec3::new(0.0, 0.0, 0.5 * (p.x - 1.0))).collect();
        // A tilted face: the picture goes behind its lowest point, so no part of the face sinks into it.
        let tilted = portrait_scene(&picture, &lower, &tris, vec![]).unwrap();
        assert_eq!(tilted.plane_z, 0.0);
        assert!(lower.iter().all(|p| p.z >= tilted.plane_z));
        let rest = scene.animation.rest();
        assert_eq!(rest.vertex_count(), 8);
        assert_eq!(rest.triangle_count(), 5);
        assert!(rest.has_texture());
        // The picture's corners do not move in the poses.
        let pose = &scene.animation.poses()[0];
        assert_eq!(&pose.positions[4..], &rest.positions()[4..]);
        assert_eq!(rest.albedo_at(3, [1.0, 0.0, 0.0]).unwrap(), [10.0 / 255.0, 20.0 / 255.0, 30.0 / 255.0]);
    }

    #[test]
    fn the_shown_expression_is_named_largest_first() {
        let names: Vec<String> = ["anger", "happiness", "sadness"].iter().map(|s| s.to_string()).collect();
        let shown = shown_expressions(&names, &[0.2, 0.01, 1.04]);
        assert_eq!(shown.iter().map(|e| e.name.as_str()).collect::<Vec<_>>(), ["sadness", "anger"]);
        assert_eq!(describe_expression(&shown), "sadness 1.04 and anger 0.20");
        assert_eq!(describe_expression(&shown[1..]), "anger 0.20");
        assert_eq!(describe_expression(&shown_expressions(&names, &[0.0; 3])), "no expression");
        // A PCA model's negative coefficients count by their size.
        let three = shown_expressions(&names, &[-0.5, 0.3, 0.1]);
        assert_eq!(describe_expression(&three), "anger -0.50, happiness 0.30 and sadness 0.10");
    }

    #[test]
    fn landmarks_must_fit_the_picture() {
        let ok = vec![[1.0, 1.0]; 68];
        assert!(check_landmarks(&ok, 10, 10, 68, "a.pts").is_ok());
        let e = check_landmarks(&ok[..67], 10, 10, 68, "a.pts").unwrap_err().to_string();
        assert!(e.contains("67 points"), "{e}");
        let mut out = ok.clone();
        out[5] = [20.0, 1.0];
        let e = check_landmarks(&out, 10, 10, 68, "a.pts").unwrap_err().to_string();
        assert!(e.contains("point 6") && e.contains("outside"), "{e}");
    }
}

//! Portraits (the paper's Fig. 1 and §5: "where 3D models are unavailable, 2D pictures can be used"): a
//! face space fitted to a picture's landmarks becomes a textured face standing on the picture's plane, and
//! its expressions (and eye turns) become the example poses of the usual pipeline.
//!
//! Coordinates: the scene is in picture pixels, x to the right from the picture's left edge, y up from its
//! bottom edge, z towards the viewer; the picture itself is the background plane.

use crate::error::{Error, ErrorKind, Result};
use crate::math::{Real, Vec3};
use crate::mesh::{Animation, Material, Mesh, MeshParts, Pose, Texture};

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
/// rectangle behind the face at the height of the face's rim, so the face rises from the painting; both are
/// textured with the picture by projection (the face is seen exactly as the camera saw it).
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
    // The rim: vertices on edges used by one triangle.
    let mut count = std::collections::HashMap::new();
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_insert(0u32) += 1;
        }
    }
    let mut rim: Vec<Real> = count
        .iter()
        .filter(|(_, c)| **c == 1)
        .flat_map(|((a, b), _)| [face[*a as usize].z, face[*b as usize].z])
        .collect();
    if rim.is_empty() {
        rim = face.iter().map(|p| p.z).collect();
    }
    rim.sort_by(|a, b| a.total_cmp(b));
    let plane_z = rim[rim.len() / 2];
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

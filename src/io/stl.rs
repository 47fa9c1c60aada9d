//! Binary STL output through `stl_io`.

use crate::error::{Error, ErrorKind, Result};
use crate::solid::Solid;

/// Encodes a solid as binary STL (f32 coordinates, unit normals from the winding).
pub fn encode_stl(solid: &Solid) -> Result<Vec<u8>> {
    let triangles: Vec<stl_io::Triangle> = solid
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| solid.positions[i as usize]);
            let n = (b - a).cross(&(c - a)).try_normalize(0.0).unwrap_or_default();
            let v = |p: crate::math::Vec3| stl_io::Vertex::new([p.x as f32, p.y as f32, p.z as f32]);
            stl_io::Triangle {
                normal: stl_io::Normal::new([n.x as f32, n.y as f32, n.z as f32]),
                vertices: [v(a), v(b), v(c)],
            }
        })
        .collect();
    let mut out = Vec::with_capacity(84 + 50 * triangles.len());
    stl_io::write_stl(&mut out, triangles.iter())
        .map_err(|e| Error::with_source(ErrorKind::Internal, "stl encoding failed", e))?;
    Ok(out)
}

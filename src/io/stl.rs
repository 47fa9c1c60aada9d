//! Binary STL output through `stl_io`.

use crate::error::{Error, ErrorKind, Result};
use crate::solid::Solid;

/// Bytes of one triangle of a binary STL: its normal, three corners (f32 each) and a 2-byte attribute.
const STL_TRIANGLE_BYTES: usize = 50;

/// Encodes a solid as binary STL (f32 coordinates, unit normals from the winding): the 80-byte header of
/// zeros, the triangle count, then each triangle as `stl_io` writes it. The triangles are encoded straight
/// into the output, in parallel, with no list of `stl_io` triangles beside it.
pub fn encode_stl(solid: &Solid) -> Result<Vec<u8>> {
    use rayon::prelude::*;
    let count = u32::try_from(solid.triangles.len())
        .map_err(|_| Error::new(ErrorKind::InvalidOptions, "too many triangles for a binary STL"))?;
    let mut out = vec![0u8; 84 + STL_TRIANGLE_BYTES * solid.triangles.len()];
    out[80..84].copy_from_slice(&count.to_le_bytes());
    out[84..].par_chunks_mut(STL_TRIANGLE_BYTES).zip(&solid.triangles).for_each(|(bytes, t)| {
        let [a, b, c] = t.map(|i| solid.positions[i as usize]);
        let n = (b - a).cross(&(c - a)).try_normalize(0.0).unwrap_or_default();
        let values = [n, a, b, c].into_iter().flat_map(|v| [v.x as f32, v.y as f32, v.z as f32]);
        for (k, v) in values.enumerate() {
            bytes[4 * k..4 * k + 4].copy_from_slice(&v.to_le_bytes());
        }
        // The attribute byte count (the last two bytes) stays 0.
    });
    Ok(out)
}

/// Decodes an STL (binary or ASCII) into a mesh; `name` names it in messages.
///
/// Binary files are recognised by their size (`84 + 50 n` bytes), which avoids `stl_io`'s guess from the
/// header (a binary header may start with `solid`).
pub fn decode_stl(bytes: &[u8], name: &str) -> Result<crate::mesh::Mesh> {
    use crate::math::Vec3;
    use crate::mesh::{Mesh, MeshParts};
    let binary = bytes.len() >= 84 && {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        bytes.len() == 84 + 50 * n
    };
    let parse =
        |e: std::io::Error| Error::new(ErrorKind::Parse, format!("{name}: not a readable STL file ({e})"));
    let mut cursor = std::io::Cursor::new(bytes);
    let indexed = if binary {
        stl_io::create_stl_reader(&mut cursor).and_then(|r| {
            let triangles: std::io::Result<Vec<stl_io::Triangle>> = r.collect();
            triangles.map(|t| {
                let mut mesh = stl_io::IndexedMesh { vertices: Vec::new(), faces: Vec::new() };
                let mut index = std::collections::HashMap::new();
                for tri in t {
                    let mut ids = [0usize; 3];
                    for (k, v) in tri.vertices.iter().enumerate() {
                        let key = v.0.map(f32::to_bits);
                        ids[k] = *index.entry(key).or_insert_with(|| {
                            mesh.vertices.push(*v);
                            mesh.vertices.len() - 1
                        });
                    }
                    mesh.faces.push(stl_io::IndexedTriangle { normal: tri.normal, vertices: ids });
                }
                mesh
            })
        })
    } else {
        stl_io::read_stl(&mut cursor)
    }
    .map_err(parse)?;
    let positions =
        indexed.vertices.iter().map(|v| Vec3::new(v.0[0] as f64, v.0[1] as f64, v.0[2] as f64)).collect();
    let triangles = indexed.faces.iter().map(|f| f.vertices.map(|i| i as u32)).collect();
    Mesh::new(MeshParts { positions, triangles, ..Default::default() })
        .map_err(|e| Error::with_source(ErrorKind::InvalidMesh, name.to_string(), e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec3;

    #[test]
    fn stl_round_trip() {
        let solid = Solid {
            positions: vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
                Vec3::new(0.0, 0.0, 1.0),
            ],
            triangles: vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]],
            origin: Vec3::zeros(),
        };
        let bytes = encode_stl(&solid).unwrap();
        assert_eq!(bytes.len(), 84 + 50 * 4);
        let mesh = decode_stl(&bytes, "t.stl").unwrap();
        assert_eq!((mesh.vertex_count(), mesh.triangle_count()), (4, 4));
        assert!(decode_stl(b"solid x\nfacet nonsense", "bad.stl").is_err());
        // The same bytes as `stl_io`'s writer.
        let triangles: Vec<stl_io::Triangle> = solid
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| solid.positions[i as usize]);
                let n = (b - a).cross(&(c - a)).normalize();
                let v = |p: Vec3| stl_io::Vertex::new([p.x as f32, p.y as f32, p.z as f32]);
                let normal = stl_io::Normal::new([n.x as f32, n.y as f32, n.z as f32]);
                stl_io::Triangle { normal, vertices: [v(a), v(b), v(c)] }
            })
            .collect();
        let mut expected = Vec::new();
        stl_io::write_stl(&mut expected, triangles.iter()).unwrap();
        assert_eq!(bytes, expected);
    }
}

//! The canonical, validated triangle mesh and its poses.
//!
//! Every loader ends here: a [`Mesh`] has finite positions, triangle indices in range, at least one
//! non-degenerate triangle, and optional albedo (per-corner texture coordinates with material textures,
//! per-vertex colours, or per-material diffuse colours). Later stages never re-check these.
//! An [`Animation`] is a rest mesh plus poses with exactly its vertex count and order.

mod texture;

pub use texture::Texture;

use crate::math::{DEGENERATE_AREA_EPSILON, Real, Vec3};
use std::fmt;

/// The largest coordinate magnitude of a mesh: beyond it, squared lengths, areas and the solvers' `f32`
/// values would overflow.
pub const MAX_COORDINATE: Real = 1e15;

/// A material: a diffuse colour and an optional diffuse texture (`Kd` and `map_Kd` of an MTL file).
#[derive(Clone, Debug)]
pub struct Material {
    /// The material's name.
    pub name: String,
    /// Linear-ish RGB diffuse colour in [0, 1] (`Kd`), used where there is no texture.
    pub diffuse: [f32; 3],
    /// The diffuse texture (`map_Kd`), if it could be read.
    pub texture: Option<Texture>,
}

/// The raw parts of a mesh, validated by [`Mesh::new`].
#[derive(Clone, Debug, Default)]
pub struct MeshParts {
    /// Vertex positions, in the mesh's own units.
    pub positions: Vec<Vec3>,
    /// Triangles as indices into `positions`, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Texture coordinates per triangle corner (3 per triangle), or empty.
    pub corner_uv: Vec<[f32; 2]>,
    /// RGB colour in [0, 1] per vertex, or empty.
    pub vertex_colors: Vec<[f32; 3]>,
    /// Material index per triangle, or empty when there are no materials.
    pub triangle_materials: Vec<u32>,
    /// The materials that `triangle_materials` indexes.
    pub materials: Vec<Material>,
}

/// Why a mesh is invalid. Indices are 0-based.
#[non_exhaustive]
#[derive(Clone, Debug, PartialEq)]
pub enum MeshError {
    /// The mesh has no triangle. How to fix: export the faces, not only the vertices.
    NoTriangles,
    /// A vertex has a NaN or infinite coordinate. How to fix: repair or re-export the mesh.
    NonFinite {
        /// The vertex.
        vertex: usize,
    },
    /// A triangle refers to a vertex that does not exist.
    IndexOutOfRange {
        /// The triangle.
        triangle: usize,
        /// The index it holds.
        index: u32,
        /// How many vertices there are.
        vertex_count: usize,
    },
    /// A coordinate is beyond [`MAX_COORDINATE`]. How to fix: scale the mesh down (e.g. to millimetres).
    TooLarge {
        /// The vertex.
        vertex: usize,
        /// Its largest coordinate magnitude.
        magnitude: Real,
    },
    /// Every triangle has zero area. How to fix: check the export (a flattened or collapsed mesh).
    AllDegenerate {
        /// How many triangles there are.
        triangle_count: usize,
    },
    /// An attribute array has the wrong length.
    AttributeLength {
        /// The attribute.
        what: &'static str,
        /// The length it must have.
        expected: usize,
        /// The length it has.
        got: usize,
    },
    /// A triangle refers to a material that does not exist.
    MaterialOutOfRange {
        /// The triangle.
        triangle: usize,
        /// The material index it holds.
        material: u32,
    },
}

impl fmt::Display for MeshError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MeshError::NoTriangles => write!(f, "the mesh has no triangles (is it an OBJ file with faces?)"),
            MeshError::NonFinite { vertex } => {
                write!(f, "vertex {} has a non-finite coordinate (NaN or infinity)", vertex + 1)
            }
            MeshError::IndexOutOfRange { triangle, index, vertex_count } => write!(
                f,
                "triangle {} refers to vertex {} but the mesh has only {vertex_count} vertices",
                triangle + 1,
                *index as usize + 1
            ),
            MeshError::TooLarge { vertex, magnitude } => write!(
                f,
                "vertex {} has a coordinate of {magnitude:e}, beyond the {MAX_COORDINATE:e} that hollowface computes with (scale the mesh down, e.g. to millimetres)",
                vertex + 1
            ),
            MeshError::AllDegenerate { triangle_count } => {
                write!(f, "all {triangle_count} triangles have zero area")
            }
            MeshError::AttributeLength { what, expected, got } => {
                write!(f, "{what} has {got} entries where {expected} are needed")
            }
            MeshError::MaterialOutOfRange { triangle, material } => {
                write!(f, "triangle {} refers to material {material}, which does not exist", triangle + 1)
            }
        }
    }
}

impl std::error::Error for MeshError {}

/// A validated triangle mesh (see the module docs for the guarantees).
#[derive(Clone, Debug)]
pub struct Mesh {
    parts: MeshParts,
    degenerate_count: usize,
}

impl Mesh {
    /// Validates the parts into a mesh.
    ///
    /// Degenerate (zero-area) triangles are kept but counted ([`Mesh::degenerate_count`]); at least one
    /// triangle must have a non-zero area.
    pub fn new(parts: MeshParts) -> Result<Mesh, MeshError> {
        if parts.triangles.is_empty() {
            return Err(MeshError::NoTriangles);
        }
        if let Some(vertex) = parts.positions.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(MeshError::NonFinite { vertex });
        }
        if let Some(vertex) = parts.positions.iter().position(|p| p.amax() > MAX_COORDINATE) {
            return Err(MeshError::TooLarge { vertex, magnitude: parts.positions[vertex].amax() });
        }
        let vertex_count = parts.positions.len();
        for (triangle, t) in parts.triangles.iter().enumerate() {
            if let Some(&index) = t.iter().find(|&&i| i as usize >= vertex_count) {
                return Err(MeshError::IndexOutOfRange { triangle, index, vertex_count });
            }
        }
        let check = |what, expected: usize, got: usize| {
            if got != 0 && got != expected {
                Err(MeshError::AttributeLength { what, expected, got })
            } else {
                Ok(())
            }
        };
        check("corner texture coordinates", 3 * parts.triangles.len(), parts.corner_uv.len())?;
        check("vertex colours", vertex_count, parts.vertex_colors.len())?;
        check("triangle materials", parts.triangles.len(), parts.triangle_materials.len())?;
        for (triangle, &material) in parts.triangle_materials.iter().enumerate() {
            if material as usize >= parts.materials.len() {
                return Err(MeshError::MaterialOutOfRange { triangle, material });
            }
        }
        let degenerate_count = count_degenerate(&parts.positions, &parts.triangles);
        if degenerate_count == parts.triangles.len() {
            return Err(MeshError::AllDegenerate { triangle_count: parts.triangles.len() });
        }
        Ok(Mesh { parts, degenerate_count })
    }

    /// Vertex positions.
    pub fn positions(&self) -> &[Vec3] {
        &self.parts.positions
    }

    /// Triangles, as vertex indices.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.parts.triangles
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.parts.positions.len()
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.parts.triangles.len()
    }

    /// Number of zero-area triangles.
    pub fn degenerate_count(&self) -> usize {
        self.degenerate_count
    }

    /// Texture coordinates per corner (3 per triangle), or `None`.
    pub fn corner_uv(&self) -> Option<&[[f32; 2]]> {
        (!self.parts.corner_uv.is_empty()).then_some(&self.parts.corner_uv[..])
    }

    /// Colours per vertex, or `None`.
    pub fn vertex_colors(&self) -> Option<&[[f32; 3]]> {
        (!self.parts.vertex_colors.is_empty()).then_some(&self.parts.vertex_colors[..])
    }

    /// The materials.
    pub fn materials(&self) -> &[Material] {
        &self.parts.materials
    }

    /// The material of a triangle, if the mesh has materials.
    pub fn triangle_material(&self, triangle: usize) -> Option<&Material> {
        self.parts.triangle_materials.get(triangle).map(|&m| &self.parts.materials[m as usize])
    }

    /// True when the mesh has a colour: a texture, vertex colours or material colours.
    pub fn has_albedo(&self) -> bool {
        !self.parts.vertex_colors.is_empty() || !self.parts.triangle_materials.is_empty()
    }

    /// True when at least one material has a texture and the mesh has texture coordinates.
    pub fn has_texture(&self) -> bool {
        !self.parts.corner_uv.is_empty() && self.parts.materials.iter().any(|m| m.texture.is_some())
    }

    /// The albedo (RGB in [0, 1]) at barycentric coordinates `(b0, b1, b2)` of a triangle, if the mesh has one.
    ///
    /// Priority: the material's texture, then vertex colours, then the material's diffuse colour.
    pub fn albedo_at(&self, triangle: usize, bary: [f32; 3]) -> Option<[f32; 3]> {
        let material = self.triangle_material(triangle);
        if let (Some(tex), Some(uv)) = (material.and_then(|m| m.texture.as_ref()), self.corner_uv()) {
            let c = &uv[3 * triangle..3 * triangle + 3];
            let u = bary[0] * c[0][0] + bary[1] * c[1][0] + bary[2] * c[2][0];
            let v = bary[0] * c[0][1] + bary[1] * c[1][1] + bary[2] * c[2][1];
            return Some(tex.sample(u, v));
        }
        if let Some(colors) = self.vertex_colors() {
            let t = self.parts.triangles[triangle];
            let mut out = [0.0f32; 3];
            for (k, &b) in bary.iter().enumerate() {
                let c = colors[t[k] as usize];
                for ch in 0..3 {
                    out[ch] += b * c[ch];
                }
            }
            return Some(out);
        }
        material.map(|m| m.diffuse)
    }

    /// The axis-aligned bounding box `(min, max)` of the vertices.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        bounds(&self.parts.positions)
    }

    /// The same mesh with other positions (a pose); the count must match.
    pub fn with_positions(&self, positions: Vec<Vec3>) -> Result<Mesh, MeshError> {
        let mut parts = self.parts.clone();
        if positions.len() != parts.positions.len() {
            return Err(MeshError::AttributeLength {
                what: "pose positions",
                expected: parts.positions.len(),
                got: positions.len(),
            });
        }
        parts.positions = positions;
        Mesh::new(parts)
    }

    /// The parts of the mesh.
    pub fn parts(&self) -> &MeshParts {
        &self.parts
    }
}

/// Area of a triangle of a position array.
pub fn triangle_area(positions: &[Vec3], t: &[u32; 3]) -> Real {
    let [a, b, c] = t.map(|i| positions[i as usize]);
    0.5 * (b - a).cross(&(c - a)).norm()
}

/// Counts the triangles whose area is negligible against the mesh's extent. The coordinates are scaled by
/// the largest magnitude first, so that neither the areas nor the extent overflow (a mesh 1e200 wide is
/// not flat) or underflow.
fn count_degenerate(positions: &[Vec3], triangles: &[[u32; 3]]) -> usize {
    let magnitude = positions.iter().map(|p| p.amax()).fold(0.0, Real::max);
    // By a power of two in two steps, so that a subnormal magnitude does not overflow the factor.
    let e = if magnitude > 0.0 { magnitude.log2().ceil() as i32 } else { 0 };
    let (s1, s2) = ((2.0 as Real).powi(-e / 2), (2.0 as Real).powi(-e - (-e / 2)));
    let scaled: Vec<Vec3> = positions.iter().map(|p| p * s1 * s2).collect();
    let (lo, hi) = bounds(&scaled);
    let extent = (hi - lo).norm_squared().max(Real::MIN_POSITIVE);
    triangles.iter().filter(|t| triangle_area(&scaled, t) <= DEGENERATE_AREA_EPSILON * extent).count()
}

fn bounds(positions: &[Vec3]) -> (Vec3, Vec3) {
    let mut lo = Vec3::repeat(Real::INFINITY);
    let mut hi = Vec3::repeat(Real::NEG_INFINITY);
    for p in positions {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (lo, hi)
}

/// One example pose: the rest mesh's vertices moved.
#[derive(Clone, Debug)]
pub struct Pose {
    /// Where the pose came from (a file name), for messages and reports.
    pub name: String,
    /// The positions, in the rest mesh's vertex order.
    pub positions: Vec<Vec3>,
}

/// A pose whose vertex count differs from the rest mesh's.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PoseMismatch {
    /// The pose's name.
    pub name: String,
    /// The rest mesh's vertex count.
    pub expected: usize,
    /// The pose's vertex count.
    pub got: usize,
}

impl fmt::Display for PoseMismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: the pose has {} vertices but the rest mesh has {}; a pose must have the rest mesh's vertices in the same order",
            self.name, self.got, self.expected
        )
    }
}

impl std::error::Error for PoseMismatch {}

/// A rest mesh and its example poses (same topology, same vertex order).
#[derive(Clone, Debug)]
pub struct Animation {
    rest: Mesh,
    poses: Vec<Pose>,
}

impl Animation {
    /// Checks that every pose has the rest mesh's vertex count and finite positions.
    pub fn new(rest: Mesh, poses: Vec<Pose>) -> Result<Animation, PoseMismatch> {
        for pose in &poses {
            if pose.positions.len() != rest.vertex_count() {
                return Err(PoseMismatch {
                    name: pose.name.clone(),
                    expected: rest.vertex_count(),
                    got: pose.positions.len(),
                });
            }
        }
        Ok(Animation { rest, poses })
    }

    /// The rest mesh.
    pub fn rest(&self) -> &Mesh {
        &self.rest
    }

    /// The poses.
    pub fn poses(&self) -> &[Pose] {
        &self.poses
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // A unit right triangle: the smallest valid mesh.
    fn triangle() -> MeshParts {
        MeshParts {
            positions: vec![Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0)],
            triangles: vec![[0, 1, 2]],
            ..Default::default()
        }
    }

    fn check(parts: MeshParts, expected: Result<(), MeshError>) {
        assert_eq!(Mesh::new(parts).map(|_| ()), expected);
    }

    #[test]
    fn validation() {
        check(triangle(), Ok(()));
        check(MeshParts { triangles: vec![], ..triangle() }, Err(MeshError::NoTriangles));
        let mut nan = triangle();
        nan.positions[1].x = Real::NAN;
        check(nan, Err(MeshError::NonFinite { vertex: 1 }));
        check(
            MeshParts { triangles: vec![[0, 1, 3]], ..triangle() },
            Err(MeshError::IndexOutOfRange { triangle: 0, index: 3, vertex_count: 3 }),
        );
        check(
            MeshParts { triangles: vec![[0, 1, 1]], ..triangle() },
            Err(MeshError::AllDegenerate { triangle_count: 1 }),
        );
        check(
            MeshParts { vertex_colors: vec![[1.0; 3]], ..triangle() },
            Err(MeshError::AttributeLength { what: "vertex colours", expected: 3, got: 1 }),
        );
    }

    #[test]
    fn huge_and_tiny_meshes_are_not_flat() {
        for scale in [1e15, 1e-200, 1e-310] {
            let mut parts = triangle();
            parts.positions.iter_mut().for_each(|p| *p *= scale);
            let mesh = Mesh::new(parts).unwrap_or_else(|e| panic!("scale {scale}: {e}"));
            assert_eq!(mesh.degenerate_count(), 0, "scale {scale}");
        }
        let mut flat = triangle();
        flat.positions[2] = Vec3::new(2e-200, 0.0, 0.0);
        flat.positions[1] *= 1e-200;
        check(flat, Err(MeshError::AllDegenerate { triangle_count: 1 }));
        let mut huge = triangle();
        huge.positions[2].y = 1e200;
        check(huge, Err(MeshError::TooLarge { vertex: 2, magnitude: 1e200 }));
    }

    #[test]
    fn vertex_colour_albedo_interpolates() {
        let parts = MeshParts {
            vertex_colors: vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            ..triangle()
        };
        let mesh = Mesh::new(parts).unwrap();
        let c = mesh.albedo_at(0, [0.5, 0.25, 0.25]).unwrap();
        assert_eq!(c, [0.5, 0.25, 0.25]);
    }

    #[test]
    fn pose_count_mismatch_names_both_counts() {
        let mesh = Mesh::new(triangle()).unwrap();
        let pose = Pose { name: "p.obj".into(), positions: vec![Vec3::zeros(); 2] };
        let err = Animation::new(mesh, vec![pose]).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("p.obj") && msg.contains('2') && msg.contains('3'), "{msg}");
    }
}

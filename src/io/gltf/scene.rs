//! The scene of a checked glTF document: the node hierarchy, each mesh primitive as a part, the materials,
//! the clips, and the merged mesh's surface.

use super::{Primitive, SceneReader, check_type, read_uri};
use crate::animation::{
    Channel, Clip, Interpolation, Mat4, Node, Part, Property, Rig, Sampler, Skin, Transform,
};
use crate::io::obj::ResourceReader;
use crate::math::{Real, Vec3};
use crate::mesh::{Material, MeshParts, Texture};
use crate::{Error, ErrorKind, Result, Warning};
use gltf::Semantic;
use gltf::accessor::{DataType as D, Dimensions};
use gltf::mesh::Mode;
use nalgebra::{Quaternion, UnitQuaternion};

type Buffers<'b> = &'b [Vec<u8>];
/// One JOINTS_n/WEIGHTS_n set: four joints and four weights per vertex.
type Influences = (Vec<[u16; 4]>, Vec<[f32; 4]>);

impl SceneReader<'_> {
    fn bad(&self, message: impl std::fmt::Display) -> Error {
        Error::new(ErrorKind::Parse, format!("{}: {message}", self.name))
    }

    fn warn(&mut self, message: impl std::fmt::Display) {
        self.warnings.push(Warning::new("gltf", format!("{}: {message}", self.name)));
    }

    /// The rig and the merged surface.
    pub(super) fn read(&mut self, read_resource: ResourceReader) -> Result<(Rig, MeshParts)> {
        let doc = self.doc;
        let scene = doc
            .default_scene()
            .or_else(|| doc.scenes().next())
            .ok_or_else(|| self.bad("the file has no scene; export the scene with its meshes"))?;
        let (nodes, order, map) = self.nodes(&scene)?;
        let mut rig = Rig { nodes, ..Default::default() };
        let materials = self.materials(read_resource);
        let mut prims = Vec::new();
        for (index, node) in order.iter().enumerate() {
            let Some(mesh) = node.mesh() else { continue };
            let skin = node.skin().map(|s| self.skin(&s, &map)).transpose()?;
            let mesh_name = mesh.name().map(str::to_string).unwrap_or_else(|| format!("{}", mesh.index()));
            for prim in mesh.primitives() {
                let what = format!("mesh `{mesh_name}`, primitive {}", prim.index());
                let defaults =
                    node.weights().or(mesh.weights()).map(|w| w.iter().map(|&x| x as Real).collect());
                let set = prim
                    .material()
                    .pbr_metallic_roughness()
                    .base_color_texture()
                    .map_or(0, |t| t.tex_coord());
                if let Some(p) = self.primitive(&prim, &what, index, defaults, skin.as_ref(), set)? {
                    prims.push(p);
                }
            }
        }
        if prims.is_empty() {
            return Err(self.bad("the scene has no triangle mesh; export the character's mesh with it"));
        }
        let (global, _) = rig.node_state(None, 0.0);
        let flips: Vec<bool> = prims
            .iter()
            .map(|p| {
                p.part.skin.is_none() && global[p.part.node].fixed_view::<3, 3>(0, 0).determinant() < 0.0
            })
            .collect();
        let surface = surface(&prims, &flips, materials);
        rig.parts = prims.into_iter().map(|p| p.part).collect();
        rig.clips = self.clips(&map, &rig)?;
        Ok((rig, surface))
    }

    /// The scene's nodes depth first from its roots, with the `gltf` nodes in the same order and the map
    /// from the file's node indices to ours.
    #[allow(clippy::type_complexity)]
    fn nodes<'d>(
        &self,
        scene: &gltf::Scene<'d>,
    ) -> Result<(Vec<Node>, Vec<gltf::Node<'d>>, Vec<Option<usize>>)> {
        let mut map = vec![None; self.doc.nodes().count()];
        let (mut nodes, mut order) = (Vec::new(), Vec::new());
        let mut stack: Vec<(gltf::Node, Option<usize>)> = scene.nodes().map(|n| (n, None)).collect();
        stack.reverse();
        while let Some((n, parent)) = stack.pop() {
            if map[n.index()].is_some() {
                return Err(self.bad(format!(
                    "node {} is reached twice in the scene's hierarchy (a cycle, or a node with two parents)",
                    n.index()
                )));
            }
            map[n.index()] = Some(nodes.len());
            stack.extend(n.children().map(|c| (c, Some(nodes.len()))).collect::<Vec<_>>().into_iter().rev());
            nodes.push(node_of(&n, parent));
            order.push(n);
        }
        Ok((nodes, order, map))
    }

    /// A skin's joints (as our node indices) and inverse bind matrices.
    fn skin(&self, skin: &gltf::Skin, map: &[Option<usize>]) -> Result<(Vec<usize>, Vec<Mat4>)> {
        let mut joints = Vec::new();
        for j in skin.joints() {
            joints.push(map[j.index()].ok_or_else(|| {
                self.bad(format!("skin {}: joint node {} is not in the scene", skin.index(), j.index()))
            })?);
        }
        let Some(accessor) = skin.inverse_bind_matrices() else {
            return Ok((joints.clone(), vec![Mat4::identity(); joints.len()]));
        };
        let what = format!("skin {}: inverse bind matrices", skin.index());
        check_type(&accessor, &what, &[D::F32], Dimensions::Mat4).map_err(|e| self.bad(e))?;
        let buffers: Buffers = self.buffers;
        let reader = skin.reader(|b| Some(&buffers[b.index()][..]));
        let matrices: Vec<Mat4> = reader
            .read_inverse_bind_matrices()
            .ok_or_else(|| self.bad(format!("{what} could not be read")))?
            .map(|m| Mat4::from_fn(|r, c| m[c][r] as Real))
            .collect();
        if matrices.len() < joints.len() {
            return Err(self.bad(format!("{what}: {} for {} joints", matrices.len(), joints.len())));
        }
        Ok((joints, matrices[..skin.joints().count()].to_vec()))
    }

    /// One primitive as a part (`None`, with a warning, for points and lines).
    fn primitive(
        &mut self,
        prim: &gltf::Primitive,
        what: &str,
        node: usize,
        defaults: Option<Vec<Real>>,
        skin: Option<&(Vec<usize>, Vec<Mat4>)>,
        uv_set: u32,
    ) -> Result<Option<Primitive>> {
        if matches!(prim.mode(), Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip) {
            self.warn(format!("{what} is made of {:?}, not triangles; it is left out", prim.mode()));
            return Ok(None);
        }
        let buffers: Buffers = self.buffers;
        let reader = prim.reader(|b| Some(&buffers[b.index()][..]));
        let unread = |attribute: &str| self.bad(format!("{what}: {attribute} could not be read"));
        let position =
            prim.get(&Semantic::Positions).ok_or_else(|| self.bad(format!("{what} has no POSITION")))?;
        check_type(&position, &format!("{what}: POSITION"), &[D::F32], Dimensions::Vec3)
            .map_err(|e| self.bad(e))?;
        let positions: Vec<Vec3> =
            reader.read_positions().ok_or_else(|| unread("POSITION"))?.map(vec3).collect();
        let n = positions.len();
        let indices: Vec<u32> = match prim.indices() {
            Some(a) => {
                let types = [D::U8, D::U16, D::U32];
                check_type(&a, &format!("{what}: indices"), &types, Dimensions::Scalar)
                    .map_err(|e| self.bad(e))?;
                reader.read_indices().ok_or_else(|| unread("the indices"))?.into_u32().collect()
            }
            None => (0..n as u32).collect(),
        };
        if let Some(i) = indices.iter().find(|&&i| i as usize >= n) {
            return Err(self.bad(format!("{what}: index {i}, but the primitive has {n} vertices")));
        }
        let uv = match prim.get(&Semantic::TexCoords(uv_set)) {
            Some(a) => {
                let name = format!("{what}: TEXCOORD_{uv_set}");
                check_type(&a, &name, &[D::U8, D::U16, D::F32], Dimensions::Vec2).map_err(|e| self.bad(e))?;
                let it = reader.read_tex_coords(uv_set).ok_or_else(|| unread("TEXCOORD"))?.into_f32();
                Some(self.sized(it.map(|[u, v]| [u, 1.0 - v]).collect(), n, &name)?)
            }
            None => None,
        };
        let colors = self.colors(prim, what, n)?;
        let targets = self.targets(prim, what, n)?;
        let default_weights = defaults.unwrap_or_else(|| vec![0.0; targets.len()]);
        if default_weights.len() != targets.len() {
            return Err(self.bad(format!(
                "{what}: {} default morph weights for {} morph targets",
                default_weights.len(),
                targets.len()
            )));
        }
        let skin = match skin {
            Some((joints, inverse_bind)) => {
                let (stride, vertex_joints, vertex_weights) = self.influences(prim, what, n)?;
                Some(Skin {
                    joints: joints.clone(),
                    inverse_bind: inverse_bind.clone(),
                    stride,
                    vertex_joints,
                    vertex_weights,
                })
            }
            None => None,
        };
        let part = Part { node, positions, targets, default_weights, skin };
        let material = prim.material().index();
        Ok(Some(Primitive { part, triangles: triangles_of(prim.mode(), &indices), uv, colors, material }))
    }

    /// An attribute read with one entry per vertex, or an error naming it.
    fn sized<T>(&self, values: Vec<T>, n: usize, what: &str) -> Result<Vec<T>> {
        if values.len() != n {
            return Err(self.bad(format!("{what} has {} entries for {n} vertices", values.len())));
        }
        Ok(values)
    }

    fn colors(&self, prim: &gltf::Primitive, what: &str, n: usize) -> Result<Option<Vec<[f32; 3]>>> {
        let buffers: Buffers = self.buffers;
        let reader = prim.reader(|b| Some(&buffers[b.index()][..]));
        let Some(a) = prim.get(&Semantic::Colors(0)) else { return Ok(None) };
        let name = format!("{what}: COLOR_0");
        let types = [D::U8, D::U16, D::F32];
        check_type(&a, &name, &types, Dimensions::Vec3)
            .or_else(|_| check_type(&a, &name, &types, Dimensions::Vec4))
            .map_err(|e| self.bad(e))?;
        let it = reader.read_colors(0).ok_or_else(|| self.bad(format!("{name} could not be read")))?;
        Ok(Some(self.sized(it.into_rgb_f32().map(|c| c.map(linear_to_srgb)).collect(), n, &name)?))
    }

    fn targets(&self, prim: &gltf::Primitive, what: &str, n: usize) -> Result<Vec<Vec<Vec3>>> {
        let buffers: Buffers = self.buffers;
        let reader = prim.reader(|b| Some(&buffers[b.index()][..]));
        for (k, target) in prim.morph_targets().enumerate() {
            if let Some(a) = target.positions() {
                let name = format!("{what}: morph target {k}'s POSITION");
                check_type(&a, &name, &[D::F32], Dimensions::Vec3).map_err(|e| self.bad(e))?;
            }
        }
        let mut targets = Vec::new();
        for (k, (positions, _, _)) in reader.read_morph_targets().enumerate() {
            let deltas: Vec<Vec3> = positions.map(|p| p.map(vec3).collect()).unwrap_or_default();
            if !deltas.is_empty() && deltas.len() != n {
                return Err(self.bad(format!(
                    "{what}: morph target {k} has {} positions for {n} vertices",
                    deltas.len()
                )));
            }
            targets.push(deltas);
        }
        Ok(targets)
    }

    /// The joints and weights of each vertex (all JOINTS_n/WEIGHTS_n sets), the weights normalised.
    fn influences(
        &self,
        prim: &gltf::Primitive,
        what: &str,
        n: usize,
    ) -> Result<(usize, Vec<u16>, Vec<f32>)> {
        let buffers: Buffers = self.buffers;
        let reader = prim.reader(|b| Some(&buffers[b.index()][..]));
        let mut sets: Vec<Influences> = Vec::new();
        let mut s = 0;
        while let (Some(ja), Some(wa)) = (prim.get(&Semantic::Joints(s)), prim.get(&Semantic::Weights(s))) {
            let (jn, wn) = (format!("{what}: JOINTS_{s}"), format!("{what}: WEIGHTS_{s}"));
            check_type(&ja, &jn, &[D::U8, D::U16], Dimensions::Vec4).map_err(|e| self.bad(e))?;
            check_type(&wa, &wn, &[D::U8, D::U16, D::F32], Dimensions::Vec4).map_err(|e| self.bad(e))?;
            let j = reader
                .read_joints(s)
                .ok_or_else(|| self.bad(format!("{jn} could not be read")))?
                .into_u16()
                .collect();
            let w = reader
                .read_weights(s)
                .ok_or_else(|| self.bad(format!("{wn} could not be read")))?
                .into_f32()
                .collect();
            sets.push((self.sized(j, n, &jn)?, self.sized(w, n, &wn)?));
            s += 1;
        }
        if sets.is_empty() {
            return Err(self.bad(format!("{what} is on a skinned node but has no JOINTS_0 and WEIGHTS_0")));
        }
        let stride = 4 * sets.len();
        let (mut joints, mut weights) = (Vec::with_capacity(n * stride), Vec::with_capacity(n * stride));
        for v in 0..n {
            let start = weights.len();
            for (j, w) in &sets {
                joints.extend_from_slice(&j[v]);
                weights.extend(w[v].iter().map(|&x| if x.is_finite() { x.max(0.0) } else { 0.0 }));
            }
            let sum: f32 = weights[start..].iter().sum();
            if sum > 0.0 {
                weights[start..].iter_mut().for_each(|x| *x /= sum);
            }
        }
        Ok((stride, joints, weights))
    }

    /// The materials: base-colour factor (to sRGB) and texture, decoded once per image.
    fn materials(&mut self, read: ResourceReader) -> Vec<Material> {
        let mut images: Vec<Option<Option<Texture>>> = vec![None; self.doc.images().count()];
        let mut out = Vec::new();
        for m in self.doc.materials() {
            let pbr = m.pbr_metallic_roughness();
            let f = pbr.base_color_factor();
            let texture = pbr.base_color_texture().and_then(|info| {
                let image = info.texture().source();
                images[image.index()].get_or_insert_with(|| self.texture(&image, read)).clone()
            });
            let name = m.name().map(str::to_string).unwrap_or_else(|| format!("material {}", out.len()));
            out.push(Material { name, diffuse: [f[0], f[1], f[2]].map(linear_to_srgb), texture });
        }
        out
    }

    fn texture(&mut self, image: &gltf::Image, read: ResourceReader) -> Option<Texture> {
        let bytes = match image.source() {
            gltf::image::Source::View { view, .. } => {
                Ok(self.buffers[view.buffer().index()][view.offset()..view.offset() + view.length()].to_vec())
            }
            gltf::image::Source::Uri { uri, .. } => {
                read_uri(uri, self.name, &format!("image {}", image.index()), read)
            }
        };
        match bytes.and_then(|b| crate::io::image::decode_texture(&b)) {
            Ok(t) => Some(t),
            Err(e) => {
                self.warn(format!("image {} is not used as a texture ({e})", image.index()));
                None
            }
        }
    }

    /// The clips, their channels on nodes of the scene.
    fn clips(&mut self, map: &[Option<usize>], rig: &Rig) -> Result<Vec<Clip>> {
        let mut clips = Vec::new();
        for anim in self.doc.animations() {
            let name =
                anim.name().map(str::to_string).unwrap_or_else(|| format!("animation {}", anim.index()));
            let mut channels = Vec::new();
            for (c, channel) in anim.channels().enumerate() {
                let what = format!("animation `{name}`, channel {c}");
                if let Some(ch) = self.channel(&channel, &what, map, rig)? {
                    channels.push(ch);
                }
            }
            clips.push(Clip { name, channels });
        }
        Ok(clips)
    }

    fn channel(
        &mut self,
        channel: &gltf::animation::Channel,
        what: &str,
        map: &[Option<usize>],
        rig: &Rig,
    ) -> Result<Option<Channel>> {
        use gltf::animation::Property as P;
        let Some(node) = map[channel.target().node().index()] else {
            self.warn(format!(
                "{what} animates node {}, which is not in the scene; it is ignored",
                channel.target().node().index()
            ));
            return Ok(None);
        };
        let any = [D::F32, D::I8, D::U8, D::I16, D::U16];
        let targets = rig.parts.iter().find(|p| p.node == node).map_or(0, |p| p.targets.len());
        let (property, types, dims, width): (Property, &[D], Dimensions, usize) =
            match channel.target().property() {
                P::Translation => (Property::Translation, &[D::F32], Dimensions::Vec3, 3),
                P::Rotation => (Property::Rotation, &any, Dimensions::Vec4, 4),
                P::Scale => (Property::Scale, &[D::F32], Dimensions::Vec3, 3),
                P::MorphTargetWeights => (Property::Weights, &any, Dimensions::Scalar, targets),
            };
        if width == 0 {
            self.warn(format!(
                "{what} animates the morph weights of a node without morph targets; it is ignored"
            ));
            return Ok(None);
        }
        let sampler = channel.sampler();
        check_type(&sampler.input(), &format!("{what}: key times"), &[D::F32], Dimensions::Scalar)
            .map_err(|e| self.bad(e))?;
        check_type(&sampler.output(), &format!("{what}: values"), types, dims).map_err(|e| self.bad(e))?;
        let buffers: Buffers = self.buffers;
        let reader = channel.reader(|b| Some(&buffers[b.index()][..]));
        let unread = || self.bad(format!("{what} could not be read"));
        let times: Vec<Real> = reader.read_inputs().ok_or_else(unread)?.map(|t| t as Real).collect();
        use gltf::animation::util::ReadOutputs as O;
        let mut values: Vec<Real> = match reader.read_outputs().ok_or_else(unread)? {
            O::Translations(it) | O::Scales(it) => it.flatten().map(|x| x as Real).collect(),
            O::Rotations(r) => r.into_f32().flatten().map(|x| x as Real).collect(),
            O::MorphTargetWeights(w) => w.into_f32().map(|x| x as Real).collect(),
        };
        let interpolation = match sampler.interpolation() {
            gltf::animation::Interpolation::Step => Interpolation::Step,
            gltf::animation::Interpolation::Linear => Interpolation::Linear,
            gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
        };
        if property == Property::Rotation && interpolation != Interpolation::CubicSpline {
            values.chunks_mut(4).for_each(normalise_quaternion);
        }
        let sampler = Sampler::new(times, values, width, interpolation)
            .map_err(|e| self.bad(format!("{what}: {e}")))?;
        Ok(Some(Channel { node, property, sampler }))
    }
}

fn normalise_quaternion(q: &mut [Real]) {
    let norm = q.iter().map(|x| x * x).sum::<Real>().sqrt();
    if norm > 0.0 && norm.is_finite() {
        q.iter_mut().for_each(|x| *x /= norm);
    }
}

fn vec3(p: [f32; 3]) -> Vec3 {
    Vec3::new(p[0] as Real, p[1] as Real, p[2] as Real)
}

/// A rotation from glTF's x, y, z, w (normalised; the identity for a zero or non-finite one).
fn unit_quaternion(r: [f32; 4]) -> UnitQuaternion<Real> {
    let q = Quaternion::new(r[3] as Real, r[0] as Real, r[1] as Real, r[2] as Real);
    if q.norm() > 1e-12 && q.coords.iter().all(|c| c.is_finite()) {
        UnitQuaternion::from_quaternion(q)
    } else {
        UnitQuaternion::identity()
    }
}

fn node_of(n: &gltf::Node, parent: Option<usize>) -> Node {
    let (t, r, s) = n.transform().decomposed();
    let trs = (vec3(t), unit_quaternion(r), vec3(s));
    let transform = match n.transform() {
        gltf::scene::Transform::Matrix { matrix } => {
            Transform::Matrix(Mat4::from_fn(|r, c| matrix[c][r] as Real))
        }
        gltf::scene::Transform::Decomposed { .. } => {
            Transform::Trs { translation: trs.0, rotation: trs.1, scale: trs.2 }
        }
    };
    let name = n.name().map(str::to_string).unwrap_or_else(|| format!("node {}", n.index()));
    Node { name, parent, transform, trs }
}

/// Triangles of a primitive's index list: as they are, or from a strip or a fan (the spec's corner order),
/// without the triangles that repeat a vertex (a strip's joins).
pub(super) fn triangles_of(mode: Mode, indices: &[u32]) -> Vec<[u32; 3]> {
    let n = indices.len();
    let tris: Vec<[u32; 3]> = match mode {
        Mode::TriangleStrip => (0..n.saturating_sub(2))
            .map(|i| [indices[i], indices[i + 1 + i % 2], indices[i + 2 - i % 2]])
            .collect(),
        Mode::TriangleFan => {
            (0..n.saturating_sub(2)).map(|i| [indices[i + 1], indices[i + 2], indices[0]]).collect()
        }
        _ => indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
    };
    tris.into_iter().filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2]).collect()
}

/// sRGB encoding of a linear colour channel in [0, 1].
fn linear_to_srgb(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 }
}

/// The merged mesh's triangles (offset per part, reversed where a part's node mirrors it), corner texture
/// coordinates where a material has a texture, vertex colours and materials.
fn surface(prims: &[Primitive], flips: &[bool], mut materials: Vec<Material>) -> MeshParts {
    let textured =
        prims.iter().any(|p| p.material.is_some_and(|m| materials[m].texture.is_some()) && p.uv.is_some());
    let with_materials = prims.iter().any(|p| p.material.is_some());
    let with_colors = prims.iter().any(|p| p.colors.is_some());
    let default_material = materials.len() as u32;
    if with_materials && prims.iter().any(|p| p.material.is_none()) {
        materials.push(Material { name: "default".into(), diffuse: [1.0; 3], texture: None });
    }
    let mut parts =
        MeshParts { materials: if with_materials { materials } else { Vec::new() }, ..Default::default() };
    let mut offset = 0u32;
    for (p, &flip) in prims.iter().zip(flips) {
        for t in &p.triangles {
            let t = if flip { [t[0], t[2], t[1]] } else { *t };
            parts.triangles.push(t.map(|i| i + offset));
            if textured {
                parts
                    .corner_uv
                    .extend(t.iter().map(|&i| p.uv.as_ref().map_or([0.0; 2], |uv| uv[i as usize])));
            }
            if with_materials {
                parts.triangle_materials.push(p.material.map_or(default_material, |m| m as u32));
            }
        }
        let n = p.part.positions.len();
        if with_colors {
            match &p.colors {
                Some(c) => parts.vertex_colors.extend_from_slice(c),
                None => parts.vertex_colors.extend(std::iter::repeat_n([1.0; 3], n)),
            }
        }
        offset += n as u32;
    }
    parts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_and_fans() {
        // A strip of four corners: two triangles, the second turned to keep the winding.
        assert_eq!(triangles_of(Mode::TriangleStrip, &[0, 1, 2, 3]), vec![[0, 1, 2], [1, 3, 2]]);
        assert_eq!(triangles_of(Mode::TriangleFan, &[0, 1, 2, 3]), vec![[1, 2, 0], [2, 3, 0]]);
        // A strip's degenerate join is dropped.
        assert_eq!(triangles_of(Mode::TriangleStrip, &[0, 1, 2, 2, 3]).len(), 1);
        assert!(triangles_of(Mode::Triangles, &[0, 1]).is_empty());
    }
}

//! Animation clips evaluated on the CPU: a node hierarchy, meshes placed on its nodes (morph targets and
//! skins), and clips of keyframed channels, turned into posed vertex positions in the rest mesh's order.
//!
//! This is the deformation model of glTF 2.0 (specification §3.5 nodes, §3.7.2.2 morph targets, §3.7.3
//! skins, §3.11 animations): a node's local matrix is `T · R · S` (or its own matrix), a global matrix is
//! its parent's global times its local one; a mesh is first morphed (`base + Σ wᵢ · targetᵢ`), then either
//! placed by its node's global matrix or skinned, `Σ wⱼ · global(jointⱼ) · inverseBind(jointⱼ)`, in which
//! case the spec has the mesh node's own transform ignored.
//!
//! The [`Rig`] is plain data, filled by a reader (`io::gltf`) and checked by [`Rig::check`]; evaluating it
//! never fails.

mod choose;
mod sampler;

pub use choose::{PoseChoice, choose_poses};
pub use sampler::{Interpolation, Sampler};

use crate::math::{Real, Vec3};
use nalgebra::{Matrix4, Quaternion, UnitQuaternion};
use rayon::prelude::*;

/// A 4 × 4 matrix of node and joint transforms (column vectors: `p' = M p`).
pub type Mat4 = Matrix4<Real>;

/// A node's local transform.
#[derive(Clone, Debug)]
pub enum Transform {
    /// A matrix (a node that no channel animates may have any affine matrix).
    Matrix(Mat4),
    /// Translation, rotation (unit quaternion), scale: `T · R · S`.
    Trs {
        /// The translation.
        translation: Vec3,
        /// The rotation.
        rotation: UnitQuaternion<Real>,
        /// The scale per axis.
        scale: Vec3,
    },
}

impl Transform {
    /// The local matrix.
    pub fn matrix(&self) -> Mat4 {
        match self {
            Transform::Matrix(m) => *m,
            Transform::Trs { translation, rotation, scale } => trs_matrix(translation, rotation, scale),
        }
    }
}

fn trs_matrix(t: &Vec3, r: &UnitQuaternion<Real>, s: &Vec3) -> Mat4 {
    let mut m = r.to_homogeneous();
    for c in 0..3 {
        for row in 0..3 {
            m[(row, c)] *= s[c];
        }
    }
    m[(0, 3)] = t.x;
    m[(1, 3)] = t.y;
    m[(2, 3)] = t.z;
    m
}

/// A node of the hierarchy.
#[derive(Clone, Debug)]
pub struct Node {
    /// The node's name, for messages.
    pub name: String,
    /// The parent node, if any.
    pub parent: Option<usize>,
    /// The local transform when no channel animates it.
    pub transform: Transform,
    /// The node's TRS, animated channels replacing their parts (a matrix node's decomposition).
    pub trs: (Vec3, UnitQuaternion<Real>, Vec3),
}

/// The joints of a skin and each vertex's influences on them.
#[derive(Clone, Debug)]
pub struct Skin {
    /// The joints, as node indices.
    pub joints: Vec<usize>,
    /// One inverse bind matrix per joint.
    pub inverse_bind: Vec<Mat4>,
    /// Influences per vertex (a multiple of 4: the JOINTS_n/WEIGHTS_n sets).
    pub stride: usize,
    /// `stride` joint indices (into `joints`) per vertex.
    pub vertex_joints: Vec<u16>,
    /// `stride` weights per vertex, normalised to sum 1 where their sum is positive.
    pub vertex_weights: Vec<f32>,
}

/// One placed mesh primitive (or several of one mesh, merged): its vertices, morph targets and skin.
#[derive(Clone, Debug)]
pub struct Part {
    /// The node that places it (and whose `weights` channels morph it).
    pub node: usize,
    /// The base positions, in the mesh's own space.
    pub positions: Vec<Vec3>,
    /// Morph targets: one position offset per vertex each (possibly empty: the target moves no position).
    pub targets: Vec<Vec<Vec3>>,
    /// The morph weights without animation (`node.weights`, else `mesh.weights`, else zeros).
    pub default_weights: Vec<Real>,
    /// The skin, if the node has one.
    pub skin: Option<Skin>,
}

/// What a channel animates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Property {
    /// The node's translation (3 numbers).
    Translation,
    /// The node's rotation, a unit quaternion x, y, z, w.
    Rotation,
    /// The node's scale (3 numbers).
    Scale,
    /// The morph weights of the node's mesh (one per target).
    Weights,
}

/// One animated property of one node.
#[derive(Clone, Debug)]
pub struct Channel {
    /// The node.
    pub node: usize,
    /// The property.
    pub property: Property,
    /// Its keys.
    pub sampler: Sampler,
}

/// A named animation clip.
#[derive(Clone, Debug)]
pub struct Clip {
    /// The clip's name (`animation N` for an unnamed one).
    pub name: String,
    /// Its channels.
    pub channels: Vec<Channel>,
}

impl Clip {
    /// The first and last key time over all channels, in seconds (`(0, 0)` for a clip without channels).
    pub fn range(&self) -> (Real, Real) {
        let keys = self.channels.iter().map(|c| c.sampler.times());
        let lo = keys.clone().map(|t| t[0]).fold(Real::INFINITY, Real::min);
        let hi = keys.map(|t| t[t.len() - 1]).fold(Real::NEG_INFINITY, Real::max);
        if lo.is_finite() { (lo, hi) } else { (0.0, 0.0) }
    }

    /// Every channel's key times, sorted, without repeats.
    pub fn key_times(&self) -> Vec<Real> {
        let mut times: Vec<Real> =
            self.channels.iter().flat_map(|c| c.sampler.times().iter().copied()).collect();
        times.sort_by(Real::total_cmp);
        times.dedup();
        times
    }
}

/// A scene: nodes (parents before children), the parts placed on them, and the clips.
///
/// Vertex `k` of the evaluated positions is vertex `k` of the parts laid end to end.
#[derive(Clone, Debug, Default)]
pub struct Rig {
    /// The nodes, every parent before its children.
    pub nodes: Vec<Node>,
    /// The mesh parts, in scene order.
    pub parts: Vec<Part>,
    /// The animation clips.
    pub clips: Vec<Clip>,
}

/// What is wrong with a rig (a reader's bug or a bad file: the reader adds the file's name).
pub type RigError = String;

impl Rig {
    /// The number of vertices of all parts together.
    pub fn vertex_count(&self) -> usize {
        self.parts.iter().map(|p| p.positions.len()).sum()
    }

    /// Checks every index and size that evaluation relies on.
    pub fn check(&self) -> Result<(), RigError> {
        let n = self.nodes.len();
        for (i, node) in self.nodes.iter().enumerate() {
            if node.parent.is_some_and(|p| p >= i) {
                return Err(format!("node {i} comes before its parent"));
            }
        }
        for (i, part) in self.parts.iter().enumerate() {
            check_part(part, n).map_err(|e| format!("mesh part {i}: {e}"))?;
        }
        for clip in &self.clips {
            for c in &clip.channels {
                let width = match c.property {
                    Property::Translation | Property::Scale => 3,
                    Property::Rotation => 4,
                    Property::Weights => self.target_count(c.node).unwrap_or(0),
                };
                if c.node >= n || c.sampler.width() != width {
                    return Err(format!(
                        "animation `{}`: a {:?} channel of node {} has {} numbers per key where {width} are needed",
                        clip.name,
                        c.property,
                        c.node,
                        c.sampler.width()
                    ));
                }
            }
        }
        Ok(())
    }

    /// The morph target count of the parts on a node, if any part is there.
    fn target_count(&self, node: usize) -> Option<usize> {
        self.parts.iter().find(|p| p.node == node).map(|p| p.targets.len())
    }

    /// The global matrix of every node at time `t` of `clip` (`None`: the nodes' own transforms), and each
    /// node's animated morph weights (empty where no channel sets them).
    pub fn node_state(&self, clip: Option<&Clip>, t: Real) -> (Vec<Mat4>, Vec<Vec<Real>>) {
        let mut trs: Vec<Option<(Vec3, UnitQuaternion<Real>, Vec3)>> = vec![None; self.nodes.len()];
        let mut weights = vec![Vec::new(); self.nodes.len()];
        let mut buffer = [0.0; 4];
        for c in clip.iter().flat_map(|c| &c.channels) {
            if c.property == Property::Weights {
                weights[c.node] = vec![0.0; c.sampler.width()];
                c.sampler.sample(t, false, &mut weights[c.node]);
                continue;
            }
            let value = &mut buffer[..c.sampler.width()];
            c.sampler.sample(t, c.property == Property::Rotation, value);
            let entry = trs[c.node].get_or_insert(self.nodes[c.node].trs);
            match c.property {
                Property::Translation => entry.0 = Vec3::new(value[0], value[1], value[2]),
                Property::Rotation => {
                    let q = Quaternion::new(value[3], value[0], value[1], value[2]);
                    entry.1 = UnitQuaternion::from_quaternion(q);
                }
                _ => entry.2 = Vec3::new(value[0], value[1], value[2]),
            }
        }
        let mut global: Vec<Mat4> = Vec::with_capacity(self.nodes.len());
        for (i, node) in self.nodes.iter().enumerate() {
            let local = match &trs[i] {
                Some((t, r, s)) => trs_matrix(t, r, s),
                None => node.transform.matrix(),
            };
            global.push(match node.parent {
                Some(p) => global[p] * local,
                None => local,
            });
        }
        (global, weights)
    }

    /// The posed positions of every vertex at time `t` of `clip`, or without animation for `None`.
    pub fn evaluate(&self, clip: Option<&Clip>, t: Real) -> Vec<Vec3> {
        let (global, animated) = self.node_state(clip, t);
        let mut out = Vec::with_capacity(self.vertex_count());
        for part in &self.parts {
            let w = &animated[part.node];
            let weights = if w.is_empty() { &part.default_weights } else { w };
            let start = out.len();
            out.extend_from_slice(&part.positions);
            let placed = &mut out[start..];
            for (target, &wk) in part.targets.iter().zip(weights) {
                if wk != 0.0 && !target.is_empty() {
                    placed.iter_mut().zip(target).for_each(|(p, d)| *p += wk * d);
                }
            }
            match &part.skin {
                Some(skin) => skin_positions(skin, &global, placed),
                None => {
                    let m = global[part.node];
                    placed.iter_mut().for_each(|p| *p = transform_point(&m, p));
                }
            }
        }
        out
    }
}

fn check_part(part: &Part, node_count: usize) -> Result<(), RigError> {
    let v = part.positions.len();
    if part.node >= node_count {
        return Err(format!("node {} does not exist", part.node));
    }
    if part.targets.iter().any(|t| !t.is_empty() && t.len() != v) {
        return Err(format!("a morph target does not have the mesh's {v} vertices"));
    }
    if part.default_weights.len() != part.targets.len() {
        return Err(format!(
            "{} default weights for {} morph targets",
            part.default_weights.len(),
            part.targets.len()
        ));
    }
    let Some(skin) = &part.skin else { return Ok(()) };
    if skin.joints.iter().any(|&j| j >= node_count) || skin.inverse_bind.len() != skin.joints.len() {
        return Err("the skin's joints or inverse bind matrices do not match".into());
    }
    if skin.stride == 0
        || skin.vertex_joints.len() != v * skin.stride
        || skin.vertex_weights.len() != v * skin.stride
    {
        return Err(format!("the skin does not give joints and weights for each of the {v} vertices"));
    }
    if let Some(&j) = skin.vertex_joints.iter().find(|&&j| j as usize >= skin.joints.len()) {
        return Err(format!("a vertex names joint {j} but the skin has {} joints", skin.joints.len()));
    }
    Ok(())
}

fn transform_point(m: &Mat4, p: &Vec3) -> Vec3 {
    let h = m * p.push(1.0);
    Vec3::new(h.x, h.y, h.z)
}

/// Linear blend skinning in place: each vertex by the weighted sum of its joints' matrices. A vertex whose
/// weights are all zero stays where it is.
fn skin_positions(skin: &Skin, global: &[Mat4], positions: &mut [Vec3]) {
    let joint_matrices: Vec<Mat4> =
        skin.joints.iter().zip(&skin.inverse_bind).map(|(&j, ibm)| global[j] * ibm).collect();
    let s = skin.stride;
    const CHUNK: usize = 4096;
    positions.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        for (offset, p) in chunk.iter_mut().enumerate() {
            let k = c * CHUNK + offset;
            let mut blended = Mat4::zeros();
            let mut any = false;
            for i in k * s..(k + 1) * s {
                let w = skin.vertex_weights[i] as Real;
                if w != 0.0 {
                    blended += joint_matrices[skin.vertex_joints[i] as usize] * w;
                    any = true;
                }
            }
            if any {
                *p = transform_point(&blended, p);
            }
        }
    });
}

#[cfg(test)]
mod tests;

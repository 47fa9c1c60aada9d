//! Mesh validation and edge topology.

use crate::papercraft::geom::*;
use crate::papercraft::net::UnfoldError;
use std::collections::HashMap;

/// An undirected mesh edge with its (one or two) face occurrences.
#[derive(Clone, Debug)]
pub struct Edge {
    pub v: [u32; 2],
    /// (face, corner k): the edge runs from corner k to corner k+1 of face.
    pub occ: Vec<(u32, u8)>,
    /// Foldable: two occurrences with opposite directions.
    pub hinge_ok: bool,
    /// Signed dihedral deviation from flat, radians (+ convex).
    pub angle: f64,
    pub length: f64,
}

pub struct Topo {
    pub edges: Vec<Edge>,
    /// Edge index per face corner k (edge k -> k+1).
    pub face_edges: Vec<[u32; 3]>,
    pub inconsistent: usize,
}

pub fn validate(pos: &[[f64; 3]], tris: &[[u32; 3]]) -> Result<(), UnfoldError> {
    if tris.is_empty() {
        return Err(UnfoldError::EmptyMesh);
    }
    for (i, p) in pos.iter().enumerate() {
        if !p.iter().all(|c| c.is_finite()) {
            return Err(UnfoldError::NonFinitePosition { vertex: i });
        }
    }
    let mut scale: f64 = 0.0;
    for p in pos {
        for c in p {
            scale = scale.max(c.abs());
        }
    }
    for (f, t) in tris.iter().enumerate() {
        for &i in t {
            if i as usize >= pos.len() {
                return Err(UnfoldError::VertexIndexOutOfRange { face: f, index: i });
            }
        }
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            return Err(UnfoldError::DegenerateFace { face: f });
        }
        let [a, b, c] = t.map(|i| pos[i as usize]);
        let n = cross3(sub3(b, a), sub3(c, a));
        let lmax = dist3(a, b).max(dist3(b, c)).max(dist3(c, a));
        // the triangle's height over its longest edge must be a real length
        if lmax <= 1e-12 * scale.max(1.0) || norm3(n) <= 1e-8 * lmax * lmax {
            return Err(UnfoldError::DegenerateFace { face: f });
        }
    }
    Ok(())
}

pub fn normal(pos: &[[f64; 3]], t: [u32; 3]) -> P3 {
    let [a, b, c] = t.map(|i| pos[i as usize]);
    let n = cross3(sub3(b, a), sub3(c, a));
    let l = norm3(n);
    [n[0] / l, n[1] / l, n[2] / l]
}

pub fn build(pos: &[[f64; 3]], tris: &[[u32; 3]]) -> Result<Topo, UnfoldError> {
    let mut map: HashMap<(u32, u32), u32> = HashMap::with_capacity(tris.len() * 2);
    let mut edges: Vec<Edge> = Vec::with_capacity(tris.len() * 3 / 2 + 4);
    let mut face_edges = vec![[0u32; 3]; tris.len()];
    for (f, t) in tris.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let key = (a.min(b), a.max(b));
            let id = *map.entry(key).or_insert_with(|| {
                edges.push(Edge {
                    v: [key.0, key.1],
                    occ: Vec::with_capacity(2),
                    hinge_ok: false,
                    angle: 0.0,
                    length: dist3(pos[a as usize], pos[b as usize]),
                });
                (edges.len() - 1) as u32
            });
            edges[id as usize].occ.push((f as u32, k as u8));
            face_edges[f][k] = id;
        }
    }
    let mut inconsistent = 0;
    for e in &mut edges {
        if e.occ.len() > 2 {
            return Err(UnfoldError::NonManifoldEdge {
                vertices: [e.v[0] as usize, e.v[1] as usize],
                faces: e.occ.len(),
            });
        }
        if e.occ.len() == 2 {
            let (f, k) = e.occ[0];
            let (g, j) = e.occ[1];
            let tf = tris[f as usize];
            let tg = tris[g as usize];
            let fa = tf[k as usize];
            let ga = tg[j as usize];
            if fa == ga {
                inconsistent += 1;
                continue;
            }
            e.hinge_ok = true;
            let nf = normal(pos, tf);
            let ng = normal(pos, tg);
            let phi = norm3(cross3(nf, ng)).atan2(dot3(nf, ng));
            let far = pos[tg[(j as usize + 2) % 3] as usize];
            let convex = dot3(sub3(far, pos[fa as usize]), nf) <= 0.0;
            e.angle = if convex { phi } else { -phi };
        }
    }
    Ok(Topo { edges, face_edges, inconsistent })
}

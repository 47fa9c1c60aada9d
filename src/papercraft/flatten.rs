//! Exact flattening of a piece along its hinge tree, and the boundary loops of its faces.

use crate::papercraft::context::Ctx;
use crate::papercraft::geom::*;
use crate::papercraft::net::{Hinge, NetFace};

/// Flattened piece in local coordinates.
pub(super) struct LocalPiece {
    pub faces: Vec<u32>,
    pub pos: Vec<[P2; 3]>,
    pub hinges: Vec<Hinge>,
}

pub(super) fn flatten(ctx: &Ctx, faces: &[u32], hinge_edges: &[u32]) -> LocalPiece {
    let mut adj: FastMap<u32, Vec<(u32, u32)>> = FastMap::default();
    for &e in hinge_edges {
        let o = &ctx.topo.edges[e as usize].occ;
        adj.entry(o[0].0).or_default().push((e, o[1].0));
        adj.entry(o[1].0).or_default().push((e, o[0].0));
    }
    let root = *faces.iter().min().unwrap();
    let mut index: FastMap<u32, usize> = FastMap::default();
    let mut out = LocalPiece { faces: vec![root], pos: vec![ctx.canonical(root)], hinges: Vec::new() };
    index.insert(root, 0);
    let mut head = 0;
    while head < out.faces.len() {
        let f = out.faces[head];
        let pf = out.pos[head];
        if let Some(list) = adj.get(&f) {
            for &(e, g) in list {
                if index.contains_key(&g) {
                    continue;
                }
                let edge = &ctx.topo.edges[e as usize];
                // g's directed edge k -> k+1 is the hinge; place corner k+2
                let k = edge.occ.iter().find(|o| o.0 == g).unwrap().1 as usize;
                let tg = ctx.tris[g as usize];
                let pk = pf[ctx.corner_of(f, tg[k])];
                let pk1 = pf[ctx.corner_of(f, tg[(k + 1) % 3])];
                let (a, b, c) = (ctx.vpos(g, k), ctx.vpos(g, k + 1), ctx.vpos(g, k + 2));
                let pk2 = place_third(pk, pk1, dist3(a, c), dist3(b, c), dist3(a, b));
                let mut p = [[0.0; 2]; 3];
                p[k] = pk;
                p[(k + 1) % 3] = pk1;
                p[(k + 2) % 3] = pk2;
                index.insert(g, out.faces.len());
                out.hinges.push(Hinge {
                    faces: [head, out.faces.len()],
                    vertices: [edge.v[0] as usize, edge.v[1] as usize],
                    angle_deg: edge.angle.to_degrees(),
                });
                out.faces.push(g);
                out.pos.push(p);
            }
        }
        head += 1;
    }
    debug_assert_eq!(out.faces.len(), faces.len());
    out
}

pub(super) fn outline_loops(
    ctx: &Ctx,
    lp: &LocalPiece,
    faces: &[NetFace],
    is_hinge: &[bool],
) -> Vec<Vec<P2>> {
    type Key = (u32, i64, i64);
    let key = |v: u32, p: P2| -> Key { (v, (p[0] * 1e6).round() as i64, (p[1] * 1e6).round() as i64) };
    let mut segs: Vec<(Key, Key, P2)> = Vec::new();
    for (j, &f) in lp.faces.iter().enumerate() {
        let t = ctx.tris[f as usize];
        for k in 0..3 {
            let e = ctx.topo.face_edges[f as usize][k];
            let inside = is_hinge[e as usize] && {
                let o = &ctx.topo.edges[e as usize].occ;
                let other = if o[0].0 == f { o[1].0 } else { o[0].0 };
                lp.faces.contains(&other)
            };
            if inside {
                continue;
            }
            let a = faces[j].corners[k];
            let b = faces[j].corners[(k + 1) % 3];
            segs.push((key(t[k], a), key(t[(k + 1) % 3], b), a));
        }
    }
    let mut by_start: FastMap<Key, Vec<usize>> = FastMap::default();
    for (i, s) in segs.iter().enumerate() {
        by_start.entry(s.0).or_default().push(i);
    }
    let mut used = vec![false; segs.len()];
    let mut loops = Vec::new();
    for i in 0..segs.len() {
        if used[i] {
            continue;
        }
        let mut lp_pts = Vec::new();
        let mut cur = i;
        loop {
            used[cur] = true;
            lp_pts.push(segs[cur].2);
            let next = by_start.get(&segs[cur].1).and_then(|v| v.iter().copied().find(|&x| !used[x]));
            match next {
                Some(n) => cur = n,
                None => break,
            }
        }
        loops.push(lp_pts);
    }
    loops.sort_by(|a, b| polygon_area(b).abs().total_cmp(&polygon_area(a).abs()));
    loops
}

//! Islands: the pieces while the cut tree grows, each face placed in its island's frame, with convex hulls
//! and face grids for the fit and overlap checks of a join.

use crate::papercraft::context::{Ctx, EPS_OVERLAP};
use crate::papercraft::geom::*;
use std::rc::Rc;

/// The value behind a shared island part, taken out (copied when another copy still shares it).
fn take<T: Clone + Default>(v: &mut Rc<T>) -> T {
    Rc::unwrap_or_clone(std::mem::take(v))
}

/// Islands during growth. Each island's faces, hull, grid and hinges are shared (copy on write), so that a
/// copy kept to undo an attempt costs the per-face arrays only, and the attempt copies just the islands it
/// changes.
#[derive(Clone)]
pub(super) struct Islands {
    pos2: Vec<[P2; 3]>,
    pub of: Vec<u32>,
    pub faces: Vec<Rc<Vec<u32>>>,
    pub hull: Vec<Rc<Vec<P2>>>,
    pub grid: Vec<Rc<Grid>>,
    pub hinges: Vec<Rc<Vec<u32>>>,
    pub anchor: Vec<bool>,
    pub dirty: Vec<bool>,
    /// Joins may not close the star of a vertex whose defect is below this
    /// (radians): such a vertex would leave a slit too narrow for a tab.
    pub guard: f64,
    /// Joins may not leave a slit leaf (a vertex whose whole ring is in one
    /// piece with a single cut edge) at a vertex whose defect is below this
    /// (radians): the two sides of that cut meet at the defect angle.
    pub leaf_guard: f64,
    /// Per mesh edge: currently a hinge of some island.
    pub hinge: Vec<bool>,
}

impl Islands {
    pub fn new(ctx: &Ctx) -> Islands {
        let n = ctx.tris.len();
        let mut s = Islands {
            pos2: Vec::with_capacity(n),
            of: Vec::with_capacity(n),
            faces: Vec::with_capacity(n),
            hull: Vec::with_capacity(n),
            grid: Vec::with_capacity(n),
            hinges: Vec::with_capacity(n),
            anchor: Vec::with_capacity(n),
            dirty: Vec::with_capacity(n),
            guard: 0.0,
            leaf_guard: 0.0,
            hinge: vec![false; ctx.topo.edges.len()],
        };
        for f in 0..n as u32 {
            s.pos2.push([[0.0; 2]; 3]);
            s.of.push(0);
            s.singleton(ctx, f);
        }
        s
    }
    pub fn singleton(&mut self, ctx: &Ctx, f: u32) {
        let p = ctx.canonical(f);
        self.pos2[f as usize] = p;
        let id = self.faces.len() as u32;
        self.of[f as usize] = id;
        self.faces.push(Rc::new(vec![f]));
        self.hull.push(Rc::new(convex_hull(p.to_vec())));
        let mut g = Grid::new(ctx.cell);
        g.insert(f, &bbox(&p));
        self.grid.push(Rc::new(g));
        self.hinges.push(Rc::default());
        self.anchor.push(false);
        self.dirty.push(true);
    }
    pub fn count(&self) -> usize {
        self.faces.iter().filter(|f| !f.is_empty()).count()
    }
    /// Try to join the islands of the two faces of edge `e` by folding it.
    pub fn try_join(&mut self, ctx: &Ctx, e: u32) -> bool {
        let edge = &ctx.topo.edges[e as usize];
        let (f, g) = (edge.occ[0].0, edge.occ[1].0);
        let (ia, ib) = (self.of[f as usize], self.of[g as usize]);
        if ia == ib {
            return false;
        }
        // move the smaller island into the frame of the larger one
        let (stay, mover, fs, fm) = if self.faces[ia as usize].len() >= self.faces[ib as usize].len() {
            (ia, ib, f, g)
        } else {
            (ib, ia, g, f)
        };
        let t = self.onto(ctx, e, fm, fs);
        let mut hp: Vec<P2> = self.hull[stay as usize].to_vec();
        hp.extend(self.hull[mover as usize].iter().map(|&p| t.apply(p)));
        let hull = convex_hull(hp);
        if !hull_fits(&hull, ctx.grow, ctx.area_w, ctx.area_h) {
            return false;
        }
        if self.guard > 0.0 {
            for &h in self.faces[mover as usize].iter() {
                for &v in &ctx.tris[h as usize] {
                    if ctx.vdefect[v as usize] < self.guard
                        && ctx.vstar[v as usize].iter().all(|&q| {
                            let o = self.of[q as usize];
                            o == stay || o == mover
                        })
                    {
                        return false;
                    }
                }
            }
        }
        if self.leaf_guard > 0.0 && self.slit_leaves(ctx, e, self.leaf_guard).0 > 0 {
            return false;
        }
        let grid = &self.grid[stay as usize];
        let mut moved: Vec<[P2; 3]> = Vec::with_capacity(self.faces[mover as usize].len());
        for &h in self.faces[mover as usize].iter() {
            let tri = self.pos2[h as usize].map(|p| t.apply(p));
            moved.push(tri);
            let tri = &tri;
            let b = bbox(tri);
            let hit = grid.any(&b, |id| {
                let q = &self.pos2[id as usize];
                let bq = bbox(q);
                if bq[0] >= b[2] || bq[2] <= b[0] || bq[1] >= b[3] || bq[3] <= b[1] {
                    return false;
                }
                convex_overlap(tri, q, EPS_OVERLAP)
            });
            if hit {
                return false;
            }
        }
        // commit
        let mfaces = take(&mut self.faces[mover as usize]);
        let grid = Rc::make_mut(&mut self.grid[stay as usize]);
        for (h, tri) in mfaces.iter().zip(moved) {
            self.pos2[*h as usize] = tri;
            self.of[*h as usize] = stay;
            grid.insert(*h, &bbox(&tri));
        }
        Rc::make_mut(&mut self.faces[stay as usize]).extend(mfaces);
        self.grid[mover as usize] = Rc::default();
        self.hull[stay as usize] = Rc::new(hull);
        self.hull[mover as usize] = Rc::default();
        let mh = take(&mut self.hinges[mover as usize]);
        let hinges = Rc::make_mut(&mut self.hinges[stay as usize]);
        hinges.extend(mh);
        hinges.push(e);
        self.hinge[e as usize] = true;
        let anch = self.anchor[stay as usize] || self.anchor[mover as usize];
        self.anchor[stay as usize] = anch;
        self.dirty[stay as usize] = true;
        true
    }

    /// Slit leaves that folding `e` would create: vertices of `e` whose ring
    /// becomes whole in one piece around a single cut edge, with a defect
    /// below `guard` (the two sides of that cut meet at the defect angle).
    /// Returns their count and the smallest defect among them.
    pub fn slit_leaves(&self, ctx: &Ctx, e: u32, guard: f64) -> (usize, f64) {
        let ed = &ctx.topo.edges[e as usize];
        let (ia, ib) = (self.of[ed.occ[0].0 as usize], self.of[ed.occ[1].0 as usize]);
        let leaf = |v: u32| -> bool {
            if ctx.vdefect[v as usize] >= guard {
                return false;
            }
            let star = &ctx.vstar[v as usize];
            if !star.iter().all(|&q| {
                let o = self.of[q as usize];
                o == ia || o == ib
            }) {
                return false;
            }
            // cut edges of the ring after the join (each ring edge seen twice)
            let mut hinge2 = 0usize;
            for &q in star {
                let t = ctx.tris[q as usize];
                for k in 0..3 {
                    if t[k] == v || t[(k + 1) % 3] == v {
                        let g = ctx.topo.face_edges[q as usize][k];
                        if g == e || self.hinge[g as usize] {
                            hinge2 += 1;
                        }
                    }
                }
            }
            star.len() - hinge2 / 2 <= 1
        };
        // a ring can only close around a single cut at a vertex of `e`:
        // elsewhere a newly closed ring has at least two seams between the islands
        let mut n = 0;
        let mut m = f64::INFINITY;
        for v in ed.v {
            if leaf(v) {
                n += 1;
                m = m.min(ctx.vdefect[v as usize]);
            }
        }
        (n, m)
    }

    /// Dissolve island `i` into single faces.
    pub fn dissolve(&mut self, ctx: &Ctx, i: u32) -> Vec<u32> {
        let fs = take(&mut self.faces[i as usize]);
        for &e in self.hinges[i as usize].iter() {
            self.hinge[e as usize] = false;
        }
        self.hinges[i as usize] = Rc::default();
        self.hull[i as usize] = Rc::default();
        self.grid[i as usize] = Rc::default();
        for &f in &fs {
            self.singleton(ctx, f);
        }
        fs
    }

    /// Remove faces `remove` from island `i`: they become single faces and the
    /// rest splits into the components of the remaining hinge forest (frames kept).
    pub fn split_out(&mut self, ctx: &Ctx, i: u32, remove: &[u32]) {
        let faces = take(&mut self.faces[i as usize]);
        let hinges = take(&mut self.hinges[i as usize]);
        self.hull[i as usize] = Rc::default();
        self.grid[i as usize] = Rc::default();
        let mut idx: FastMap<u32, usize> = FastMap::default();
        for (k, &f) in faces.iter().enumerate() {
            idx.insert(f, k);
        }
        let removed: FastMap<u32, ()> = remove.iter().map(|&f| (f, ())).collect();
        let mut uf: Vec<usize> = (0..faces.len()).collect();
        fn find(uf: &mut [usize], mut x: usize) -> usize {
            while uf[x] != x {
                uf[x] = uf[uf[x]];
                x = uf[x];
            }
            x
        }
        let mut kept_h = Vec::new();
        for &e in &hinges {
            let o = &ctx.topo.edges[e as usize].occ;
            let (a, b) = (o[0].0, o[1].0);
            if removed.contains_key(&a) || removed.contains_key(&b) {
                self.hinge[e as usize] = false;
                continue;
            }
            let (ra, rb) = (find(&mut uf, idx[&a]), find(&mut uf, idx[&b]));
            uf[ra] = rb;
            kept_h.push(e);
        }
        let mut comp: FastMap<usize, u32> = FastMap::default();
        for (k, &f) in faces.iter().enumerate() {
            if removed.contains_key(&f) {
                continue;
            }
            let r = find(&mut uf, k);
            let id = *comp.entry(r).or_insert_with(|| {
                self.faces.push(Rc::default());
                self.hull.push(Rc::default());
                self.grid.push(Rc::new(Grid::new(ctx.cell)));
                self.hinges.push(Rc::default());
                self.anchor.push(false);
                self.dirty.push(true);
                (self.faces.len() - 1) as u32
            });
            Rc::make_mut(&mut self.faces[id as usize]).push(f);
            self.of[f as usize] = id;
            let b = bbox(&self.pos2[f as usize]);
            Rc::make_mut(&mut self.grid[id as usize]).insert(f, &b);
        }
        for &e in &kept_h {
            let f = ctx.topo.edges[e as usize].occ[0].0;
            let id = self.of[f as usize];
            Rc::make_mut(&mut self.hinges[id as usize]).push(e);
        }
        for &id in comp.values() {
            let pts: Vec<P2> = self.faces[id as usize].iter().flat_map(|&f| self.pos2[f as usize]).collect();
            self.hull[id as usize] = Rc::new(convex_hull(pts));
        }
        for &f in remove {
            self.singleton(ctx, f);
        }
    }

    /// Cut hinge `e` of island `i`: the island splits into the two halves of its hinge tree (frames kept).
    pub fn cut_hinge(&mut self, ctx: &Ctx, i: u32, e: u32) {
        self.hinge[e as usize] = false;
        Rc::make_mut(&mut self.hinges[i as usize]).retain(|&x| x != e);
        self.split_out(ctx, i, &[]);
    }

    /// Faces on the side of `occ[0]` of hinge `e` when `e` is cut from its island's hinge tree.
    pub fn side_size(&self, ctx: &Ctx, e: u32) -> usize {
        let start = ctx.topo.edges[e as usize].occ[0].0;
        let mut seen: FastMap<u32, ()> = FastMap::default();
        seen.insert(start, ());
        let mut stack = vec![start];
        while let Some(f) = stack.pop() {
            for &g in &ctx.topo.face_edges[f as usize] {
                if g == e || !self.hinge[g as usize] {
                    continue;
                }
                let o = &ctx.topo.edges[g as usize].occ;
                let other = if o[0].0 == f { o[1].0 } else { o[0].0 };
                if seen.insert(other, ()).is_none() {
                    stack.push(other);
                }
            }
        }
        seen.len()
    }

    /// Kruskal pass restricted to edges touching a dirty island.
    /// Between two pieces that both have several faces only the first few
    /// (cheapest) edges are tried: a heuristic that bounds the work.
    pub fn join_dirty(&mut self, ctx: &Ctx, order: &[u32]) {
        let mut tried: FastMap<(u32, u32), u8> = FastMap::default();
        for &e in order {
            let o = &ctx.topo.edges[e as usize].occ;
            let (a, b) = (self.of[o[0].0 as usize], self.of[o[1].0 as usize]);
            if a != b && (self.dirty[a as usize] || self.dirty[b as usize]) {
                if self.faces[a as usize].len() > 4 && self.faces[b as usize].len() > 4 {
                    let c = tried.entry((a.min(b), a.max(b))).or_insert(0);
                    if *c >= 3 {
                        continue;
                    }
                    *c += 1;
                }
                self.try_join(ctx, e);
            }
        }
    }

    /// The rigid motion that brings face `from` (in its island's frame) onto face `to` along their shared
    /// edge `e`.
    fn onto(&self, ctx: &Ctx, e: u32, from: u32, to: u32) -> Rigid {
        let [va, vb] = ctx.topo.edges[e as usize].v;
        let (pf, pt) = (self.pos2[from as usize], self.pos2[to as usize]);
        Rigid::from_segments(
            pf[ctx.corner_of(from, va)],
            pf[ctx.corner_of(from, vb)],
            pt[ctx.corner_of(to, va)],
            pt[ctx.corner_of(to, vb)],
        )
    }

    /// Faces of the island of `g` that a single face `f` would overlap when
    /// attached along edge `e`.
    pub fn conflicts(&self, ctx: &Ctx, e: u32, f: u32, g: u32) -> Vec<u32> {
        let t = self.onto(ctx, e, f, g);
        let tri = self.pos2[f as usize].map(|p| t.apply(p));
        let b = bbox(&tri);
        let mut out = Vec::new();
        let ig = self.of[g as usize];
        self.grid[ig as usize].any(&b, |id| {
            if !out.contains(&id) && convex_overlap(&tri, &self.pos2[id as usize], EPS_OVERLAP) {
                out.push(id);
            }
            false
        });
        out
    }
}

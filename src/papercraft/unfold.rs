//! Piece growth (greedy Kruskal-style island joining with overlap checks),
//! exact flattening, tabs, labels and assembly of the [`Net`].

use crate::papercraft::geom::*;
use crate::papercraft::net::*;
use crate::papercraft::topology::{self as mesh, Topo};
use std::collections::HashMap;

const EPS_OVERLAP: f64 = 1e-7;
/// Default of [`NetOptions::slit_leaf_deg`].
const DEFAULT_SLIT_LEAF_DEG: f64 = 10.0;
/// Variant choice: one more piece is worth this many cut edges without tab.
const MARKS_PER_PIECE: usize = 20;
/// Guarded BFS variants only run up to this many faces (time).
const GUARDED_BFS_MAX_FACES: usize = 2000;

pub(crate) struct Ctx<'a> {
    pub pos: &'a [[f64; 3]],
    pub tris: &'a [[u32; 3]],
    pub uv: Option<&'a [[f32; 2]]>,
    pub topo: Topo,
    pub opts: &'a NetOptions,
    /// Printable area.
    pub area_w: f64,
    pub area_h: f64,
    /// Allowance around faces for tabs and spacing in fit checks.
    pub grow: f64,
    pub cell: f64,
    /// Faces around each vertex.
    pub vstar: Vec<Vec<u32>>,
    /// Angle defect per vertex (2π − corner angles); infinite on the boundary.
    pub vdefect: Vec<f64>,
}

impl Ctx<'_> {
    fn vpos(&self, f: u32, k: usize) -> P3 {
        self.pos[self.tris[f as usize][k % 3] as usize]
    }
    fn corner_of(&self, f: u32, v: u32) -> usize {
        self.tris[f as usize].iter().position(|&x| x == v).unwrap()
    }
    fn canonical(&self, f: u32) -> [P2; 3] {
        let [a, b, c] = [self.vpos(f, 0), self.vpos(f, 1), self.vpos(f, 2)];
        let l01 = dist3(a, b);
        let p0 = [0.0, 0.0];
        let p1 = [l01, 0.0];
        [p0, p1, place_third(p0, p1, dist3(a, c), dist3(b, c), l01)]
    }
    /// Interior angle of face `f` at mesh vertex `v` (3-D).
    fn angle_at(&self, f: u32, v: u32) -> f64 {
        let k = self.corner_of(f, v);
        let p = self.vpos(f, k);
        let a = sub3(self.vpos(f, k + 1), p);
        let b = sub3(self.vpos(f, k + 2), p);
        norm3(cross3(a, b)).atan2(dot3(a, b))
    }
}

/// Islands during growth.
#[derive(Clone)]
struct Islands {
    pos2: Vec<[P2; 3]>,
    of: Vec<u32>,
    faces: Vec<Vec<u32>>,
    hull: Vec<Vec<P2>>,
    grid: Vec<Grid>,
    hinges: Vec<Vec<u32>>,
    anchor: Vec<bool>,
    dirty: Vec<bool>,
    /// Joins may not close the star of a vertex whose defect is below this
    /// (radians): such a vertex would leave a slit too narrow for a tab.
    guard: f64,
    /// Joins may not leave a slit leaf (a vertex whose whole ring is in one
    /// piece with a single cut edge) at a vertex whose defect is below this
    /// (radians): the two sides of that cut meet at the defect angle.
    leaf_guard: f64,
    /// Per mesh edge: currently a hinge of some island.
    hinge: Vec<bool>,
}

impl Islands {
    fn new(ctx: &Ctx) -> Islands {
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
    fn singleton(&mut self, ctx: &Ctx, f: u32) {
        let p = ctx.canonical(f);
        self.pos2[f as usize] = p;
        let id = self.faces.len() as u32;
        self.of[f as usize] = id;
        self.faces.push(vec![f]);
        self.hull.push(convex_hull(p.to_vec()));
        let mut g = Grid::new(ctx.cell);
        g.insert(f, &bbox(&p));
        self.grid.push(g);
        self.hinges.push(Vec::new());
        self.anchor.push(false);
        self.dirty.push(true);
    }
    fn count(&self) -> usize {
        self.faces.iter().filter(|f| !f.is_empty()).count()
    }
    /// Try to join the islands of the two faces of edge `e` by folding it.
    fn try_join(&mut self, ctx: &Ctx, e: u32) -> bool {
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
        let [va, vb] = edge.v;
        let ps = self.pos2[fs as usize];
        let pm = self.pos2[fm as usize];
        let t = Rigid::from_segments(
            pm[ctx.corner_of(fm, va)],
            pm[ctx.corner_of(fm, vb)],
            ps[ctx.corner_of(fs, va)],
            ps[ctx.corner_of(fs, vb)],
        );
        let mut hp: Vec<P2> = self.hull[stay as usize].clone();
        hp.extend(self.hull[mover as usize].iter().map(|&p| t.apply(p)));
        let hull = convex_hull(hp);
        if !hull_fits(&hull, ctx.grow, ctx.area_w, ctx.area_h) {
            return false;
        }
        if self.guard > 0.0 {
            for &h in &self.faces[mover as usize] {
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
        for &h in &self.faces[mover as usize] {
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
        let mfaces = std::mem::take(&mut self.faces[mover as usize]);
        for (h, tri) in mfaces.iter().zip(moved) {
            self.pos2[*h as usize] = tri;
            self.of[*h as usize] = stay;
            self.grid[stay as usize].insert(*h, &bbox(&tri));
        }
        self.faces[stay as usize].extend(mfaces);
        self.grid[mover as usize] = Grid::default();
        self.hull[stay as usize] = hull;
        self.hull[mover as usize].clear();
        let mh = std::mem::take(&mut self.hinges[mover as usize]);
        self.hinges[stay as usize].extend(mh);
        self.hinges[stay as usize].push(e);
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
    fn slit_leaves(&self, ctx: &Ctx, e: u32, guard: f64) -> (usize, f64) {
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
    fn dissolve(&mut self, ctx: &Ctx, i: u32) -> Vec<u32> {
        let fs = std::mem::take(&mut self.faces[i as usize]);
        for &e in &self.hinges[i as usize] {
            self.hinge[e as usize] = false;
        }
        self.hinges[i as usize].clear();
        self.hull[i as usize].clear();
        self.grid[i as usize] = Grid::default();
        for &f in &fs {
            self.singleton(ctx, f);
        }
        fs
    }

    /// Remove faces `remove` from island `i`: they become single faces and the
    /// rest splits into the components of the remaining hinge forest (frames kept).
    fn split_out(&mut self, ctx: &Ctx, i: u32, remove: &[u32]) {
        let faces = std::mem::take(&mut self.faces[i as usize]);
        let hinges = std::mem::take(&mut self.hinges[i as usize]);
        self.hull[i as usize].clear();
        self.grid[i as usize] = Grid::default();
        let mut idx: HashMap<u32, usize> = HashMap::with_capacity(faces.len());
        for (k, &f) in faces.iter().enumerate() {
            idx.insert(f, k);
        }
        let removed: std::collections::HashSet<u32> = remove.iter().copied().collect();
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
            if removed.contains(&a) || removed.contains(&b) {
                self.hinge[e as usize] = false;
                continue;
            }
            let (ra, rb) = (find(&mut uf, idx[&a]), find(&mut uf, idx[&b]));
            uf[ra] = rb;
            kept_h.push(e);
        }
        let mut comp: HashMap<usize, u32> = HashMap::new();
        for (k, &f) in faces.iter().enumerate() {
            if removed.contains(&f) {
                continue;
            }
            let r = find(&mut uf, k);
            let id = *comp.entry(r).or_insert_with(|| {
                self.faces.push(Vec::new());
                self.hull.push(Vec::new());
                self.grid.push(Grid::new(ctx.cell));
                self.hinges.push(Vec::new());
                self.anchor.push(false);
                self.dirty.push(true);
                (self.faces.len() - 1) as u32
            });
            self.faces[id as usize].push(f);
            self.of[f as usize] = id;
            let b = bbox(&self.pos2[f as usize]);
            self.grid[id as usize].insert(f, &b);
        }
        for &e in &kept_h {
            let f = ctx.topo.edges[e as usize].occ[0].0;
            let id = self.of[f as usize];
            self.hinges[id as usize].push(e);
        }
        for &id in comp.values() {
            let pts: Vec<P2> = self.faces[id as usize].iter().flat_map(|&f| self.pos2[f as usize]).collect();
            self.hull[id as usize] = convex_hull(pts);
        }
        for &f in remove {
            self.singleton(ctx, f);
        }
    }

    /// Kruskal pass restricted to edges touching a dirty island.
    /// Between two pieces that both have several faces only the first few
    /// (cheapest) edges are tried: a heuristic that bounds the work.
    fn join_dirty(&mut self, ctx: &Ctx, order: &[u32]) {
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

    /// Faces of the island of `g` that a single face `f` would overlap when
    /// attached along edge `e`.
    fn conflicts(&self, ctx: &Ctx, e: u32, f: u32, g: u32) -> Vec<u32> {
        let [va, vb] = ctx.topo.edges[e as usize].v;
        let pf = self.pos2[f as usize];
        let pg = self.pos2[g as usize];
        let t = Rigid::from_segments(
            pf[ctx.corner_of(f, va)],
            pf[ctx.corner_of(f, vb)],
            pg[ctx.corner_of(g, va)],
            pg[ctx.corner_of(g, vb)],
        );
        let tri = pf.map(|p| t.apply(p));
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

/// Edge cost: low = fold first. Flat edges are folded, sharp edges cut.
fn edge_order(ctx: &Ctx, w_convex: f64, w_concave: f64, w_len: f64) -> Vec<u32> {
    let edges = &ctx.topo.edges;
    let n = edges.iter().filter(|e| e.hinge_ok).count().max(1);
    let avg = edges.iter().filter(|e| e.hinge_ok).map(|e| e.length).sum::<f64>() / n as f64;
    let mut v: Vec<(f64, u32)> = edges
        .iter()
        .enumerate()
        .filter(|(_, e)| e.hinge_ok)
        .map(|(i, e)| {
            let a = e.angle / std::f64::consts::PI;
            let c = if a >= 0.0 { w_convex * a } else { -w_concave * a };
            (c + w_len * e.length / avg, i as u32)
        })
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    v.into_iter().map(|x| x.1).collect()
}

/// How pieces are grown before the joining / small-piece passes.
#[derive(Clone, Copy, Debug)]
enum Growth {
    /// Kruskal over all edges: every face starts as a piece.
    Kruskal,
    /// One piece at a time from a seed, best edge first (priority queue);
    /// `compact` weights the 3-D distance to the seed (compact pieces).
    Bfs { compact: f64, seed_by_area: bool },
}

fn grow_islands(
    ctx: &Ctx,
    order: &[u32],
    growth: Growth,
    guard: f64,
    leaf_guard: f64,
    small_frac: f64,
) -> Islands {
    let mut isl = Islands::new(ctx);
    isl.guard = guard;
    isl.leaf_guard = leaf_guard;
    match growth {
        Growth::Kruskal => {}
        Growth::Bfs { compact, seed_by_area } => {
            use std::cmp::Reverse;
            use std::collections::BinaryHeap;
            let n = ctx.tris.len();
            let mut rank = vec![0usize; ctx.topo.edges.len()];
            for (r, &e) in order.iter().enumerate() {
                rank[e as usize] = r;
            }
            let avg = ctx.cell / 1.5;
            let centroid = |f: u32| {
                let [a, b, c] = [ctx.vpos(f, 0), ctx.vpos(f, 1), ctx.vpos(f, 2)];
                [(a[0] + b[0] + c[0]) / 3.0, (a[1] + b[1] + c[1]) / 3.0, (a[2] + b[2] + c[2]) / 3.0]
            };
            let mut seeds: Vec<u32> = (0..n as u32).collect();
            if seed_by_area {
                let area = |f: u32| {
                    norm3(cross3(sub3(ctx.vpos(f, 1), ctx.vpos(f, 0)), sub3(ctx.vpos(f, 2), ctx.vpos(f, 0))))
                };
                seeds.sort_by(|&a, &b| area(b).total_cmp(&area(a)).then(a.cmp(&b)));
            }
            let mut assigned = vec![false; n];
            let nrank = order.len().max(1) as f64;
            for &seed in &seeds {
                if assigned[seed as usize] {
                    continue;
                }
                assigned[seed as usize] = true;
                let sc = centroid(seed);
                let mut heap: BinaryHeap<Reverse<(u64, u32)>> = BinaryHeap::new();
                let push = |heap: &mut BinaryHeap<Reverse<(u64, u32)>>, f: u32, assigned: &[bool]| {
                    for &e in &ctx.topo.face_edges[f as usize] {
                        let ed = &ctx.topo.edges[e as usize];
                        if !ed.hinge_ok {
                            continue;
                        }
                        let g = if ed.occ[0].0 == f { ed.occ[1].0 } else { ed.occ[0].0 };
                        if assigned[g as usize] {
                            continue;
                        }
                        let d = dist3(centroid(g), sc) / avg;
                        let key = rank[e as usize] as f64 / nrank + compact * d;
                        heap.push(Reverse(((key * 1e9) as u64, e)));
                    }
                };
                push(&mut heap, seed, &assigned);
                while let Some(Reverse((_, e))) = heap.pop() {
                    let ed = &ctx.topo.edges[e as usize];
                    let (f, g) = (ed.occ[0].0, ed.occ[1].0);
                    let newf = if assigned[f as usize] { g } else { f };
                    if assigned[newf as usize] {
                        continue;
                    }
                    if isl.try_join(ctx, e) {
                        assigned[newf as usize] = true;
                        push(&mut heap, newf, &assigned);
                    }
                }
            }
        }
    }
    let dbg = std::env::var_os("UNFOLD_DEBUG").is_some();
    let t0 = std::time::Instant::now();
    for &e in order {
        isl.try_join(ctx, e);
    }
    let t1 = t0.elapsed().as_secs_f64();
    let n1 = isl.count();
    if isl.leaf_guard > 0.0 {
        // small pieces first go into neighbours without new slits, then
        // the rest is joined with as few (and as wide) slit leaves as possible
        repair(ctx, &mut isl, order, small_frac);
        merge_slits(ctx, &mut isl, order, 2);
        isl.leaf_guard = 0.0;
        for &e in order {
            isl.try_join(ctx, e);
        }
    }
    let t2 = t0.elapsed().as_secs_f64();
    let n2 = isl.count();
    repair(ctx, &mut isl, order, small_frac);
    if dbg {
        eprintln!(
            "grow {growth:?}: {n1} pieces {t1:.3}s, merged {n2} {t2:.3}s, repaired {} {:.3}s",
            isl.count(),
            t0.elapsed().as_secs_f64()
        );
    }
    isl
}

/// Join pieces whose growth stopped at the slit guard, accepting joins that
/// create at most `max_leaves` slit leaves, fewest (and widest) first.
fn merge_slits(ctx: &Ctx, isl: &mut Islands, order: &[u32], max_leaves: usize) {
    let guard = isl.leaf_guard;
    for level in 1..=max_leaves {
        loop {
            let mut cands: Vec<(usize, std::cmp::Reverse<u64>, usize, u32)> = Vec::new();
            for (r, &e) in order.iter().enumerate() {
                let o = &ctx.topo.edges[e as usize].occ;
                if isl.of[o[0].0 as usize] == isl.of[o[1].0 as usize] {
                    continue;
                }
                let (n, m) = isl.slit_leaves(ctx, e, guard);
                if n <= level {
                    let m = if m.is_finite() { (m * 1e9) as u64 } else { u64::MAX };
                    cands.push((n, std::cmp::Reverse(m), r, e));
                }
            }
            cands.sort_unstable();
            let before = isl.count();
            // at most a few (best) tries per pair of pieces and round
            let mut tried: FastMap<(u32, u32), u8> = FastMap::default();
            for &(_, _, _, e) in &cands {
                let o = &ctx.topo.edges[e as usize].occ;
                let (a, b) = (isl.of[o[0].0 as usize], isl.of[o[1].0 as usize]);
                if a == b || isl.slit_leaves(ctx, e, guard).0 > level {
                    continue;
                }
                let c = tried.entry((a.min(b), a.max(b))).or_insert(0);
                if *c >= 3 {
                    continue;
                }
                *c += 1;
                isl.leaf_guard = 0.0;
                isl.try_join(ctx, e);
                isl.leaf_guard = guard;
            }
            if std::env::var_os("UNFOLD_DEBUG").is_some() {
                eprintln!("merge level {level}: {} -> {}", before, isl.count());
            }
            if isl.count() == before {
                break;
            }
        }
    }
}

/// Local search: a small piece is dissolved, one of its faces is attached to a
/// neighbouring piece after evicting the faces it would overlap, and every
/// changed piece is re-joined greedily. Kept only when the piece count drops.
fn repair(ctx: &Ctx, isl: &mut Islands, order: &[u32], small_frac: f64) {
    let n = ctx.tris.len();
    let small = ((n as f64 * small_frac) as usize).max(4);
    let mut rank = vec![usize::MAX; ctx.topo.edges.len()];
    for (r, &e) in order.iter().enumerate() {
        rank[e as usize] = r;
    }
    let mut attempts = 0usize;
    let max_attempts = 40 + n / 20;
    // deterministic stop: give up after this many failed attempts in a row
    let max_fail_run = 60usize;
    let mut fail_run = 0usize;
    for _pass in 0..6 {
        let mut improved = false;
        let mut smalls: Vec<(usize, u32, u32)> = (0..isl.faces.len() as u32)
            .filter_map(|i| {
                let fs = &isl.faces[i as usize];
                (!fs.is_empty() && fs.len() < small).then(|| (fs.len(), *fs.iter().min().unwrap(), i))
            })
            .collect();
        smalls.sort_unstable();
        for &(len, _, s) in &smalls {
            if isl.faces[s as usize].len() != len {
                continue;
            }
            let mut cands: Vec<(usize, u32, u32, u32)> = Vec::new();
            for &f in &isl.faces[s as usize] {
                for &e in &ctx.topo.face_edges[f as usize] {
                    let ed = &ctx.topo.edges[e as usize];
                    if !ed.hinge_ok {
                        continue;
                    }
                    let g = if ed.occ[0].0 == f { ed.occ[1].0 } else { ed.occ[0].0 };
                    if isl.of[g as usize] != s {
                        cands.push((rank[e as usize], e, f, g));
                    }
                }
            }
            cands.sort_unstable();
            cands.truncate(4);
            for &(_, e, f, g) in &cands {
                if attempts >= max_attempts || fail_run >= max_fail_run {
                    return;
                }
                attempts += 1;
                let before = isl.count();
                let backup = isl.clone();
                isl.dirty.iter_mut().for_each(|d| *d = false);
                isl.dissolve(ctx, s);
                let conf = isl.conflicts(ctx, e, f, g);
                let p = isl.of[g as usize];
                if !conf.is_empty() {
                    isl.split_out(ctx, p, &conf);
                }
                isl.try_join(ctx, e);
                isl.join_dirty(ctx, order);
                if isl.count() < before {
                    improved = true;
                    fail_run = 0;
                    break;
                }
                fail_run += 1;
                *isl = backup;
            }
        }
        if !improved {
            break;
        }
    }
}

/// Flattened piece in local coordinates.
struct LocalPiece {
    faces: Vec<u32>,
    pos: Vec<[P2; 3]>,
    hinges: Vec<Hinge>,
}

fn flatten(ctx: &Ctx, faces: &[u32], hinge_edges: &[u32]) -> LocalPiece {
    let mut adj: HashMap<u32, Vec<(u32, u32)>> = HashMap::new();
    for &e in hinge_edges {
        let o = &ctx.topo.edges[e as usize].occ;
        adj.entry(o[0].0).or_default().push((e, o[1].0));
        adj.entry(o[1].0).or_default().push((e, o[0].0));
    }
    let root = *faces.iter().min().unwrap();
    let mut index: HashMap<u32, usize> = HashMap::new();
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

/// Free angle at `a`, measured from the direction `a -> b` towards the tab
/// side (`sign` = +1 at the start vertex, -1 at the end vertex), before the
/// first face or tab of the piece that has a corner at `a`.
#[allow(clippy::too_many_arguments)]
fn free_angle(
    a: P2,
    b: P2,
    sign: f64,
    own: usize,
    faces: &[[P2; 3]],
    grid: &Grid,
    tabs: &[Vec<P2>],
    tab_grid: &Grid,
) -> f64 {
    let u = sub(b, a);
    let tol = 1e-7 * (1.0 + norm(u));
    let bb = [a[0] - tol, a[1] - tol, a[0] + tol, a[1] + tol];
    let mut best = std::f64::consts::PI;
    let mut consider = |d: P2| {
        let r = (sign * cross(u, d)).atan2(dot(u, d));
        let r = if r < -1e-12 { r + 2.0 * std::f64::consts::PI } else { r.max(0.0) };
        if r < best {
            best = r;
        }
    };
    let mut visit = |poly: &[P2]| {
        let n = poly.len();
        for c in 0..n {
            if dist(poly[c], a) <= tol {
                consider(sub(poly[(c + 1) % n], a));
                consider(sub(poly[(c + n - 1) % n], a));
            }
        }
    };
    grid.any(&bb, |id| {
        if id as usize != own {
            visit(&faces[id as usize]);
        }
        false
    });
    tab_grid.any(&bb, |id| {
        visit(&tabs[id as usize]);
        false
    });
    best
}

fn tab_polygon(a: P2, b: P2, ta: f64, tb: f64, h: f64) -> Vec<P2> {
    let l = dist(a, b);
    let e = mul(sub(b, a), 1.0 / l);
    let out = [-e[1], e[0]];
    let (ca, cb) = (1.0 / ta.tan(), 1.0 / tb.tan());
    vec![a, b, add(b, add(mul(out, h), mul(e, -h * cb))), add(a, add(mul(out, h), mul(e, h * ca)))]
}

fn make_label(number: usize, a: P2, b: P2, tri: &[P2; 3], label_mm: f64) -> Label {
    let l = dist(a, b);
    // incircle: its centre is inside the face and projects inside every edge
    let (la, lb, lc) = (dist(tri[1], tri[2]), dist(tri[2], tri[0]), dist(tri[0], tri[1]));
    let per = la + lb + lc;
    let inc = mul(add(add(mul(tri[0], la), mul(tri[1], lb)), mul(tri[2], lc)), 1.0 / per);
    let r = area2(tri[0], tri[1], tri[2]).abs() / per;
    let digits = number.to_string().len() as f64;
    let size = label_mm.min(1.2 * r).min(1.4 * l / (0.6 * digits + 0.6));
    let mid = mul(add(a, b), 0.5);
    let d = (0.75 * size).min(r);
    let pos = add(mid, mul(sub(inc, mid), d / r));
    let e = sub(b, a);
    Label { number, pos, rotation_deg: e[1].atan2(e[0]).to_degrees(), size }
}

struct TabStats {
    tabs: usize,
    shrunk: usize,
    moved: usize,
    marks: usize,
}

/// Build the complete net for a given island partition.
fn assemble(ctx: &Ctx, isl: &Islands) -> (Net, TabStats) {
    let opts = ctx.opts;
    let mut order: Vec<usize> = (0..isl.faces.len()).filter(|&i| !isl.faces[i].is_empty()).collect();
    order.sort_by_key(|&i| (std::cmp::Reverse(isl.faces[i].len()), *isl.faces[i].iter().min().unwrap()));
    let locals: Vec<LocalPiece> =
        order.iter().map(|&i| flatten(ctx, &isl.faces[i], &isl.hinges[i])).collect();
    let nf = ctx.tris.len();
    let mut piece_of = vec![(0usize, 0usize); nf];
    for (p, lp) in locals.iter().enumerate() {
        for (j, &f) in lp.faces.iter().enumerate() {
            piece_of[f as usize] = (p, j);
        }
    }
    let mut is_hinge = vec![false; ctx.topo.edges.len()];
    for &i in &order {
        for &e in &isl.hinges[i] {
            is_hinge[e as usize] = true;
        }
    }
    // per-piece face grids for tab checks
    let grids: Vec<Grid> = locals
        .iter()
        .map(|lp| {
            let mut g = Grid::new(ctx.cell);
            for (j, t) in lp.pos.iter().enumerate() {
                g.insert(j as u32, &bbox(t));
            }
            g
        })
        .collect();
    let mut tab_grids: Vec<Grid> = locals.iter().map(|_| Grid::new(ctx.cell)).collect();
    let mut tab_polys: Vec<Vec<Vec<P2>>> = locals.iter().map(|_| Vec::new()).collect();

    // cut edges, longest first for tab priority; numbered in that order
    let mut cuts: Vec<u32> = (0..ctx.topo.edges.len() as u32)
        .filter(|&e| {
            let ed = &ctx.topo.edges[e as usize];
            ed.occ.len() == 2 && !is_hinge[e as usize]
        })
        .collect();
    cuts.sort_by(|&a, &b| {
        ctx.topo.edges[b as usize].length.total_cmp(&ctx.topo.edges[a as usize].length).then(a.cmp(&b))
    });
    let boundary_edges = ctx.topo.edges.iter().filter(|e| e.occ.len() == 1).count();
    let mut stats = TabStats { tabs: 0, shrunk: 0, moved: 0, marks: 0 };
    let max_tab_angle = 45f64.to_radians();
    let mut cut_edges = Vec::with_capacity(cuts.len());
    let mut label_pts: Vec<Vec<P2>> = locals.iter().map(|_| Vec::new()).collect();
    for (ci, &e) in cuts.iter().enumerate() {
        let ed = &ctx.topo.edges[e as usize];
        let number = ci + 1;
        let mut sides = Vec::with_capacity(2);
        // candidate tab per side: (piece, polygon base a,b, angles, h0)
        let mut cand = Vec::with_capacity(2);
        for s in 0..2 {
            let (f, k) = ed.occ[s];
            let (p, j) = piece_of[f as usize];
            let tri = locals[p].pos[j];
            let (a, b) = (tri[k as usize], tri[(k as usize + 1) % 3]);
            let label = make_label(number, a, b, &tri, opts.label_mm);
            // a 16-gon around the circle that holds the label's square box in any rotation
            let r = 0.5 * label.size * std::f64::consts::SQRT_2 / (std::f64::consts::PI / 16.0).cos();
            for i in 0..16 {
                let t = i as f64 * std::f64::consts::PI / 8.0;
                label_pts[p].push(add(label.pos, [r * t.cos(), r * t.sin()]));
            }
            sides.push(EdgeSide { piece: p, face: j, a, b, label });
            let mate = ed.occ[1 - s].0;
            let tf = ctx.tris[f as usize];
            let (va, vb) = (tf[k as usize], tf[(k as usize + 1) % 3]);
            let fa = free_angle(a, b, 1.0, j, &locals[p].pos, &grids[p], &tab_polys[p], &tab_grids[p]);
            let fb = free_angle(b, a, -1.0, j, &locals[p].pos, &grids[p], &tab_polys[p], &tab_grids[p]);
            let ta = (0.85 * ctx.angle_at(mate, va)).min(max_tab_angle).min(0.8 * fa);
            let tb = (0.85 * ctx.angle_at(mate, vb)).min(max_tab_angle).min(0.8 * fb);
            let l = dist(a, b);
            let hmax = 0.9 * l / (1.0 / ta.tan() + 1.0 / tb.tan());
            cand.push((p, a, b, ta, tb, opts.tab_mm.min(hmax)));
        }
        let pref = if cand[1].5 > cand[0].5 + 1e-9 { 1 } else { 0 };
        let mut chosen = None;
        'sides: for s in [pref, 1 - pref] {
            let (p, a, b, ta, tb, h0) = cand[s];
            let hmin = (0.2 * opts.tab_mm).min(1.0);
            // shrink until it fits (the full height first, then by 0.75 steps)
            let mut h = h0;
            loop {
                if h < 0.25 * hmin {
                    break;
                }
                let poly = tab_polygon(a, b, ta, tb, h);
                let bb = bbox(&poly);
                let lp = &locals[p];
                let hit = grids[p].any(&bb, |id| convex_overlap(&poly, &lp.pos[id as usize], EPS_OVERLAP))
                    || tab_grids[p]
                        .any(&bb, |id| convex_overlap(&poly, &tab_polys[p][id as usize], EPS_OVERLAP));
                if !hit {
                    tab_grids[p].insert(tab_polys[p].len() as u32, &bb);
                    tab_polys[p].push(poly.clone());
                    chosen = Some((s, poly, h));
                    break 'sides;
                }
                h *= 0.75;
            }
        }
        let sides: [EdgeSide; 2] = [sides[0].clone(), sides[1].clone()];
        let (tab_side, tab, mark) = match chosen {
            Some((s, poly, h)) => {
                stats.tabs += 1;
                if h < opts.tab_mm - 1e-9 {
                    stats.shrunk += 1;
                }
                if s != pref {
                    stats.moved += 1;
                }
                (Some(s), Some(Tab { polygon: poly, height_mm: h }), false)
            }
            None => {
                stats.marks += 1;
                (None, None, true)
            }
        };
        cut_edges.push(CutEdge {
            number,
            vertices: [ed.v[0] as usize, ed.v[1] as usize],
            sides,
            tab_side,
            tab,
            mark,
        });
    }

    // layout: one rigid transform + page per piece
    let mut footprints: Vec<Vec<P2>> =
        locals.iter().map(|lp| lp.pos.iter().flat_map(|t| t.iter().copied()).collect()).collect();
    let face_hulls: Vec<Vec<P2>> = footprints.iter().map(|f| convex_hull(f.clone())).collect();
    for (p, tp) in tab_polys.iter().enumerate() {
        for poly in tp {
            footprints[p].extend(poly.iter().copied());
        }
        footprints[p].extend(label_pts[p].iter().copied());
    }
    let placements = crate::papercraft::layout::layout(
        &footprints,
        &face_hulls,
        ctx.area_w,
        ctx.area_h,
        opts.margin_mm,
        opts.spacing_mm,
    );
    let pages = placements.iter().map(|p| p.0 + 1).max().unwrap_or(0);

    // apply transforms
    let mut pieces = Vec::with_capacity(locals.len());
    let mut folds = Vec::new();
    for (p, lp) in locals.iter().enumerate() {
        let (page, t) = placements[p];
        let faces: Vec<NetFace> = lp
            .faces
            .iter()
            .zip(&lp.pos)
            .map(|(&f, tri)| NetFace {
                source_face: f as usize,
                corners: tri.map(|q| t.apply(q)),
                uv: ctx.uv.map(|uv| {
                    let b = 3 * f as usize;
                    [uv[b], uv[b + 1], uv[b + 2]]
                }),
            })
            .collect();
        for h in &lp.hinges {
            if h.angle_deg.abs() >= opts.fold_threshold_deg {
                let f = lp.faces[h.faces[0]];
                let tri = &faces[h.faces[0]].corners;
                let a = tri[ctx.corner_of(f, h.vertices[0] as u32)];
                let b = tri[ctx.corner_of(f, h.vertices[1] as u32)];
                folds.push(Fold {
                    piece: p,
                    a,
                    b,
                    kind: if h.angle_deg > 0.0 { FoldKind::Mountain } else { FoldKind::Valley },
                    angle_deg: h.angle_deg.abs(),
                });
            }
        }
        let outline = outline_loops(ctx, lp, &faces, &is_hinge);
        pieces.push(Piece { page, faces, hinges: lp.hinges.clone(), outline, id: Default::default() });
    }
    let rot_deg = |p: usize| placements[p].1.angle().to_degrees();
    for ce in &mut cut_edges {
        for s in &mut ce.sides {
            let t = placements[s.piece].1;
            s.a = t.apply(s.a);
            s.b = t.apply(s.b);
            s.label.pos = t.apply(s.label.pos);
            let mut r = s.label.rotation_deg + rot_deg(s.piece);
            if r > 180.0 {
                r -= 360.0;
            }
            if r <= -180.0 {
                r += 360.0;
            }
            s.label.rotation_deg = r;
        }
        if let (Some(s), Some(tab)) = (ce.tab_side, ce.tab.as_mut()) {
            let t = placements[ce.sides[s].piece].1;
            for q in &mut tab.polygon {
                *q = t.apply(*q);
            }
        }
    }
    let net = Net { options: opts.clone(), pages, pieces, cut_edges, folds, boundary_edges };
    (net, stats)
}

fn outline_loops(ctx: &Ctx, lp: &LocalPiece, faces: &[NetFace], is_hinge: &[bool]) -> Vec<Vec<P2>> {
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
    let mut by_start: HashMap<Key, Vec<usize>> = HashMap::new();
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

pub(crate) fn run(
    positions: &[[f64; 3]],
    triangles: &[[u32; 3]],
    uv: Option<&[[f32; 2]]>,
    opts: &NetOptions,
) -> Result<(Net, NetReport), UnfoldError> {
    let bad = |s: &str| Err(UnfoldError::BadOptions(s.to_string()));
    let vals = [
        opts.page_mm[0],
        opts.page_mm[1],
        opts.margin_mm,
        opts.footer_mm,
        opts.tab_mm,
        opts.fold_threshold_deg,
        opts.label_mm,
        opts.spacing_mm,
    ];
    if vals.iter().any(|v| !v.is_finite() || *v < 0.0)
        || opts.slit_leaf_deg.is_some_and(|v| !v.is_finite() || v < 0.0)
    {
        return bad("all sizes must be finite and non-negative");
    }
    let area_w = opts.page_mm[0] - 2.0 * opts.margin_mm;
    let area_h = opts.page_mm[1] - 2.0 * opts.margin_mm - opts.footer_mm;
    let grow = opts.tab_mm + 0.5 * opts.spacing_mm;
    if area_w - 2.0 * grow <= 0.0 || area_h - 2.0 * grow <= 0.0 {
        return bad("page minus margins leaves no room for a face with tabs");
    }
    mesh::validate(positions, triangles)?;
    if let Some(u) = uv
        && u.len() != 3 * triangles.len()
    {
        return Err(UnfoldError::UvCountMismatch { expected: 3 * triangles.len(), got: u.len() });
    }
    let topo = mesh::build(positions, triangles)?;
    let avg_len = topo.edges.iter().map(|e| e.length).sum::<f64>() / topo.edges.len().max(1) as f64;
    let ctx = Ctx {
        pos: positions,
        tris: triangles,
        uv,
        topo,
        opts,
        area_w,
        area_h,
        grow,
        cell: (1.5 * avg_len).max(1e-6),
        vstar: Vec::new(),
        vdefect: Vec::new(),
    };
    let mut ctx = ctx;
    {
        let nv = positions.len();
        let mut vstar = vec![Vec::new(); nv];
        let mut vdefect = vec![2.0 * std::f64::consts::PI; nv];
        for (f, t) in triangles.iter().enumerate() {
            for &v in t {
                vstar[v as usize].push(f as u32);
                vdefect[v as usize] -= ctx.angle_at(f as u32, v);
            }
        }
        for e in &ctx.topo.edges {
            if e.occ.len() != 2 || !e.hinge_ok {
                vdefect[e.v[0] as usize] = f64::INFINITY;
                vdefect[e.v[1] as usize] = f64::INFINITY;
            }
        }
        ctx.vstar = vstar;
        ctx.vdefect = vdefect;
    }
    let ctx = ctx;
    // every single face must fit; otherwise tell the largest scale that fits
    let mut worst: Option<(usize, f64)> = None;
    for f in 0..triangles.len() {
        let hull = convex_hull(ctx.canonical(f as u32).to_vec());
        if !hull_fits(&hull, grow, area_w, area_h) {
            let (w2, h2) = (area_w - 2.0 * grow, area_h - 2.0 * grow);
            let s = hull_rects(&hull)
                .iter()
                .map(|&(_, a, b)| (w2 / a).min(h2 / b).max((w2 / b).min(h2 / a)))
                .fold(0.0, f64::max);
            if worst.is_none_or(|w| s < w.1) {
                worst = Some((f, s));
            }
        }
    }
    if let Some((face, _)) = worst {
        let (w2, h2) = (area_w - 2.0 * grow, area_h - 2.0 * grow);
        let max_scale = (0..triangles.len())
            .map(|f| {
                let hull = convex_hull(ctx.canonical(f as u32).to_vec());
                hull_rects(&hull)
                    .iter()
                    .map(|&(_, a, b)| (w2 / a).min(h2 / b).max((w2 / b).min(h2 / a)))
                    .fold(0.0, f64::max)
            })
            .fold(f64::INFINITY, f64::min);
        return Err(UnfoldError::FaceTooLarge { face, max_scale });
    }

    // several deterministic weightings; keep the best net
    let mut variants: Vec<((f64, f64, f64), Growth)> = vec![
        ((1.0, 1.0, 0.0), Growth::Kruskal),
        ((1.0, 1.0, -0.05), Growth::Kruskal),
        ((1.0, 1.0, 0.1), Growth::Kruskal),
        ((1.0, 1.0, 0.0), Growth::Bfs { compact: 0.0, seed_by_area: false }),
        ((1.0, 1.0, 0.0), Growth::Bfs { compact: 0.02, seed_by_area: false }),
        ((1.0, 1.0, 0.05), Growth::Bfs { compact: 0.05, seed_by_area: true }),
        ((1.0, 1.0, 0.0), Growth::Bfs { compact: 0.2, seed_by_area: true }),
    ];
    // the slit-leaf guard pays off with Kruskal growth (many small islands
    // to choose from); BFS variants run unguarded, and on smaller meshes
    // (where the extra time is small) also guarded
    let leaf_deg = opts.slit_leaf_deg.unwrap_or(DEFAULT_SLIT_LEAF_DEG);
    let nplain = variants.len();
    if leaf_deg > 0.0 && triangles.len() <= GUARDED_BFS_MAX_FACES {
        let bfs: Vec<_> = variants.iter().filter(|v| matches!(v.1, Growth::Bfs { .. })).copied().collect();
        variants.extend(bfs);
    }
    let nvar = variants.len();
    let variants = &variants;
    let run_variant = |i: usize| {
        let ((wc, wv, wl), growth) = variants[i];
        let guard = opts.slit_guard_deg.to_radians();
        let order = edge_order(&ctx, wc, wv, wl);
        let leaf_guard = match growth {
            Growth::Kruskal => leaf_deg,
            Growth::Bfs { .. } if i >= nplain => leaf_deg,
            Growth::Bfs { .. } => 0.0,
        };
        let isl = grow_islands(&ctx, &order, growth, guard, leaf_guard.to_radians(), 0.02);
        let (net, st) = assemble(&ctx, &isl);
        let (ov, oob) = self_check(&net);
        // a piece costs as much as MARK_PER_PIECE marks (cut edges without tab)
        let score = (ov + oob, net.pages, MARKS_PER_PIECE * net.pieces.len() + st.marks, net.pieces.len(), i);
        if std::env::var_os("UNFOLD_DEBUG").is_some() {
            let sizes: Vec<usize> = net.pieces.iter().map(|p| p.faces.len()).collect();
            eprintln!("variant {i} {growth:?}: score {score:?} {:?}", &sizes[..sizes.len().min(6)]);
        }
        (score, net, st)
    };
    // deterministic: every variant runs, the best score wins (ties: lowest index)
    let threads = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1).clamp(1, nvar);
    let mut results: Vec<_> = std::thread::scope(|sc| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let run_variant = &run_variant;
                sc.spawn(move || (t..nvar).step_by(threads).map(run_variant).collect::<Vec<_>>())
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("variant thread panicked")).collect()
    });
    results.sort_by_key(|r| r.0);
    let best = results.into_iter().next().map(|(s, n, t)| (n, t, s));
    let (net, st, _) = best.unwrap();
    let (overlaps, out_of_bounds) = self_check(&net);
    let face_area: f64 = net
        .pieces
        .iter()
        .flat_map(|p| p.faces.iter())
        .map(|f| 0.5 * area2(f.corners[0], f.corners[1], f.corners[2]).abs())
        .sum();
    let (mut lf, mut lmm) = (0usize, [0.0, 0.0]);
    for p in &net.pieces {
        if p.faces.len() > lf {
            lf = p.faces.len();
            let pts: Vec<P2> = p.faces.iter().flat_map(|f| f.corners).collect();
            let b = bbox(&pts);
            lmm = [b[2] - b[0], b[3] - b[1]];
        }
    }
    let report = NetReport {
        pieces: net.pieces.len(),
        pages: net.pages,
        faces: triangles.len(),
        cut_edges: net.cut_edges.len(),
        tabs: st.tabs,
        tabs_shrunk: st.shrunk,
        tabs_moved_to_other_side: st.moved,
        marks: st.marks,
        folds_drawn: net.folds.len(),
        paper_use: face_area / (net.pages.max(1) as f64 * area_w * area_h),
        overlaps,
        out_of_bounds,
        largest_piece_faces: lf,
        largest_piece_mm: lmm,
        inconsistent_edges: ctx.topo.inconsistent,
    };
    Ok((net, report))
}

pub(crate) fn self_check(net: &Net) -> (usize, usize) {
    let o = &net.options;
    let (x0, y0) = (o.margin_mm - 1e-6, o.margin_mm - 1e-6);
    let (x1, y1) = (o.page_mm[0] - o.margin_mm + 1e-6, o.page_mm[1] - o.margin_mm - o.footer_mm + 1e-6);
    let inside = |p: &P2| p[0] >= x0 && p[0] <= x1 && p[1] >= y0 && p[1] <= y1;
    let mut oob = 0;
    let mut per_page: Vec<Vec<Vec<P2>>> = vec![Vec::new(); net.pages];
    for p in &net.pieces {
        for f in &p.faces {
            if !f.corners.iter().all(inside) {
                oob += 1;
            }
            per_page[p.page].push(f.corners.to_vec());
        }
    }
    for ce in &net.cut_edges {
        for s in &ce.sides {
            let h = 0.5 * s.label.size;
            let l = s.label.pos;
            if !inside(&[l[0] - h, l[1] - h]) || !inside(&[l[0] + h, l[1] + h]) {
                oob += 1;
            }
        }
        if let (Some(s), Some(t)) = (ce.tab_side, &ce.tab) {
            if !t.polygon.iter().all(inside) {
                oob += 1;
            }
            per_page[net.pieces[ce.sides[s].piece].page].push(t.polygon.clone());
        }
    }
    let mut overlaps = 0;
    for polys in &per_page {
        if polys.is_empty() {
            continue;
        }
        let avg = polys
            .iter()
            .map(|p| {
                let b = bbox(p);
                (b[2] - b[0]).max(b[3] - b[1])
            })
            .sum::<f64>()
            / polys.len() as f64;
        let mut g = Grid::new(avg.max(1e-3));
        let bbs: Vec<[f64; 4]> = polys.iter().map(|p| bbox(p)).collect();
        for (i, b) in bbs.iter().enumerate() {
            g.insert(i as u32, b);
        }
        let mut seen = std::collections::HashSet::new();
        for (i, b) in bbs.iter().enumerate() {
            g.any(b, |j| {
                let j = j as usize;
                if j > i && seen.insert((i, j)) && convex_overlap(&polys[i], &polys[j], 1e-6) {
                    overlaps += 1;
                    if std::env::var_os("UNFOLD_DEBUG").is_some() {
                        eprintln!("overlap {:?} {:?}", polys[i], polys[j]);
                    }
                }
                false
            });
        }
    }
    (overlaps, oob)
}

//! The cut tree: which edges are folded and which cut. Edges are ordered by cost (flat first), islands
//! grown by Kruskal or best-first growth with slit guards, then joined and repaired.

use crate::papercraft::context::Ctx;
use crate::papercraft::geom::*;
use crate::papercraft::islands::Islands;

/// Slit leaves at vertices whose angle defect is below this many degrees are opened after growth: the
/// two sides of such a slit meet at the defect angle, too narrow for a glue tab of usable size (a 2 mm
/// tab on a 8 mm edge needs a base angle of about 21°, and tabs take at most 80 % of the free angle).
pub(super) const OPEN_SLIT_DEG: f64 = 30.0;

/// Edge cost: low = fold first. Flat edges are folded, sharp edges cut.
pub(super) fn edge_order(ctx: &Ctx, w_convex: f64, w_concave: f64, w_len: f64) -> Vec<u32> {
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
pub(super) enum Growth {
    /// Kruskal over all edges: every face starts as a piece.
    Kruskal,
    /// One piece at a time from a seed, best edge first (priority queue);
    /// `compact` weights the 3-D distance to the seed (compact pieces).
    Bfs { compact: f64, seed_by_area: bool },
}

pub(super) fn grow_islands(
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
    // slits too narrow for a tab are opened, then pieces joined again without new ones
    let open = OPEN_SLIT_DEG.to_radians();
    if open_slits(ctx, &mut isl, order, open) > 0 {
        isl.leaf_guard = open;
        for &e in order {
            isl.try_join(ctx, e);
        }
        repair(ctx, &mut isl, order, small_frac);
    }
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
            for &f in isl.faces[s as usize].iter() {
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

/// The edges of the ring around vertex `v` (each once).
fn ring_edges(ctx: &Ctx, v: u32) -> Vec<u32> {
    let mut out = Vec::with_capacity(8);
    for &q in &ctx.vstar[v as usize] {
        let t = ctx.tris[q as usize];
        for k in 0..3 {
            if t[k] == v || t[(k + 1) % 3] == v {
                let e = ctx.topo.face_edges[q as usize][k];
                if !out.contains(&e) {
                    out.push(e);
                }
            }
        }
    }
    out
}

/// Opens the slit leaves whose defect is below `guard` (radians): a vertex whose whole ring lies in one
/// piece around a single cut edge opens by its defect only, too narrow for a usable tab. One hinge of the
/// ring is cut, which splits the piece in two and opens the vertex: the sharpest fold whose smaller side
/// keeps at least four faces, else the most even split. Returns the number of slits opened.
fn open_slits(ctx: &Ctx, isl: &mut Islands, order: &[u32], guard: f64) -> usize {
    let mut rank = vec![0usize; ctx.topo.edges.len()];
    for (r, &e) in order.iter().enumerate() {
        rank[e as usize] = r;
    }
    let mut opened = 0;
    for v in 0..ctx.pos.len() as u32 {
        let star = &ctx.vstar[v as usize];
        if ctx.vdefect[v as usize] >= guard || star.is_empty() {
            continue;
        }
        let i = isl.of[star[0] as usize];
        if star.iter().any(|&q| isl.of[q as usize] != i) {
            continue;
        }
        let ring = ring_edges(ctx, v);
        let hinges: Vec<u32> = ring.iter().copied().filter(|&e| isl.hinge[e as usize]).collect();
        if ring.len() - hinges.len() != 1 {
            continue;
        }
        let n = isl.faces[i as usize].len();
        let best = hinges
            .iter()
            .map(|&h| {
                let s = isl.side_size(ctx, h);
                let small = s.min(n - s);
                (small >= 4, if small >= 4 { rank[h as usize] } else { small }, h)
            })
            .max();
        if let Some((_, _, h)) = best {
            isl.cut_hinge(ctx, i, h);
            opened += 1;
        }
    }
    opened
}

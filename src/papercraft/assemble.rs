//! Assembly of the [`Net`] from a partition into islands: flattening, tabs, labels, page layout and the
//! transforms onto the pages.

use crate::papercraft::context::Ctx;
use crate::papercraft::flatten::{LocalPiece, flatten, outline_loops};
use crate::papercraft::geom::*;
use crate::papercraft::islands::Islands;
use crate::papercraft::labels::{LabelPlacer, LabelStats, Side, label_box};
use crate::papercraft::net::*;
use crate::papercraft::tabs::{TabPlacer, TabStats};

/// The pieces of a partition flattened in their own frames.
struct Parts {
    locals: Vec<LocalPiece>,
    /// Per mesh face: (piece, index in the piece).
    piece_of: Vec<(usize, usize)>,
    is_hinge: Vec<bool>,
}

fn flatten_all(ctx: &Ctx, isl: &Islands) -> Parts {
    let mut order: Vec<usize> = (0..isl.faces.len()).filter(|&i| !isl.faces[i].is_empty()).collect();
    order.sort_by_key(|&i| (std::cmp::Reverse(isl.faces[i].len()), *isl.faces[i].iter().min().unwrap()));
    let locals: Vec<LocalPiece> =
        order.iter().map(|&i| flatten(ctx, &isl.faces[i], &isl.hinges[i])).collect();
    let mut piece_of = vec![(0usize, 0usize); ctx.tris.len()];
    for (p, lp) in locals.iter().enumerate() {
        for (j, &f) in lp.faces.iter().enumerate() {
            piece_of[f as usize] = (p, j);
        }
    }
    let mut is_hinge = vec![false; ctx.topo.edges.len()];
    for &i in &order {
        for &e in isl.hinges[i].iter() {
            is_hinge[e as usize] = true;
        }
    }
    Parts { locals, piece_of, is_hinge }
}

/// The cut edges in the pieces' frames: a tab on one side where one fits (the longest edges first), and
/// both sides' numbers (the shortest edges get the shortest numbers). Also returns the points outside faces and tabs that the layout must
/// keep free (labels of the last resort).
fn cut_edges(ctx: &Ctx, parts: &Parts) -> (Vec<CutEdge>, TabStats, LabelStats, Vec<Vec<P2>>) {
    let Parts { locals, piece_of, is_hinge } = parts;
    let mut cuts: Vec<u32> = (0..ctx.topo.edges.len() as u32)
        .filter(|&e| ctx.topo.edges[e as usize].occ.len() == 2 && !is_hinge[e as usize])
        .collect();
    cuts.sort_by(|&a, &b| {
        ctx.topo.edges[b as usize].length.total_cmp(&ctx.topo.edges[a as usize].length).then(a.cmp(&b))
    });
    let faces: Vec<Vec<[P2; 3]>> = locals.iter().map(|lp| lp.pos.clone()).collect();
    let mut tabs = TabPlacer::new(&faces, ctx.cell);
    let mut labels = LabelPlacer::new(locals.len(), ctx.cell, ctx.opts.label_mm);
    let mut extra: Vec<Vec<P2>> = locals.iter().map(|_| Vec::new()).collect();
    // tabs: the longest edges first
    let sides_of = |tabs: &TabPlacer, e: u32| {
        let ed = &ctx.topo.edges[e as usize];
        [0, 1].map(|s| {
            let (f, k) = ed.occ[s];
            let (p, j) = piece_of[f as usize];
            let tri = locals[p].pos[j];
            let (a, b) = (tri[k as usize], tri[(k as usize + 1) % 3]);
            let (mate, tf) = (ed.occ[1 - s].0, ctx.tris[f as usize]);
            let (va, vb) = (tf[k as usize], tf[(k as usize + 1) % 3]);
            tabs.side(p, j, a, b, [ctx.angle_at(mate, va), ctx.angle_at(mate, vb)])
        })
    };
    let mut placed = Vec::with_capacity(cuts.len());
    for &e in &cuts {
        let cand = sides_of(&tabs, e);
        let chosen = tabs.place(&cand, ctx.opts.tab_mm);
        placed.push((e, cand, chosen));
    }
    // numbers: the shortest edges get the shortest numbers (and their labels, the hardest to fit, go first)
    placed.reverse();
    // (a later number may move an earlier one within its face: the labels are read once all are placed)
    let handles: Vec<[usize; 2]> = placed
        .iter()
        .enumerate()
        .map(|(ci, (_, cand, chosen))| {
            [0, 1].map(|s| {
                let c = &cand[s];
                let tab = chosen.as_ref().filter(|t| t.0 == s).map(|t| t.1.as_slice());
                let tri = locals[c.piece].pos[c.face];
                labels.place(Side { piece: c.piece, face: c.face, a: c.a, b: c.b, tri }, ci + 1, tab)
            })
        })
        .collect();
    let (placed_labels, label_stats) = labels.finish();
    let mut out = Vec::with_capacity(placed.len());
    for (ci, ((e, cand, chosen), handle)) in placed.into_iter().zip(handles).enumerate() {
        let ed = &ctx.topo.edges[e as usize];
        let sides = [0, 1].map(|s| {
            let c = &cand[s];
            let label = placed_labels[handle[s]].clone();
            if !label.on_tab && !label_inside(&label, &locals[c.piece].pos[c.face]) {
                extra[c.piece].extend(label_box(&label));
            }
            EdgeSide { piece: c.piece, face: c.face, a: c.a, b: c.b, label }
        });
        let (tab_side, tab) = match chosen {
            Some((s, polygon, height_mm)) => (Some(s), Some(Tab { polygon, height_mm })),
            None => (None, None),
        };
        out.push(CutEdge {
            number: ci + 1,
            vertices: [ed.v[0] as usize, ed.v[1] as usize],
            sides,
            tab_side,
            mark: tab.is_none(),
            tab,
        });
    }
    let tab_polys = tabs.tabs;
    for (p, tp) in tab_polys.into_iter().enumerate() {
        extra[p].extend(tp.into_iter().flatten());
    }
    (out, tabs.stats, label_stats, extra)
}

fn label_inside(label: &Label, tri: &[P2; 3]) -> bool {
    let b = label_box(label);
    let ccw = area2(tri[0], tri[1], tri[2]) > 0.0;
    (0..3).all(|i| {
        let (p, q) = (tri[i], tri[(i + 1) % 3]);
        b.iter().all(|&c| (area2(p, q, c) > 0.0) == ccw)
    })
}

/// Build the complete net for a given island partition.
pub(super) fn assemble(ctx: &Ctx, isl: &Islands) -> (Net, TabStats, LabelStats) {
    let opts = ctx.opts;
    let parts = flatten_all(ctx, isl);
    let (mut cut_edges, tab_stats, label_stats, extra) = cut_edges(ctx, &parts);
    let boundary_edges = ctx.topo.edges.iter().filter(|e| e.occ.len() == 1).count();
    let Parts { locals, is_hinge, .. } = &parts;

    // layout: one rigid transform + page per piece
    let mut footprints: Vec<Vec<P2>> =
        locals.iter().map(|lp| lp.pos.iter().flat_map(|t| t.iter().copied()).collect()).collect();
    let face_hulls: Vec<Vec<P2>> = footprints.iter().map(|f| convex_hull(f.clone())).collect();
    for (p, pts) in extra.into_iter().enumerate() {
        footprints[p].extend(pts);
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
        let outline = outline_loops(ctx, lp, &faces, is_hinge);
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
    (net, tab_stats, label_stats)
}

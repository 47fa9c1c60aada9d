//! Assembly of the [`Net`] from a partition into islands: flattening, tabs, labels, page layout and the
//! transforms onto the pages.

use crate::papercraft::context::{Ctx, EPS_OVERLAP};
use crate::papercraft::flatten::{LocalPiece, flatten, outline_loops};
use crate::papercraft::geom::*;
use crate::papercraft::islands::Islands;
use crate::papercraft::labels::make_label;
use crate::papercraft::net::*;
use crate::papercraft::tabs::{TabStats, free_angle, tab_polygon};

/// Build the complete net for a given island partition.
pub(super) fn assemble(ctx: &Ctx, isl: &Islands) -> (Net, TabStats) {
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
        pieces.push(Piece { page, faces, hinges: lp.hinges.clone(), outline });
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

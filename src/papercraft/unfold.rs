//! Unfolding: several deterministic cut-tree variants, each assembled into a net; the best one wins.

use crate::papercraft::assemble::assemble;
use crate::papercraft::check::self_check;
use crate::papercraft::context::Ctx;
use crate::papercraft::cut_tree::{Growth, edge_order, grow_islands};
use crate::papercraft::geom::*;
use crate::papercraft::net::*;
use crate::papercraft::piece_ids::place_piece_ids;

/// Default of [`NetOptions::slit_leaf_deg`].
const DEFAULT_SLIT_LEAF_DEG: f64 = 10.0;
/// Variant choice: one more piece is worth this many cut edges without tab.
const MARKS_PER_PIECE: usize = 20;
/// Variant choice: one more page is worth this many pieces (paper is cheaper than assembly work).
const PIECES_PER_PAGE: usize = 5;

/// Unfold a triangle mesh (positions in mm) into printable nets: the best variant's net, with its pieces'
/// ids placed.
pub fn unfold(
    positions: &[[f64; 3]],
    triangles: &[[u32; 3]],
    uv: Option<&[[f32; 2]]>,
    opts: &NetOptions,
) -> Result<(Net, NetReport), UnfoldError> {
    let ctx = Ctx::new(positions, triangles, uv, opts)?;
    let (area_w, area_h) = (ctx.area_w, ctx.area_h);

    // several deterministic weightings; keep the best net
    // (convex, concave, length) weights of the edge cost (`edge_order`); a negative length weight folds
    // long edges first, which shortens the cut line (Blender's Export Paper Model uses 0.5, 1, -0.05)
    let variants: Vec<((f64, f64, f64), Growth)> = vec![
        ((1.0, 1.0, 0.0), Growth::Kruskal),
        ((1.0, 1.0, -0.05), Growth::Kruskal),
        ((0.5, 1.0, -0.05), Growth::Kruskal),
        ((0.5, 1.0, -0.5), Growth::Kruskal),
        ((1.0, 1.0, -1.0), Growth::Kruskal),
        ((1.0, 1.0, -2.0), Growth::Kruskal),
        ((1.0, 1.0, 0.0), Growth::Bfs { compact: 0.05, seed_by_area: true }),
        ((1.0, 1.0, -0.5), Growth::Bfs { compact: 0.0, seed_by_area: true }),
    ];
    // the slit-leaf guard pays off with Kruskal growth (many small islands to choose from); BFS variants
    // run unguarded (the slits they leave are opened after growth: guarded copies of them, tried before,
    // cost a third of the time and gained at most a piece)
    let leaf_deg = opts.slit_leaf_deg.unwrap_or(DEFAULT_SLIT_LEAF_DEG);
    let nvar = variants.len();
    let variants = &variants;
    let run_variant = |i: usize| {
        let ((wc, wv, wl), growth) = variants[i];
        let guard = opts.slit_guard_deg.to_radians();
        let order = edge_order(&ctx, wc, wv, wl);
        let leaf_guard = match growth {
            Growth::Kruskal => leaf_deg,
            Growth::Bfs { .. } => 0.0,
        };
        let isl = grow_islands(&ctx, &order, growth, guard, leaf_guard.to_radians(), 0.02);
        let (net, st, ls) = assemble(&ctx, &isl);
        let (ov, oob) = self_check(&net);
        // a piece costs as much as MARK_PER_PIECE marks (cut edges without tab); a tab or label under its
        // minimum size as a mark; then the shorter cut line wins (less to cut and to glue), to 0.1 mm
        let flaws = st.marks + st.below_min + ls.below_min + ls.collisions;
        let cut_mm: f64 = net.cut_edges.iter().map(|c| dist(c.sides[0].a, c.sides[0].b)).sum();
        let work = MARKS_PER_PIECE * (PIECES_PER_PAGE * net.pages + net.pieces.len()) + flaws;
        let score = (ov + oob, work, (cut_mm * 10.0) as u64, i);
        if std::env::var_os("UNFOLD_DEBUG").is_some() {
            let sizes: Vec<usize> = net.pieces.iter().map(|p| p.faces.len()).collect();
            eprintln!("variant {i} {growth:?}: score {score:?} {:?}", &sizes[..sizes.len().min(6)]);
        }
        (score, net, (st, ls))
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
    let (mut net, (st, ls), _) = best.unwrap();
    place_piece_ids(&mut net);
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
        tabs_below_min: st.below_min,
        labels_on_tabs: ls.on_tabs,
        labels_below_min: ls.below_min,
        smallest_label_mm: if ls.smallest_mm.is_finite() { ls.smallest_mm } else { 0.0 },
        label_collisions: ls.collisions,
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

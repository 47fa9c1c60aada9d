//! The line a knife follows around a piece: its outline with its tabs, one closed loop per boundary loop.

use super::geom::P2;
use super::net::Net;
use std::collections::HashMap;

type Key = (i64, i64);

fn key(p: P2) -> Key {
    ((p[0] * 1e6).round() as i64, (p[1] * 1e6).round() as i64)
}

/// The closed loops around piece `piece` (outer loop first, then its holes): its outline, with every tab on
/// the piece walked around instead of along its base. A tab's base is a fold, not a cut.
pub fn cut_loops(net: &Net, piece: usize) -> Vec<Vec<P2>> {
    // Base (a, b) in the face's corner order → the tab's top corners next to a and next to b.
    let mut tabs: HashMap<(Key, Key), (P2, P2)> = HashMap::new();
    for ce in &net.cut_edges {
        if let (Some(s), Some(tab)) = (ce.tab_side, &ce.tab)
            && ce.sides[s].piece == piece
            && let [a, b, top_b, top_a] = tab.polygon[..]
        {
            tabs.insert((key(a), key(b)), (top_a, top_b));
        }
    }
    net.pieces[piece]
        .outline
        .iter()
        .map(|lp| {
            let mut out = Vec::with_capacity(lp.len() + 2 * tabs.len());
            for (i, &p) in lp.iter().enumerate() {
                out.push(p);
                let q = lp[(i + 1) % lp.len()];
                if let Some(&(top_a, top_b)) = tabs.get(&(key(p), key(q))) {
                    out.extend([top_a, top_b]);
                }
            }
            out
        })
        .collect()
}

/// The bases of the tabs on page `page`: the score lines a tab is folded back along.
pub fn tab_bases(net: &Net, page: usize) -> Vec<[P2; 2]> {
    net.cut_edges
        .iter()
        .filter_map(|ce| {
            let side = &ce.sides[ce.tab_side?];
            let tab = ce.tab.as_ref()?;
            (net.pieces[side.piece].page == page && tab.polygon.len() >= 2)
                .then(|| [tab.polygon[0], tab.polygon[1]])
        })
        .collect()
}

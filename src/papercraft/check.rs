//! Self-check of a net: overlapping faces and tabs per page, elements outside the printable area.

use crate::papercraft::geom::*;
use crate::papercraft::net::Net;

/// Internal self-check: overlapping pairs among faces and tabs per page
/// (separating-axis test), and elements outside the printable area.
pub fn self_check(net: &Net) -> (usize, usize) {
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

//! Page layout: minimal-area bounding rectangle per piece, then MaxRects
//! (best short side fit, 90° rotations) over as many pages as needed.

use crate::papercraft::geom::*;

#[derive(Clone, Copy, Debug)]
struct Rect {
    x: f64,
    y: f64,
    w: f64,
    h: f64,
}

struct Bin {
    free: Vec<Rect>,
}

impl Bin {
    fn new(w: f64, h: f64) -> Bin {
        Bin { free: vec![Rect { x: 0.0, y: 0.0, w, h }] }
    }
    /// Best short side fit: (score, x, y, rotated).
    fn find(&self, w: f64, h: f64) -> Option<(f64, f64, f64, f64, bool)> {
        let mut best: Option<(f64, f64, f64, f64, bool)> = None;
        for r in &self.free {
            for (rw, rh, rot) in [(w, h, false), (h, w, true)] {
                if rw <= r.w + 1e-9 && rh <= r.h + 1e-9 {
                    let short = (r.w - rw).min(r.h - rh);
                    let long = (r.w - rw).max(r.h - rh);
                    // prefer top-left positions slightly for compact pages
                    let score = short + 1e-3 * long;
                    if best.is_none_or(|b| (score, r.y, r.x) < (b.0, b.2, b.1)) {
                        best = Some((score, r.x, r.y, 0.0, rot));
                    }
                }
            }
        }
        best
    }
    fn place(&mut self, u: Rect) {
        let mut out = Vec::with_capacity(self.free.len() + 4);
        for r in &self.free {
            if u.x >= r.x + r.w || u.x + u.w <= r.x || u.y >= r.y + r.h || u.y + u.h <= r.y {
                out.push(*r);
                continue;
            }
            if u.x > r.x {
                out.push(Rect { w: u.x - r.x, ..*r });
            }
            if u.x + u.w < r.x + r.w {
                out.push(Rect { x: u.x + u.w, w: r.x + r.w - u.x - u.w, ..*r });
            }
            if u.y > r.y {
                out.push(Rect { h: u.y - r.y, ..*r });
            }
            if u.y + u.h < r.y + r.h {
                out.push(Rect { y: u.y + u.h, h: r.y + r.h - u.y - u.h, ..*r });
            }
        }
        out.retain(|r| r.w > 1e-9 && r.h > 1e-9);
        // prune contained rectangles
        let n = out.len();
        let mut keep = vec![true; n];
        for i in 0..n {
            if !keep[i] {
                continue;
            }
            for j in 0..n {
                if i != j && keep[j] {
                    let (a, b) = (out[i], out[j]);
                    if a.x >= b.x && a.y >= b.y && a.x + a.w <= b.x + b.w && a.y + a.h <= b.y + b.h {
                        keep[i] = false;
                        break;
                    }
                }
            }
        }
        self.free = out.into_iter().zip(keep).filter(|x| x.1).map(|x| x.0).collect();
    }
}

/// Returns (page, transform from piece-local to page coordinates) per piece.
pub fn layout(
    footprints: &[Vec<P2>],
    face_hulls: &[Vec<P2>],
    area_w: f64,
    area_h: f64,
    margin: f64,
    spacing: f64,
) -> Vec<(usize, Rigid)> {
    let bw = area_w + spacing;
    let bh = area_h + spacing;
    // orient each piece: minimal-area rectangle among orientations that fit
    let mut items: Vec<(Rigid, f64, f64)> = Vec::with_capacity(footprints.len());
    for (fp, fh) in footprints.iter().zip(face_hulls) {
        let hull = convex_hull(fp.clone());
        let mut angles: Vec<f64> = hull_rects(&hull).iter().map(|r| r.0).collect();
        angles.extend(hull_rects(fh).iter().map(|r| r.0));
        let mut best: Option<(bool, f64, Rigid, f64, f64)> = None;
        for a in angles {
            let r = Rigid::rotation(-a);
            let pts: Vec<P2> = hull.iter().map(|&p| r.apply(p)).collect();
            let b = bbox(&pts);
            let (w, h) = (b[2] - b[0] + spacing, b[3] - b[1] + spacing);
            let fits = (w <= bw + 1e-9 && h <= bh + 1e-9) || (h <= bw + 1e-9 && w <= bh + 1e-9);
            let area = w * h;
            let t = Rigid { t: [-b[0], -b[1]], ..r };
            let better = match &best {
                None => true,
                Some(bb) => (fits && !bb.0) || (fits == bb.0 && area < bb.1 - 1e-9),
            };
            if better {
                best = Some((fits, area, t, w, h));
            }
        }
        let b = best.unwrap();
        items.push((b.2, b.3, b.4));
    }
    let mut order: Vec<usize> = (0..items.len()).collect();
    order.sort_by(|&a, &b| {
        let ka = items[a].1.max(items[a].2);
        let kb = items[b].1.max(items[b].2);
        kb.total_cmp(&ka).then(a.cmp(&b))
    });
    let mut bins: Vec<Bin> = Vec::new();
    let mut out = vec![(0usize, Rigid::IDENTITY); items.len()];
    for i in order {
        let (t, w, h) = items[i];
        let mut placed = None;
        for (bi, bin) in bins.iter().enumerate() {
            if let Some(f) = bin.find(w, h) {
                placed = Some((bi, f));
                break;
            }
        }
        let (bi, f) = match placed {
            Some(p) => p,
            None => {
                bins.push(Bin::new(bw, bh));
                let bi = bins.len() - 1;
                // a piece larger than a page is placed anyway (reported by the self-check)
                let f = bins[bi].find(w, h).unwrap_or((0.0, 0.0, 0.0, 0.0, false));
                (bi, f)
            }
        };
        let (_, x, y, _, rot) = f;
        let (pw, ph) = if rot { (h, w) } else { (w, h) };
        bins[bi].place(Rect { x, y, w: pw, h: ph });
        let mut t = t;
        if rot {
            // rotate by +90° (clockwise on the page): (x, y) -> (h - y, x), h without spacing
            let r = Rigid { c: 0.0, s: 1.0, t: [h - spacing, 0.0] };
            t = t.then(&r);
        }
        let shift = Rigid { c: 1.0, s: 0.0, t: [margin + x, margin + y] };
        out[i] = (bi, t.then(&shift));
    }
    out
}

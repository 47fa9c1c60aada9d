//! Matching numbers of the cut edges: each side's number on its tab or inside its face beside the edge,
//! at least [`MIN_LABEL_MM`] tall where the piece has room, clear of every line and of the other labels.

use crate::papercraft::context::EPS_OVERLAP;
use crate::papercraft::geom::*;
use crate::papercraft::net::{Label, MIN_CONDENSED};

/// The smallest label height (mm) a person reads at arm's length; smaller ones are a last resort, counted.
pub const MIN_LABEL_MM: f64 = 2.0;
/// Clearance between a label's box and any line (cut, fold, tab base), mm.
const GAP_MM: f64 = 0.25;
/// Clearance on a glue tab (hidden once glued), mm.
const TAB_GAP_MM: f64 = 0.15;
/// The smallest label drawn at all, mm.
const FLOOR_MM: f64 = 0.5;

/// The box a label's text fills, centred on its position (sans-serif digits are at most 0.64 em wide and
/// 0.73 em tall; a number that reads as another one upside down has an underline 0.55 em below the
/// centre): corners, page mm.
pub fn label_box(label: &Label) -> [P2; 4] {
    let [hw, up, down] = extents(label.number, label.size, label.width);
    let (sin, cos) = label.rotation_deg.to_radians().sin_cos();
    let (u, n) = ([cos, sin], [-sin, cos]);
    let c = label.pos;
    [
        add(c, add(mul(u, -hw), mul(n, -up))),
        add(c, add(mul(u, hw), mul(n, -up))),
        add(c, add(mul(u, hw), mul(n, down))),
        add(c, add(mul(u, -hw), mul(n, down))),
    ]
}

/// Half the width of a label's box, and how far it reaches above and below the centre (the underline of a
/// number that reads otherwise upside down lies below), mm.
fn extents(number: usize, size: f64, width: f64) -> [f64; 3] {
    let digits = number.to_string().len() as f64;
    let underlined = reads_otherwise_upside_down(number);
    [0.5 * size * (0.64 * digits * width + 0.1), 0.42 * size, size * if underlined { 0.62 } else { 0.42 }]
}

/// True when every corner lies inside the convex polygon `poly` by at least `gap`.
fn inside(corners: &[P2], poly: &[P2], gap: f64) -> bool {
    let ccw = polygon_area(poly) > 0.0;
    let n = poly.len();
    (0..n).all(|i| {
        let (p, q) = (poly[i], poly[(i + 1) % n]);
        let l = dist(p, q);
        l <= 1e-12
            || corners.iter().all(|&c| {
                let d = cross(sub(q, p), sub(c, p)) / l;
                (if ccw { d } else { -d }) >= gap
            })
    })
}

/// How the labels went.
#[derive(Default)]
pub(super) struct LabelStats {
    pub on_tabs: usize,
    pub below_min: usize,
    pub smallest_mm: f64,
    /// Labels that found no free place and overlap another label or cross a line.
    pub collisions: usize,
}

/// Places the labels piece by piece (local frames), each clear of the earlier ones.
pub(super) struct LabelPlacer {
    grids: Vec<Grid>,
    boxes: Vec<Vec<[P2; 4]>>,
    pub stats: LabelStats,
    label_mm: f64,
}

impl LabelPlacer {
    pub fn new(pieces: usize, cell: f64, label_mm: f64) -> LabelPlacer {
        LabelPlacer {
            grids: (0..pieces).map(|_| Grid::new(cell)).collect(),
            boxes: vec![Vec::new(); pieces],
            stats: LabelStats { smallest_mm: f64::INFINITY, ..LabelStats::default() },
            label_mm,
        }
    }

    fn free(&self, piece: usize, b: &[P2; 4]) -> bool {
        let bb = bbox(b);
        !self.grids[piece].any(&bb, |id| convex_overlap(b, &self.boxes[piece][id as usize], EPS_OVERLAP))
    }

    fn commit(&mut self, piece: usize, label: &Label) {
        let b = label_box(label);
        self.grids[piece].insert(self.boxes[piece].len() as u32, &bbox(&b));
        self.boxes[piece].push(b);
        self.stats.smallest_mm = self.stats.smallest_mm.min(label.size);
        self.stats.below_min += usize::from(label.size < MIN_LABEL_MM.min(self.label_mm) - 1e-9);
    }

    /// The first free label of `sizes` × positions along `a → b` (fractions `ts`), its box `gap` from the
    /// edge towards `inward` and inside `region` by `gap`.
    #[allow(clippy::too_many_arguments)]
    fn search(
        &self,
        piece: usize,
        number: usize,
        a: P2,
        b: P2,
        inward: P2,
        region: &[P2],
        sizes: &[f64],
        ts: &[f64],
        gap: f64,
    ) -> Option<Label> {
        let rotation_deg = sub(b, a)[1].atan2(sub(b, a)[0]).to_degrees();
        let (sin, cos) = rotation_deg.to_radians().sin_cos();
        let down_inward = dot([-sin, cos], inward) > 0.0;
        // at each height the font's own width first, then condensed digits (a number of several digits on
        // a short edge reads better condensed than smaller)
        let widths: &[f64] = if number >= 10 { &[1.0, 0.85, MIN_CONDENSED] } else { &[1.0] };
        for &size in sizes {
            let [_, up, down] = extents(number, size, 1.0);
            let half_height = if down_inward { up } else { down };
            for &width in widths {
                for &t in ts {
                    let base = add(a, mul(sub(b, a), t));
                    let pos = add(base, mul(inward, gap + half_height + 1e-6));
                    let label = Label { number, pos, rotation_deg, size, on_tab: false, width };
                    let bx = label_box(&label);
                    if inside(&bx, region, gap) && self.free(piece, &bx) {
                        return Some(label);
                    }
                }
            }
        }
        None
    }

    /// The label of one side `a → b` of a cut edge on face `tri` of `piece`; on `tab` (the side's tab
    /// polygon, base `a`, `b` first) when it fits there at full size or at least [`MIN_LABEL_MM`].
    pub fn place(
        &mut self,
        piece: usize,
        number: usize,
        a: P2,
        b: P2,
        tri: &[P2; 3],
        tab: Option<&[P2]>,
    ) -> Label {
        let sizes = |top: f64, low: f64| {
            let mut v = vec![top];
            while v[v.len() - 1] * 0.9 > low {
                v.push(v[v.len() - 1] * 0.9);
            }
            if v[v.len() - 1] > low {
                v.push(low);
            }
            v
        };
        let full = self.label_mm;
        let usable = sizes(full, MIN_LABEL_MM.min(full));
        let u = mul(sub(b, a), 1.0 / dist(a, b).max(1e-12));
        if let Some(poly) = tab {
            let out = sub(poly[2], b);
            let out = if cross(u, out) > 0.0 { [-u[1], u[0]] } else { [u[1], -u[0]] };
            if let Some(mut l) =
                self.search(piece, number, a, b, out, poly, &usable, &[0.5, 0.4, 0.6], TAB_GAP_MM)
            {
                l.on_tab = true;
                self.stats.on_tabs += 1;
                self.commit(piece, &l);
                return l;
            }
        }
        let c = tri.iter().copied().find(|&p| dist(p, a) > 1e-12 && dist(p, b) > 1e-12).unwrap_or(tri[2]);
        let inward = if cross(u, sub(c, a)) > 0.0 { [-u[1], u[0]] } else { [u[1], -u[0]] };
        // towards the edge's end first: the labels of a face's edges (corner order) then turn like a
        // pinwheel and leave each other room
        let ts = [0.62, 0.56, 0.68, 0.5, 0.74, 0.44, 0.38, 0.8, 0.32, 0.26];
        let found = self.search(piece, number, a, b, inward, tri, &usable, &ts, GAP_MM).or_else(|| {
            self.search(
                piece,
                number,
                a,
                b,
                inward,
                tri,
                &sizes(MIN_LABEL_MM.min(full) * 0.9, FLOOR_MM),
                &ts,
                GAP_MM,
            )
        });
        let label = found.unwrap_or_else(|| {
            let l = fallback(number, a, b, tri, FLOOR_MM.max(full.min(MIN_LABEL_MM) * 0.25));
            self.stats.collisions +=
                usize::from(!self.free(piece, &label_box(&l)) || !inside(&label_box(&l), tri, 0.0));
            l
        });
        self.commit(piece, &label);
        label
    }
}

/// A label that found no free place: by the incircle, shrunk to the face.
fn fallback(number: usize, a: P2, b: P2, tri: &[P2; 3], size_mm: f64) -> Label {
    let (la, lb, lc) = (dist(tri[1], tri[2]), dist(tri[2], tri[0]), dist(tri[0], tri[1]));
    let per = la + lb + lc;
    let inc = mul(add(add(mul(tri[0], la), mul(tri[1], lb)), mul(tri[2], lc)), 1.0 / per);
    let r = area2(tri[0], tri[1], tri[2]).abs() / per;
    let mid = mul(add(a, b), 0.5);
    let pos = add(mid, mul(sub(inc, mid), (0.6 * size_mm).min(r) / r.max(1e-12)));
    let e = sub(b, a);
    Label {
        number,
        pos,
        rotation_deg: e[1].atan2(e[0]).to_degrees(),
        size: size_mm,
        on_tab: false,
        width: 1.0,
    }
}

/// Whether a number reads as another number when the page is upside down (`6` as `9`, `16` as `91`): such
/// labels are underlined, so the underline says which way is up.
pub fn reads_otherwise_upside_down(number: usize) -> bool {
    let text = number.to_string();
    let turned: Option<String> = text
        .chars()
        .rev()
        .map(|d| match d {
            '0' | '1' | '8' => Some(d),
            '6' => Some('9'),
            '9' => Some('6'),
            _ => None,
        })
        .collect();
    turned.is_some_and(|t| t != text && !t.starts_with('0'))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_that_turn_into_others_are_found() {
        let marked: Vec<usize> = (1..=100).filter(|&n| reads_otherwise_upside_down(n)).collect();
        assert_eq!(marked, [6, 9, 16, 18, 19, 61, 66, 68, 81, 86, 89, 91, 98, 99]);
    }
}

#[cfg(test)]
mod placement_tests {
    use super::*;

    #[test]
    fn two_digit_label_fits_an_equilateral_face() {
        let tri = [[0.0, 0.0], [7.8, 0.0], [3.9, 6.75]];
        let mut lp = LabelPlacer::new(1, 5.0, 2.0);
        let l = lp.place(0, 42, tri[0], tri[1], &tri, None);
        eprintln!("{l:?} {:?}", label_box(&l));
        assert!(l.size >= 2.0, "{l:?}");
        let l = lp.place(0, 43, tri[1], tri[2], &tri, None);
        assert!(l.size >= 2.0, "{l:?}");
        let l = lp.place(0, 44, tri[2], tri[0], &tri, None);
        assert!(l.size >= 2.0, "{l:?}");
    }
}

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

/// One side of a cut edge: the segment `a → b` of face `face` (corners `tri`) of `piece`, in the piece's
/// frame.
#[derive(Clone, Copy)]
pub(super) struct Side {
    pub piece: usize,
    pub face: usize,
    pub a: P2,
    pub b: P2,
    pub tri: [P2; 3],
}

/// A label placed inside a face, with the side it belongs to (so that it can make room for another).
struct InFace {
    handle: usize,
    side: Side,
}

/// Places the labels piece by piece (local frames), each clear of the earlier ones; a label that would
/// have to be smaller than [`MIN_LABEL_MM`] first asks the other labels of its face to move over.
pub(super) struct LabelPlacer {
    grids: Vec<Grid>,
    boxes: Vec<Vec<[P2; 4]>>,
    /// Boxes of labels that moved (their grid entries stay).
    dead: Vec<Vec<bool>>,
    /// Per label: its box's index in its piece.
    box_of: Vec<usize>,
    labels: Vec<Label>,
    /// The labels inside each (piece, face), at full size.
    in_face: FastMap<(usize, usize), Vec<InFace>>,
    on_tabs: usize,
    collisions: usize,
    label_mm: f64,
}

impl LabelPlacer {
    pub fn new(pieces: usize, cell: f64, label_mm: f64) -> LabelPlacer {
        LabelPlacer {
            grids: (0..pieces).map(|_| Grid::new(cell)).collect(),
            boxes: vec![Vec::new(); pieces],
            dead: vec![Vec::new(); pieces],
            box_of: Vec::new(),
            labels: Vec::new(),
            in_face: FastMap::default(),
            on_tabs: 0,
            collisions: 0,
            label_mm,
        }
    }

    /// The label behind a handle.
    #[cfg(test)]
    pub fn label(&self, handle: usize) -> &Label {
        &self.labels[handle]
    }

    /// The labels in the order they were placed (handles are their indices) and how they went.
    pub fn finish(self) -> (Vec<Label>, LabelStats) {
        let min = MIN_LABEL_MM.min(self.label_mm) - 1e-9;
        let stats = LabelStats {
            on_tabs: self.on_tabs,
            below_min: self.labels.iter().filter(|l| l.size < min).count(),
            smallest_mm: self.labels.iter().map(|l| l.size).fold(f64::INFINITY, f64::min),
            collisions: self.collisions,
        };
        (self.labels, stats)
    }

    fn free(&self, piece: usize, b: &[P2; 4]) -> bool {
        let bb = bbox(b);
        !self.grids[piece].any(&bb, |id| {
            !self.dead[piece][id as usize] && convex_overlap(b, &self.boxes[piece][id as usize], EPS_OVERLAP)
        })
    }

    /// Adds a label's box to its piece; returns the box's index.
    fn insert_box(&mut self, piece: usize, label: &Label) -> usize {
        let b = label_box(label);
        let id = self.boxes[piece].len();
        self.grids[piece].insert(id as u32, &bbox(&b));
        self.boxes[piece].push(b);
        self.dead[piece].push(false);
        id
    }

    fn commit(&mut self, piece: usize, label: Label) -> usize {
        let id = self.insert_box(piece, &label);
        self.box_of.push(id);
        self.labels.push(label);
        self.labels.len() - 1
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

    /// A label inside the side's face beside it, at one of `sizes`.
    fn search_face(&self, side: &Side, number: usize, sizes: &[f64]) -> Option<Label> {
        let Side { piece, a, b, tri, .. } = *side;
        let u = mul(sub(b, a), 1.0 / dist(a, b).max(1e-12));
        let c = tri.iter().copied().find(|&p| dist(p, a) > 1e-12 && dist(p, b) > 1e-12).unwrap_or(tri[2]);
        let inward = if cross(u, sub(c, a)) > 0.0 { [-u[1], u[0]] } else { [u[1], -u[0]] };
        // towards the edge's end first: the labels of a face's edges (corner order) then turn like a
        // pinwheel and leave each other room
        let ts = [0.62, 0.56, 0.68, 0.5, 0.74, 0.44, 0.38, 0.8, 0.32, 0.26];
        self.search(piece, number, a, b, inward, &tri, sizes, &ts, GAP_MM)
    }

    /// The sizes from `top` down to `low` in steps of 10 %.
    fn sizes(top: f64, low: f64) -> Vec<f64> {
        let mut v = vec![top];
        while v[v.len() - 1] * 0.9 > low {
            v.push(v[v.len() - 1] * 0.9);
        }
        if v[v.len() - 1] > low {
            v.push(low);
        }
        v
    }

    /// The label numbered `number` of one side of a cut edge, on `tab` (the side's tab polygon, base `a`,
    /// `b` first) when it fits there at full size or at least [`MIN_LABEL_MM`], else in its face; returns
    /// its handle.
    pub fn place(&mut self, side: Side, number: usize, tab: Option<&[P2]>) -> usize {
        let Side { piece, a, b, tri, .. } = side;
        let full = self.label_mm;
        let usable = Self::sizes(full, MIN_LABEL_MM.min(full));
        if let Some(poly) = tab {
            let u = mul(sub(b, a), 1.0 / dist(a, b).max(1e-12));
            let out = sub(poly[2], b);
            let out = if cross(u, out) > 0.0 { [-u[1], u[0]] } else { [u[1], -u[0]] };
            if let Some(mut l) =
                self.search(piece, number, a, b, out, poly, &usable, &[0.5, 0.4, 0.6], TAB_GAP_MM)
            {
                l.on_tab = true;
                self.on_tabs += 1;
                return self.commit(piece, l);
            }
        }
        if let Some(l) =
            self.search_face(&side, number, &usable).or_else(|| self.make_room(&side, number, &usable))
        {
            let handle = self.commit(piece, l);
            self.in_face.entry((piece, side.face)).or_default().push(InFace { handle, side });
            return handle;
        }
        let small = Self::sizes(MIN_LABEL_MM.min(full) * 0.9, FLOOR_MM);
        let label = self.search_face(&side, number, &small).unwrap_or_else(|| {
            let l = fallback(number, a, b, &tri, FLOOR_MM.max(full.min(MIN_LABEL_MM) * 0.25));
            self.collisions +=
                usize::from(!self.free(piece, &label_box(&l)) || !inside(&label_box(&l), &tri, 0.0));
            l
        });
        self.commit(piece, label)
    }

    /// A place at a usable size made by moving one of the face's earlier labels: without it the new label
    /// fits, and then it fits again elsewhere; that label is moved and the new one returned.
    fn make_room(&mut self, side: &Side, number: usize, usable: &[f64]) -> Option<Label> {
        let piece = side.piece;
        let others: Vec<(usize, Side)> =
            self.in_face.get(&(piece, side.face))?.iter().map(|o| (o.handle, o.side)).collect();
        for (handle, other) in others {
            let obox = self.box_of[handle];
            self.dead[piece][obox] = true;
            if let Some(l) = self.search_face(side, number, usable) {
                let trial = self.insert_box(piece, &l);
                let onumber = self.labels[handle].number;
                if let Some(moved) = self.search_face(&other, onumber, usable) {
                    self.dead[piece][trial] = true;
                    let id = self.insert_box(piece, &moved);
                    self.box_of[handle] = id;
                    self.labels[handle] = moved;
                    return Some(l);
                }
                self.dead[piece][trial] = true;
            }
            self.dead[piece][obox] = false;
        }
        None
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
        let side = |a: usize, b: usize| Side { piece: 0, face: 0, a: tri[a], b: tri[b], tri };
        let h = lp.place(side(0, 1), 42, None);
        let l = lp.label(h);
        eprintln!("{l:?} {:?}", label_box(l));
        assert!(l.size >= 2.0, "{l:?}");
        let h = lp.place(side(1, 2), 43, None);
        assert!(lp.label(h).size >= 2.0, "{:?}", lp.label(h));
        let h = lp.place(side(2, 0), 44, None);
        assert!(lp.label(h).size >= 2.0, "{:?}", lp.label(h));
    }
}

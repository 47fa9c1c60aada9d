//! Piece ids: every piece is named A, B, …, Z, AA, AB, … in the order of [`Net::pieces`], and its id is
//! placed on it, inside its outline and clear of its cut lines, its drawn folds, its edge numbers and its
//! marks, as large as the room allows ([`ID_MAX_MM`] down to [`ID_MIN_MM`], never below [`ID_FLOOR_MM`]),
//! at the most open point of the largest free area.
//!
//! The piece is rasterised onto a grid of small cells (at most about 200,000 per piece): a cell is free
//! when its centre lies in a face and no obstacle (an outline or fold segment, an edge number's box, a mark)
//! touches it. A text box fits at a cell when every cell it covers, grown by a gap, is free (a summed-area
//! table answers that in constant time); among the cells where the largest box fits, the one farthest from
//! any obstacle (a chamfer distance transform) is taken. Every free cell lies wholly inside the piece, so a
//! box on free cells never crosses a line.
//!
//! On a finely folded piece (a 2000-face bunny at 100 mm) no spot of [`ID_FLOOR_MM`] may be clear of the
//! drawn folds: the id is then placed clear of the cut lines, numbers and marks only, over fold lines, and
//! marked [`PieceId::cramped`]; only where even that finds no room ([`PieceId::no_room`]) is it put where it
//! covers the least of the outside and of the numbers.

use super::geom::*;
use super::net::{Label, Net, PieceId, mark_position};

/// The largest id, mm.
pub const ID_MAX_MM: f64 = 5.0;
/// The smallest id where the piece allows it, mm.
pub const ID_MIN_MM: f64 = 3.0;
/// The smallest id ever placed clear of lines and labels, mm; below it the id is [`PieceId::cramped`].
pub const ID_FLOOR_MM: f64 = 2.0;
/// The clear gap around an id, mm (at least half a raster cell, see [`Raster::block_segment`]).
const GAP_MM: f64 = 0.2;
/// The sizes tried, largest first, mm.
const SIZES: [f64; 7] = [ID_MAX_MM, 4.5, 4.0, 3.5, ID_MIN_MM, 2.5, ID_FLOOR_MM];

/// The id of piece `index` (0-based): A … Z, AA … AZ, BA … ZZ, AAA … (bijective base 26).
pub fn piece_name(index: usize) -> String {
    let mut n = index + 1;
    let mut letters = Vec::new();
    while n > 0 {
        letters.push((b'A' + ((n - 1) % 26) as u8) as char);
        n = (n - 1) / 26;
    }
    letters.iter().rev().collect()
}

/// Advance widths of the upper-case letters A … Z in Helvetica-Bold, in 1/1000 em (the widest of the
/// standard sans-serif faces' bold capitals, W included).
pub const BOLD_CAPS: [u16; 26] = [
    722, 722, 722, 722, 667, 611, 778, 722, 278, 556, 722, 611, 833, 722, 778, 667, 778, 722, 667, 611, 722,
    667, 944, 667, 667, 611,
];

/// The advance width of an id's text in Helvetica-Bold, em.
pub fn id_advance(text: &str) -> f64 {
    text.chars()
        .map(|c| if c.is_ascii_uppercase() { BOLD_CAPS[(c as u8 - b'A') as usize] as f64 } else { 722.0 })
        .sum::<f64>()
        / 1000.0
}

/// The box kept free for an id of `text` at `size` mm, `[width, height]` in mm: its Helvetica-Bold width
/// with 8 % to spare (for a wider sans-serif face in an SVG viewer), and 0.8 em, the capitals' height
/// (0.72 em) with a little to spare, centred on the text's centre.
pub fn id_box(text: &str, size: f64) -> [f64; 2] {
    [1.08 * id_advance(text) * size, 0.8 * size]
}

/// The corners of the box an edge number covers (its digits, one em tall, and its underline), page mm.
pub fn label_box(label: &Label) -> [P2; 4] {
    let digits = label.number.to_string().len() as f64;
    let (hw, hh) = (0.3 * label.size * digits, 0.62 * label.size);
    rotated_box(label.pos, [hw, hh], label.rotation_deg)
}

/// The corners of a box of half extents `half` centred at `c`, turned by `rotation_deg` (clockwise on the
/// page, y down).
pub fn rotated_box(c: P2, half: [f64; 2], rotation_deg: f64) -> [P2; 4] {
    let (sin, cos) = rotation_deg.to_radians().sin_cos();
    let (ex, ey) = ([cos, sin], [-sin, cos]);
    [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]
        .map(|[sx, sy]| add(c, add(mul(ex, sx * half[0]), mul(ey, sy * half[1]))))
}

/// Names every piece and places its id (see the module's documentation). Called once, on the finished net.
pub fn place_piece_ids(net: &mut Net) {
    let ids: Vec<PieceId> = (0..net.pieces.len()).map(|p| place(net, p)).collect();
    for (piece, id) in net.pieces.iter_mut().zip(ids) {
        piece.id = id;
    }
}

/// The pieces whose id had to be placed without a clear spot of [`ID_FLOOR_MM`].
pub fn cramped_ids(net: &Net) -> usize {
    net.pieces.iter().filter(|p| p.id.cramped).count()
}

/// The raster of one piece: which cells are free, and each free cell's distance to the nearest blocked one.
struct Raster {
    origin: P2,
    cell: f64,
    nx: usize,
    ny: usize,
    blocked: Vec<bool>,
}

impl Raster {
    fn centre(&self, i: usize, j: usize) -> P2 {
        [self.origin[0] + (i as f64 + 0.5) * self.cell, self.origin[1] + (j as f64 + 0.5) * self.cell]
    }

    /// The cell range `[i0, j0, i1, j1]` (inclusive, clamped) that a page-mm box `[x0, y0, x1, y1]` touches.
    fn cells(&self, b: [f64; 4]) -> Option<[usize; 4]> {
        let f = |v: f64, o: f64, n: usize| ((v - o) / self.cell).floor().clamp(-1.0, n as f64) as i64;
        let (i0, i1) = (f(b[0], self.origin[0], self.nx), f(b[2], self.origin[0], self.nx));
        let (j0, j1) = (f(b[1], self.origin[1], self.ny), f(b[3], self.origin[1], self.ny));
        let (i0, j0) = (i0.max(0) as usize, j0.max(0) as usize);
        if i1 < 0 || j1 < 0 || i0 >= self.nx || j0 >= self.ny {
            return None;
        }
        Some([i0, j0, (i1 as usize).min(self.nx - 1), (j1 as usize).min(self.ny - 1)])
    }

    /// Blocks the cells a segment passes through (sampled at half a cell, so a cell it only grazes may be
    /// missed; the gap around an id, more than half a cell, covers that).
    fn block_segment(&mut self, a: P2, b: P2) {
        let steps = (dist(a, b) / (0.5 * self.cell)).ceil().max(1.0) as usize;
        for k in 0..=steps {
            let p = add(a, mul(sub(b, a), k as f64 / steps as f64));
            if let Some([i, j, _, _]) = self.cells([p[0], p[1], p[0], p[1]]) {
                self.blocked[j * self.nx + i] = true;
            }
        }
    }

    /// Blocks the cells that a convex polygon, grown by a cell's half diagonal, holds the centre of.
    fn block_convex(&mut self, poly: &[P2]) {
        let grow = 0.75 * self.cell;
        let b = bbox(poly);
        let Some([i0, j0, i1, j1]) = self.cells([b[0] - grow, b[1] - grow, b[2] + grow, b[3] + grow]) else {
            return;
        };
        let ccw = polygon_area(poly) > 0.0;
        for j in j0..=j1 {
            for i in i0..=i1 {
                let c = self.centre(i, j);
                let inside = (0..poly.len()).all(|k| {
                    let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
                    let e = sub(b, a);
                    let s = cross(e, sub(c, a)) / norm(e).max(1e-12);
                    if ccw { s >= -grow } else { s <= grow }
                });
                if inside {
                    self.blocked[j * self.nx + i] = true;
                }
            }
        }
    }
}

fn tri_contains(t: &[P2; 3], p: P2) -> bool {
    let d = [area2(t[0], t[1], p), area2(t[1], t[2], p), area2(t[2], t[0], p)];
    d.iter().all(|&v| v >= 0.0) || d.iter().all(|&v| v <= 0.0)
}

fn raster(net: &Net, p: usize, folds: bool) -> Raster {
    let piece = &net.pieces[p];
    let corners: Vec<P2> = piece.faces.iter().flat_map(|f| f.corners).collect();
    let b = bbox(&corners);
    let area = (b[2] - b[0]) * (b[3] - b[1]);
    let cell = (area / 60_000.0).sqrt().max(0.2);
    let origin = [b[0] - cell, b[1] - cell];
    let nx = ((b[2] - b[0]) / cell).ceil() as usize + 2;
    let ny = ((b[3] - b[1]) / cell).ceil() as usize + 2;
    let mut r = Raster { origin, cell, nx, ny, blocked: vec![true; nx * ny] };
    // Free: cells whose centre lies in a face.
    for f in &piece.faces {
        let fb = bbox(&f.corners);
        let Some([i0, j0, i1, j1]) = r.cells(fb) else { continue };
        for j in j0..=j1 {
            for i in i0..=i1 {
                if tri_contains(&f.corners, r.centre(i, j)) {
                    r.blocked[j * nx + i] = false;
                }
            }
        }
    }
    // Blocked: the cut lines (the outline, slits included), the drawn folds, the edge numbers, the marks.
    for lp in &piece.outline {
        for k in 0..lp.len() {
            r.block_segment(lp[k], lp[(k + 1) % lp.len()]);
        }
    }
    for fo in net.folds.iter().filter(|fo| folds && fo.piece == p) {
        r.block_segment(fo.a, fo.b);
    }
    for (e, ce) in net.cut_edges.iter().enumerate() {
        for (si, s) in ce.sides.iter().enumerate().filter(|(_, s)| s.piece == p) {
            r.block_convex(&label_box(&s.label));
            if ce.mark {
                let (c, rad) = mark_position(net, e, si);
                let square = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
                r.block_convex(&square.map(|[x, y]| [c[0] + x * rad, c[1] + y * rad]));
            }
        }
    }
    r
}

/// The cells outside piece `p` or on its outline, on the grid of `r` (a raster of the piece).
fn outline_only(net: &Net, p: usize, r: &Raster) -> Vec<bool> {
    let mut bare = Raster { blocked: vec![true; r.nx * r.ny], ..*r };
    for f in &net.pieces[p].faces {
        let Some([i0, j0, i1, j1]) = bare.cells(bbox(&f.corners)) else { continue };
        for j in j0..=j1 {
            for i in i0..=i1 {
                if tri_contains(&f.corners, bare.centre(i, j)) {
                    bare.blocked[j * bare.nx + i] = false;
                }
            }
        }
    }
    for lp in &net.pieces[p].outline {
        for k in 0..lp.len() {
            bare.block_segment(lp[k], lp[(k + 1) % lp.len()]);
        }
    }
    bare.blocked
}

/// Chamfer distance (in cells, 1 and √2 steps) from each cell to the nearest blocked one.
fn clearance(r: &Raster) -> Vec<f32> {
    let (nx, ny) = (r.nx, r.ny);
    let mut d: Vec<f32> = r.blocked.iter().map(|&b| if b { 0.0 } else { f32::INFINITY }).collect();
    let diag = std::f32::consts::SQRT_2;
    for j in 0..ny {
        for i in 0..nx {
            let mut v = d[j * nx + i];
            if i > 0 {
                v = v.min(d[j * nx + i - 1] + 1.0);
            }
            if j > 0 {
                v = v.min(d[(j - 1) * nx + i] + 1.0);
                if i > 0 {
                    v = v.min(d[(j - 1) * nx + i - 1] + diag);
                }
                if i + 1 < nx {
                    v = v.min(d[(j - 1) * nx + i + 1] + diag);
                }
            }
            d[j * nx + i] = v;
        }
    }
    for j in (0..ny).rev() {
        for i in (0..nx).rev() {
            let mut v = d[j * nx + i];
            if i + 1 < nx {
                v = v.min(d[j * nx + i + 1] + 1.0);
            }
            if j + 1 < ny {
                v = v.min(d[(j + 1) * nx + i] + 1.0);
                if i + 1 < nx {
                    v = v.min(d[(j + 1) * nx + i + 1] + diag);
                }
                if i > 0 {
                    v = v.min(d[(j + 1) * nx + i - 1] + diag);
                }
            }
            d[j * nx + i] = v;
        }
    }
    d
}

/// The best centre cell for a box of half extents `half` (mm, gap included): every cell it touches free,
/// farthest from the obstacles; `None` when it fits nowhere.
fn best_fit(r: &Raster, sat: &[u32], clear: &[f32], half: [f64; 2]) -> Option<(usize, usize, f32)> {
    let (nx, ny) = (r.nx, r.ny);
    // From a cell's centre, the box spans cells i + lo ..= i + hi.
    let span = |h: f64| ((0.5 - h / r.cell).floor() as i64, (0.5 + h / r.cell).floor() as i64);
    let ((lx, hx), (ly, hy)) = (span(half[0]), span(half[1]));
    let w = nx + 1;
    let mut best: Option<(usize, usize, f32)> = None;
    for j in 0..ny {
        let (j0, j1) = (j as i64 + ly, j as i64 + hy);
        if j0 < 0 || j1 >= ny as i64 {
            continue;
        }
        for i in 0..nx {
            let (i0, i1) = (i as i64 + lx, i as i64 + hx);
            if i0 < 0 || i1 >= nx as i64 || clear[j * nx + i] <= best.map_or(0.0, |b| b.2) {
                continue;
            }
            let (i0, i1, j0, j1) = (i0 as usize, i1 as usize + 1, j0 as usize, j1 as usize + 1);
            let blocked = sat[j1 * w + i1] + sat[j0 * w + i0] - sat[j0 * w + i1] - sat[j1 * w + i0];
            if blocked == 0 {
                best = Some((i, j, clear[j * nx + i]));
            }
        }
    }
    best
}

/// The summed-area table of a raster's blocked cells, `(nx + 1) × (ny + 1)`.
fn summed(r: &Raster) -> Vec<u32> {
    let (nx, ny) = (r.nx, r.ny);
    let w = nx + 1;
    let mut sat = vec![0u32; w * (ny + 1)];
    for j in 0..ny {
        let mut row = 0;
        for i in 0..nx {
            row += r.blocked[j * nx + i] as u32;
            sat[(j + 1) * w + i + 1] = sat[j * w + i + 1] + row;
        }
    }
    sat
}

/// The id's size, rotation and centre where it fits clear on `r` with a gap of at least `gap` mm around
/// it, if it fits at [`ID_FLOOR_MM`].
fn fit_on(r: &Raster, text: &str, gap: f64) -> Option<(f64, f64, P2)> {
    let sat = summed(r);
    let clear = clearance(r);
    let gap = gap.max(0.55 * r.cell);
    // The largest size that fits upright, and the largest that fits turned to read upwards.
    let fit = |rotation_deg: f64| {
        SIZES.iter().find_map(|&size| {
            let [bw, bh] = id_box(text, size);
            let half = if rotation_deg == 0.0 { [0.5 * bw, 0.5 * bh] } else { [0.5 * bh, 0.5 * bw] };
            let (i, j, _) = best_fit(r, &sat, &clear, [half[0] + gap, half[1] + gap])?;
            Some((size, rotation_deg, r.centre(i, j)))
        })
    };
    match fit(0.0) {
        Some(u) if u.0 >= ID_MIN_MM => Some(u),
        u => match (u, fit(-90.0)) {
            (Some(u), Some(t)) => Some(if t.0 > u.0 { t } else { u }),
            (u, t) => u.or(t),
        },
    }
}

fn place(net: &Net, p: usize) -> PieceId {
    let text = piece_name(p);
    let strict = raster(net, p, true);
    if let Some((size, rotation_deg, pos)) = fit_on(&strict, &text, GAP_MM) {
        return PieceId { text, pos, rotation_deg, size, cramped: false, no_room: false };
    }
    // Over the fold lines, still clear of the cut lines, the numbers and the marks (with the gap, then
    // with only the raster's half cell).
    let loose = raster(net, p, false);
    for gap in [GAP_MM, 0.0] {
        if let Some((size, rotation_deg, pos)) = fit_on(&loose, &text, gap) {
            return PieceId { text, pos, rotation_deg, size, cramped: true, no_room: false };
        }
    }
    // No room at all: where the smallest upright id covers the fewest cells outside the piece or on its
    // cut lines, then the fewest blocked ones (numbers, marks), then the most open such spot; or the
    // centroid of the largest face.
    let r = &loose;
    let bare = Raster { blocked: outline_only(net, p, r), ..*r };
    let (sat, outside, clear) = (summed(r), summed(&bare), clearance(r));
    let [bw, bh] = id_box(&text, ID_FLOOR_MM);
    let span = |h: f64| ((0.5 - h / r.cell).floor() as i64, (0.5 + h / r.cell).floor() as i64);
    let ((lx, hx), (ly, hy)) = (span(0.5 * bw), span(0.5 * bh));
    let covered = |sat: &[u32], k: usize| {
        let (i, j) = ((k % r.nx) as i64, (k / r.nx) as i64);
        let c = |v: i64, n: usize| v.clamp(0, n as i64) as usize;
        let (i0, i1) = (c(i + lx, r.nx), c(i + hx + 1, r.nx));
        let (j0, j1) = (c(j + ly, r.ny), c(j + hy + 1, r.ny));
        let w = r.nx + 1;
        sat[j1 * w + i1] + sat[j0 * w + i0] - sat[j0 * w + i1] - sat[j1 * w + i0]
    };
    let cost = |k: usize| (covered(&outside, k), covered(&sat, k));
    let open = (0..r.nx * r.ny)
        .filter(|&k| !r.blocked[k])
        .min_by(|&a, &b| cost(a).cmp(&cost(b)).then(clear[b].total_cmp(&clear[a])));
    let pos = match open {
        Some(k) => r.centre(k % r.nx, k / r.nx),
        None => {
            let f = net.pieces[p]
                .faces
                .iter()
                .max_by(|a, b| {
                    let s = |c: &[P2; 3]| area2(c[0], c[1], c[2]).abs();
                    s(&a.corners).total_cmp(&s(&b.corners))
                })
                .expect("a piece has faces");
            let c = f.corners;
            mul(add(add(c[0], c[1]), c[2]), 1.0 / 3.0)
        }
    };
    PieceId { text, pos, rotation_deg: 0.0, size: ID_FLOOR_MM, cramped: true, no_room: true }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::papercraft::{NetOptions, unfold};

    #[test]
    fn names_count_in_bijective_base_26() {
        let names: Vec<String> =
            [0, 1, 25, 26, 27, 51, 52, 701, 702].iter().map(|&i| piece_name(i)).collect();
        assert_eq!(names, ["A", "B", "Z", "AA", "AB", "AZ", "BA", "ZZ", "AAA"]);
    }

    #[test]
    fn a_cubes_ids_sit_clear_inside_their_pieces() {
        let (p, t) = crate::papercraft::test_cube(40.0);
        let (net, _) = unfold(&p, &t, None, &NetOptions::default()).unwrap();
        for (k, piece) in net.pieces.iter().enumerate() {
            let id = &piece.id;
            assert_eq!(id.text, piece_name(k));
            assert!(!id.cramped && id.size >= ID_MIN_MM, "{id:?}");
            let [bw, bh] = id_box(&id.text, id.size);
            let corners = rotated_box(id.pos, [0.5 * bw, 0.5 * bh], id.rotation_deg);
            for c in corners {
                assert!(piece.faces.iter().any(|f| tri_contains(&f.corners, c)), "{id:?} leaves its piece");
            }
            for ce in &net.cut_edges {
                for s in ce.sides.iter().filter(|s| std::ptr::eq(&net.pieces[s.piece], piece)) {
                    let b = label_box(&s.label);
                    assert!(!convex_overlap(&corners, &b, 0.0), "{id:?} covers label {}", ce.number);
                }
            }
        }
    }
}

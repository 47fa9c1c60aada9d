//! The assembled model as a vector drawing, for the overview page: orthographic views (front and back, so
//! that every piece of a closed mesh shows in one of them), each a list of flat-shaded triangles sorted back
//! to front (the painter's algorithm), every piece tinted its own light colour, with the piece boundaries
//! to stroke, and each piece's id on the projected centroid of its largest visible face.
//!
//! Visibility is measured on a z-buffer of quarter-millimetre pixels: a face's visible area is its count of
//! nearest pixels. A piece seen in no view (hidden in a hollow) still gets its id, in the view where it
//! faces the viewer most, marked as occluded.

use super::geom::*;
use super::net::Net;
use super::piece_ids::id_advance;

/// The overview's drawing: one or two views, in page mm (y down).
#[derive(Clone, Debug, PartialEq)]
pub struct AssemblyView {
    /// The views, in reading order.
    pub views: Vec<View>,
}

/// One orthographic view of the assembled model.
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    /// What it shows, as its caption says.
    pub caption: String,
    /// The caption's left end on its baseline, page mm.
    pub caption_at: P2,
    /// The caption's height, mm.
    pub caption_mm: f64,
    /// The area the drawing was fitted into (`x, y, width, height`), page mm.
    pub frame: [f64; 4],
    /// The triangles, back to front.
    pub faces: Vec<ViewFace>,
    /// The piece ids.
    pub ids: Vec<ViewId>,
}

/// A projected, flat-shaded triangle.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewFace {
    /// The piece it belongs to.
    pub piece: usize,
    /// Its corners on the page, mm.
    pub points: [P2; 3],
    /// Its shaded colour, RGB in [0, 1].
    pub rgb: [f32; 3],
    /// For each side `k` (corner `k` to `k + 1`): whether it is a piece boundary (a cut edge or the mesh's
    /// boundary), to be stroked.
    pub boundary: [bool; 3],
}

/// A piece's id placed on a view.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewId {
    /// The piece.
    pub piece: usize,
    /// Its id.
    pub text: String,
    /// The text's centre, page mm.
    pub pos: P2,
    /// Its height, mm.
    pub size: f64,
    /// True when no face of the piece is visible in any view: the id marks where the hidden piece lies.
    pub occluded: bool,
}

/// The ids' height on the overview, mm.
pub const ID_MM: f64 = 3.5;
/// The captions' height, mm.
const CAPTION_MM: f64 = 3.0;
/// The z-buffer's pixel, mm on the page.
const PIXEL_MM: f64 = 0.25;
/// The direction of the front view: from 30° to the right of +z and 20° above (y is up).
const YAW_DEG: f64 = 30.0;
const PITCH_DEG: f64 = 20.0;

/// The light tints of the pieces: each piece the palette colour its neighbours (the pieces it shares a cut
/// edge with) do not have, the least used one among those, larger pieces first.
pub fn piece_tints(net: &Net) -> Vec<[f32; 3]> {
    let n = net.pieces.len();
    let mut neighbours = vec![Vec::new(); n];
    for ce in &net.cut_edges {
        let [a, b] = [ce.sides[0].piece, ce.sides[1].piece];
        if a != b && a < n && b < n {
            neighbours[a].push(b);
            neighbours[b].push(a);
        }
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&p| (std::cmp::Reverse(net.pieces[p].faces.len()), p));
    let mut colour = vec![usize::MAX; n];
    let mut used = [0usize; PALETTE];
    for p in order {
        let taken: Vec<usize> = neighbours[p].iter().map(|&q| colour[q]).collect();
        let pick = (0..PALETTE)
            .min_by_key(|&c| (taken.contains(&c), taken.iter().filter(|&&t| t == c).count(), used[c], c))
            .unwrap_or(0);
        colour[p] = pick;
        used[pick] += 1;
    }
    colour.into_iter().map(palette_tint).collect()
}

/// The size of the tints' palette.
const PALETTE: usize = 12;

/// Palette colour `k`: twelve light hues, every other one a little deeper, in an order that puts far
/// hues next to each other.
fn palette_tint(k: usize) -> [f32; 3] {
    let k = k % PALETTE;
    let h = ((k * 5) % PALETTE) as f64 / PALETTE as f64 * 6.0;
    let (s, v) = if k.is_multiple_of(2) { (0.28, 1.0) } else { (0.42, 0.97) };
    let f = h - h.floor();
    let (p, q, t) = (v * (1.0 - s), v * (1.0 - s * f), v * (1.0 - s * (1.0 - f)));
    let rgb = match h as usize {
        0 => [v, t, p],
        1 => [q, v, p],
        2 => [p, v, t],
        3 => [p, q, v],
        4 => [t, p, v],
        _ => [v, p, q],
    };
    rgb.map(|c| c as f32)
}

/// The box an overview id takes, `[width, height]` mm (with its white plate's padding).
pub fn view_id_box(text: &str, size: f64) -> [f64; 2] {
    [id_advance(text) * size + 0.6 * size, 1.25 * size]
}

struct Camera {
    right: P3,
    up: P3,
    toward: P3,
}

impl Camera {
    fn new(toward: P3) -> Camera {
        let world_up = [0.0, 1.0, 0.0];
        let mut right = cross3(world_up, toward);
        if norm3(right) < 1e-9 {
            right = [1.0, 0.0, 0.0];
        }
        let right = scale3(right, 1.0 / norm3(right));
        let up = cross3(toward, right);
        Camera { right, up, toward }
    }

    /// Screen x, y (y down, model units) and depth (larger is nearer).
    fn project(&self, p: P3) -> (P2, f64) {
        ([dot3(p, self.right), -dot3(p, self.up)], dot3(p, self.toward))
    }
}

/// A camera fitted onto the page: model mm to page mm and depth.
struct Projector {
    cam: Camera,
    scale: f64,
    offset: P2,
}

impl Projector {
    fn page(&self, p: P3) -> (P2, f64) {
        let (s, depth) = self.cam.project(p);
        (add(mul(s, self.scale), self.offset), depth)
    }
}

fn scale3(a: P3, s: f64) -> P3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

fn unit3(a: P3) -> P3 {
    scale3(a, 1.0 / norm3(a).max(1e-300))
}

/// The drawing of the model `positions` (mm) and `triangles` (those `net`'s faces index) fitted into
/// `frame` (`x, y, width, height`, page mm): the front view and the back view (turned round, seen from
/// below as much as the front is from above), the back dropped when it shows almost nothing (a relief).
pub fn assembly_view(positions: &[P3], triangles: &[[u32; 3]], net: &Net, frame: [f64; 4]) -> AssemblyView {
    let n = triangles.len();
    let mut piece_of = vec![usize::MAX; n];
    for (p, piece) in net.pieces.iter().enumerate() {
        for f in &piece.faces {
            if f.source_face < n {
                piece_of[f.source_face] = p;
            }
        }
    }
    // Edges to their faces: a side is a boundary where the edge has one face or joins two pieces.
    let mut edges: std::collections::HashMap<(u32, u32), Vec<usize>> = std::collections::HashMap::new();
    for (f, t) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            edges.entry((a.min(b), a.max(b))).or_default().push(f);
        }
    }
    let closed = edges.values().all(|fs| fs.len() == 2);
    let boundary: Vec<[bool; 3]> = triangles
        .iter()
        .enumerate()
        .map(|(f, t)| {
            [0, 1, 2].map(|k| {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let fs = &edges[&(a.min(b), a.max(b))];
                fs.len() != 2 || fs.iter().any(|&g| piece_of[g] != piece_of[f])
            })
        })
        .collect();
    let normals: Vec<P3> = triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            cross3(sub3(b, a), sub3(c, a))
        })
        .collect();
    let tints = piece_tints(net);
    let total_area: f64 = normals.iter().map(|v| 0.5 * norm3(*v)).sum();
    let (yaw, pitch) = (YAW_DEG.to_radians(), PITCH_DEG.to_radians());
    let front = [yaw.sin() * pitch.cos(), pitch.sin(), yaw.cos() * pitch.cos()];
    let mut cameras = vec![("front", Camera::new(front))];
    let back = scale3(front, -1.0);
    let back_area: f64 = normals.iter().filter(|v| dot3(**v, back) > 0.0).map(|v| 0.5 * norm3(*v)).sum();
    if back_area > 0.02 * total_area {
        cameras.push(("back (turned round, seen from below)", Camera::new(back)));
    }
    // Both views at one scale, side by side or one above the other, whichever draws them larger.
    let extents: Vec<[f64; 4]> = cameras
        .iter()
        .map(|(_, cam)| bbox(&positions.iter().map(|&p| cam.project(p).0).collect::<Vec<_>>()))
        .collect();
    let gap = 6.0;
    let band = CAPTION_MM + 2.0;
    let k = cameras.len() as f64;
    let fit = |w: f64, h: f64| {
        extents.iter().fold(f64::INFINITY, |s, e| {
            s.min(w / (e[2] - e[0]).max(1e-9)).min((h - band).max(1.0) / (e[3] - e[1]).max(1e-9))
        })
    };
    let [fx, fy, fw, fh] = frame;
    let row = fit((fw - gap * (k - 1.0)) / k, fh);
    let column = fit(fw, (fh - gap * (k - 1.0)) / k);
    let (scale, cell) = if row > column {
        (row, [(fw - gap * (k - 1.0)) / k, fh])
    } else {
        (column, [fw, (fh - gap * (k - 1.0)) / k])
    };
    let scale = 0.95 * scale;
    let mut views = Vec::new();
    let mut projectors = Vec::new();
    let mut visible: Vec<Vec<(usize, f64, P2)>> = vec![Vec::new(); net.pieces.len()];
    for (v, ((caption, cam), e)) in cameras.iter().zip(&extents).enumerate() {
        let origin = if row > column {
            [fx + v as f64 * (cell[0] + gap), fy]
        } else {
            [fx, fy + v as f64 * (cell[1] + gap)]
        };
        let sub_frame = [origin[0], origin[1] + band, cell[0], cell[1] - band];
        let (dw, dh) = ((e[2] - e[0]) * scale, (e[3] - e[1]) * scale);
        let offset = [
            sub_frame[0] + 0.5 * (sub_frame[2] - dw) - e[0] * scale,
            sub_frame[1] + 0.5 * (sub_frame[3] - dh) - e[1] * scale,
        ];
        let projector = Projector { cam: Camera::new(cam.toward), scale, offset };
        let page = |p: P3| projector.page(p);
        let light = unit3(add3(add3(scale3(cam.toward, 0.8), scale3(cam.up, 0.5)), scale3(cam.right, -0.35)));
        let mut drawn: Vec<(f64, usize, ViewFace)> = Vec::new();
        for (f, t) in triangles.iter().enumerate() {
            let nrm = unit3(normals[f]);
            let facing = dot3(nrm, cam.toward) > 0.0;
            if !facing && closed {
                continue;
            }
            let corners = t.map(|i| page(positions[i as usize]));
            let lambert = dot3(nrm, light).abs() as f32;
            let shade = 0.6 + 0.4 * lambert;
            let base =
                if facing && piece_of[f] != usize::MAX { tints[piece_of[f]] } else { [0.72, 0.72, 0.72] };
            let depth = corners.iter().map(|c| c.1).sum::<f64>() / 3.0;
            let face = ViewFace {
                piece: piece_of[f],
                points: corners.map(|c| c.0),
                rgb: base.map(|c| c * shade),
                boundary: boundary[f],
            };
            drawn.push((depth, f, face));
        }
        drawn.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        // Visible area of each face: its pixels nearest the viewer.
        let seen = visible_pixels(&drawn, triangles, positions, &page, sub_frame);
        for (f, (count, spot)) in seen {
            let p = piece_of[f];
            if p == usize::MAX || dot3(normals[f], cam.toward) <= 0.0 || count < 4 {
                continue;
            }
            visible[p].push((v, count as f64, spot));
        }
        views.push(View {
            caption: caption.to_string(),
            caption_at: [origin[0], origin[1] + CAPTION_MM],
            caption_mm: CAPTION_MM,
            frame: sub_frame,
            faces: drawn.into_iter().map(|d| d.2).collect(),
            ids: Vec::new(),
        });
        projectors.push(projector);
    }
    place_ids(&mut views, &mut visible, positions, triangles, net, &projectors, &normals);
    AssemblyView { views }
}

/// Per face drawn: the count of pixels where it is the nearest, and the spot for its id: the projected
/// centroid where the face is the nearest there, else its nearest pixel to the centroid of its visible
/// pixels (so the spot is always on the face's visible part).
fn visible_pixels(
    drawn: &[(f64, usize, ViewFace)],
    triangles: &[[u32; 3]],
    positions: &[P3],
    page: &dyn Fn(P3) -> (P2, f64),
    frame: [f64; 4],
) -> std::collections::HashMap<usize, (usize, P2)> {
    let (nx, ny) = ((frame[2] / PIXEL_MM).ceil() as usize + 1, (frame[3] / PIXEL_MM).ceil() as usize + 1);
    let pixel =
        |i: usize, j: usize| [frame[0] + (i as f64 + 0.5) * PIXEL_MM, frame[1] + (j as f64 + 0.5) * PIXEL_MM];
    let index = |q: P2| {
        let (i, j) = ((q[0] - frame[0]) / PIXEL_MM, (q[1] - frame[1]) / PIXEL_MM);
        (i >= 0.0 && j >= 0.0 && (i as usize) < nx && (j as usize) < ny).then(|| j as usize * nx + i as usize)
    };
    let mut depth = vec![f64::NEG_INFINITY; nx * ny];
    let mut owner = vec![usize::MAX; nx * ny];
    let mut centroids = std::collections::HashMap::new();
    for (_, f, _) in drawn {
        let c = triangles[*f].map(|i| page(positions[i as usize]));
        let (p, z) = (c.map(|q| q.0), c.map(|q| q.1));
        centroids.insert(*f, mul(add(add(p[0], p[1]), p[2]), 1.0 / 3.0));
        let a = area2(p[0], p[1], p[2]);
        if a.abs() < 1e-12 {
            continue;
        }
        let b = bbox(&p);
        let i0 = ((b[0] - frame[0]) / PIXEL_MM).floor().max(0.0) as usize;
        let j0 = ((b[1] - frame[1]) / PIXEL_MM).floor().max(0.0) as usize;
        let i1 = (((b[2] - frame[0]) / PIXEL_MM).ceil().max(0.0) as usize).min(nx - 1);
        let j1 = (((b[3] - frame[1]) / PIXEL_MM).ceil().max(0.0) as usize).min(ny - 1);
        for j in j0..=j1 {
            for i in i0..=i1 {
                let q = pixel(i, j);
                let w = [area2(p[1], p[2], q) / a, area2(p[2], p[0], q) / a, area2(p[0], p[1], q) / a];
                if w.iter().any(|&x| x < 0.0) {
                    continue;
                }
                let d = w[0] * z[0] + w[1] * z[1] + w[2] * z[2];
                let k = j * nx + i;
                if d > depth[k] {
                    depth[k] = d;
                    owner[k] = *f;
                }
            }
        }
    }
    // Count and sum the visible pixels, then find each face's pixel nearest their centroid.
    let mut seen: std::collections::HashMap<usize, (usize, P2)> = std::collections::HashMap::new();
    for j in 0..ny {
        for i in 0..nx {
            let f = owner[j * nx + i];
            if f != usize::MAX {
                let e = seen.entry(f).or_insert((0, [0.0, 0.0]));
                e.0 += 1;
                e.1 = add(e.1, pixel(i, j));
            }
        }
    }
    let mut nearest: std::collections::HashMap<usize, (f64, P2)> = std::collections::HashMap::new();
    for j in 0..ny {
        for i in 0..nx {
            let f = owner[j * nx + i];
            if f == usize::MAX {
                continue;
            }
            let (count, sum) = seen[&f];
            let (q, mean) = (pixel(i, j), mul(sum, 1.0 / count as f64));
            let d = dist(q, mean);
            let e = nearest.entry(f).or_insert((f64::INFINITY, q));
            if d < e.0 {
                *e = (d, q);
            }
        }
    }
    seen.into_iter()
        .map(|(f, (count, _))| {
            let c = centroids[&f];
            let spot = if index(c).is_some_and(|k| owner[k] == f) { c } else { nearest[&f].1 };
            (f, (count, spot))
        })
        .collect()
}

fn add3(a: P3, b: P3) -> P3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// Each piece's id in every view where it is visible, on its largest visible face (or, where that spot is
/// taken by another id, on its next largest); a piece visible nowhere on its largest face turned towards
/// the viewer, marked occluded.
fn place_ids(
    views: &mut [View],
    visible: &mut [Vec<(usize, f64, P2)>],
    positions: &[P3],
    triangles: &[[u32; 3]],
    net: &Net,
    projectors: &[Projector],
    normals: &[P3],
) {
    let mut taken: Vec<Vec<[P2; 4]>> = vec![Vec::new(); views.len()];
    let boxed = |text: &str, pos: P2| {
        let [w, h] = view_id_box(text, ID_MM);
        super::piece_ids::rotated_box(pos, [0.5 * w, 0.5 * h], 0.0)
    };
    // Larger pieces first, so that small ones move out of their way.
    let mut order: Vec<usize> = (0..net.pieces.len()).collect();
    let area = |p: usize| visible[p].iter().map(|s| s.1).sum::<f64>();
    order.sort_by(|&a, &b| area(b).total_cmp(&area(a)).then(a.cmp(&b)));
    for p in order {
        let text = net.pieces[p].id.text.clone();
        let text = if text.is_empty() { super::piece_ids::piece_name(p) } else { text };
        visible[p].sort_by(|a, b| b.1.total_cmp(&a.1));
        for v in 0..views.len() {
            let spots: Vec<P2> = visible[p].iter().filter(|s| s.0 == v).take(8).map(|s| s.2).collect();
            let Some(&first) = spots.first() else { continue };
            let free = |q: &P2| !taken[v].iter().any(|t| convex_overlap(t, &boxed(&text, *q), 0.0));
            let pos = spots.iter().copied().find(free).unwrap_or(first);
            taken[v].push(boxed(&text, pos));
            views[v].ids.push(ViewId { piece: p, text: text.clone(), pos, size: ID_MM, occluded: false });
        }
        if !visible[p].is_empty() || views.is_empty() {
            continue;
        }
        // Hidden everywhere: on its largest face, in the view it faces most.
        let faces: Vec<usize> = net.pieces[p].faces.iter().map(|f| f.source_face).collect();
        let facing = |v: usize, f: usize| dot3(normals[f], projectors[v].cam.toward).max(0.0);
        let v = (0..views.len())
            .max_by(|&a, &b| {
                let s = |v: usize| faces.iter().map(|&f| facing(v, f)).sum::<f64>();
                s(a).total_cmp(&s(b))
            })
            .unwrap_or(0);
        let Some(&f) = faces.iter().max_by(|&&a, &&b| facing(v, a).total_cmp(&facing(v, b))) else {
            continue;
        };
        let pos = tri_centroid(&triangles[f].map(|i| projectors[v].page(positions[i as usize]).0));
        views[v].ids.push(ViewId { piece: p, text, pos, size: ID_MM, occluded: true });
    }
}

fn tri_centroid(p: &[P2; 3]) -> P2 {
    mul(add(add(p[0], p[1]), p[2]), 1.0 / 3.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::papercraft::{NetOptions, unfold};

    use crate::papercraft::test_cube as cube;

    fn inside(t: &[P2; 3], p: P2) -> bool {
        let d = [area2(t[0], t[1], p), area2(t[1], t[2], p), area2(t[2], t[0], p)];
        d.iter().all(|&v| v >= 0.0) || d.iter().all(|&v| v <= 0.0)
    }

    #[test]
    fn every_piece_is_named_where_it_shows() {
        let (p, t) = cube(40.0);
        // Small pages: the cube comes apart into several pieces.
        let options = NetOptions { page_mm: [110.0, 110.0], margin_mm: 5.0, ..NetOptions::default() };
        let (net, _) = unfold(&p, &t, None, &options).unwrap();
        assert!(net.pieces.len() > 1);
        let frame = [10.0, 30.0, 190.0, 240.0];
        let view = assembly_view(&p, &t, &net, frame);
        assert_eq!(view.views.len(), 2, "a closed mesh is drawn from the front and from the back");
        let mut named = vec![false; net.pieces.len()];
        for v in &view.views {
            // Back faces are culled on a closed mesh: 6 of the 12 faces of a cube seen from a corner.
            assert_eq!(v.faces.len(), 6);
            for f in &v.faces {
                for q in f.points {
                    assert!(q[0] >= frame[0] - 1e-9 && q[0] <= frame[0] + frame[2] + 1e-9);
                    assert!(q[1] >= frame[1] - 1e-9 && q[1] <= frame[1] + frame[3] + 1e-9);
                }
            }
            for id in &v.ids {
                assert!(!id.occluded);
                assert_eq!(id.text, net.pieces[id.piece].id.text);
                // The face drawn last (nearest) under the id belongs to its piece.
                let top = v.faces.iter().rev().find(|f| inside(&f.points, id.pos)).expect("on the model");
                assert_eq!(top.piece, id.piece, "id {} lands on piece {}", id.text, top.piece);
                named[id.piece] = true;
            }
        }
        assert!(named.iter().all(|&n| n), "{named:?}");
        // Neighbouring pieces differ in colour.
        let tints = piece_tints(&net);
        for ce in &net.cut_edges {
            let [a, b] = [ce.sides[0].piece, ce.sides[1].piece];
            assert!(a == b || tints[a] != tints[b], "pieces {a} and {b} share a tint");
        }
    }
}

//! SVG output of one page.

use crate::io::net_page::*;
use crate::papercraft::assembly_view::{AssemblyView, view_id_box};
use crate::papercraft::cut_path::{cut_loops, tab_bases};
use crate::papercraft::geom::*;
use crate::papercraft::{FoldKind, Net};
use svg::Document;
use svg::node::element::{Circle, ClipPath, Definitions, Group, Image, Line, Polygon, Text, Use};

fn f(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.').to_string();
    if s == "-0" { "0".into() } else { s }
}

fn pts(p: &[P2]) -> String {
    p.iter().map(|q| format!("{},{}", f(q[0]), f(q[1]))).collect::<Vec<_>>().join(" ")
}

fn base64(data: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(data.len().div_ceil(3) * 4);
    for c in data.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = ((b[0] as u32) << 16) | ((b[1] as u32) << 8) | b[2] as u32;
        for i in 0..4 {
            if i <= c.len() {
                s.push(T[((n >> (18 - 6 * i)) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// Affine map (SVG `matrix(a b c d e f)`) from texture pixels to page mm
/// for a face with corners `p` and texture coordinates `uv` (v up).
pub fn uv_affine(p: &[P2; 3], uv: &[[f32; 2]; 3], tw: u32, th: u32) -> Option<[f64; 6]> {
    let s: Vec<P2> = uv.iter().map(|t| [t[0] as f64 * tw as f64, (1.0 - t[1] as f64) * th as f64]).collect();
    let (ds1, ds2) = (sub(s[1], s[0]), sub(s[2], s[0]));
    let det = cross(ds1, ds2);
    if det.abs() < 1e-12 {
        return None;
    }
    let (dp1, dp2) = (sub(p[1], p[0]), sub(p[2], p[0]));
    // M [ds1 ds2] = [dp1 dp2]  =>  M = [dp1 dp2] [ds1 ds2]^-1
    let inv = [ds2[1] / det, -ds2[0] / det, -ds1[1] / det, ds1[0] / det]; // [[i00 i01],[i10 i11]]
    let a = dp1[0] * inv[0] + dp2[0] * inv[2];
    let c = dp1[0] * inv[1] + dp2[0] * inv[3];
    let b = dp1[1] * inv[0] + dp2[1] * inv[2];
    let d = dp1[1] * inv[1] + dp2[1] * inv[3];
    let e = p[0][0] - (a * s[0][0] + c * s[0][1]);
    let ff = p[0][1] - (b * s[0][0] + d * s[0][1]);
    Some([a, b, c, d, e, ff])
}

/// An Inkscape layer (a plain group elsewhere) drawn in a line style.
fn layer(style: &LineStyle) -> Group {
    let g = Group::new()
        .set("id", style.id)
        .set("inkscape:groupmode", "layer")
        .set("inkscape:label", style.layer)
        .set("fill", "none")
        .set("stroke", style.hex())
        .set("stroke-width", f(style.width))
        .set("stroke-linecap", "round")
        .set("stroke-linejoin", "round");
    if style.dash.is_empty() {
        g
    } else {
        g.set("stroke-dasharray", style.dash.iter().map(|&d| f(d)).collect::<Vec<_>>().join(" "))
    }
}

fn line(a: P2, b: P2) -> Line {
    Line::new().set("x1", f(a[0])).set("y1", f(a[1])).set("x2", f(b[0])).set("y2", f(b[1]))
}

fn text(s: &str, x: f64, y: f64, size: f64) -> Text {
    Text::new(s).set("x", f(x)).set("y", f(y)).set("font-size", f(size))
}

/// Digits or capitals centred on `c`, turned by `rotation_deg` about it and condensed along the line by
/// `width`: placed by their baseline ([`BASELINE_BELOW_CENTRE`]) with `text-anchor="middle"` (set on the
/// group), which every renderer honours.
fn centred_text(s: &str, c: P2, size: f64, rotation_deg: f64, width: f64) -> Text {
    let t = text(s, c[0], c[1] + BASELINE_BELOW_CENTRE * size, size);
    let (x, y) = (f(c[0]), f(c[1]));
    let mut transform = String::new();
    if rotation_deg != 0.0 {
        transform = format!("rotate({} {x} {y})", f(rotation_deg));
    }
    if width != 1.0 {
        let (nx, ny) = (f(-c[0]), f(-c[1]));
        transform += &format!(" translate({x} {y}) scale({} 1) translate({nx} {ny})", f(width));
    }
    if transform.is_empty() { t } else { t.set("transform", transform.trim_start()) }
}

/// The page's footer band: a 50 mm scale bar, the model and page number, and the legend of lines and marks.
fn footer(items: Vec<FooterItem>) -> Group {
    let mut g = Group::new().set("id", "footer").set("font-family", "sans-serif").set("fill", hex(TEXT_RGB));
    let mut bar = Group::new().set("id", "scale-bar").set("stroke", "#000").set("stroke-width", "0.15");
    let mut legend = Group::new().set("id", "legend");
    for item in items {
        match item {
            FooterItem::Block([x, y, w, h], black) => {
                let block = svg::node::element::Rectangle::new()
                    .set("x", f(x))
                    .set("y", f(y))
                    .set("width", f(w))
                    .set("height", f(h))
                    .set("fill", if black { "#000" } else { "#fff" });
                bar = bar.add(block);
            }
            FooterItem::Text { text: s, at, size, end } => {
                let t = text(&s, at[0], at[1], size);
                g = g.add(if end { t.set("text-anchor", "end") } else { t });
            }
            FooterItem::Sample(style, a, b) => {
                let sample =
                    layer(style).set("id", format!("legend-{}", style.id)).set("inkscape:groupmode", "none");
                legend = legend.add(sample.add(line(a, b)));
            }
            FooterItem::Mark(c, r) => {
                let dot = Circle::new().set("cx", f(c[0])).set("cy", f(c[1])).set("r", f(r));
                legend = legend.add(dot.set("fill", hex(MARK_RGB)));
            }
        }
    }
    g.add(bar).add(legend)
}

/// Render one page (0-based) as an SVG document sized in mm, with Inkscape layers: `Print` (faces, tabs,
/// labels, marks and the footer), the folds, the tab bases to score, and on top `Cut` (one closed path per
/// piece: its outline with its tabs, and nothing else).
/// `texture`: PNG bytes with pixel width and height, used for faces with uv; `title` names the model;
/// `print_and_cut` adds the registration marks' layer `Regmarks` (printed, locked, never cut).
pub fn page_svg(
    net: &Net,
    page: usize,
    texture: Option<(&[u8], u32, u32)>,
    title: &str,
    print_and_cut: bool,
) -> String {
    let [pw, ph] = net.options.page_mm;
    let mut doc = Document::new()
        .set("width", format!("{}mm", f(pw)))
        .set("height", format!("{}mm", f(ph)))
        .set("viewBox", format!("0 0 {} {}", f(pw), f(ph)))
        .set("xmlns:xlink", "http://www.w3.org/1999/xlink")
        .set("xmlns:inkscape", "http://www.inkscape.org/namespaces/inkscape");
    let on_page: Vec<usize> = (0..net.pieces.len()).filter(|&i| net.pieces[i].page == page).collect();
    let (defs, faces) = faces_group(net, &on_page, texture);
    let mut cut = layer(&CUT);
    for &pi in &on_page {
        let d: String = cut_loops(net, pi)
            .iter()
            .filter(|lp| !lp.is_empty())
            .map(|lp| format!("M{}Z", pts(lp).replace(' ', " L")))
            .collect();
        cut = cut.add(svg::node::element::Path::new().set("d", d).set("data-piece", pi));
    }
    let (mut mountain, mut valley) = (layer(&MOUNTAIN), layer(&VALLEY));
    for fo in net.folds.iter().filter(|fo| net.pieces[fo.piece].page == page) {
        match fo.kind {
            FoldKind::Mountain => mountain = mountain.add(line(fo.a, fo.b)),
            FoldKind::Valley => valley = valley.add(line(fo.a, fo.b)),
        }
    }
    let mut bases = layer(&TAB_BASE);
    for [a, b] in tab_bases(net, page) {
        bases = bases.add(line(a, b));
    }
    let mut print = Group::new()
        .set("id", "print")
        .set("inkscape:groupmode", "layer")
        .set("inkscape:label", "Print")
        .add(faces)
        .add(annotations(net, page))
        .add(piece_ids(net, page));
    if net.options.footer_mm >= 8.0 {
        print = print.add(footer(footer_items(net, page, title)));
    }
    if let Some(defs) = defs {
        doc = doc.add(defs);
    }
    doc = doc.add(print);
    if print_and_cut {
        doc = doc.set("xmlns:sodipodi", "http://sodipodi.sourceforge.net/DTD/sodipodi-0.dtd");
        doc = doc.add(regmarks_layer(net.options.page_mm));
    }
    doc = doc.add(mountain).add(valley).add(bases).add(cut);
    doc.to_string()
}

/// The registration marks as inkscape-silhouette makes them: a locked layer `Regmarks` (id `regmark`),
/// which its "Send to Silhouette" skips, holding the filled square and the two L marks.
fn regmarks_layer(page_mm: [f64; 2]) -> Group {
    let ([x, y, w, h], ls) = regmarks::marks(page_mm);
    let square = svg::node::element::Rectangle::new()
        .set("x", f(x))
        .set("y", f(y))
        .set("width", f(w))
        .set("height", f(h))
        .set("fill", "#000")
        .set("stroke", "none");
    let mut g = Group::new()
        .set("id", "regmark")
        .set("inkscape:groupmode", "layer")
        .set("inkscape:label", "Regmarks")
        .set("sodipodi:insensitive", "true")
        .add(square);
    for l in ls {
        let d = format!("M{}", pts(&l).replace(' ', " L"));
        g = g.add(
            svg::node::element::Path::new()
                .set("d", d)
                .set("fill", "none")
                .set("stroke", "#000")
                .set("stroke-width", f(regmarks::LINE_MM))
                .set("stroke-linecap", "square"),
        );
    }
    g
}

/// The faces of the pieces on a page, textured where there is a texture, and the definitions they use.
fn faces_group(
    net: &Net,
    on_page: &[usize],
    texture: Option<(&[u8], u32, u32)>,
) -> (Option<Definitions>, Group) {
    let mut defs = Definitions::new();
    let mut faces = Group::new().set("id", "faces").set("fill", hex(FACE_RGB)).set("stroke", "none");
    if let Some((png, tw, th)) = texture {
        let img = Image::new()
            .set("id", "tex")
            .set("width", tw)
            .set("height", th)
            .set("preserveAspectRatio", "none")
            .set("href", format!("data:image/png;base64,{}", base64(png)));
        defs = defs.add(img);
    }
    for &pi in on_page {
        for (j, face) in net.pieces[pi].faces.iter().enumerate() {
            let affine = match (texture, &face.uv) {
                (Some((_, tw, th)), Some(uv)) => uv_affine(&face.corners, uv, tw, th),
                _ => None,
            };
            let Some(m) = affine else {
                faces = faces
                    .add(Polygon::new().set("points", pts(&face.corners)).set("data-face", face.source_face));
                continue;
            };
            let id = format!("c{pi}_{j}");
            defs = defs.add(
                ClipPath::new().set("id", id.clone()).add(Polygon::new().set("points", pts(&face.corners))),
            );
            let m = m.map(|v| format!("{v:.7}")).join(" ");
            let u = Use::new()
                .set("href", "#tex")
                .set("xlink:href", "#tex")
                .set("transform", format!("matrix({m})"));
            faces = faces.add(
                Group::new()
                    .set("clip-path", format!("url(#{id})"))
                    .set("data-face", face.source_face)
                    .add(u),
            );
        }
    }
    (texture.is_some().then_some(defs), faces)
}

/// The pieces' ids, bold, with a white halo.
fn piece_ids(net: &Net, page: usize) -> Group {
    let mut g = Group::new()
        .set("id", "piece-ids")
        .set("font-family", "sans-serif")
        .set("font-weight", "bold")
        .set("text-anchor", "middle")
        .set("fill", hex(ID_RGB))
        .set("stroke", "#fff")
        .set("stroke-linejoin", "round")
        .set("paint-order", "stroke");
    for (pi, piece) in net.pieces.iter().enumerate().filter(|(_, p)| p.page == page) {
        let id = &piece.id;
        if id.text.is_empty() {
            continue;
        }
        let t = centred_text(&id.text, id.pos, id.size, id.rotation_deg, 1.0)
            .set("data-piece", pi)
            .set("stroke-width", f(ID_HALO * id.size));
        g = g.add(t);
    }
    g
}

/// The overview page: the assembled model's views (`view`, drawn by [`crate::papercraft::assembly_view`]),
/// flat-shaded and tinted by piece, the piece boundaries stroked, each piece's id on a white plate where it
/// goes, with the model's name, the instructions and the footer; sized as the pages.
pub fn overview_svg(net: &Net, view: &AssemblyView, title: &str) -> String {
    let [pw, ph] = net.options.page_mm;
    let mut doc = Document::new()
        .set("width", format!("{}mm", f(pw)))
        .set("height", format!("{}mm", f(ph)))
        .set("viewBox", format!("0 0 {} {}", f(pw), f(ph)))
        .set("xmlns:inkscape", "http://www.inkscape.org/namespaces/inkscape");
    let mut views = Group::new().set("id", "views").set("stroke-linejoin", "round");
    let mut ids = Group::new()
        .set("id", "piece-ids")
        .set("font-family", "sans-serif")
        .set("font-weight", "bold")
        .set("text-anchor", "middle");
    for (k, v) in view.views.iter().enumerate() {
        let mut g = Group::new().set("id", format!("view-{}", k + 1));
        let caption = text(&v.caption, v.caption_at[0], v.caption_at[1], v.caption_mm)
            .set("font-family", "sans-serif")
            .set("fill", hex(TEXT_RGB));
        g = g.add(caption);
        for face in &v.faces {
            let colour = hex(face.rgb);
            // Stroked in its own colour too, so that no seam shows between neighbours.
            g = g.add(
                Polygon::new()
                    .set("points", pts(&face.points))
                    .set("data-piece", face.piece)
                    .set("fill", colour.clone())
                    .set("stroke", colour)
                    .set("stroke-width", "0.08"),
            );
            let d: String = (0..3)
                .filter(|&s| face.boundary[s])
                .map(|s| {
                    let (a, b) = (face.points[s], face.points[(s + 1) % 3]);
                    format!("M{},{} L{},{}", f(a[0]), f(a[1]), f(b[0]), f(b[1]))
                })
                .collect::<Vec<_>>()
                .join(" ");
            if !d.is_empty() {
                let edge = svg::node::element::Path::new()
                    .set("d", d)
                    .set("fill", "none")
                    .set("stroke", hex(BOUNDARY_RGB))
                    .set("stroke-width", "0.25")
                    .set("stroke-linecap", "round");
                g = g.add(edge);
            }
        }
        views = views.add(g);
        for id in &v.ids {
            let [w, h] = view_id_box(&id.text, id.size);
            let plate = svg::node::element::Rectangle::new()
                .set("x", f(id.pos[0] - 0.5 * w))
                .set("y", f(id.pos[1] - 0.5 * h))
                .set("width", f(w))
                .set("height", f(h))
                .set("rx", f(0.25 * h))
                .set("fill", "#fff")
                .set("stroke", hex(ID_RGB))
                .set("stroke-width", "0.2");
            let plate = if id.occluded { plate.set("stroke-dasharray", "0.6 0.4") } else { plate };
            let label = centred_text(&id.text, id.pos, id.size, 0.0, 1.0)
                .set("data-piece", id.piece)
                .set("data-view", k + 1)
                .set("data-occluded", id.occluded)
                .set("fill", if id.occluded { hex(TEXT_RGB) } else { hex(ID_RGB) });
            ids = ids.add(plate).add(label);
        }
    }
    let header: Vec<FooterItem> = overview_items(net, title);
    doc = doc.add(views).add(ids).add(footer(header));
    doc.to_string()
}

/// The tabs' fill (their outline is the cut line, their base a score line), the edge numbers and the marks.
fn annotations(net: &Net, page: usize) -> Group {
    let mut tabs = Group::new().set("id", "tabs").set("fill", hex(TAB_RGB)).set("stroke", "none");
    let mut labels = Group::new()
        .set("id", "labels")
        .set("font-family", "sans-serif")
        .set("text-anchor", "middle")
        .set("fill", hex(TEXT_RGB));
    let mut marks = Group::new().set("id", "marks").set("fill", hex(MARK_RGB));
    let mut underlines = Group::new().set("id", "underlines").set("stroke", hex(TEXT_RGB));
    for (e, ce) in net.cut_edges.iter().enumerate() {
        for (si, s) in ce.sides.iter().enumerate() {
            if net.pieces[s.piece].page != page {
                continue;
            }
            let l = &s.label;
            labels = labels.add(centred_text(&l.number.to_string(), l.pos, l.size, l.rotation_deg, l.width));
            if let Some([a, b]) = label_underline(l) {
                let width = f(0.08 * l.size);
                underlines = underlines.add(line(a, b).set("stroke-width", width));
            }
            if ce.mark {
                let (m, r) = mark_position(net, e, si);
                marks = marks.add(Circle::new().set("cx", f(m[0])).set("cy", f(m[1])).set("r", f(r)));
            }
            if ce.tab_side == Some(si)
                && let Some(t) = &ce.tab
            {
                tabs = tabs.add(Polygon::new().set("points", pts(&t.polygon)));
            }
        }
    }
    Group::new().add(tabs).add(labels).add(underlines).add(marks)
}

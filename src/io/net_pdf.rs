//! The papercraft's pages as one PDF at the paper's true size, with pdf-writer. Labels are set in the
//! standard Helvetica, which every PDF reader has, so no font is embedded; the texture is one image drawn
//! into each face's clip.

use crate::io::image::RgbImage;
use crate::io::net_page::*;
use crate::io::net_svg::uv_affine;
use crate::papercraft::assembly_view::{AssemblyView, view_id_box};
use crate::papercraft::cut_path::{cut_loops, tab_bases};
use crate::papercraft::geom::*;
use crate::papercraft::piece_ids::id_advance;
use crate::papercraft::{FoldKind, Net};
use pdf_writer::{Content, Filter, Finish, Name, Pdf, Rect, Ref, Str, TextStr};

/// Points per millimetre.
const PT_PER_MM: f64 = 72.0 / 25.4;
/// Advance widths of Helvetica's printable ASCII characters (space to `~`), in 1/1000 em.
const HELVETICA: [u16; 95] = [
    278, 278, 355, 556, 556, 889, 667, 191, 333, 333, 389, 584, 278, 333, 278, 278, 556, 556, 556, 556, 556,
    556, 556, 556, 556, 556, 278, 278, 584, 584, 584, 556, 1015, 667, 667, 722, 722, 667, 611, 778, 722, 278,
    500, 667, 556, 833, 722, 778, 667, 778, 722, 667, 611, 722, 667, 944, 667, 667, 611, 278, 278, 278, 469,
    556, 333, 556, 556, 500, 556, 556, 278, 556, 556, 222, 222, 500, 222, 833, 556, 556, 556, 556, 333, 500,
    278, 556, 500, 722, 500, 500, 500, 334, 260, 334, 584,
];

/// Every page of a net in one PDF, after the `overview` page when there is one (the assembled model, as
/// [`crate::io::net_svg::overview_svg`] draws it): faces (textured by `texture` where they have texture
/// coordinates), tab fills, labels, marks, the piece ids and the footer, then (with `print_and_cut`) the
/// registration marks, the folds, the tab bases and, on top, the cut lines.
pub fn nets_pdf(
    net: &Net,
    overview: Option<&AssemblyView>,
    texture: Option<&RgbImage>,
    title: &str,
    print_and_cut: bool,
) -> Vec<u8> {
    let mut pdf = Pdf::new();
    let (catalog, tree, font, image, info, bold) =
        (Ref::new(1), Ref::new(2), Ref::new(3), Ref::new(4), Ref::new(5), Ref::new(6));
    let count = net.pages + overview.is_some() as usize;
    let ids: Vec<(Ref, Ref)> =
        (0..count as i32).map(|k| (Ref::new(7 + 2 * k), Ref::new(8 + 2 * k))).collect();
    pdf.catalog(catalog).pages(tree);
    pdf.pages(tree).kids(ids.iter().map(|p| p.0)).count(count as i32);
    pdf.document_info(info).title(TextStr(title)).creator(TextStr("hollowface"));
    pdf.type1_font(font).base_font(Name(b"Helvetica")).encoding_predefined(Name(b"WinAnsiEncoding"));
    pdf.type1_font(bold).base_font(Name(b"Helvetica-Bold")).encoding_predefined(Name(b"WinAnsiEncoding"));
    if let Some(t) = texture {
        let raw: Vec<u8> = t.pixels.iter().flatten().copied().collect();
        let data = miniz_oxide::deflate::compress_to_vec_zlib(&raw, 6);
        let mut img = pdf.image_xobject(image, &data);
        img.filter(Filter::FlateDecode);
        img.width(t.width as i32).height(t.height as i32).bits_per_component(8).interpolate(true);
        img.color_space().device_rgb();
    }
    let [w, h] = net.options.page_mm;
    for (k, &(id, content_id)) in ids.iter().enumerate() {
        let tex = texture.map(|t| (t.width as u32, t.height as u32));
        let drawing = match overview {
            Some(view) if k == 0 => overview_content(net, view, title),
            Some(_) => page_content(net, k - 1, tex, title, print_and_cut),
            None => page_content(net, k, tex, title, print_and_cut),
        };
        let content = miniz_oxide::deflate::compress_to_vec_zlib(&drawing, 6);
        let mut p = pdf.page(id);
        p.parent(tree).media_box(Rect::new(0.0, 0.0, (w * PT_PER_MM) as f32, (h * PT_PER_MM) as f32));
        p.contents(content_id);
        let mut resources = p.resources();
        resources.fonts().pair(Name(b"F1"), font).pair(Name(b"F2"), bold);
        if texture.is_some() {
            resources.x_objects().pair(Name(b"Im1"), image);
        }
        resources.finish();
        p.finish();
        pdf.stream(content_id, &content).filter(Filter::FlateDecode);
    }
    pdf.finish()
}

/// The drawing of one page, in millimetres with y down (the first operator maps them to points).
fn page_content(net: &Net, page: usize, texture: Option<(u32, u32)>, title: &str, marks: bool) -> Vec<u8> {
    let mut c = Content::new();
    let h = net.options.page_mm[1];
    let k = PT_PER_MM as f32;
    c.transform([k, 0.0, 0.0, -k, 0.0, (h * PT_PER_MM) as f32]);
    let on_page: Vec<usize> = (0..net.pieces.len()).filter(|&i| net.pieces[i].page == page).collect();
    faces(&mut c, net, &on_page, texture);
    annotations(&mut c, net, page);
    piece_ids(&mut c, net, page);
    footer(&mut c, footer_items(net, page, title));
    if marks {
        regmarks(&mut c, net.options.page_mm);
    }
    let folds = |kind| net.folds.iter().filter(move |f| net.pieces[f.piece].page == page && f.kind == kind);
    stroke(&mut c, &MOUNTAIN, folds(FoldKind::Mountain).map(|f| vec![f.a, f.b]), false);
    stroke(&mut c, &VALLEY, folds(FoldKind::Valley).map(|f| vec![f.a, f.b]), false);
    stroke(&mut c, &TAB_BASE, tab_bases(net, page).into_iter().map(|ab| ab.to_vec()), false);
    stroke(&mut c, &CUT, on_page.iter().flat_map(|&p| cut_loops(net, p)), true);
    c.finish().to_vec()
}

/// The print-and-cut registration marks: the filled square and the two L marks, black.
fn regmarks(c: &mut Content, page_mm: [f64; 2]) {
    let ([x, y, w, h], ls) = regmarks::marks(page_mm);
    c.save_state();
    c.set_fill_rgb(0.0, 0.0, 0.0).set_stroke_rgb(0.0, 0.0, 0.0);
    c.rect(x as f32, y as f32, w as f32, h as f32).fill_nonzero();
    c.set_line_width(regmarks::LINE_MM as f32);
    c.set_line_cap(pdf_writer::types::LineCapStyle::ProjectingSquareCap);
    c.set_line_join(pdf_writer::types::LineJoinStyle::MiterJoin);
    for l in ls {
        path(c, &l, false);
        c.stroke();
    }
    c.restore_state();
}

fn path(c: &mut Content, points: &[P2], close: bool) {
    for (i, p) in points.iter().enumerate() {
        if i == 0 {
            c.move_to(p[0] as f32, p[1] as f32);
        } else {
            c.line_to(p[0] as f32, p[1] as f32);
        }
    }
    if close {
        c.close_path();
    }
}

fn fill(c: &mut Content, rgb: [f32; 3], points: &[P2]) {
    c.set_fill_rgb(rgb[0], rgb[1], rgb[2]);
    path(c, points, true);
    c.fill_nonzero();
}

fn stroke(c: &mut Content, style: &LineStyle, lines: impl Iterator<Item = Vec<P2>>, closed: bool) {
    let [r, g, b] = style.rgb;
    c.save_state();
    c.set_stroke_rgb(r, g, b).set_line_width(style.width as f32);
    c.set_line_cap(pdf_writer::types::LineCapStyle::RoundCap);
    c.set_line_join(pdf_writer::types::LineJoinStyle::RoundJoin);
    c.set_dash_pattern(style.dash.iter().map(|&d| d as f32), 0.0);
    for l in lines.filter(|l| l.len() >= 2) {
        path(c, &l, closed);
        c.stroke();
    }
    c.restore_state();
}

/// A disc, as four Bézier quarters.
fn disc(c: &mut Content, rgb: [f32; 3], centre: P2, r: f64) {
    let (x, y, r, k) = (centre[0] as f32, centre[1] as f32, r as f32, 0.5523 * r as f32);
    c.set_fill_rgb(rgb[0], rgb[1], rgb[2]);
    c.move_to(x + r, y);
    c.cubic_to(x + r, y + k, x + k, y + r, x, y + r);
    c.cubic_to(x - k, y + r, x - r, y + k, x - r, y);
    c.cubic_to(x - r, y - k, x - k, y - r, x, y - r);
    c.cubic_to(x + k, y - r, x + r, y - k, x + r, y);
    c.fill_nonzero();
}

fn faces(c: &mut Content, net: &Net, on_page: &[usize], texture: Option<(u32, u32)>) {
    for face in on_page.iter().flat_map(|&p| &net.pieces[p].faces) {
        let affine = match (texture, &face.uv) {
            (Some((tw, th)), Some(uv)) => uv_affine(&face.corners, uv, tw, th),
            _ => None,
        };
        let Some([a, b, cc, d, e, f]) = affine else {
            fill(c, FACE_RGB, &face.corners);
            continue;
        };
        // The image's unit square → texture pixels (y down from the top) → page mm.
        let (tw, th) = texture.map_or((1.0, 1.0), |(w, h)| (w as f64, h as f64));
        let m = [a * tw, b * tw, -cc * th, -d * th, cc * th + e, d * th + f].map(|v| v as f32);
        c.save_state();
        path(c, &face.corners, true);
        c.clip_nonzero().end_path();
        c.transform(m).x_object(Name(b"Im1"));
        c.restore_state();
    }
}

fn annotations(c: &mut Content, net: &Net, page: usize) {
    for (e, ce) in net.cut_edges.iter().enumerate() {
        for (si, s) in ce.sides.iter().enumerate().filter(|(_, s)| net.pieces[s.piece].page == page) {
            if ce.tab_side == Some(si)
                && let Some(t) = &ce.tab
            {
                fill(c, TAB_RGB, &t.polygon);
            }
            let l = &s.label;
            condensed_text(
                c,
                &l.number.to_string(),
                l.pos,
                [l.size, l.width],
                l.rotation_deg,
                [0.5, BASELINE_BELOW_CENTRE],
            );
            if let Some(underline) = label_underline(l) {
                let [r, g, b] = TEXT_RGB;
                c.save_state();
                c.set_stroke_rgb(r, g, b).set_line_width((0.08 * l.size) as f32);
                path(c, &underline, false);
                c.stroke();
                c.restore_state();
            }
            if ce.mark {
                let (m, r) = mark_position(net, e, si);
                disc(c, MARK_RGB, m, r);
            }
        }
    }
}

/// The overview page: the views back to front (each face filled and stroked in its colour, so that no seam
/// shows, its piece-boundary sides stroked after it), the ids on white plates, the title, the instructions
/// and the footer.
fn overview_content(net: &Net, view: &AssemblyView, title: &str) -> Vec<u8> {
    let mut c = Content::new();
    let h = net.options.page_mm[1];
    let k = PT_PER_MM as f32;
    c.transform([k, 0.0, 0.0, -k, 0.0, (h * PT_PER_MM) as f32]);
    c.set_line_join(pdf_writer::types::LineJoinStyle::RoundJoin);
    c.set_line_cap(pdf_writer::types::LineCapStyle::RoundCap);
    for v in &view.views {
        text(&mut c, &v.caption, v.caption_at, v.caption_mm, 0.0, [0.0, 0.0]);
        for face in &v.faces {
            let [r, g, b] = face.rgb;
            c.set_fill_rgb(r, g, b).set_stroke_rgb(r, g, b).set_line_width(0.08);
            path(&mut c, &face.points, true);
            c.fill_nonzero_and_stroke();
            if face.boundary.iter().any(|&b| b) {
                let [r, g, b] = BOUNDARY_RGB;
                c.set_stroke_rgb(r, g, b).set_line_width(0.25);
                for s in (0..3).filter(|&s| face.boundary[s]) {
                    path(&mut c, &[face.points[s], face.points[(s + 1) % 3]], false);
                }
                c.stroke();
            }
        }
    }
    for v in &view.views {
        for id in &v.ids {
            let [w, hh] = view_id_box(&id.text, id.size);
            let [r, g, b] = ID_RGB;
            c.save_state();
            c.set_fill_rgb(1.0, 1.0, 1.0).set_stroke_rgb(r, g, b).set_line_width(0.2);
            if id.occluded {
                c.set_dash_pattern([0.6, 0.4], 0.0);
            }
            rounded_rect(&mut c, [id.pos[0] - 0.5 * w, id.pos[1] - 0.5 * hh, w, hh], 0.25 * hh);
            c.fill_nonzero_and_stroke();
            c.restore_state();
            let rgb = if id.occluded { TEXT_RGB } else { ID_RGB };
            bold_text(&mut c, &id.text, id.pos, id.size, 0.0, rgb, None);
        }
    }
    footer(&mut c, overview_items(net, title));
    c.finish().to_vec()
}

/// A rectangle `x, y, width, height` with corners rounded to `r`.
fn rounded_rect(c: &mut Content, [x, y, w, h]: [f64; 4], r: f64) {
    let (x, y, w, h, r) = (x as f32, y as f32, w as f32, h as f32, r as f32);
    let k = 0.5523 * r;
    c.move_to(x + r, y);
    c.line_to(x + w - r, y);
    c.cubic_to(x + w - r + k, y, x + w, y + r - k, x + w, y + r);
    c.line_to(x + w, y + h - r);
    c.cubic_to(x + w, y + h - r + k, x + w - r + k, y + h, x + w - r, y + h);
    c.line_to(x + r, y + h);
    c.cubic_to(x + r - k, y + h, x, y + h - r + k, x, y + h - r);
    c.line_to(x, y + r);
    c.cubic_to(x, y + r - k, x + r - k, y, x + r, y);
    c.close_path();
}

/// The pieces' ids on a page, bold, each over a white halo.
fn piece_ids(c: &mut Content, net: &Net, page: usize) {
    for piece in net.pieces.iter().filter(|p| p.page == page && !p.id.text.is_empty()) {
        let id = &piece.id;
        bold_text(c, &id.text, id.pos, id.size, id.rotation_deg, ID_RGB, Some(ID_HALO * id.size));
    }
}

/// Upper-case text in Helvetica-Bold centred at `at` (the middle of its capitals), over a white halo of
/// `halo` mm when given.
fn bold_text(
    c: &mut Content,
    s: &str,
    at: P2,
    size: f64,
    rotation_deg: f64,
    rgb: [f32; 3],
    halo: Option<f64>,
) {
    let width = id_advance(s);
    let (sin, cos) = rotation_deg.to_radians().sin_cos();
    let (ex, up) = ([cos, sin], [sin, -cos]);
    let origin = sub(sub(at, mul(ex, 0.5 * width * size)), mul(up, BASELINE_BELOW_CENTRE * size));
    let m = [size * cos, size * sin, size * sin, -size * cos, origin[0], origin[1]].map(|v| v as f32);
    let bytes = win_ansi(s);
    c.save_state();
    if let Some(halo) = halo {
        c.set_stroke_rgb(1.0, 1.0, 1.0).set_line_width(halo as f32);
        c.set_line_join(pdf_writer::types::LineJoinStyle::RoundJoin);
        c.begin_text();
        c.set_font(Name(b"F2"), 1.0);
        c.set_text_rendering_mode(pdf_writer::types::TextRenderingMode::Stroke);
        c.set_text_matrix(m);
        c.show(Str(&bytes));
        c.end_text();
    }
    c.set_fill_rgb(rgb[0], rgb[1], rgb[2]);
    c.begin_text();
    c.set_font(Name(b"F2"), 1.0);
    c.set_text_rendering_mode(pdf_writer::types::TextRenderingMode::Fill);
    c.set_text_matrix(m);
    c.show(Str(&bytes));
    c.end_text();
    c.restore_state();
}

fn footer(c: &mut Content, items: Vec<FooterItem>) {
    for item in items {
        match item {
            FooterItem::Block([x, y, w, h], black) => {
                let v = if black { 0.0 } else { 1.0 };
                c.set_fill_rgb(v, v, v).set_stroke_rgb(0.0, 0.0, 0.0).set_line_width(0.15);
                c.rect(x as f32, y as f32, w as f32, h as f32).fill_nonzero_and_stroke();
            }
            FooterItem::Text { text: s, at, size, end } => {
                text(c, &s, at, size, 0.0, [if end { 1.0 } else { 0.0 }, 0.0]);
            }
            FooterItem::Sample(style, a, b) => stroke(c, style, std::iter::once(vec![a, b]), false),
            FooterItem::Mark(centre, r) => disc(c, MARK_RGB, centre, r),
        }
    }
}

/// Text of height `size` mm turned by `rotation_deg` (clockwise on the page), placed so that the point at
/// `anchor` (fractions of its width and of its height above the baseline) is at `at`.
fn text(c: &mut Content, s: &str, at: P2, size: f64, rotation_deg: f64, anchor: [f64; 2]) {
    condensed_text(c, s, at, [size, 1.0], rotation_deg, anchor);
}

/// Text `size[0]` tall with its glyphs scaled horizontally by `size[1]`.
fn condensed_text(c: &mut Content, s: &str, at: P2, size: [f64; 2], rotation_deg: f64, anchor: [f64; 2]) {
    let bytes = win_ansi(s);
    let ([size, scale], width) = (size, bytes.iter().map(|&b| advance(b)).sum::<f64>() / 1000.0);
    let (sin, cos) = rotation_deg.to_radians().sin_cos();
    let (ex, up) = ([cos, sin], [sin, -cos]);
    let origin = sub(sub(at, mul(ex, anchor[0] * width * size * scale)), mul(up, anchor[1] * size));
    let [r, g, b] = TEXT_RGB;
    c.set_fill_rgb(r, g, b);
    c.begin_text();
    c.set_font(Name(b"F1"), 1.0);
    let m = [size * scale * cos, size * scale * sin, size * sin, -size * cos, origin[0], origin[1]];
    c.set_text_matrix(m.map(|v| v as f32));
    c.show(Str(&bytes));
    c.end_text();
}

fn advance(byte: u8) -> f64 {
    match byte {
        32..=126 => HELVETICA[(byte - 32) as usize] as f64,
        _ => 556.0,
    }
}

/// Text in WinAnsi (Latin-1 in its upper half); other characters become `?`.
fn win_ansi(s: &str) -> Vec<u8> {
    s.chars()
        .map(|ch| if (ch as u32) < 0x7f || (0xa0..=0xff).contains(&(ch as u32)) { ch as u8 } else { b'?' })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_latin1_and_measured_in_helvetica() {
        assert_eq!(win_ansi("a · b → c"), b"a \xb7 b ? c");
        assert_eq!(advance(b'0'), 556.0);
        assert_eq!(advance(b'W'), 944.0);
    }
}

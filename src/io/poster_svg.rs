//! A flat print's sheet as SVG: the page at its true size in millimetres, the poster's image embedded,
//! and the cut lines, labels, registration marks and overlap lines as separate vector layers.

use crate::flat::{Region, Sheet};
use base64::Engine;
use svg::Document;
use svg::node::element::{Circle, ClipPath, Definitions, Group, Image, Line, Path, Rectangle, Text};

/// A length in mm as SVG text: 4 decimals (0.1 µm), no trailing zeros.
pub fn mm(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// The SVG of one sheet; `image_png` is the PNG of the sheet's part of the poster, `image_px` its size
/// in pixels, printed at `dpi`.
pub fn sheet_svg(
    sheet: &Sheet,
    image_png: &[u8],
    image_px: [usize; 2],
    dpi: f64,
    regions: &[Region],
) -> String {
    let [pw, ph] = sheet.page_mm;
    let [ox, oy] = sheet.offset_mm;
    let [x0, y0, x1, y1] = sheet.poster_rect_mm;
    let ppm = dpi / 25.4;
    let data = base64::engine::general_purpose::STANDARD.encode(image_png);
    let image = Image::new()
        .set("x", mm(x0 + ox))
        .set("y", mm(y0 + oy))
        .set("width", mm(image_px[0] as f64 / ppm))
        .set("height", mm(image_px[1] as f64 / ppm))
        .set("preserveAspectRatio", "none")
        .set("href", format!("data:image/png;base64,{data}"));
    let clip = ClipPath::new().set("id", "sheet-area").add(
        Rectangle::new()
            .set("x", mm(x0 + ox))
            .set("y", mm(y0 + oy))
            .set("width", mm(x1 - x0))
            .set("height", mm(y1 - y0)),
    );
    let mut cut = Group::new()
        .set("id", "cut")
        .set("clip-path", "url(#sheet-area)")
        .set("fill", "none")
        .set("stroke", "#000")
        .set("stroke-width", "0.25");
    let mut labels = Group::new()
        .set("id", "labels")
        .set("font-family", "sans-serif")
        .set("font-size", "3")
        .set("fill", "#000");
    for r in regions {
        let mut d = String::new();
        for (k, p) in r.page_outline_mm.iter().enumerate() {
            d.push_str(&format!("{}{} {} ", if k == 0 { "M" } else { "L" }, mm(p[0] + ox), mm(p[1] + oy)));
        }
        d.push('Z');
        cut = cut.add(Path::new().set("id", format!("cut-{}", r.label)).set("d", d));
        let [bx0, by0, bx1, by1] = r.page_bounds_mm;
        if bx1 >= x0 && bx0 <= x1 && by1 >= y0 && by0 <= y1 {
            let (x, anchor) = if bx1 + 6.0 <= x1 { (bx1 + 1.0, "start") } else { (bx0 - 1.0, "end") };
            labels = labels.add(
                Text::new(r.label.clone())
                    .set("x", mm(x + ox))
                    .set("y", mm(by0.max(y0 + 3.0) + oy))
                    .set("text-anchor", anchor),
            );
        }
    }
    labels = labels.add(
        Text::new(format!("sheet {}", sheet.label))
            .set("x", mm(x0 + ox))
            .set("y", mm((y0 + oy - 1.0).max(3.0)))
            .set("font-size", "2.5"),
    );
    let mut registration = Group::new()
        .set("id", "registration")
        .set("fill", "none")
        .set("stroke", "#000")
        .set("stroke-width", "0.15");
    for m in &sheet.registration_mm {
        let (x, y) = (m[0] + ox, m[1] + oy);
        registration = registration
            .add(Circle::new().set("cx", mm(x)).set("cy", mm(y)).set("r", "1.5"))
            .add(Line::new().set("x1", mm(x - 2.5)).set("y1", mm(y)).set("x2", mm(x + 2.5)).set("y2", mm(y)))
            .add(Line::new().set("x1", mm(x)).set("y1", mm(y - 2.5)).set("x2", mm(x)).set("y2", mm(y + 2.5)));
    }
    let mut overlap = Group::new()
        .set("id", "overlap")
        .set("stroke", "#000")
        .set("stroke-width", "0.15")
        .set("stroke-dasharray", "2,2");
    for l in &sheet.overlap_lines_mm {
        overlap = overlap.add(
            Line::new()
                .set("x1", mm(l[0] + ox))
                .set("y1", mm(l[1] + oy))
                .set("x2", mm(l[2] + ox))
                .set("y2", mm(l[3] + oy)),
        );
    }
    Document::new()
        .set("width", format!("{}mm", mm(pw)))
        .set("height", format!("{}mm", mm(ph)))
        .set("viewBox", format!("0 0 {} {}", mm(pw), mm(ph)))
        .add(Definitions::new().add(clip))
        .add(Group::new().set("id", "poster").add(image))
        .add(cut)
        .add(labels)
        .add(registration)
        .add(overlap)
        .to_string()
}

/// A sheet's SVG with the viewing guide's card (`flat::card`) drawn on it, in its own `guide` layer: the
/// card's lines in sans-serif at its capital height, in the margin it was placed in.
pub fn add_card(svg: &str, card: &crate::flat::card::Card) -> String {
    // A sans-serif capital is about 0.72 of the font size.
    let mut group = Group::new()
        .set("id", "guide")
        .set("font-family", "sans-serif")
        .set("font-size", mm(card.text_mm / 0.72))
        .set("fill", "#000");
    for (k, line) in card.lines.iter().enumerate() {
        let y = card.at_mm[1] + card.text_mm + k as f64 * card.line_mm;
        group = group.add(Text::new(line.clone()).set("x", mm(card.at_mm[0])).set("y", mm(y)));
    }
    match svg.rfind("</svg>") {
        Some(end) => format!("{}{}\n{}", &svg[..end], group, &svg[end..]),
        None => svg.to_string(),
    }
}

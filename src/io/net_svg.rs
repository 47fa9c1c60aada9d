//! SVG output of one page.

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

/// Render one page (0-based) as an SVG document sized in mm.
/// `texture`: PNG bytes with pixel width and height, used for faces with uv.
pub fn page_svg(net: &Net, page: usize, texture: Option<(&[u8], u32, u32)>) -> String {
    let [pw, ph] = net.options.page_mm;
    let mut doc = Document::new()
        .set("width", format!("{}mm", f(pw)))
        .set("height", format!("{}mm", f(ph)))
        .set("viewBox", format!("0 0 {} {}", f(pw), f(ph)))
        .set("xmlns:xlink", "http://www.w3.org/1999/xlink");
    let on_page: Vec<usize> = (0..net.pieces.len()).filter(|&i| net.pieces[i].page == page).collect();
    let mut defs = Definitions::new();
    let mut faces = Group::new().set("id", "faces").set("fill", "#f2f2ee").set("stroke", "none");
    let mut have_defs = false;
    if let Some((png, tw, th)) = texture {
        let img = Image::new()
            .set("id", "tex")
            .set("width", tw)
            .set("height", th)
            .set("preserveAspectRatio", "none")
            .set("href", format!("data:image/png;base64,{}", base64(png)));
        defs = defs.add(img);
        have_defs = true;
    }
    for &pi in &on_page {
        for (j, face) in net.pieces[pi].faces.iter().enumerate() {
            let poly = Polygon::new().set("points", pts(&face.corners)).set("data-face", face.source_face);
            let affine = match (texture, &face.uv) {
                (Some((_, tw, th)), Some(uv)) => uv_affine(&face.corners, uv, tw, th),
                _ => None,
            };
            match affine {
                Some(m) => {
                    let id = format!("c{pi}_{j}");
                    defs = defs.add(
                        ClipPath::new()
                            .set("id", id.clone())
                            .add(Polygon::new().set("points", pts(&face.corners))),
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
                None => faces = faces.add(poly),
            }
        }
    }
    let mut cut = Group::new()
        .set("id", "cut")
        .set("fill", "none")
        .set("stroke", "#000")
        .set("stroke-width", "0.2")
        .set("stroke-linejoin", "round");
    for &pi in &on_page {
        for lp in &net.pieces[pi].outline {
            cut = cut.add(Polygon::new().set("points", pts(lp)));
        }
    }
    let mut mountain = Group::new()
        .set("id", "fold-mountain")
        .set("stroke", "#a33")
        .set("stroke-width", "0.2")
        .set("stroke-dasharray", "2 0.6 0.3 0.6");
    let mut valley = Group::new()
        .set("id", "fold-valley")
        .set("stroke", "#33a")
        .set("stroke-width", "0.2")
        .set("stroke-dasharray", "1 0.6");
    for fo in &net.folds {
        if net.pieces[fo.piece].page != page {
            continue;
        }
        let l = Line::new()
            .set("x1", f(fo.a[0]))
            .set("y1", f(fo.a[1]))
            .set("x2", f(fo.b[0]))
            .set("y2", f(fo.b[1]));
        match fo.kind {
            FoldKind::Mountain => mountain = mountain.add(l),
            FoldKind::Valley => valley = valley.add(l),
        }
    }
    let mut tabs = Group::new()
        .set("id", "tabs")
        .set("fill", "#dcdcdc")
        .set("stroke", "#000")
        .set("stroke-width", "0.2");
    let mut labels = Group::new()
        .set("id", "labels")
        .set("font-family", "sans-serif")
        .set("text-anchor", "middle")
        .set("dominant-baseline", "central")
        .set("fill", "#222");
    let mut marks = Group::new().set("id", "marks").set("fill", "#c00");
    for ce in &net.cut_edges {
        for (si, s) in ce.sides.iter().enumerate() {
            if net.pieces[s.piece].page != page {
                continue;
            }
            let l = &s.label;
            labels = labels.add(
                Text::new(l.number.to_string())
                    .set("x", f(l.pos[0]))
                    .set("y", f(l.pos[1]))
                    .set("font-size", f(l.size))
                    .set(
                        "transform",
                        format!("rotate({} {} {})", f(l.rotation_deg), f(l.pos[0]), f(l.pos[1])),
                    ),
            );
            if ce.mark {
                let fc = &net.pieces[s.piece].faces[s.face].corners;
                let c = mul(add(add(fc[0], fc[1]), fc[2]), 1.0 / 3.0);
                let q = add(mul(s.a, 0.8), mul(s.b, 0.2));
                let m = add(q, mul(sub(c, q), 0.25));
                marks = marks.add(
                    Circle::new()
                        .set("cx", f(m[0]))
                        .set("cy", f(m[1]))
                        .set("r", f((0.25 * l.size).max(0.15))),
                );
            }
            if ce.tab_side == Some(si)
                && let Some(t) = &ce.tab
            {
                tabs = tabs.add(Polygon::new().set("points", pts(&t.polygon)));
            }
        }
    }
    if have_defs || texture.is_some() {
        doc = doc.add(defs);
    } else {
        let _ = defs;
    }
    doc = doc.add(faces).add(tabs).add(cut).add(mountain).add(valley).add(labels).add(marks);
    doc.to_string()
}

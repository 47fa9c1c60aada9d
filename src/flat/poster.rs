//! The poster: the relief's colours at the paper's resolution, its sheets, and the marks printed on them.

use super::Region;
use crate::error::{Error, ErrorKind, Result};
use crate::heightfield::HeightField;
use crate::io::image::RgbImage;
use crate::math::Real;
use crate::preview::font::{draw_text, text_height, text_width};
use crate::profile::PaperProfile;
use tiny_skia::{Paint, PathBuilder, Pixmap, Stroke, StrokeDash, Transform};

/// One sheet of a (possibly tiled) poster.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Sheet {
    /// `1` for a single sheet, else `R1C2` (row 1, column 2).
    pub label: String,
    /// Column and row of the sheet, from the top-left.
    pub position: [usize; 2],
    /// The page's width and height in the orientation it is printed, mm.
    pub page_mm: [Real; 2],
    /// The part of the poster on this sheet: x0, y0, x1, y1 in poster mm (y down).
    pub poster_rect_mm: [Real; 4],
    /// Where the poster's top-left corner lies on the page, mm (page = poster + offset).
    pub offset_mm: [Real; 2],
    /// Points of the poster (mm, y down) where registration marks are printed; neighbouring sheets share
    /// the ones in their overlap, so the sheets line up by them.
    pub registration_mm: Vec<[Real; 2]>,
    /// Centre lines of the overlap bands on this sheet, poster mm (y down): `[x0, y0, x1, y1]` each.
    pub overlap_lines_mm: Vec<[Real; 4]>,
}

/// Splits a poster over sheets of a paper: one sheet (centred in the printable area) when it fits, else
/// the fewest sheets in portrait or landscape, neighbours overlapping by `overlap_mm`. Returns the sheets,
/// whether they are landscape, and the columns × rows.
pub fn plan_sheets(
    paper: &PaperProfile,
    poster_mm: [Real; 2],
    overlap_mm: Real,
) -> Result<(Vec<Sheet>, bool, [usize; 2])> {
    let [x0, y0, _, _] = paper.printable_mm();
    let [pw, ph] = paper.printable_size_mm();
    let [w, h] = poster_mm;
    let eps = 1e-6;
    let count = |aw: Real, ah: Real| -> Option<[usize; 2]> {
        let n = |len: Real, a: Real| {
            if len <= a + eps {
                Some(1)
            } else if a > overlap_mm + eps {
                Some(((len - overlap_mm) / (a - overlap_mm) - eps).ceil().max(1.0) as usize)
            } else {
                None
            }
        };
        Some([n(w, aw)?, n(h, ah)?])
    };
    let portrait = count(pw, ph);
    let landscape = count(ph, pw);
    let (use_landscape, grid) = match (portrait, landscape) {
        (Some(p), Some(l)) if l[0] * l[1] < p[0] * p[1] => (true, l),
        (Some(p), _) => (false, p),
        (None, Some(l)) => (true, l),
        (None, None) => {
            return Err(Error::new(
                ErrorKind::InvalidOptions,
                format!(
                    "the sheet overlap of {overlap_mm} mm leaves nothing of the {} sheet's printable area",
                    paper.name
                ),
            ));
        }
    };
    let (page, origin, area) = if use_landscape {
        ([paper.size_mm[1], paper.size_mm[0]], [y0, x0], [ph, pw])
    } else {
        (paper.size_mm, [x0, y0], [pw, ph])
    };
    let single = grid == [1, 1];
    let inset = if single { 5.0_f64.min(0.1 * w.min(h)) } else { 0.5 * overlap_mm };
    let mut sheets = Vec::new();
    for row in 0..grid[1] {
        for col in 0..grid[0] {
            let rx0 = col as Real * (area[0] - overlap_mm);
            let ry0 = row as Real * (area[1] - overlap_mm);
            let rect = if single {
                [0.0, 0.0, w, h]
            } else {
                [rx0, ry0, (rx0 + area[0]).min(w), (ry0 + area[1]).min(h)]
            };
            let offset = if single {
                [origin[0] + 0.5 * (area[0] - w), origin[1] + 0.5 * (area[1] - h)]
            } else {
                [origin[0] - rx0, origin[1] - ry0]
            };
            let registration = vec![
                [rect[0] + inset, rect[1] + inset],
                [rect[2] - inset, rect[1] + inset],
                [rect[2] - inset, rect[3] - inset],
                [rect[0] + inset, rect[3] - inset],
            ];
            let mut lines = Vec::new();
            if col > 0 {
                lines.push([rect[0] + 0.5 * overlap_mm, rect[1], rect[0] + 0.5 * overlap_mm, rect[3]]);
            }
            if col + 1 < grid[0] {
                lines.push([rect[2] - 0.5 * overlap_mm, rect[1], rect[2] - 0.5 * overlap_mm, rect[3]]);
            }
            if row > 0 {
                lines.push([rect[0], rect[1] + 0.5 * overlap_mm, rect[2], rect[1] + 0.5 * overlap_mm]);
            }
            if row + 1 < grid[1] {
                lines.push([rect[0], rect[3] - 0.5 * overlap_mm, rect[2], rect[3] - 0.5 * overlap_mm]);
            }
            sheets.push(Sheet {
                label: if single { "1".into() } else { format!("R{}C{}", row + 1, col + 1) },
                position: [col, row],
                page_mm: page,
                poster_rect_mm: rect,
                offset_mm: offset,
                registration_mm: registration,
                overlap_lines_mm: lines,
            });
        }
    }
    Ok((sheets, use_landscape, grid))
}

/// Bilinear albedo at a point of the field's world (cell centres at the grid's centres); white outside
/// the mask (the paper) and grey inside when the relief has no colour.
fn albedo_at(field: &HeightField, x: Real, y: Real) -> [u8; 3] {
    let g = &field.grid;
    let (r, c) = g.to_cell(x, y);
    let (ri, ci) = (r.round(), c.round());
    if ri < 0.0 || ci < 0.0 || ri >= g.height as Real || ci >= g.width as Real {
        return [255; 3];
    }
    if !field.mask[g.index(ri as usize, ci as usize)] {
        return [255; 3];
    }
    let Some(albedo) = &field.albedo else { return [204; 3] };
    let (r0, c0) =
        (r.floor().clamp(0.0, (g.height - 1) as Real), c.floor().clamp(0.0, (g.width - 1) as Real));
    let (fr, fc) = ((r - r0).clamp(0.0, 1.0) as f32, (c - c0).clamp(0.0, 1.0) as f32);
    let (r0, c0) = (r0 as usize, c0 as usize);
    let (r1, c1) = ((r0 + 1).min(g.height - 1), (c0 + 1).min(g.width - 1));
    let mut out = [0u8; 3];
    let mut total = [0.0f32; 3];
    let mut weight = 0.0f32;
    for (rr, cc, wgt) in [
        (r0, c0, (1.0 - fr) * (1.0 - fc)),
        (r0, c1, (1.0 - fr) * fc),
        (r1, c0, fr * (1.0 - fc)),
        (r1, c1, fr * fc),
    ] {
        let k = g.index(rr, cc);
        if field.mask[k] && wgt > 0.0 {
            for ch in 0..3 {
                total[ch] += wgt * albedo[k][ch];
            }
            weight += wgt;
        }
    }
    let weight = weight.max(1e-6);
    for ch in 0..3 {
        out[ch] = ((total[ch] / weight).clamp(0.0, 1.0) * 255.0).round() as u8;
    }
    out
}

/// The colours over a rectangle of poster mm (x0, y0, x1, y1 with y down), at `dpi`.
pub fn sample_rect(field: &HeightField, rect: [Real; 4], dpi: Real) -> RgbImage {
    let ppm = dpi / 25.4;
    let width = ((rect[2] - rect[0]) * ppm).round().max(1.0) as usize;
    let height = ((rect[3] - rect[1]) * ppm).round().max(1.0) as usize;
    let top = field.grid.origin_y;
    let mut pixels = Vec::with_capacity(width * height);
    for py in 0..height {
        for px in 0..width {
            let x = rect[0] + (px as Real + 0.5) / ppm;
            let y = rect[1] + (py as Real + 0.5) / ppm;
            pixels.push(albedo_at(field, x, top - y));
        }
    }
    RgbImage { width, height, pixels }
}

/// The poster without marks: the field (in poster mm, grid origin at the top-left corner) at `size` pixels.
pub fn draw_poster(field: &HeightField, size: [usize; 2]) -> RgbImage {
    let g = &field.grid;
    let (w_mm, h_mm) = (g.width as Real * g.cell_size, g.height as Real * g.cell_size);
    let (sx, sy) = (w_mm / size[0] as Real, h_mm / size[1] as Real);
    let mut pixels = Vec::with_capacity(size[0] * size[1]);
    for py in 0..size[1] {
        for px in 0..size[0] {
            let (x, y) = ((px as Real + 0.5) * sx, (py as Real + 0.5) * sy);
            pixels.push(albedo_at(field, g.origin_x + x, g.origin_y - y));
        }
    }
    RgbImage { width: size[0], height: size[1], pixels }
}

fn to_pixmap(image: &RgbImage) -> Option<Pixmap> {
    let mut pm = Pixmap::new(image.width as u32, image.height as u32)?;
    for (dst, src) in pm.data_mut().chunks_exact_mut(4).zip(&image.pixels) {
        dst.copy_from_slice(&[src[0], src[1], src[2], 255]);
    }
    Some(pm)
}

fn from_pixmap(pm: &Pixmap) -> RgbImage {
    let pixels = pm.data().chunks_exact(4).map(|p| [p[0], p[1], p[2]]).collect();
    RgbImage { width: pm.width() as usize, height: pm.height() as usize, pixels }
}

/// Draws a sheet (or, with `sheet = None`, the whole poster with its marks) at the paper's resolution:
/// the poster's part, the cut lines and labels of the regions, registration marks and overlap lines.
pub fn draw_sheet(
    poster: &RgbImage,
    poster_mm: [Real; 2],
    regions: &[Region],
    sheet: Option<&Sheet>,
    dpi: Real,
) -> Result<RgbImage> {
    let ppm = dpi / 25.4;
    let too_big = || Error::new(ErrorKind::InvalidOptions, "the sheet is too large to draw");
    let (mut pm, offset, rect) = match sheet {
        Some(s) => {
            let (w, h) = ((s.page_mm[0] * ppm).round() as u32, (s.page_mm[1] * ppm).round() as u32);
            let mut pm = Pixmap::new(w, h).ok_or_else(too_big)?;
            pm.fill(tiny_skia::Color::WHITE);
            // Copy the poster's pixels of this sheet.
            let (ox, oy) = (s.offset_mm[0] * ppm, s.offset_mm[1] * ppm);
            let [x0, y0, x1, y1] = s.poster_rect_mm.map(|v| v * ppm);
            let data = pm.data_mut();
            for qy in (y0 + oy).floor().max(0.0) as usize..((y1 + oy).ceil() as usize).min(h as usize) {
                for qx in (x0 + ox).floor().max(0.0) as usize..((x1 + ox).ceil() as usize).min(w as usize) {
                    let (px, py) = (qx as Real + 0.5 - ox, qy as Real + 0.5 - oy);
                    if px < x0 || py < y0 || px >= x1 || py >= y1 {
                        continue;
                    }
                    let (pi, pj) = (py.floor() as usize, px.floor() as usize);
                    if pi < poster.height && pj < poster.width {
                        let c = poster.pixels[pi * poster.width + pj];
                        let k = 4 * (qy * w as usize + qx);
                        data[k..k + 4].copy_from_slice(&[c[0], c[1], c[2], 255]);
                    }
                }
            }
            (pm, s.offset_mm, s.poster_rect_mm)
        }
        None => (to_pixmap(poster).ok_or_else(too_big)?, [0.0, 0.0], [0.0, 0.0, poster_mm[0], poster_mm[1]]),
    };
    let to_px = |p: [Real; 2]| (((p[0] + offset[0]) * ppm) as f32, ((p[1] + offset[1]) * ppm) as f32);
    let clip = {
        let (a, b) = to_px([rect[0], rect[1]]);
        let (c, d) = to_px([rect[2], rect[3]]);
        let mut mask = tiny_skia::Mask::new(pm.width(), pm.height()).ok_or_else(too_big)?;
        if let Some(r) = tiny_skia::Rect::from_ltrb(a, b, c, d) {
            mask.fill_path(
                &PathBuilder::from_rect(r),
                tiny_skia::FillRule::Winding,
                false,
                Transform::identity(),
            );
        }
        mask
    };
    let mut paint = Paint { anti_alias: true, ..Paint::default() };
    paint.set_color_rgba8(0, 0, 0, 255);
    let line = |mm: Real| Stroke { width: (mm * ppm).max(1.0) as f32, ..Stroke::default() };
    // Cut lines.
    for r in regions {
        let mut pb = PathBuilder::new();
        for (k, p) in r.page_outline_mm.iter().enumerate() {
            let (x, y) = to_px(*p);
            if k == 0 { pb.move_to(x, y) } else { pb.line_to(x, y) }
        }
        pb.close();
        if let Some(path) = pb.finish() {
            pm.stroke_path(&path, &paint, &line(0.25), Transform::identity(), Some(&clip));
        }
    }
    // Registration marks: a circle and a cross.
    let marks: Vec<[Real; 2]> = match sheet {
        Some(s) => s.registration_mm.clone(),
        None => {
            let inset = 5.0_f64.min(0.1 * poster_mm[0].min(poster_mm[1]));
            vec![
                [inset, inset],
                [poster_mm[0] - inset, inset],
                [poster_mm[0] - inset, poster_mm[1] - inset],
                [inset, poster_mm[1] - inset],
            ]
        }
    };
    for m in marks {
        let (x, y) = to_px(m);
        let r = (2.5 * ppm) as f32;
        let mut pb = PathBuilder::new();
        pb.push_circle(x, y, r * 0.6);
        pb.move_to(x - r, y);
        pb.line_to(x + r, y);
        pb.move_to(x, y - r);
        pb.line_to(x, y + r);
        if let Some(path) = pb.finish() {
            pm.stroke_path(&path, &paint, &line(0.15), Transform::identity(), None);
        }
    }
    // Overlap lines, dashed.
    if let Some(s) = sheet {
        let dash = (2.0 * ppm) as f32;
        let mut stroke = line(0.15);
        stroke.dash = StrokeDash::new(vec![dash, dash], 0.0);
        for l in &s.overlap_lines_mm {
            let (a, b) = to_px([l[0], l[1]]);
            let (c, d) = to_px([l[2], l[3]]);
            let mut pb = PathBuilder::new();
            pb.move_to(a, b);
            pb.line_to(c, d);
            if let Some(path) = pb.finish() {
                pm.stroke_path(&path, &paint, &stroke, Transform::identity(), None);
            }
        }
        // The sheet's name in the top margin.
        let scale = ((2.5 * ppm) / 7.0).round().max(1.0) as u32;
        let text = format!("SHEET {}", s.label);
        let y = ((s.offset_mm[1] + s.poster_rect_mm[1]) * ppm - text_height(scale) as Real - ppm).max(0.0);
        draw_text(&mut pm, (offset[0] + rect[0]) as f32 * ppm as f32, y as f32, scale, &text, [0, 0, 0]);
    }
    // Labels beside each region (outside the hole, so they survive the cutting).
    let scale = ((3.0 * ppm) / 7.0).round().max(1.0) as u32;
    for r in regions {
        let (tw, th) = (text_width(&r.label, scale) as Real / ppm, text_height(scale) as Real / ppm);
        let [bx0, by0, bx1, _] = r.page_bounds_mm;
        let mut x = bx1 + 1.0;
        if x + tw > rect[2] {
            x = bx0 - 1.0 - tw;
        }
        let y = (by0 - th - 0.5).max(rect[1]);
        let (px, py) = to_px([x, y]);
        draw_text(&mut pm, px, py, scale, &r.label, [0, 0, 0]);
    }
    Ok(from_pixmap(&pm))
}

/// The pixels of a rectangle of poster mm in the poster image.
pub fn crop_mm(poster: &RgbImage, rect: [Real; 4], dpi: Real) -> RgbImage {
    let ppm = dpi / 25.4;
    let x0 = ((rect[0] * ppm).round() as usize).min(poster.width);
    let y0 = ((rect[1] * ppm).round() as usize).min(poster.height);
    let x1 = ((rect[2] * ppm).round() as usize).clamp(x0, poster.width);
    let y1 = ((rect[3] * ppm).round() as usize).clamp(y0, poster.height);
    let mut pixels = Vec::with_capacity((x1 - x0) * (y1 - y0));
    for y in y0..y1 {
        pixels.extend_from_slice(&poster.pixels[y * poster.width + x0..y * poster.width + x1]);
    }
    RgbImage { width: x1 - x0, height: y1 - y0, pixels }
}

//! The viewing guide's small printed card on a flat print's first sheet: placed in a margin beside or
//! below the poster (never over it), its lines wrapped to the margin's width, and drawn into the sheet's
//! picture; `io::poster_svg::add_card` draws the same card on the sheet's SVG.

use super::Sheet;
use crate::io::image::RgbImage;
use crate::math::Real;
use crate::preview::font::draw_text;

/// The card's capital height, mm (about 8 pt type).
pub const CARD_TEXT_MM: Real = 2.0;

/// The smallest capital height the card shrinks to where a margin is narrow, mm.
pub const MIN_CARD_TEXT_MM: Real = 1.6;

/// Baseline to baseline, in capital heights.
const LEADING: Real = 1.6;

/// A glyph's advance in capital heights (the 5 × 7 font's 6 columns per 7 rows).
const ADVANCE: Real = 6.0 / 7.0;

/// The gap kept between the card and the poster or the page's edge, mm.
const GAP_MM: Real = 2.0;

/// A placed card: its wrapped lines, the top-left corner of its text on the page (mm, y down) and its
/// capital height.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Card {
    /// The lines, wrapped.
    pub lines: Vec<String>,
    /// Top-left corner of the first line's capitals, page mm.
    pub at_mm: [Real; 2],
    /// Capital height, mm.
    pub text_mm: Real,
    /// Baseline to baseline, mm.
    pub line_mm: Real,
}

/// `text` wrapped into lines of at most `columns` characters (a longer word stands alone).
fn wrap(text: &str, columns: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > columns {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

/// The card for `lines` in the largest free margin of `sheet` where it fits (right, left, below, above the
/// poster, in that order at the full text size, then at the smallest), or `None` where no margin holds it.
pub fn place_card(sheet: &Sheet, lines: &[String]) -> Option<Card> {
    let [pw, ph] = sheet.page_mm;
    let [ox, oy] = sheet.offset_mm;
    let [x0, y0, x1, y1] = sheet.poster_rect_mm;
    let (left, top, right, bottom) = (x0 + ox, y0 + oy, x1 + ox, y1 + oy);
    // (x, y, width, height) of each margin, less the gaps; the top one below the sheet's name.
    let bands = [
        (right + GAP_MM, top, pw - right - 2.0 * GAP_MM, bottom - top),
        (GAP_MM, top, left - 2.0 * GAP_MM, bottom - top),
        (left, bottom + GAP_MM, right - left, ph - bottom - 2.0 * GAP_MM),
        (left, GAP_MM + 4.0, right - left, top - 2.0 * GAP_MM - 4.0),
    ];
    for text_mm in [CARD_TEXT_MM, MIN_CARD_TEXT_MM] {
        for &(x, y, w, h) in &bands {
            let columns = (w / (ADVANCE * text_mm)).floor();
            if columns < 16.0 {
                continue;
            }
            let wrapped: Vec<String> = lines.iter().flat_map(|l| wrap(l, columns as usize)).collect();
            let line_mm = LEADING * text_mm;
            let height = line_mm * (wrapped.len() as Real - 1.0) + text_mm;
            if height <= h && wrapped.iter().all(|l| l.chars().count() as Real <= columns) {
                return Some(Card { lines: wrapped, at_mm: [x, y], text_mm, line_mm });
            }
        }
    }
    None
}

/// Draws a card into a sheet's picture at `dpi` (capitals of the pixel font, black).
pub fn draw_card(image: &mut RgbImage, card: &Card, dpi: Real) {
    let ppm = dpi / 25.4;
    let Some(mut pixmap) = tiny_skia::Pixmap::new(image.width as u32, image.height as u32) else { return };
    for (p, c) in pixmap.pixels_mut().iter_mut().zip(&image.pixels) {
        *p = tiny_skia::ColorU8::from_rgba(c[0], c[1], c[2], 255).premultiply();
    }
    // Never larger than asked, so the wrapped lines keep to their margin.
    let scale = ((card.text_mm * ppm) / 7.0).floor().max(1.0) as u32;
    for (k, line) in card.lines.iter().enumerate() {
        let (x, y) = (card.at_mm[0] * ppm, (card.at_mm[1] + k as Real * card.line_mm) * ppm);
        draw_text(&mut pixmap, x as f32, y as f32, scale, &line.to_uppercase(), [0, 0, 0]);
    }
    for (c, p) in image.pixels.iter_mut().zip(pixmap.pixels()) {
        *c = [p.red(), p.green(), p.blue()];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sheet(page: [Real; 2], rect: [Real; 4], offset: [Real; 2]) -> Sheet {
        Sheet {
            label: "1".into(),
            position: [0, 0],
            page_mm: page,
            poster_rect_mm: rect,
            offset_mm: offset,
            registration_mm: Vec::new(),
            overlap_lines_mm: Vec::new(),
        }
    }

    #[test]
    fn the_card_goes_into_a_margin_and_never_over_the_poster() {
        let lines: Vec<String> =
            ["How to show it:", "Stand 1.3 m to 3.4 m away (best about 1.9 m).", "Close one eye."]
                .map(String::from)
                .to_vec();
        // A4 landscape with a square poster: the right margin, 46 mm wide.
        let s = sheet([297.0, 210.0], [0.0, 0.0, 205.0, 200.0], [46.0, 5.0]);
        let card = place_card(&s, &lines).unwrap();
        assert!(card.at_mm[0] >= 251.0 + GAP_MM - 1e-9);
        let widest = card.lines.iter().map(|l| l.chars().count()).max().unwrap() as Real;
        assert!(card.at_mm[0] + widest * ADVANCE * card.text_mm <= 297.0 - GAP_MM + 1e-9);
        assert!(card.lines.len() > lines.len(), "wrapped: {:?}", card.lines);
        // A poster that fills the page leaves no room.
        let full = sheet([210.0, 297.0], [0.0, 0.0, 206.0, 293.0], [2.0, 2.0]);
        assert!(place_card(&full, &lines).is_none());
        // Drawing inks the card's box only.
        let mut image =
            RgbImage { width: 297 * 4, height: 210 * 4, pixels: vec![[255; 3]; 297 * 4 * 210 * 4] };
        draw_card(&mut image, &card, 4.0 * 25.4);
        let inked = image.pixels.iter().enumerate().filter(|(_, p)| p[0] < 128);
        let mut count = 0;
        for (k, _) in inked {
            count += 1;
            assert!((k % image.width) as Real >= card.at_mm[0] * 4.0 - 1.0);
        }
        assert!(count > 100);
    }
}

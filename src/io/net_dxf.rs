//! DXF output of one page, for cutters and laser software that do not read SVG: the cut loops and the score
//! lines on their own layers, in millimetres, y up (DXF's convention: the page's bottom left is the origin).
//!
//! Written by hand as DXF R12 (`AC1009`), the version every cutter and laser program reads: a HEADER, the
//! TABLES with the line type and the four layers, and the ENTITIES. A cut loop is a closed `POLYLINE` (R12 has
//! no `LWPOLYLINE`), a score line a `LINE`. R12 has no units variable; `$INSUNITS` = 4 (mm, R2000's) and
//! `$MEASUREMENT` = 1 (metric) are written too, so newer readers (LibreCAD, Inkscape, LightBurn, ezdxf) take
//! the drawing as millimetres; R12 readers skip header variables they do not know.

use crate::papercraft::cut_path::{cut_loops, tab_bases};
use crate::papercraft::geom::P2;
use crate::papercraft::{FoldKind, Net};
use std::fmt::Write;

/// The layers: name and AutoCAD colour index (7 black/white, 1 red, 5 blue, 8 grey).
pub const LAYERS: [(&str, u8); 4] =
    [("CUT", 7), ("SCORE_MOUNTAIN", 1), ("SCORE_VALLEY", 5), ("SCORE_TAB", 8)];

/// A DXF text of group code / value pairs.
struct Dxf {
    text: String,
    /// The page's height, mm: y is flipped about it.
    height: f64,
}

impl Dxf {
    fn pair(&mut self, code: u16, value: impl std::fmt::Display) {
        // Writing to a String cannot fail.
        let _ = write!(self.text, "{code:>3}\n{value}\n");
    }

    fn num(&mut self, code: u16, v: f64) {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0');
        self.pair(code, if s.ends_with('.') { format!("{s}0") } else { s.to_string() });
    }

    /// A point on the page (mm, y down) as DXF's x and y (y up).
    fn point(&mut self, base: u16, p: P2) {
        self.num(base, p[0]);
        self.num(base + 10, self.height - p[1]);
    }

    fn line(&mut self, layer: &str, a: P2, b: P2) {
        self.pair(0, "LINE");
        self.pair(8, layer);
        self.point(10, a);
        self.point(11, b);
    }

    fn closed_polyline(&mut self, layer: &str, points: &[P2]) {
        self.pair(0, "POLYLINE");
        self.pair(8, layer);
        self.pair(66, 1);
        self.pair(10, "0.0");
        self.pair(20, "0.0");
        self.pair(30, "0.0");
        self.pair(70, 1);
        for &p in points {
            self.pair(0, "VERTEX");
            self.pair(8, layer);
            self.point(10, p);
        }
        self.pair(0, "SEQEND");
        self.pair(8, layer);
    }
}

/// Page `page` (0-based) of a net as DXF R12 text: cut loops on `CUT`, mountain and valley folds on
/// `SCORE_MOUNTAIN` and `SCORE_VALLEY`, tab bases on `SCORE_TAB`; millimetres, y up.
pub fn page_dxf(net: &Net, page: usize) -> String {
    let [w, h] = net.options.page_mm;
    let mut d = Dxf { text: String::new(), height: h };
    header(&mut d, w, h);
    tables(&mut d);
    d.pair(0, "SECTION");
    d.pair(2, "ENTITIES");
    for pi in (0..net.pieces.len()).filter(|&i| net.pieces[i].page == page) {
        for lp in cut_loops(net, pi).iter().filter(|lp| lp.len() >= 2) {
            d.closed_polyline("CUT", lp);
        }
    }
    for fo in net.folds.iter().filter(|fo| net.pieces[fo.piece].page == page) {
        let layer = match fo.kind {
            FoldKind::Mountain => "SCORE_MOUNTAIN",
            FoldKind::Valley => "SCORE_VALLEY",
        };
        d.line(layer, fo.a, fo.b);
    }
    for [a, b] in tab_bases(net, page) {
        d.line("SCORE_TAB", a, b);
    }
    d.pair(0, "ENDSEC");
    d.pair(0, "EOF");
    d.text
}

fn header(d: &mut Dxf, w: f64, h: f64) {
    d.pair(0, "SECTION");
    d.pair(2, "HEADER");
    d.pair(9, "$ACADVER");
    d.pair(1, "AC1009");
    d.pair(9, "$INSUNITS");
    d.pair(70, 4);
    d.pair(9, "$MEASUREMENT");
    d.pair(70, 1);
    for (name, [x, y]) in
        [("$EXTMIN", [0.0, 0.0]), ("$EXTMAX", [w, h]), ("$LIMMIN", [0.0, 0.0]), ("$LIMMAX", [w, h])]
    {
        d.pair(9, name);
        d.num(10, x);
        d.num(20, y);
    }
    d.pair(0, "ENDSEC");
}

/// The line type CONTINUOUS and the layers (all solid: a cutter tells them apart by layer, not by dashes).
fn tables(d: &mut Dxf) {
    d.pair(0, "SECTION");
    d.pair(2, "TABLES");
    d.pair(0, "TABLE");
    d.pair(2, "LTYPE");
    d.pair(70, 1);
    d.pair(0, "LTYPE");
    d.pair(2, "CONTINUOUS");
    d.pair(70, 0);
    d.pair(3, "Solid line");
    d.pair(72, 65);
    d.pair(73, 0);
    d.pair(40, "0.0");
    d.pair(0, "ENDTAB");
    d.pair(0, "TABLE");
    d.pair(2, "LAYER");
    d.pair(70, LAYERS.len());
    for (name, colour) in LAYERS {
        d.pair(0, "LAYER");
        d.pair(2, name);
        d.pair(70, 0);
        d.pair(62, colour);
        d.pair(6, "CONTINUOUS");
    }
    d.pair(0, "ENDTAB");
    d.pair(0, "ENDSEC");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_short_and_y_is_flipped() {
        let mut d = Dxf { text: String::new(), height: 297.0 };
        d.point(10, [12.5, 7.0]);
        d.num(40, 3.0);
        assert_eq!(d.text, " 10\n12.5\n 20\n290.0\n 40\n3.0\n");
    }
}

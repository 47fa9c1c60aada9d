//! What a papercraft page shows, shared by its SVG and PDF writers: the line styles (one per kind of line,
//! with its layer and legend) and the footer's layout (scale bar, model and page number, legend).

use crate::papercraft::Net;
use crate::papercraft::geom::*;

/// How a kind of line is drawn: on the page and in the legend.
pub struct LineStyle {
    /// The SVG id of its layer.
    pub id: &'static str,
    /// The layer's name in Inkscape.
    pub layer: &'static str,
    /// Its colour, RGB in [0, 1].
    pub rgb: [f32; 3],
    /// Its width, mm.
    pub width: f64,
    /// Its dash pattern (mm on, mm off, …); empty for a solid line.
    pub dash: &'static [f64],
    /// What the legend calls it.
    pub legend: &'static str,
}

/// The cut line: solid black, the only solid line outside the print layer.
pub const CUT: LineStyle =
    LineStyle { id: "cut", layer: "Cut", rgb: [0.0, 0.0, 0.0], width: 0.25, dash: &[], legend: "cut" };
/// Mountain folds: red dash-dot (told from valleys in greyscale too, by the dash).
pub const MOUNTAIN: LineStyle = LineStyle {
    id: "fold-mountain",
    layer: "Fold mountain",
    rgb: [0.667, 0.2, 0.2],
    width: 0.2,
    dash: &[2.0, 0.6, 0.3, 0.6],
    legend: "mountain fold (ridge up)",
};
/// Valley folds: blue dashes.
pub const VALLEY: LineStyle = LineStyle {
    id: "fold-valley",
    layer: "Fold valley",
    rgb: [0.2, 0.2, 0.667],
    width: 0.2,
    dash: &[1.0, 0.6],
    legend: "valley fold (crease down)",
};
/// Tab bases: grey dots, scored and folded back.
pub const TAB_BASE: LineStyle = LineStyle {
    id: "score-tabs",
    layer: "Score tab bases",
    rgb: [0.467, 0.467, 0.467],
    width: 0.2,
    dash: &[0.4, 0.5],
    legend: "tab: fold back, glue under the same number",
};

/// How far below the centre of a line of digits or capitals (0.72 em tall in Helvetica and DejaVu Sans)
/// its baseline lies, em: text is placed by its baseline, which every renderer honours
/// (`dominant-baseline`, for one, is ignored by librsvg and the tools built on it).
pub const BASELINE_BELOW_CENTRE: f64 = 0.36;

/// The colour of the marks on cut edges without a tab.
pub const MARK_RGB: [f32; 3] = [0.8, 0.0, 0.0];
/// The colour of the faces without texture.
pub const FACE_RGB: [f32; 3] = [0.949, 0.949, 0.933];
/// The colour of the tabs' fill.
pub const TAB_RGB: [f32; 3] = [0.863, 0.863, 0.863];
/// The colour of text.
pub const TEXT_RGB: [f32; 3] = [0.133, 0.133, 0.133];
/// The colour of the piece ids (set in bold, with a white halo).
pub const ID_RGB: [f32; 3] = [0.11, 0.17, 0.42];
/// The colour of the piece boundaries on the overview.
pub const BOUNDARY_RGB: [f32; 3] = [0.2, 0.2, 0.2];
/// The halo around a piece id, as a share of its height.
pub const ID_HALO: f64 = 0.18;

impl LineStyle {
    /// The colour as `#rrggbb`.
    pub fn hex(&self) -> String {
        hex(self.rgb)
    }
}

/// A colour as `#rrggbb`.
pub fn hex(rgb: [f32; 3]) -> String {
    let [r, g, b] = rgb.map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8);
    format!("#{r:02x}{g:02x}{b:02x}")
}

/// One element of a page's footer, in page mm.
pub enum FooterItem {
    /// A block of the scale bar (`x, y, width, height`), filled black or white.
    Block([f64; 4], bool),
    /// A line of text.
    Text {
        /// What it says.
        text: String,
        /// Its left end (or, when `end`, its right end) on its baseline.
        at: P2,
        /// Its height, mm.
        size: f64,
        /// Whether `at` is its right end.
        end: bool,
    },
    /// A sample of a line style.
    Sample(&'static LineStyle, P2, P2),
    /// A sample of the mark: its centre and radius.
    Mark(P2, f64),
}

/// The footer of page `page` (0-based): a 50 mm scale bar, the model and page number, and the legend; empty
/// when the net keeps no footer band (`footer_mm` below 8).
pub fn footer_items(net: &Net, page: usize, title: &str) -> Vec<FooterItem> {
    footer_with(net, format!("{title} · page {} of {}", page + 1, net.pages))
}

/// The footer of the overview page: as a page's, naming the pages that follow.
pub fn overview_footer_items(net: &Net, title: &str) -> Vec<FooterItem> {
    let s = if net.pages == 1 { "" } else { "s" };
    footer_with(net, format!("{title} · overview, then {} page{s} of pieces", net.pages))
}

fn footer_with(net: &Net, right: String) -> Vec<FooterItem> {
    let o = &net.options;
    if o.footer_mm < 8.0 {
        return Vec::new();
    }
    let [pw, ph] = o.page_mm;
    let (x0, x1) = (o.margin_mm, pw - o.margin_mm);
    let size = (o.footer_mm / 5.0).clamp(1.8, 2.5);
    let (by, bh) = (ph - o.margin_mm - o.footer_mm + 1.0, 0.4 * size);
    let mut items: Vec<FooterItem> =
        (0..5).map(|k| FooterItem::Block([x0 + 10.0 * k as f64, by, 10.0, bh], k % 2 == 0)).collect();
    let text = |text: &str, at: P2, end: bool| FooterItem::Text { text: text.into(), at, size, end };
    items.push(text(
        "50 mm: measure it to check that the page printed at 100 %",
        [x0 + 52.0, by + bh],
        false,
    ));
    items.push(text(&right, [x1, by + bh], true));
    let (ly, mut x) = (by + bh + 1.8 * size, x0);
    for style in [&CUT, &MOUNTAIN, &VALLEY, &TAB_BASE] {
        items.push(FooterItem::Sample(style, [x, ly - 0.35 * size], [x + 7.0, ly - 0.35 * size]));
        items.push(text(style.legend, [x + 8.0, ly], false));
        x += 10.0 + 0.52 * size * style.legend.chars().count() as f64;
    }
    items.push(FooterItem::Mark([x + 0.6, ly - 0.35 * size], 0.6));
    items.push(text("no tab: tape the two edges together", [x + 2.0, ly], false));
    items
}

/// The overview page's title, its height in mm.
const OVERVIEW_TITLE_MM: f64 = 6.0;
/// The band above the overview's drawing for the title and the instructions, mm.
const OVERVIEW_HEADER_MM: f64 = 19.0;
/// The overview's instructions, one line each.
const HOW_TO_BUILD: [&str; 2] = [
    "How to build: cut each piece out along its solid outline, crease the fold lines (mountain: ridge up; valley: crease down) and fold the tabs back;",
    "glue each tab under the edge with the same number. The letters printed on the pieces show where each piece goes on the model below.",
];

/// Where the overview's drawing goes (`x, y, width, height`, page mm): the page inside its margins, below
/// the title and instructions, above the footer.
pub fn overview_frame(net: &Net) -> [f64; 4] {
    let o = &net.options;
    let [pw, ph] = o.page_mm;
    let footer = if o.footer_mm >= 8.0 { o.footer_mm } else { 0.0 };
    let top = o.margin_mm + OVERVIEW_HEADER_MM;
    let card = card_height_mm(net);
    [o.margin_mm, top, pw - 2.0 * o.margin_mm, (ph - o.margin_mm - footer - 2.0 - top - card).max(10.0)]
}

/// The card's text size on the overview, mm (about 8 pt: readable at arm's length).
pub const CARD_TEXT_MM: f64 = 2.8;

/// The height the overview's card takes above the footer (0 without one), mm.
fn card_height_mm(net: &Net) -> f64 {
    let n = net.options.card.len();
    if n == 0 { 0.0 } else { 1.45 * CARD_TEXT_MM * n as f64 + 3.0 }
}

/// The card's lines as overview text, below the drawing and above the footer, shrunk to the page's width.
fn card_items(net: &Net) -> Vec<FooterItem> {
    let o = &net.options;
    let footer = if o.footer_mm >= 8.0 { o.footer_mm } else { 0.0 };
    let bottom = o.page_mm[1] - o.margin_mm - footer - 2.0;
    let top = bottom - card_height_mm(net) + 2.0;
    let longest = o.card.iter().map(|l| l.chars().count()).max().unwrap_or(1) as f64;
    let size = ((o.page_mm[0] - 2.0 * o.margin_mm) / (0.5 * longest)).min(CARD_TEXT_MM);
    let lines = o.card.iter().enumerate();
    lines
        .map(|(k, line)| FooterItem::Text {
            text: line.clone(),
            at: [o.margin_mm, top + size + 1.45 * size * k as f64],
            size,
            end: false,
        })
        .collect()
}

/// The overview page's text: the model's name, the instructions (shrunk to the page's width) and the
/// footer.
pub fn overview_items(net: &Net, title: &str) -> Vec<FooterItem> {
    let o = &net.options;
    let (x0, width) = (o.margin_mm, o.page_mm[0] - 2.0 * o.margin_mm);
    let y = o.margin_mm;
    let mut items = vec![FooterItem::Text {
        text: title.to_string(),
        at: [x0, y + OVERVIEW_TITLE_MM],
        size: OVERVIEW_TITLE_MM,
        end: false,
    }];
    // Helvetica's lower case averages about half an em.
    let longest = HOW_TO_BUILD.iter().map(|l| l.chars().count()).max().unwrap_or(1) as f64;
    let size = (width / (0.5 * longest)).min(2.6);
    for (k, line) in HOW_TO_BUILD.iter().enumerate() {
        let at = [x0, y + OVERVIEW_TITLE_MM + 5.0 + 1.45 * size * k as f64];
        items.push(FooterItem::Text { text: line.to_string(), at, size, end: false });
    }
    items.extend(card_items(net));
    items.extend(overview_footer_items(net, title));
    items
}

/// Print-and-cut registration marks, in the Silhouette standard style (inkscape-silhouette's "Regmarks"):
/// a filled 5 mm square at the top left and L marks with 20 mm arms at the top right and bottom left, lines
/// 0.3 mm wide, their outer edges 10 mm from the page's edges. The cutter's optical sensor finds them and
/// takes them as its origin: give it these offsets (10 mm) and the mark-to-mark distances (page − 20 mm).
pub mod regmarks {
    use crate::papercraft::geom::P2;

    /// The marks' outer edges from the page's left, top, right and bottom edges, mm.
    pub const INSET_MM: f64 = 10.0;
    /// The side of the filled square at the top left, mm.
    pub const SQUARE_MM: f64 = 5.0;
    /// The arms of the L marks, mm.
    pub const ARM_MM: f64 = 20.0;
    /// The L marks' line width, mm.
    pub const LINE_MM: f64 = 0.3;
    /// The clear gap between a keep-out corner and the nearest piece, mm.
    pub const CLEARANCE_MM: f64 = 2.0;

    /// The margin that keeps every piece (and the footer) out of the marks' corners: the inset, an arm and
    /// the clearance, 32 mm. A uniform margin wastes the middle of the page's edges, but the packing knows
    /// only one margin, and it keeps the sensor's view of each mark clear.
    pub fn margin_mm() -> f64 {
        INSET_MM + ARM_MM + CLEARANCE_MM
    }

    /// The filled square (`x, y, width, height`) and the two L marks of a page of `page_mm`: polylines along
    /// the lines' middles, so that with square caps and mitred corners the ink spans exactly the arms.
    pub fn marks(page_mm: [f64; 2]) -> ([f64; 4], [[P2; 3]; 2]) {
        let [w, h] = page_mm;
        let (i, a) = (INSET_MM + 0.5 * LINE_MM, ARM_MM - LINE_MM);
        let top_right = [[w - i - a, i], [w - i, i], [w - i, i + a]];
        let bottom_left = [[i, h - i - a], [i, h - i], [i + a, h - i]];
        ([INSET_MM, INSET_MM, SQUARE_MM, SQUARE_MM], [top_right, bottom_left])
    }

    /// The areas (`x0, y0, x1, y1`) where no piece may lie: the three marked corners, from the page's
    /// corner to the mark's far end plus the clearance.
    pub fn keep_out(page_mm: [f64; 2]) -> [[f64; 4]; 3] {
        let ([w, h], m) = (page_mm, margin_mm());
        [[0.0, 0.0, m, m], [w - m, 0.0, w, m], [0.0, h - m, m, h]]
    }
}

/// Where the mark of a cut edge without a tab goes on side `side` of it: inside the face, near one end.
pub fn mark_position(net: &Net, edge: usize, side: usize) -> (P2, f64) {
    crate::papercraft::mark_position(net, edge, side)
}

pub use crate::papercraft::labels::reads_otherwise_upside_down;

/// The underline of a label that reads otherwise upside down: a segment just below its digits, in page mm.
pub fn label_underline(label: &crate::papercraft::Label) -> Option<[P2; 2]> {
    if !reads_otherwise_upside_down(label.number) {
        return None;
    }
    let half = 0.3 * label.size * label.width * label.number.to_string().len() as f64;
    let (sin, cos) = label.rotation_deg.to_radians().sin_cos();
    let (along, down) = ([cos, sin], [-sin, cos]);
    let below = add(label.pos, mul(down, 0.55 * label.size));
    Some([sub(below, mul(along, half)), add(below, mul(along, half))])
}

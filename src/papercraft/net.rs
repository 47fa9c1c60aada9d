//! The net: pieces of faces placed on pages, cut edges with tabs and labels, folds; its options, report
//! and errors.
//!
//! Page coordinates are millimetres with y pointing down (as in SVG). The
//! printed side is the outside of the model; faces keep their orientation
//! (they appear counter-clockwise on the page, as seen from outside).

use serde::{Deserialize, Serialize};
use std::fmt;

/// Options for [`unfold`](super::unfold).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct NetOptions {
    /// Page size `[width, height]` in mm.
    pub page_mm: [f64; 2],
    /// Unprintable margin on every side, mm.
    pub margin_mm: f64,
    /// A band above the bottom margin kept free of pieces for the page's footer (scale bar, page number,
    /// legend), mm; the footer is drawn when it is at least 8 mm. 0 in [`NetOptions::default`].
    #[serde(default)]
    pub footer_mm: f64,
    /// Nominal glue tab height, mm.
    pub tab_mm: f64,
    /// Folds flatter than this (degrees) are not drawn.
    pub fold_threshold_deg: f64,
    /// Label text height, mm: at least 2 mm where the face or tab has room, smaller only as a last resort
    /// (counted in the report).
    pub label_mm: f64,
    /// Gap between pieces, mm.
    pub spacing_mm: f64,
    /// 0 = off (fewest pieces). When > 0, no piece may contain the whole
    /// ring of faces around a vertex whose angle defect is below this many
    /// degrees: such vertices leave slits too narrow for a glue tab. Larger
    /// values trade pieces for tabs; superseded by the opening of narrow slits after growth (which gives
    /// almost every cut edge a tab by itself), so it is kept off.
    #[serde(default)]
    pub slit_guard_deg: f64,
    /// Slit leaves: a cut edge that ends inside a piece (the whole ring of
    /// faces around its end vertex is in the piece) opens by the vertex's
    /// angle defect only, too little for a tab when the defect is small.
    /// Pieces are first grown without such leaves at vertices whose defect
    /// is below this many degrees, then joined with as few and as wide
    /// leaves as possible. `None` = default (10°), `Some(0.0)` = off.
    #[serde(default)]
    pub slit_leaf_deg: Option<f64>,
    /// Lines of a small card printed on the overview page below the drawing (a relief's viewing guide,
    /// `preview::guide`); empty: none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub card: Vec<String>,
}

impl Default for NetOptions {
    fn default() -> Self {
        NetOptions {
            page_mm: [210.0, 297.0],
            margin_mm: 10.0,
            footer_mm: 0.0,
            tab_mm: 5.0,
            fold_threshold_deg: 1.0,
            label_mm: 2.0,
            spacing_mm: 1.0,
            slit_guard_deg: 0.0,
            slit_leaf_deg: None,
            card: Vec::new(),
        }
    }
}

/// One triangle of a piece, placed on its page.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct NetFace {
    /// Index of the input triangle.
    pub source_face: usize,
    /// Corners in the input corner order, page mm (y down).
    pub corners: [[f64; 2]; 3],
    /// Per-corner texture coordinates, when given.
    pub uv: Option<[[f32; 2]; 3]>,
}

/// A folded edge inside a piece (between two faces of the piece).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Hinge {
    /// Indices into [`Piece::faces`]; `faces[0]` is the parent in the flattening tree.
    pub faces: [usize; 2],
    /// Mesh vertex indices of the hinge edge.
    pub vertices: [usize; 2],
    /// Signed dihedral deviation from flat in degrees: positive = convex
    /// (mountain seen from the printed side), negative = concave (valley).
    pub angle_deg: f64,
}

/// A connected piece of the net.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Piece {
    /// The page it lies on (0-based).
    pub page: usize,
    /// Its faces.
    pub faces: Vec<NetFace>,
    /// Hinges in flattening order (a spanning tree of the piece's faces).
    pub hinges: Vec<Hinge>,
    /// Boundary loops of the faces (first = outer, largest area), page mm.
    pub outline: Vec<Vec<[f64; 2]>>,
    /// Its id (A, B, …) and where it is printed on the piece: set by [`unfold`](super::unfold()) once the net is finished
    /// ([`super::piece_ids::place_piece_ids`]).
    #[serde(default)]
    pub id: PieceId,
}

/// A piece's id as printed on it: upper-case letters in the order of [`Net::pieces`] (A … Z, AA, AB …),
/// upright or turned to read upwards, inside the piece and clear of its cut lines, drawn folds, edge
/// numbers and marks.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct PieceId {
    /// The letters.
    pub text: String,
    /// Text centre, page mm.
    pub pos: [f64; 2],
    /// SVG rotation in degrees (clockwise on the page): 0, or −90 to read upwards.
    pub rotation_deg: f64,
    /// Text height (font size), mm.
    pub size: f64,
    /// True when no place of [`super::piece_ids::ID_FLOOR_MM`] clear of the drawn folds was found: the id
    /// then lies over fold lines (still clear of cut lines, numbers and marks), or, where even that finds no
    /// room, at the piece's most open point.
    #[serde(default)]
    pub cramped: bool,
    /// True when even over the folds no place of [`super::piece_ids::ID_FLOOR_MM`] clear of the cut lines,
    /// numbers and marks was found (a piece of a few small faces): the id is where it covers the least of
    /// the outside and of the numbers. Implies `cramped`.
    #[serde(default)]
    pub no_room: bool,
}

/// A text label.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Label {
    /// The cut edge's number.
    pub number: usize,
    /// Text centre, page mm.
    pub pos: [f64; 2],
    /// SVG rotation in degrees (clockwise on the page).
    pub rotation_deg: f64,
    /// Text height (font size), mm.
    pub size: f64,
    /// Printed on the side's glue tab (else inside its face, beside the edge).
    #[serde(default)]
    pub on_tab: bool,
    /// Horizontal scale of the digits (1 = the font's own width; down to [`MIN_CONDENSED`] where a number
    /// fits at full height only condensed, which reads better than a smaller one).
    #[serde(default = "full_width")]
    pub width: f64,
}

/// The narrowest digits a label is condensed to (a share of the font's own width).
pub const MIN_CONDENSED: f64 = 0.7;

fn full_width() -> f64 {
    1.0
}

/// One of the two 2-D occurrences of a cut edge.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct EdgeSide {
    /// Index of the piece.
    pub piece: usize,
    /// Index into the piece's faces.
    pub face: usize,
    /// Segment endpoints, page mm, in the face's corner order.
    pub a: [f64; 2],
    /// Second endpoint.
    pub b: [f64; 2],
    /// The matching number printed beside this side.
    pub label: Label,
}

/// Glue tab polygon (trapezoid: base a, b then the two top corners), page mm.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Tab {
    /// Corners, page mm.
    pub polygon: Vec<[f64; 2]>,
    /// Its height (shrunk where the full height does not fit), mm.
    pub height_mm: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
/// An edge of the mesh cut open: it appears on two sides of the net, glued by one tab.
pub struct CutEdge {
    /// The number printed on both sides.
    pub number: usize,
    /// Mesh vertex indices of the edge.
    pub vertices: [usize; 2],
    /// Its two occurrences on the pages.
    pub sides: [EdgeSide; 2],
    /// Which side carries the tab (index into `sides`), if any.
    pub tab_side: Option<usize>,
    /// The tab, on `sides[tab_side]`.
    pub tab: Option<Tab>,
    /// True when no tab fits: both sides get a small mark instead.
    pub mark: bool,
}

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
/// How a fold is made, seen from the printed side.
pub enum FoldKind {
    /// The crease points towards the viewer (convex edge).
    Mountain,
    /// The crease points away from the viewer (concave edge).
    Valley,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
/// A fold line drawn on a piece.
pub struct Fold {
    /// Index of the piece.
    pub piece: usize,
    /// First endpoint, page mm.
    pub a: [f64; 2],
    /// Second endpoint, page mm.
    pub b: [f64; 2],
    /// Mountain or valley.
    pub kind: FoldKind,
    /// Unsigned dihedral deviation from flat, degrees.
    pub angle_deg: f64,
}

/// The whole unfolded net.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Net {
    /// The options it was made with.
    pub options: NetOptions,
    /// Number of pages.
    pub pages: usize,
    /// The pieces.
    pub pieces: Vec<Piece>,
    /// The cut edges.
    pub cut_edges: Vec<CutEdge>,
    /// The fold lines drawn (sharper than the threshold).
    pub folds: Vec<Fold>,
    /// Mesh boundary edges (open meshes / holes): cut lines without partner.
    pub boundary_edges: usize,
}

/// Summary figures.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct NetReport {
    /// Pieces.
    pub pieces: usize,
    /// Pages.
    pub pages: usize,
    /// Faces (each appears once).
    pub faces: usize,
    /// Cut edges (each glued by a tab or marked).
    pub cut_edges: usize,
    /// Tabs drawn.
    pub tabs: usize,
    /// Tabs lower than `tab_mm` (by face geometry or conflicts).
    pub tabs_shrunk: usize,
    /// Tabs put on the other side of their edge because the first side had no room.
    pub tabs_moved_to_other_side: usize,
    /// Cut edges without tab (a mark is drawn instead).
    pub marks: usize,
    /// Tabs under 2 mm tall or on a base under 3 mm (kept, but hard to glue).
    #[serde(default)]
    pub tabs_below_min: usize,
    /// Edge numbers printed on their side's glue tab.
    #[serde(default)]
    pub labels_on_tabs: usize,
    /// Edge numbers under 2 mm tall (or under the asked label size when that is smaller): no room for
    /// more on their face.
    #[serde(default)]
    pub labels_below_min: usize,
    /// The smallest edge number's text height, mm.
    #[serde(default)]
    pub smallest_label_mm: f64,
    /// Edge numbers that found no free place and overlap another number or a line.
    #[serde(default)]
    pub label_collisions: usize,
    /// Fold lines drawn.
    pub folds_drawn: usize,
    /// Face area / (pages x printable area).
    pub paper_use: f64,
    /// Overlapping polygon pairs found by the internal self-check (must be 0).
    pub overlaps: usize,
    /// Elements outside the printable area found by the self-check.
    pub out_of_bounds: usize,
    /// Faces of the largest piece.
    pub largest_piece_faces: usize,
    /// Bounding box of the largest piece on its page, mm.
    pub largest_piece_mm: [f64; 2],
    /// Edges shared by faces of inconsistent orientation (cut, not folded).
    pub inconsistent_edges: usize,
}

/// Errors of [`unfold`](super::unfold()).
#[derive(Clone, Debug, PartialEq)]
pub enum UnfoldError {
    /// The mesh has no triangles.
    EmptyMesh,
    /// The options are impossible.
    BadOptions(String),
    /// A face names a vertex that does not exist.
    VertexIndexOutOfRange {
        /// The face.
        face: usize,
        /// The missing vertex.
        index: u32,
    },
    /// A vertex has a NaN or infinite coordinate.
    NonFinitePosition {
        /// The vertex.
        vertex: usize,
    },
    /// A face has no area.
    DegenerateFace {
        /// The face.
        face: usize,
    },
    /// An edge shared by more than two faces.
    NonManifoldEdge {
        /// The edge's vertices.
        vertices: [usize; 2],
        /// How many faces share it.
        faces: usize,
    },
    /// The texture coordinates do not match the faces.
    UvCountMismatch {
        /// Three per face.
        expected: usize,
        /// Given.
        got: usize,
    },
    /// Some face cannot fit the printable area even with a tab around it.
    FaceTooLarge {
        /// The face.
        face: usize,
        /// The largest scale of the model at which every face fits.
        max_scale: f64,
    },
}

impl fmt::Display for UnfoldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            UnfoldError::EmptyMesh => write!(f, "the mesh has no triangles"),
            UnfoldError::BadOptions(s) => write!(f, "bad options: {s}"),
            UnfoldError::VertexIndexOutOfRange { face, index } => {
                write!(f, "face {face} refers to missing vertex {index}")
            }
            UnfoldError::NonFinitePosition { vertex } => {
                write!(f, "vertex {vertex} has a non-finite coordinate")
            }
            UnfoldError::DegenerateFace { face } => {
                write!(f, "face {face} is degenerate (zero area or repeated vertex)")
            }
            UnfoldError::NonManifoldEdge { vertices, faces } => write!(
                f,
                "edge {}-{} is shared by {faces} faces (non-manifold); split it first",
                vertices[0], vertices[1]
            ),
            UnfoldError::UvCountMismatch { expected, got } => {
                write!(f, "expected {expected} texture coordinates (3 per face), got {got}")
            }
            UnfoldError::FaceTooLarge { face, max_scale } => write!(
                f,
                "face {face} does not fit the printable area; the largest model scale that fits is {max_scale:.4}"
            ),
        }
    }
}

impl std::error::Error for UnfoldError {}

/// Where the mark of cut edge `edge` (one without a tab) goes on its side `side`: inside the face, near one
/// end of the edge; its centre and radius, page mm.
pub fn mark_position(net: &Net, edge: usize, side: usize) -> ([f64; 2], f64) {
    let ce = &net.cut_edges[edge];
    let s = &ce.sides[side];
    let fc = &net.pieces[s.piece].faces[s.face].corners;
    let c = [(fc[0][0] + fc[1][0] + fc[2][0]) / 3.0, (fc[0][1] + fc[1][1] + fc[2][1]) / 3.0];
    let q = [0.8 * s.a[0] + 0.2 * s.b[0], 0.8 * s.a[1] + 0.2 * s.b[1]];
    ([q[0] + 0.25 * (c[0] - q[0]), q[1] + 0.25 * (c[1] - q[1])], (0.25 * s.label.size).max(0.15))
}

//! Papercraft (DESIGN §4.7): a mesh (a relief, or any closed or open triangle mesh) simplified to a face
//! budget, unfolded into non-overlapping pieces with glue tabs, matching labels and fold lines, and packed
//! onto pages of a paper profile at true scale.
//!
//! * [`net`](mod@net): the net's types (pieces, faces, cut edges, tabs, labels, folds), options, report and errors.
//! * `topology`: the mesh's edges, dual graph and dihedral angles.
//! * `context`: what every step reads (mesh, topology, vertex stars and angle defects, printable area) and
//!   the checks that the options and every face allow a net.
//! * `islands` and `cut_tree`: the cut tree (folding flat edges, cutting sharp and long ones): pieces
//!   grown without overlaps, guarded against slits too narrow for a tab, joined and repaired.
//! * `flatten`: the exact flattening of a piece along its hinges, and its outline loops.
//! * `tabs` and `labels`: glue tabs on cut edges and the matching numbers.
//! * `assemble`: the net of one partition (flattening, tabs, labels, layout, transforms onto pages).
//! * `unfold`: several cut-tree variants assembled, the best kept; [`unfold()`] is the entry point.
//! * `check`: the self-check (overlaps, elements outside the printable area).
//! * `layout`: each piece turned to its smallest bounding rectangle and packed onto pages (MaxRects).
//! * [`cut_path`]: the cut line of a piece (its outline with its tabs) and the tab bases to score.
//! * `orient`: faces re-oriented to agree with their neighbours, closed parts turned outwards.
//! * `geom`: 2-D geometry (triangle overlap tests, hulls, rectangles).
//! * [`piece_ids`]: each piece's id (A, B, …, AA, …) and its place on the piece, clear of lines and labels.
//! * [`assembly_view`]: the assembled model drawn for the overview page (projected, depth-sorted, flat-shaded
//!   triangles tinted by piece, and each piece's id where it goes).
//!
//! Page coordinates are millimetres, y down (as in SVG); the printed side is the outside of the model.

mod assemble;
pub mod assembly_view;
mod check;
mod context;
pub mod cut_path;
mod cut_tree;
mod flatten;
pub(crate) mod geom;
mod islands;
pub mod labels;
mod layout;
pub mod net;
mod orient;
pub mod piece_ids;
mod tabs;
mod topology;
mod unfold;

pub use check::self_check;
pub use net::*;
pub use unfold::unfold;

use crate::error::{Error, ErrorKind, Result};
use crate::math::Real;
use crate::simplify::slivers::feature_sizes;
use crate::simplify::{
    HausdorffReport, SimplifyOptions, SimplifyReport, SliverOptions, SliverReport, hausdorff, remove_slivers,
    simplify,
};

/// Positions and triangles.
pub type TriangleMesh = (Vec<[Real; 3]>, Vec<[u32; 3]>);

/// How the faces are textured.
#[derive(Clone, Debug, PartialEq)]
pub enum TextureMapping {
    /// No texture.
    None,
    /// Texture coordinates per corner (3 per input triangle); lost if the mesh is simplified.
    Corners(Vec<[f32; 2]>),
    /// A picture seen from +Z over a rectangle of x and y (a relief's albedo): `[x0, y_top, width, height]`
    /// in the input's units; survives simplification.
    Planar([Real; 4]),
}

/// Options of [`make_papercraft`].
#[non_exhaustive]
#[derive(Clone, Debug)]
pub struct PapercraftOptions {
    /// Simplify to at most this many faces (quadric edge collapse). `None`: no face budget.
    pub faces: Option<usize>,
    /// Simplify as far as no collapse moves the surface by more than this (the quadric error, in mm of the
    /// model at its final size). `None`: no error bound. With neither bound the mesh is kept.
    pub max_error_mm: Option<Real>,
    /// The model's longest side in mm. `None`: the input is already in mm.
    pub size_mm: Option<Real>,
    /// The net's options (page, margins, tabs, labels).
    pub net: NetOptions,
    /// Samples per mesh for the Hausdorff distance of the simplification. Default value: 200,000.
    pub hausdorff_samples: usize,
    /// With neither a face budget nor an error bound, simplify a mesh finer than its print size allows to
    /// [`buildable_faces`] (the report's `auto_faces`). Default value: false.
    pub auto_faces: bool,
    /// The smallest face altitude and edge at print size, mm: a simplification (a face budget, an error
    /// bound or the automatic budget) removes shorter edges and thinner faces after the quadric collapses
    /// ([`remove_slivers`]), and the automatic budget counts faces of this size. 0: no minimum. Default
    /// value: [`MIN_FEATURE_MM`].
    pub min_feature_mm: Real,
}

impl PapercraftOptions {
    /// The footer band of every page (scale bar, page number, legend), mm.
    pub const FOOTER_MM: Real = 10.0;

    /// Options for a page and margins (mm), a footer band, tabs of 5 mm, no simplification, the input's own size.
    pub fn new(page_mm: [Real; 2], margin_mm: Real) -> PapercraftOptions {
        PapercraftOptions {
            faces: None,
            max_error_mm: None,
            size_mm: None,
            net: NetOptions { page_mm, margin_mm, footer_mm: Self::FOOTER_MM, ..NetOptions::default() },
            hausdorff_samples: 200_000,
            auto_faces: false,
            min_feature_mm: MIN_FEATURE_MM,
        }
    }
}

/// What [`make_papercraft`] measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PapercraftReport {
    /// Faces of the input.
    pub input_faces: usize,
    /// Degenerate input faces removed before unfolding (a repair).
    pub removed_degenerate_faces: usize,
    /// Faces turned to agree with their neighbours and face outwards (a repair).
    pub reoriented_faces: usize,
    /// The face budget chosen from the print size ([`buildable_faces`]), when no budget or bound was given.
    pub auto_faces: Option<usize>,
    /// Simplifications run to meet the error bound (each one tighter than the last); 0 without a bound.
    pub error_bound_attempts: usize,
    /// The simplification, when one ran (the quadric collapses to the budget or bound).
    pub simplify: Option<SimplifyReport>,
    /// The sliver pass after it, when one ran (lengths in mm at print size).
    pub slivers: Option<SliverReport>,
    /// The smallest features of the unfolded mesh at print size.
    pub features: FeatureReport,
    /// Its Hausdorff distance to the input, in the model's mm.
    pub hausdorff: Option<HausdorffReport>,
    /// The symmetric Hausdorff distance over the bounding-box diagonal.
    pub hausdorff_relative: Option<Real>,
    /// Scale from the input's units to mm.
    pub scale: Real,
    /// The model's bounding box in mm.
    pub size_mm: [Real; 3],
    /// True when texture coordinates were given per corner but dropped by the simplification.
    pub texture_dropped: bool,
    /// The net.
    pub net: NetReport,
}

/// The smallest features (face altitudes and edges) of the unfolded mesh at print size, and where they are.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FeatureReport {
    /// The minimum feature size asked for, mm.
    pub min_feature_mm: Real,
    /// The smallest face altitude, mm.
    pub min_altitude_mm: Real,
    /// The shortest edge, mm.
    pub min_edge_mm: Real,
    /// Faces with an altitude below the minimum (a face's altitudes are never longer than its edges).
    pub faces_below: usize,
    /// Edges shorter than the minimum.
    pub edges_below: usize,
    /// The thinnest face: an index of the unfolded triangles (the net's `source_face`).
    pub thinnest_face: usize,
    /// The thinnest face's centre, mm, in the model's frame.
    pub thinnest_at_mm: [Real; 3],
    /// True when no simplification was asked for (no face budget or error bound, and the mesh is no finer
    /// than its print size allows): the mesh was unfolded as given, so its faces below the minimum are the
    /// input's.
    pub kept_input: bool,
}

impl FeatureReport {
    /// The features of `triangles` over `positions` (mm) against `min_feature_mm`.
    pub fn measure(
        positions: &[[Real; 3]],
        triangles: &[[u32; 3]],
        min_feature_mm: Real,
        kept_input: bool,
    ) -> FeatureReport {
        // A rounding error's worth under the minimum is at the minimum.
        let min = min_feature_mm * (1.0 - 1e-9);
        let (min_altitude_mm, min_edge_mm, faces_below) = feature_sizes(positions, triangles, min);
        let mut edges: Vec<(u32, u32)> = triangles
            .iter()
            .flat_map(|t| (0..3).map(move |k| (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]))))
            .filter(|&(a, b)| dist(positions[a as usize], positions[b as usize]) < min)
            .collect();
        edges.sort_unstable();
        edges.dedup();
        let altitude = |t: &[u32; 3]| crate::simplify::slivers::altitude(t.map(|i| positions[i as usize]));
        let thinnest_face = (0..triangles.len())
            .min_by(|&a, &b| altitude(&triangles[a]).total_cmp(&altitude(&triangles[b])).then(a.cmp(&b)))
            .unwrap_or(0);
        let thinnest_at_mm = triangles.get(thinnest_face).map_or([0.0; 3], |t| {
            let c = t.map(|i| positions[i as usize]);
            [0, 1, 2].map(|k| (c[0][k] + c[1][k] + c[2][k]) / 3.0)
        });
        FeatureReport {
            min_feature_mm,
            min_altitude_mm,
            min_edge_mm,
            faces_below,
            edges_below: edges.len(),
            thinnest_face,
            thinnest_at_mm,
            kept_input,
        }
    }
}

/// A papercraft model: the mesh that was unfolded (in mm) and its net.
#[derive(Clone, Debug)]
pub struct Papercraft {
    /// Vertex positions in mm.
    pub positions: Vec<[Real; 3]>,
    /// Triangles (the net's `source_face` indexes them).
    pub triangles: Vec<[u32; 3]>,
    /// The net.
    pub net: Net,
    /// The figures.
    pub report: PapercraftReport,
}

impl Papercraft {
    /// The assembled model drawn into `frame` (`x, y, width, height`, page mm) for the overview page.
    pub fn assembly_view(&self, frame: [Real; 4]) -> assembly_view::AssemblyView {
        assembly_view::assembly_view(&self.positions, &self.triangles, &self.net, frame)
    }
}

/// What [`make_papercraft_with`] is doing, for a progress display.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Step {
    /// Dropping degenerate faces and orienting the rest.
    Repair,
    /// Simplifying (attempt 1, 2, … while an error bound is not met).
    Simplify(usize),
    /// Measuring the simplification's Hausdorff distance to the input.
    Measure,
    /// Unfolding and laying out the nets.
    Unfold,
}

impl Step {
    /// The steps in order, for a progress bar's length.
    pub const COUNT: u64 = 4;

    /// This step's place among [`Step::COUNT`].
    pub fn index(self) -> u64 {
        match self {
            Step::Repair => 0,
            Step::Simplify(_) => 1,
            Step::Measure => 2,
            Step::Unfold => 3,
        }
    }
}

/// The smallest feature (face altitude, edge) that can be cut and folded, mm: the default of
/// [`PapercraftOptions::min_feature_mm`], the automatic budget's unit.
pub const MIN_FEATURE_MM: Real = 3.0;
/// The automatic budget never goes above this many faces (a net a person builds in an afternoon, and one
/// that unfolds in seconds), nor below [`AUTO_FACES_MIN`].
pub const AUTO_FACES_MAX: usize = 2000;
/// The automatic budget's floor.
pub const AUTO_FACES_MIN: usize = 100;
/// The automatic face budget's edge length in label heights: three numbers of three digits (each about
/// 2 label heights wide with its clearances) side by side around an equilateral face.
pub const LABEL_EDGES: Real = 5.0;
/// Simplifications tried to meet an error bound before the input is kept as it is.
const BOUND_ATTEMPTS: usize = 6;

/// The face budget a surface of `area_mm2` allows at print size: as many equilateral faces as cover it, each
/// with an altitude of at least the minimum feature `min_feature_mm` ([`MIN_FEATURE_MM`] by default) and
/// edges of at least [`LABEL_EDGES`] × `label_mm`, so that a face holds the numbers of its three edges at
/// the label size; within [`AUTO_FACES_MIN`]..=[`AUTO_FACES_MAX`]. Below the floor the sliver pass still
/// removes the faces under the minimum, so a small model ends with fewer, larger faces.
pub fn buildable_faces(area_mm2: Real, min_feature_mm: Real, label_mm: Real) -> usize {
    let edge = (2.0 / 3f64.sqrt() * min_feature_mm).max(LABEL_EDGES * label_mm);
    let face = 3f64.sqrt() / 4.0 * edge * edge;
    let faces = (area_mm2 / face).floor();
    if faces.is_finite() { (faces as usize).clamp(AUTO_FACES_MIN, AUTO_FACES_MAX) } else { AUTO_FACES_MAX }
}

fn area2(p: &[[Real; 3]], t: &[u32; 3]) -> Real {
    let [a, b, c] = t.map(|i| p[i as usize]);
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
    (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
}

/// Simplifies, scales and unfolds a mesh.
pub fn make_papercraft(
    positions: &[[Real; 3]],
    triangles: &[[u32; 3]],
    texture: &TextureMapping,
    options: &PapercraftOptions,
) -> Result<Papercraft> {
    make_papercraft_with(positions, triangles, texture, options, &mut |_| {})
}

/// [`make_papercraft`], telling `progress` each [`Step`] as it starts.
pub fn make_papercraft_with(
    positions: &[[Real; 3]],
    triangles: &[[u32; 3]],
    texture: &TextureMapping,
    options: &PapercraftOptions,
    progress: &mut dyn FnMut(Step),
) -> Result<Papercraft> {
    progress(Step::Repair);
    let bad = |what: String| Error::new(ErrorKind::InvalidMesh, what);
    if triangles.is_empty() {
        return Err(bad("the mesh has no triangles".into()));
    }
    // Repair: degenerate faces (zero area, repeated vertex) cannot be unfolded; they are dropped.
    let (lo, hi) = bounds(positions);
    let diagonal = dist(lo, hi);
    let tiny = (1e-12 * diagonal * diagonal).max(Real::MIN_POSITIVE);
    let keep: Vec<usize> = (0..triangles.len())
        .filter(|&t| {
            let tri = triangles[t];
            tri.iter().all(|&i| (i as usize) < positions.len())
                && tri[0] != tri[1]
                && tri[1] != tri[2]
                && tri[0] != tri[2]
                && area2(positions, &tri) > tiny
        })
        .collect();
    let removed = triangles.len() - keep.len();
    if keep.is_empty() {
        return Err(bad("every face of the mesh is degenerate (zero area)".into()));
    }
    let tris: Vec<[u32; 3]> = keep.iter().map(|&t| triangles[t]).collect();
    let corner_uv: Option<Vec<[f32; 2]>> = match texture {
        TextureMapping::Corners(uv) if uv.len() == 3 * triangles.len() => {
            Some(keep.iter().flat_map(|&t| [uv[3 * t], uv[3 * t + 1], uv[3 * t + 2]]).collect())
        }
        TextureMapping::Corners(uv) => {
            return Err(bad(format!(
                "{} texture coordinates for {} faces (3 per face)",
                uv.len(),
                triangles.len()
            )));
        }
        _ => None,
    };
    // Repair: faces that disagree with their neighbours, or closed parts inside out, are turned outwards.
    let mut tris = tris;
    let flipped = orient::orient_consistently(positions, &mut tris);
    let reoriented_faces = flipped.iter().filter(|&&f| f).count();
    let corner_uv = corner_uv.map(|mut uv| {
        for f in (0..flipped.len()).filter(|&f| flipped[f]) {
            uv.swap(3 * f + 1, 3 * f + 2);
        }
        uv
    });
    // The error bound is in mm of the final model: in the input's units it is divided by the scale.
    let input_longest = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, Real::max);
    let input_scale = options.size_mm.map_or(1.0, |mm| mm / input_longest.max(Real::MIN_POSITIVE));
    let auto_faces = (options.auto_faces && options.faces.is_none() && options.max_error_mm.is_none())
        .then(|| {
            let area: Real = tris.iter().map(|t| 0.5 * area2(positions, t)).sum();
            buildable_faces(area * input_scale * input_scale, options.min_feature_mm, options.net.label_mm)
        })
        .filter(|&f| f < tris.len());
    if !(options.min_feature_mm.is_finite() && options.min_feature_mm >= 0.0) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!("the minimum feature {} mm must be 0 or more", options.min_feature_mm),
        ));
    }
    // A budget at or above the face count still runs the sliver pass; the mesh is kept if it changes nothing.
    let budget = options.faces.or(auto_faces);
    if let Some(faces) = budget.filter(|&f| f < 4 && f < tris.len()) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!("a budget of {faces} faces is too small (at least 4)"),
        ));
    }
    let max_error_mm = match options.max_error_mm {
        Some(e) if e.is_finite() && e > 0.0 => Some(e),
        Some(e) => {
            return Err(Error::new(
                ErrorKind::InvalidOptions,
                format!("the maximum error {e} mm must be positive"),
            ));
        }
        None => None,
    };
    let asked = budget.is_some() || max_error_mm.is_some();
    let (pos, tris, simplify_report, slivers, hd, attempts) = if asked {
        let (p, t, r, s, h, attempts) =
            simplify_within(positions, tris.clone(), budget, max_error_mm, options, progress).map_err(bad)?;
        let unchanged = max_error_mm.is_none()
            && r.collapses == 0
            && s.as_ref().is_none_or(|s| s.collapses + s.flips == 0);
        if unchanged {
            (positions.to_vec(), tris, None, s, None, 0)
        } else {
            (p, t, Some(r), s, Some(h), attempts)
        }
    } else {
        (positions.to_vec(), tris, None, None, None, 0)
    };
    let texture_dropped = corner_uv.is_some() && simplify_report.is_some();
    let uv: Option<Vec<[f32; 2]>> = match texture {
        TextureMapping::Corners(_) if simplify_report.is_none() => corner_uv,
        TextureMapping::Planar([x0, y0, w, h]) => Some(
            tris.iter()
                .flat_map(|t| {
                    t.map(|i| {
                        let p = pos[i as usize];
                        [((p[0] - x0) / w) as f32, ((y0 - p[1]) / h) as f32]
                    })
                })
                .collect(),
        ),
        _ => None,
    };
    // Scale to mm.
    let (lo, hi) = bounds(&pos);
    let longest = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, Real::max);
    let scale = match options.size_mm {
        Some(mm) if mm.is_finite() && mm > 0.0 => mm / longest,
        Some(mm) => {
            return Err(Error::new(ErrorKind::InvalidOptions, format!("the size {mm} mm must be positive")));
        }
        None => 1.0,
    };
    let pos_mm: Vec<[Real; 3]> = pos.iter().map(|p| p.map(|v| v * scale)).collect();
    progress(Step::Unfold);
    let (net, net_report) = unfold(&pos_mm, &tris, uv.as_deref(), &options.net).map_err(|e| match e {
        UnfoldError::FaceTooLarge { face, max_scale } => Error::new(
            ErrorKind::InvalidOptions,
            format!(
                "face {face} does not fit the printable area at {:.1} mm: the largest model that fits these pages is {:.1} mm (use a smaller --size-mm or a larger paper)",
                longest * scale,
                longest * scale * max_scale
            ),
        ),
        UnfoldError::BadOptions(s) => Error::new(ErrorKind::InvalidOptions, s),
        other => bad(format!("cannot unfold the mesh: {other}")),
    })?;
    let report = PapercraftReport {
        input_faces: triangles.len(),
        removed_degenerate_faces: removed,
        reoriented_faces,
        auto_faces,
        error_bound_attempts: attempts,
        hausdorff_relative: hd.as_ref().map(|h| h.symmetric / diagonal.max(Real::MIN_POSITIVE)),
        hausdorff: hd.map(|h| HausdorffReport {
            a_to_b: h.a_to_b * scale,
            b_to_a: h.b_to_a * scale,
            symmetric: h.symmetric * scale,
            samples: h.samples,
        }),
        simplify: simplify_report,
        slivers: slivers.map(|s| SliverReport {
            max_error: s.max_error * scale,
            min_altitude: s.min_altitude * scale,
            min_edge: s.min_edge * scale,
            ..s
        }),
        features: FeatureReport::measure(&pos_mm, &tris, options.min_feature_mm, !asked),
        scale,
        size_mm: [(hi[0] - lo[0]) * scale, (hi[1] - lo[1]) * scale, (hi[2] - lo[2]) * scale],
        texture_dropped,
        net: net_report,
    };
    Ok(Papercraft { positions: pos_mm, triangles: tris, net, report })
}

/// The scale from a mesh's units to mm at the options' size (1 without one).
fn scale_of(p: &[[Real; 3]], options: &PapercraftOptions) -> Real {
    let (lo, hi) = bounds(p);
    let longest = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, Real::max);
    options.size_mm.map_or(1.0, |mm| mm / longest.max(Real::MIN_POSITIVE))
}

/// A face this many label heights tall holds its edges' numbers at the label size (two rows of number boxes
/// with their clearances from the edges).
pub const LABEL_ALTITUDES: Real = 2.25;

/// The smallest altitude and edge the sliver pass makes when it simplifies: the minimum feature, or the
/// room the edge numbers need ([`LABEL_ALTITUDES`] label heights) where that is more.
pub fn working_feature_mm(options: &PapercraftOptions) -> Real {
    options.min_feature_mm.max(LABEL_ALTITUDES * options.net.label_mm)
}

/// A simplified mesh, its reports and the number of simplifications run.
type Simplified =
    (Vec<[Real; 3]>, Vec<[u32; 3]>, SimplifyReport, Option<SliverReport>, HausdorffReport, usize);

/// The sliver pass ([`remove_slivers`]) at print size: edges shorter and faces thinner than the options'
/// minimum feature (mm, so `min_feature_mm / scale` in the mesh's units) removed, each collapse and flip
/// within `max_error` (the mesh's units). The pass moves the bounding box a little, and with it the scale,
/// so it runs again (up to 3 times) while that leaves faces under the minimum at the new scale. `None`
/// without a minimum.
fn slivers_at_size(
    p: Vec<[Real; 3]>,
    t: Vec<[u32; 3]>,
    options: &PapercraftOptions,
    max_error: Option<Real>,
) -> (Vec<[Real; 3]>, Vec<[u32; 3]>, Option<SliverReport>) {
    if options.min_feature_mm <= 0.0 {
        return (p, t, None);
    }
    let min_mm = working_feature_mm(options);
    let (mut p, mut t) = (p, t);
    let mut total: Option<SliverReport> = None;
    for _ in 0..3 {
        // Aim a hair above the minimum, so that rounding in the scale does not count a face as under it.
        let min = min_mm / scale_of(&p, options) * (1.0 + 1e-9);
        let o = SliverOptions { min_feature: min, max_error, preserve_boundary: true };
        let (np, nt, r) = remove_slivers(&p, &t, &o);
        (p, t) = (np, nt);
        let changed = r.collapses + r.flips > 0;
        let left = r.faces_below;
        total = Some(match total {
            None => r,
            Some(a) => SliverReport {
                input_faces: a.input_faces,
                collapses: a.collapses + r.collapses,
                flips: a.flips + r.flips,
                rounds: a.rounds + r.rounds,
                max_error: a.max_error.max(r.max_error),
                ..r
            },
        });
        let below_now = feature_sizes(&p, &t, min_mm / scale_of(&p, options)).2;
        if !changed || below_now <= left {
            break;
        }
    }
    (p, t, total)
}

/// Simplifies to the face budget, or as far as the error bound (mm at print size) allows: the quadric
/// error only estimates the distance, so the sampled symmetric Hausdorff distance (the one reported) is
/// measured after each run (after the sliver pass, whose collapses and flips keep within the same quadric
/// bound), and a run above the bound is redone with a proportionally tighter quadric bound. After [`BOUND_ATTEMPTS`] runs the input is kept (distance 0). Returns the mesh, the reports (the
/// distance in the input's units) and the number of runs.
fn simplify_within(
    positions: &[[Real; 3]],
    tris: Vec<[u32; 3]>,
    faces: Option<usize>,
    bound_mm: Option<Real>,
    options: &PapercraftOptions,
    progress: &mut dyn FnMut(Step),
) -> std::result::Result<Simplified, String> {
    let input_scale = scale_of(positions, options);
    let mut quadric_bound = bound_mm.map(|e| e / input_scale);
    for attempt in 1..=BOUND_ATTEMPTS {
        progress(Step::Simplify(attempt));
        let o =
            SimplifyOptions { target_faces: faces, max_error: quadric_bound, ..SimplifyOptions::default() };
        let (p, t, r) =
            simplify(positions, &tris, &o).map_err(|e| format!("cannot simplify the mesh: {e}"))?;
        let (p, t, s) = slivers_at_size(p, t, options, quadric_bound);
        progress(Step::Measure);
        let h = hausdorff((positions, &tris), (&p, &t), options.hausdorff_samples);
        let measured_mm = h.symmetric * scale_of(&p, options);
        match (bound_mm, quadric_bound) {
            (Some(limit), Some(q)) if measured_mm > limit => {
                // Distances shrink about in proportion to the quadric bound; aim 10 % under the limit.
                quadric_bound = Some(q * (0.9 * limit / measured_mm).min(0.7));
            }
            _ => return Ok((p, t, r, s, h, if bound_mm.is_some() { attempt } else { 0 })),
        }
    }
    let n = tris.len();
    let report = SimplifyReport {
        input_faces: n,
        output_faces: n,
        output_vertices: positions.len(),
        ..Default::default()
    };
    let h = HausdorffReport { a_to_b: 0.0, b_to_a: 0.0, symmetric: 0.0, samples: 0 };
    Ok((positions.to_vec(), tris, report, None, h, BOUND_ATTEMPTS))
}

/// A relief's surface as a clean mesh for papercraft: each part of the mask (holes filled) outlined by a
/// simplified polygon on the background plane (height 0), its inside meshed adaptively to `max_error` (the
/// relief's units). A raster outline would be a staircase of locked corners; this one is a smooth cut line.
pub fn relief_surface(field: &crate::heightfield::HeightField, max_error: Real) -> Result<TriangleMesh> {
    use crate::solid::{inside_cells, simplify as simplify_polygon, triangulate_polygon};
    let g = &field.grid;
    let (w, h) = (g.width, g.height);
    let parts = crate::heightfield::find_regions(field, &field.mask);
    let tolerance = (0.004 * w.max(h) as Real).max(1.0);
    let (mut positions, mut triangles) = (Vec::new(), Vec::new());
    for part in parts.iter().filter(|r| r.count >= 16) {
        let polygon = simplify_polygon(&part.outline, tolerance);
        let inside = inside_cells(&polygon, w, h);
        let eligible: Vec<bool> = inside.iter().zip(&part.cells).map(|(&a, &b)| a && b).collect();
        let z: Vec<Real> = (0..w * h).map(|k| if part.cells[k] { field.height[k] } else { 0.0 }).collect();
        let (tin, _) = triangulate_polygon(w, h, &z, &polygon, &eligible, max_error, 2_000_000)?;
        let base = positions.len() as u32;
        let s = g.cell_size;
        positions.extend(
            tin.vertices.iter().map(|v| [g.origin_x + (v[0] + 0.5) * s, g.origin_y - (v[1] + 0.5) * s, v[2]]),
        );
        for t in &tin.triangles {
            let [a, b, c] = t.map(|i| positions[(base + i) as usize]);
            let up = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            let t = if up >= 0.0 { *t } else { [t[0], t[2], t[1]] };
            triangles.push(t.map(|i| base + i));
        }
    }
    if triangles.is_empty() {
        return Err(Error::new(ErrorKind::InvalidMesh, "the relief is empty (no part of 16 cells or more)"));
    }
    Ok((positions, triangles))
}

fn bounds(p: &[[Real; 3]]) -> ([Real; 3], [Real; 3]) {
    p.iter().fold(([Real::INFINITY; 3], [Real::NEG_INFINITY; 3]), |(lo, hi), v| {
        (
            [lo[0].min(v[0]), lo[1].min(v[1]), lo[2].min(v[2])],
            [hi[0].max(v[0]), hi[1].max(v[1]), hi[2].max(v[2])],
        )
    })
}

fn dist(a: [Real; 3], b: [Real; 3]) -> Real {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// A cube of side `s` (mm) with outward counter-clockwise faces, for the papercraft's unit tests.
#[cfg(test)]
pub(crate) fn test_cube(s: Real) -> (Vec<[Real; 3]>, Vec<[u32; 3]>) {
    let p = [
        [0., 0., 0.],
        [1., 0., 0.],
        [1., 1., 0.],
        [0., 1., 0.],
        [0., 0., 1.],
        [1., 0., 1.],
        [1., 1., 1.],
        [0., 1., 1.],
    ];
    let t = vec![
        [0, 2, 1],
        [0, 3, 2],
        [4, 5, 6],
        [4, 6, 7],
        [0, 1, 5],
        [0, 5, 4],
        [1, 2, 6],
        [1, 6, 5],
        [2, 3, 7],
        [2, 7, 6],
        [3, 0, 4],
        [3, 4, 7],
    ];
    (p.iter().map(|v| v.map(|c| c * s)).collect(), t)
}

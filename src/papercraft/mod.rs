//! Papercraft (DESIGN §4.7): a mesh (a relief, or any closed or open triangle mesh) simplified to a face
//! budget, unfolded into non-overlapping pieces with glue tabs, matching labels and fold lines, and packed
//! onto pages of a paper profile at true scale.
//!
//! * [`net`](mod@net): the net's types (pieces, faces, cut edges, tabs, labels, folds), options, report and errors.
//! * `topology`: the mesh's edges, dual graph and dihedral angles.
//! * `unfold`: the cut tree (folding flat edges, cutting sharp and long ones), the exact flattening along
//!   hinges, piece growth without overlaps, tabs and labels.
//! * `layout`: each piece turned to its smallest bounding rectangle and packed onto pages (MaxRects).
//! * [`cut_path`]: the cut line of a piece (its outline with its tabs) and the tab bases to score.
//! * `orient`: faces re-oriented to agree with their neighbours, closed parts turned outwards.
//! * `geom`: 2-D geometry (triangle overlap tests, hulls, rectangles).
//!
//! Page coordinates are millimetres, y down (as in SVG); the printed side is the outside of the model.

pub mod cut_path;
pub(crate) mod geom;
mod layout;
pub mod net;
mod orient;
mod topology;
mod unfold;

pub use net::*;

use crate::error::{Error, ErrorKind, Result};
use crate::math::Real;
use crate::simplify::{HausdorffReport, SimplifyOptions, SimplifyReport, hausdorff, simplify};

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
    /// The simplification, when one ran.
    pub simplify: Option<SimplifyReport>,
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
    let budget = options.faces.filter(|&f| f < tris.len());
    if let Some(faces) = budget.filter(|&f| f < 4) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!("a budget of {faces} faces is too small (at least 4)"),
        ));
    }
    // The error bound is in mm of the final model: in the input's units it is divided by the scale.
    let input_longest = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, Real::max);
    let input_scale = options.size_mm.map_or(1.0, |mm| mm / input_longest.max(Real::MIN_POSITIVE));
    let max_error = match options.max_error_mm {
        Some(e) if e.is_finite() && e > 0.0 => Some(e / input_scale),
        Some(e) => {
            return Err(Error::new(
                ErrorKind::InvalidOptions,
                format!("the maximum error {e} mm must be positive"),
            ));
        }
        None => None,
    };
    let (pos, tris, simplify_report, hd) = match (budget, max_error) {
        (None, None) => (positions.to_vec(), tris, None, None),
        (faces, max_error) => {
            let o = SimplifyOptions { target_faces: faces, max_error, ..SimplifyOptions::default() };
            let (p, t, r) =
                simplify(positions, &tris, &o).map_err(|e| bad(format!("cannot simplify the mesh: {e}")))?;
            let h = hausdorff((positions, &tris), (&p, &t), options.hausdorff_samples);
            (p, t, Some(r), Some(h))
        }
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
        hausdorff_relative: hd.as_ref().map(|h| h.symmetric / diagonal.max(Real::MIN_POSITIVE)),
        hausdorff: hd.map(|h| HausdorffReport {
            a_to_b: h.a_to_b * scale,
            b_to_a: h.b_to_a * scale,
            symmetric: h.symmetric * scale,
            samples: h.samples,
        }),
        simplify: simplify_report,
        scale,
        size_mm: [(hi[0] - lo[0]) * scale, (hi[1] - lo[1]) * scale, (hi[2] - lo[2]) * scale],
        texture_dropped,
        net: net_report,
    };
    Ok(Papercraft { positions: pos_mm, triangles: tris, net, report })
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

//! The face prior applied to a surface on the relief grid (DESIGN §4.4, steps 2 and 3): align the face
//! space to the surface, fit its coefficients (eq. 6), render the fitted face `F(Ŝ)` on the grid, and pull
//! the surface towards it (eq. 7).

use super::align::{LandmarkMap, align_landmarks, umeyama};
use super::deform::{DeformOptions, DeformReport, FaceBlocks, deform_at, deform_on_blocks};
use super::holes::{MAX_HOLE_SHARE, fill_small_holes};
use super::place::{SearchOptions, search_placement};
use super::project::{FitOptions, fit_face_space, fit_face_space_points};
use super::space::FaceSpace;
use crate::error::{Error, ErrorKind, Result, Warning};
use crate::gradient::{FLAT_DOWN, FLAT_RIGHT};
use crate::heightfield::{Grid, depth_onto};
use crate::math::{Real, Vec3};
use crate::solver::PoissonSolver;
use rayon::prelude::*;

/// How the face space is placed on the surface before the fit.
#[derive(Clone, Debug, PartialEq)]
pub enum Alignment {
    /// The source mesh is an instance of the face space: the position of each face-space vertex in the
    /// relief's frame (grid x and y, height above the plane as z), in the face space's vertex order.
    Correspondence(Vec<[Real; 3]>),
    /// Landmarks: iBUG numbers with their points in the relief's frame, and the map from iBUG numbers to
    /// the face space's vertices (`ibug_to_sfm.txt` for the Surrey model).
    Landmarks {
        /// The face space's landmark vertices.
        map: LandmarkMap,
        /// `(iBUG number, point)` on the source.
        points: Vec<(u32, [Real; 3])>,
    },
    /// Any face mesh, without landmarks: the mean face's render searched over scales, rolls and
    /// translations against the surface, then refined by the height fit with the scale bounded
    /// ([`super::place`]).
    Icp,
}

/// The face prior's options.
#[derive(Clone, Debug)]
pub struct FacePrior {
    /// The face space.
    pub space: FaceSpace,
    /// The pull α of eq. 7 (0: no prior).
    pub alpha: Real,
    /// How to place the face space.
    pub alignment: Alignment,
    /// Shape coefficients fitted (the first ones). Default value: all.
    pub coefficients: Option<usize>,
}

impl FacePrior {
    /// A prior with a face space, α and an alignment.
    pub fn new(space: FaceSpace, alpha: Real, alignment: Alignment) -> FacePrior {
        FacePrior { space, alpha, alignment, coefficients: None }
    }
}

/// What the prior measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PriorReport {
    /// `correspondence`, `landmarks` or `search`.
    pub alignment: &'static str,
    /// RMS distance after the alignment alone (the surface's units).
    pub alignment_rms: Real,
    /// The similarity's scale (face space → relief).
    pub scale: Real,
    /// RMS height residual of the fit before and after it.
    pub fit_rms: [Real; 2],
    /// Fit iterations.
    pub fit_iterations: usize,
    /// Face-space vertices used by the fit.
    pub fit_vertices: usize,
    /// The first (up to ten) shape coefficients of the face, in standard deviations: on the correspondence
    /// path the source's identity (fitted to its 3-D vertices), otherwise those fitted to Ŝ's heights.
    pub coefficients: Vec<Real>,
    /// The first (up to ten) shape coefficients of the face the pull goes towards, fitted to Ŝ's heights
    /// with a quadratic bend beside them: they also take the part of Ŝ's bend by its flattened outline
    /// that the quadratic bend leaves, so on the correspondence path they differ from `coefficients`
    /// (the mean face: −3.06σ on the first component); elsewhere they are `coefficients`.
    pub pulled_coefficients: Vec<Real>,
    /// The deformation towards the face: distances before and after, the change of the Laplacian detail.
    pub deform: DeformReport,
    /// The fraction of the surface's cells the fitted face covers (its footprint).
    pub footprint_of_surface: Real,
    /// The fraction of the fitted face's render on the grid that lies on the surface.
    pub footprint_of_face: Real,
    /// Cells inside the face that its render missed (small holes, at most 0.5 % of the footprint each),
    /// pulled with the face around them.
    pub holes_filled: usize,
    /// The fit's RMS height residual as a fraction of the fitted face's size (its diagonal).
    pub relative_fit_rms: Real,
    /// What looked wrong with the placement or the fit (also printed by the command line).
    pub warnings: Vec<Warning>,
}

/// The fitted face must lie on the surface by at least this fraction of its render, or the placement failed.
const MIN_FOOTPRINT_OF_FACE: Real = 0.5;
/// A fitted shape coefficient beyond this many standard deviations is reported: no real face lies there (the
/// fits of issue 20's faces stay within 3.4, where the shape takes some of Ŝ's bend; a misplaced face on eos'
/// reference mesh with a jaw pose reached 9.4 at scale 1.77, the right scale being 0.97).
const MAX_PLAUSIBLE_COEFFICIENT: Real = 5.0;
/// A fit whose RMS height residual is above this fraction of the face's size is reported as poor.
const MAX_RELATIVE_FIT_RMS: Real = 0.03;

/// A surface on a grid: heights on the masked cells.
struct Surface<'a> {
    grid: &'a Grid,
    mask: &'a [bool],
    height: &'a [Real],
}

/// Bilinear sample of a surface's heights at world `(x, y)`, `None` off the mask.
fn sample(field: &Surface, x: Real, y: Real) -> Option<Real> {
    let g = field.grid;
    let (r, c) = g.to_cell(x, y);
    if !(r >= 0.0 && c >= 0.0 && r <= (g.height - 1) as Real && c <= (g.width - 1) as Real) {
        return None;
    }
    let (r0, c0) = (r.floor() as usize, c.floor() as usize);
    let (r1, c1) = ((r0 + 1).min(g.height - 1), (c0 + 1).min(g.width - 1));
    let (fr, fc) = (r - r0 as Real, c - c0 as Real);
    let mut total = 0.0;
    for (rr, cc, w) in [
        (r0, c0, (1.0 - fr) * (1.0 - fc)),
        (r0, c1, (1.0 - fr) * fc),
        (r1, c0, fr * (1.0 - fc)),
        (r1, c1, fr * fc),
    ] {
        let k = g.index(rr, cc);
        if !field.mask[k] {
            if w > 1e-12 {
                return None;
            }
            continue;
        }
        total += w * field.height[k];
    }
    Some(total)
}

/// The pull's blocks (`deform_on_blocks`): `√(footprint's cells) / FACE_SOLVE_SIDE` cells wide (a real
/// number, at least 1), so the face's footprint covers 103² blocks on any grid fine enough (a face 128 blocks
/// tall, for the Surrey faces; the displacement is smooth, DESIGN §4.4). The footprint's area, unlike its
/// bounding box, does not move with a stray cell at its outline. With whole cells per block, sized from the
/// bounding box, the Surrey smile's face spanned 115 to 131 blocks from 256² to 2048², and the relative
/// Laplacian change moved with that rounding.
const FACE_SOLVE_SIDE: Real = 103.0;

/// Width of the pull's fade towards a seam, as a fraction of the face's size (the longer side of its
/// footprint): 2 blocks of 128 (the least the fade takes). The fade is C¹ on the blocks and the spline C².
/// The fitted face differs from Ŝ most near its outline, where the fade holds the pull back: with ν from
/// the footprint (`deform_on_blocks`), over 4 of 128 the distance to the face fell by 35 % on eos'
/// reference mesh and the Mona Lisa (at ν = 24 ν_F), over 2 by 40 % and 42 % (at 22 ν_F); the crease along
/// λ = 0 stays 0.84–0.94 times the one without the prior on the smile examples.
const SEAM_FADE: Real = 2.0 / 128.0;

/// Pulls the surface `height` (Ŝ, heights on the masked cells of the relief grid) towards the closest face
/// of the face space. Returns the new heights (equal to Ŝ outside the face's footprint) and the figures.
/// `flattened` gives the edges the relief flattens ([`crate::gradient::flattened_edges`]): where the fitted
/// face ends across one of them (a portrait's face rising from the painting) the pull need not fade out,
/// as eq. 11 sees no step there; `None` fades it out wherever the face ends inside the surface.
pub fn apply_face_prior(
    grid: &Grid,
    mask: &[bool],
    height: &[Real],
    prior: &FacePrior,
    flattened: Option<&[u8]>,
    solver: &mut PoissonSolver,
) -> Result<(Vec<Real>, PriorReport)> {
    if mask.len() != grid.cell_count() || height.len() != grid.cell_count() {
        return Err(Error::new(ErrorKind::Internal, "the surface's arrays do not match the grid"));
    }
    let field = Surface { grid, mask, height };
    let fs = &prior.space;
    let face_err =
        |what: &str, e: super::FaceSpaceError| Error::new(ErrorKind::InvalidMesh, format!("{what}: {e}"));
    let g = *grid;
    // The surface as points, for ICP and for its size.
    let stride = ((mask.iter().filter(|&&m| m).count() as Real / 40_000.0).sqrt().ceil() as usize).max(1);
    let mut points = Vec::new();
    for i in (0..g.height).step_by(stride) {
        for j in (0..g.width).step_by(stride) {
            let k = g.index(i, j);
            if field.mask[k] {
                let (x, y) = g.center(i, j);
                points.push([x, y, field.height[k]]);
            }
        }
    }
    if points.len() < 3 {
        return Err(Error::new(ErrorKind::InvalidMesh, "the relief is too small for a face prior"));
    }
    // Tolerances in the surface's units, from its size (the face space's defaults are for millimetres).
    let (lo, hi) = points.iter().fold(([Real::INFINITY; 3], [Real::NEG_INFINITY; 3]), |(lo, hi), p| {
        (
            [lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])],
            [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])],
        )
    });
    let diagonal = dist2(&lo, &hi).sqrt();
    // The prior weight η in the surface's units² on standard-normal coefficients (η Σ αⱼ², σ units).
    let eta = (0.005 * diagonal).powi(2);
    let mean = fs.mean_vertices();
    let mut scale_range = None;
    // On the instance path the shape is the source's own (fitted to its 3-D vertices), not Ŝ's.
    let mut identity: Option<Vec<Real>> = None;
    let (alignment, initial, mut alignment_rms) = match &prior.alignment {
        Alignment::Correspondence(target) => {
            if target.len() != mean.len() {
                return Err(Error::new(
                    ErrorKind::InvalidOptions,
                    format!(
                        "{} corresponding points for a face space of {} vertices",
                        target.len(),
                        mean.len()
                    ),
                ));
            }
            let t = umeyama(&mean, target, None, true).map_err(|e| face_err("aligning the face space", e))?;
            let rms = (mean.iter().zip(target).map(|(m, p)| dist2(&t.apply(*m), p)).sum::<Real>()
                / mean.len() as Real)
                .sqrt();
            // Ŝ is the source bent by its flattened outline: a shape fitted to its heights takes the bend as
            // identity (the mean face gives −3.06σ on the first component). The source's own vertices give
            // its identity, for the report; the pull goes towards the face fitted to Ŝ's heights.
            let pairs: Vec<(usize, [Real; 3])> = target.iter().copied().enumerate().collect();
            let options = FitOptions { eta, num_coefficients: prior.coefficients, ..FitOptions::default() };
            let shape = fit_face_space_points(fs, &pairs, &options)
                .map_err(|e| face_err("fitting the face space to the source's vertices", e))?;
            identity = Some(shape.coefficients);
            ("correspondence", t, rms)
        }
        Alignment::Landmarks { map, points } => {
            let t = align_landmarks(&mean, map, points, true)
                .map_err(|e| face_err("aligning the face space by landmarks", e))?;
            let pairs: Vec<([Real; 3], [Real; 3])> = points
                .iter()
                .filter_map(|(ib, p)| {
                    map.vertex(*ib).and_then(|v| mean.get(v as usize)).map(|m| (t.apply(*m), *p))
                })
                .collect();
            if pairs.len() < 4 {
                return Err(Error::new(
                    ErrorKind::InvalidOptions,
                    format!("only {} landmarks are on the face space's map: give at least 4", pairs.len()),
                ));
            }
            let rms = (pairs.iter().map(|(a, b)| dist2(a, b)).sum::<Real>() / pairs.len() as Real).sqrt();
            ("landmarks", t, rms)
        }
        Alignment::Icp => {
            let found =
                search_placement(fs, &|x, y| sample(&field, x, y), &points, &SearchOptions::default())
                    .map_err(|e| placement_err("the search", e))?;
            scale_range = Some(found.scale_range);
            ("search", found.transform, Real::NAN)
        }
    };
    // The heights fit, on every path: the pose, the shape and a quadratic bend. Ŝ's bend by its flattened
    // outline is not quadratic, and the shape takes what the bend leaves of it, so the face the pull goes
    // towards follows Ŝ. The identity is not the pull's face: on the Surrey smile example a pose-and-bend
    // fit with the identity held left a relative Laplacian change of 1.59 at α = 0.2 with a quadratic bend
    // and 0.90 with a quartic one, against 0.21 this way; with the identity as the fit's start and prior
    // centre the Mona Lisa's pull fell from 27 % to 22 % of the distance.
    let fit_options = FitOptions {
        eta,
        num_coefficients: prior.coefficients,
        trim_floor: 0.0025 * diagonal,
        gradient_step: (0.0025 * diagonal).max(g.cell_size),
        scale_range,
        trend: true,
        ..FitOptions::default()
    };
    // A searched pose is refined alone first (no coefficients), so that the shape does not absorb it.
    let initial = match scale_range {
        Some(_) => {
            let pose_only = FitOptions { num_coefficients: Some(0), ..fit_options.clone() };
            let posed = fit_face_space(fs, |x, y| sample(&field, x, y), &initial, &pose_only)
                .map_err(|e| placement_err("refining the pose", e))?;
            alignment_rms = posed.rms_after;
            posed.transform
        }
        None => initial,
    };
    let fit = fit_face_space(fs, |x, y| sample(&field, x, y), &initial, &fit_options).map_err(|e| {
        if scale_range.is_some() {
            placement_err("the fit", e)
        } else {
            face_err("fitting the face space", e)
        }
    })?;
    let face = fs.instance(&fit.coefficients, &[]).map_err(|e| face_err("the fitted face", e))?;
    let placed: Vec<Vec3> = face
        .iter()
        .map(|v| {
            let p = fit.transform.apply(*v);
            Vec3::new(p[0], p[1], p[2])
        })
        .collect();
    // The face's heights where it covers the surface, the surface's own elsewhere.
    let mut h_face = depth_onto(&g, &placed, &facing_viewer(&placed, &fs.triangles));
    let mut footprint: Vec<bool> =
        h_face.par_iter().zip(field.mask).map(|(z, &m)| m && z.is_finite()).collect();
    let checks = check_placement(&h_face, &footprint, mask, &placed, &fit, alignment)?;
    // The face as the surface sees it: with the bend of the surface the fit found beside it (Ŝ is the
    // source's shape bent by its flattened outline; the pull is towards the face's shape, not away from the bend).
    if let Some(trend) = &fit.trend {
        h_face.par_chunks_mut(g.width).enumerate().for_each(|(i, row)| {
            for (j, z) in row.iter_mut().enumerate() {
                if z.is_finite() {
                    let (x, y) = g.center(i, j);
                    *z += trend.at(x, y);
                }
            }
        });
    }
    h_face.par_iter_mut().zip(field.height).for_each(|(z, &h)| {
        if !z.is_finite() {
            *z = h;
        }
    });
    // Cells the render misses inside the face are pulled like the face around them, not seams.
    let max_hole = (MAX_HOLE_SHARE * footprint.iter().filter(|&&f| f).count() as Real) as usize;
    let holes_filled =
        fill_small_holes(g.width, g.height, field.mask, field.height, &mut footprint, &mut h_face, max_hole);
    let options = DeformOptions::with_alpha(prior.alpha);
    let seam = seam_cells(&g, field.mask, &footprint, flattened);
    let (heights, deform) = pull(&g, field.height, &h_face, &footprint, &seam, &options, solver)?;
    let report = PriorReport {
        alignment,
        alignment_rms,
        scale: fit.transform.scale,
        fit_rms: [fit.rms_before, fit.rms_after],
        fit_iterations: fit.iterations,
        fit_vertices: fit.vertices_used,
        coefficients: identity.as_ref().unwrap_or(&fit.coefficients).iter().take(10).copied().collect(),
        pulled_coefficients: fit.coefficients.iter().take(10).copied().collect(),
        deform,
        footprint_of_surface: checks.of_surface,
        footprint_of_face: checks.of_face,
        holes_filled,
        relative_fit_rms: checks.relative_rms,
        warnings: checks.warnings,
    };
    Ok((heights, report))
}

/// The cells where the pull must fade out: surface cells off the footprint next to a footprint cell across
/// an edge that eq. 11 keeps (`flattened` gives the kept edges as non-zero entries, the source's own
/// gradients scaled by |λ|). Across a flattened edge (a silhouette or an occlusion step the relief
/// removes, such as a portrait's face rising from the painting) eq. 11 sees no step in the pull.
fn seam_cells(g: &Grid, mask: &[bool], footprint: &[bool], flattened: Option<&[u8]>) -> Vec<bool> {
    let w = g.width;
    let kept_right = |flat: &[u8], c: usize| flat[c] & FLAT_RIGHT == 0;
    let kept_down = |flat: &[u8], c: usize| flat[c] & FLAT_DOWN == 0;
    (0..g.cell_count())
        .into_par_iter()
        .map(|c| {
            if !mask[c] || footprint[c] {
                return false;
            }
            let Some(flat) = flattened else { return true };
            let (i, j) = (c / w, c % w);
            (j > 0 && footprint[c - 1] && kept_right(flat, c - 1))
                || (j + 1 < w && footprint[c + 1] && kept_right(flat, c))
                || (i > 0 && footprint[c - w] && kept_down(flat, c - w))
                || (i + 1 < g.height && footprint[c + w] && kept_down(flat, c))
        })
        .collect()
}

/// Eq. 7 on the face's own grid: the window around the footprint, blocks relative to the face's size, the
/// fade towards the seams (where the fitted face ends inside the surface) measured in the face's size. The
/// heights outside the window are the surface's; the figures are measured once, after the fade.
fn pull(
    g: &Grid,
    surface: &[Real],
    face: &[Real],
    footprint: &[bool],
    seam: &[bool],
    options: &DeformOptions,
    solver: &mut PoissonSolver,
) -> Result<(Vec<Real>, DeformReport)> {
    let Some([r0, r1, c0, c1]) = footprint_box(g, footprint) else {
        return deform_at(g.width, g.height, surface, face, footprint, options, solver, None, true);
    };
    let size = (r1 - r0 + 1).max(c1 - c0 + 1);
    let area = footprint.iter().filter(|&&f| f).count() as Real;
    let scale = (area.sqrt() / FACE_SOLVE_SIDE).max(1.0);
    let blocks = FaceBlocks { scale, fade: (SEAM_FADE * size as Real / scale).max(2.0) };
    let margin = ((blocks.fade + 4.0) * scale).ceil() as usize;
    let (top, left) = (r0.saturating_sub(margin), c0.saturating_sub(margin));
    let (rows, cols) = ((r1 + margin).min(g.height - 1) + 1 - top, (c1 + margin).min(g.width - 1) + 1 - left);
    let window = [top, left, rows, cols];
    let (ws, wf) = (crop(surface, g.width, window), crop(face, g.width, window));
    let (wm, wseam) = (crop(footprint, g.width, window), crop(seam, g.width, window));
    let mut heights = surface.to_vec();
    if options.alpha == 0.0 {
        let report = deform_at(cols, rows, &ws, &wf, &wm, options, solver, None, true)?.1;
        return Ok((heights, report));
    }
    let (moved, report) = deform_on_blocks(cols, rows, &ws, &wf, &wm, &wseam, options, blocks, solver)?;
    for (i, row) in moved.chunks(cols).enumerate() {
        let k = (top + i) * g.width + left;
        heights[k..k + cols].copy_from_slice(row);
    }
    Ok((heights, report))
}

/// The `[first row, first column, rows, columns]` window of a row-major grid `width` cells wide.
fn crop<T: Copy>(a: &[T], width: usize, [top, left, rows, cols]: [usize; 4]) -> Vec<T> {
    (top..top + rows).flat_map(|i| a[i * width + left..i * width + left + cols].iter().copied()).collect()
}

/// The footprint's bounding box, `[first row, last row, first column, last column]`.
fn footprint_box(g: &Grid, footprint: &[bool]) -> Option<[usize; 4]> {
    let (mut r0, mut r1, mut c0, mut c1) = (usize::MAX, 0, usize::MAX, 0);
    for i in 0..g.height {
        let row = &footprint[i * g.width..(i + 1) * g.width];
        if let (Some(a), Some(b)) = (row.iter().position(|&m| m), row.iter().rposition(|&m| m)) {
            (r0, r1, c0, c1) = (r0.min(i), i, c0.min(a), c1.max(b));
        }
    }
    (r0 != usize::MAX).then_some([r0, r1, c0, c1])
}

/// What to do when the face space cannot be placed.
const PLACEMENT_HELP: &str = "give --face-landmarks with --landmark-map, turn the mesh to face +Z (--yaw, --pitch), or leave out --face-space";

/// A placement without landmarks that failed.
fn placement_err(step: &str, e: super::FaceSpaceError) -> Error {
    Error::new(
        ErrorKind::InvalidMesh,
        format!(
            "the face prior could not place the face space on the surface ({step}: {e}); {PLACEMENT_HELP}"
        ),
    )
}

/// How well the fitted face sits on the surface.
struct Checks {
    of_surface: Real,
    of_face: Real,
    relative_rms: Real,
    warnings: Vec<Warning>,
}

/// A placement that leaves most of the fitted face off the surface, or a scale that is not a positive
/// number, is an error (a prior that silently does nothing is worse); a poor fit is a warning.
fn check_placement(
    h_face: &[Real],
    footprint: &[bool],
    mask: &[bool],
    placed: &[Vec3],
    fit: &super::project::FitResult,
    alignment: &str,
) -> Result<Checks> {
    let face_cells = h_face.iter().filter(|z| z.is_finite()).count();
    let on = footprint.iter().filter(|&&f| f).count();
    let surface_cells = mask.iter().filter(|&&m| m).count().max(1);
    let of_face = on as Real / face_cells.max(1) as Real;
    let of_surface = on as Real / surface_cells as Real;
    let (lo, hi) = placed
        .iter()
        .fold((Vec3::repeat(Real::INFINITY), Vec3::repeat(Real::NEG_INFINITY)), |(lo, hi), p| {
            (lo.inf(p), hi.sup(p))
        });
    let size = (hi - lo).norm();
    let relative_rms = fit.rms_after / size;
    let scale = fit.transform.scale;
    if !(scale.is_finite() && scale > 0.0) || on == 0 || of_face < MIN_FOOTPRINT_OF_FACE {
        return Err(Error::new(
            ErrorKind::InvalidMesh,
            format!(
                "the face prior could not place the face space on the surface ({alignment}): the fitted face \
                 (scale {scale:.3}) covers {on} cells, {:.0} % of its render and {:.0} % of the surface; \
                 {PLACEMENT_HELP}",
                100.0 * of_face,
                100.0 * of_surface
            ),
        ));
    }
    let mut warnings = Vec::new();
    if relative_rms.is_nan() || relative_rms > MAX_RELATIVE_FIT_RMS {
        warnings.push(Warning::new(
            "face prior",
            format!(
                "the fitted face is far from the surface ({alignment}): its RMS height residual is {:.1} % of \
                 the face's size (above {:.0} %); the pull may go towards the wrong face: check \
                 relief.prior in report.json, or give --face-landmarks",
                100.0 * relative_rms,
                100.0 * MAX_RELATIVE_FIT_RMS
            ),
        ));
    }
    if let Some((k, &c)) = fit.coefficients.iter().enumerate().max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
        && c.abs() > MAX_PLAUSIBLE_COEFFICIENT
    {
        warnings.push(Warning::new(
            "face prior",
            format!(
                "the fitted face is not a plausible face ({alignment}, scale {scale:.3}): its shape coefficient \
                 {} is {c:.1} standard deviations (a face lies within about 3); the placement may have gone \
                 wrong (a relief whose λ = 0 bands cross the face flattens Ŝ there): check relief.prior in \
                 report.json, or give --face-landmarks",
                k + 1
            ),
        ));
    }
    if of_surface < 0.2 {
        warnings.push(Warning::new(
            "face prior",
            format!(
                "the fitted face covers only {:.0} % of the surface ({alignment}): the prior acts there only",
                100.0 * of_surface
            ),
        ));
    }
    Ok(Checks { of_surface, of_face, relative_rms, warnings })
}

/// The triangles of a placed face that face the viewer (+z): those whose projected winding agrees with the
/// winding of most of the projected area. Where the fitted face folds over itself near its outline (the
/// hairline, the jaw seen edge-on), the folded-back layer is dropped instead of rendering as a bump.
pub(crate) fn facing_viewer(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<[u32; 3]> {
    let signed = |t: &[u32; 3]| {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x)
    };
    let total: Real = triangles.iter().map(signed).sum();
    let front = if total >= 0.0 { 1.0 } else { -1.0 };
    triangles.iter().filter(|t| signed(t) * front > 0.0).copied().collect()
}

fn dist2(a: &[Real; 3], b: &[Real; 3]) -> Real {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folded_back_layer_is_not_rendered() {
        // A square of two counter-clockwise triangles, and a flap folded back over it (clockwise in
        // projection, nearer the viewer): only the square is kept, so the render shows the square's depth.
        let positions = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.5, 0.9, 1.0),
        ];
        let triangles = vec![[0, 1, 2], [0, 2, 3], [2, 4, 3]];
        assert_eq!(facing_viewer(&positions, &triangles), vec![[0, 1, 2], [0, 2, 3]]);
        // The winding convention does not matter: the same mesh reversed keeps the same triangles.
        let reversed: Vec<[u32; 3]> = triangles.iter().map(|t| [t[0], t[2], t[1]]).collect();
        assert_eq!(facing_viewer(&positions, &reversed), vec![[0, 2, 1], [0, 3, 2]]);
    }
}

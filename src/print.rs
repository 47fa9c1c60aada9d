//! Fitting a relief to a printer: physical size, thickness compression to a target depth, the solid, and
//! the checks against the build volume (DESIGN §4.5, §4.6).

use crate::compress::{
    CompressOptions, CompressReport, CompressionMethod, DetailOptions, compress_to_depth_owned,
};
use crate::error::{Error, ErrorKind, Result};
use crate::heightfield::{Grid, HeightField};
use crate::math::Real;
use crate::profile::PrinterProfile;
use crate::relief::{Relief, lambda_field};
use crate::solid::{PlateOutline, Solid, SolidOptions, SolidReport, build_solid};
use crate::solver::PoissonSolver;

/// How big the object is printed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PrintSize {
    /// The object's height (its extent along y), mm.
    Height(Real),
    /// The object's width (its extent along x), mm.
    Width(Real),
    /// As large as the bed allows, margins included.
    FitBed,
}

/// How deep the relief is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PrintDepth {
    /// Depth (max − min height) in mm.
    Millimetres(Real),
    /// Depth as a fraction of the object's height (the paper's thin face: 1/40).
    Ratio(Real),
    /// Keep the heights as they are (a height map whose full range is already the depth).
    AsIs,
}

/// Options of [`fit_to_printer`].
#[non_exhaustive]
#[derive(Clone, Debug)]
pub struct PrintOptions {
    /// The size.
    pub size: PrintSize,
    /// The depth.
    pub depth: PrintDepth,
    /// Largest vertical error of the top surface, mm. Default value: just below half the profile's default
    /// layer height.
    pub max_error_mm: Option<Real>,
    /// Backing-plate thickness, mm. Default value: the profile's.
    pub plate_mm: Option<Real>,
    /// Flat margin of the plate around the object, mm. Default value: [`PrintOptions::DEFAULT_MARGIN_MM`].
    pub margin_mm: Real,
    /// The plate's outline. Default value: [`PlateOutline::Rectangle`].
    pub outline: PlateOutline,
    /// How the relief is made shallower. Default value: [`CompressionMethod::Detail`].
    pub compression: CompressionMethod,
    /// The detail method's parameters.
    pub detail: DetailOptions,
}

impl PrintOptions {
    /// Default plate margin around the object.
    pub const DEFAULT_MARGIN_MM: Real = 3.0;
    /// The paper's thin face: a depth of 1/40 of the object's height.
    pub const DEFAULT_DEPTH_RATIO: Real = 1.0 / 40.0;

    /// The compression's options for a depth.
    pub fn compress_options(&self, depth: Real) -> CompressOptions {
        CompressOptions::new(depth).with_method(self.compression).with_detail(self.detail)
    }

    /// Options with a size and a depth, the rest from the profile.
    pub fn new(size: PrintSize, depth: PrintDepth) -> PrintOptions {
        PrintOptions {
            size,
            depth,
            max_error_mm: None,
            plate_mm: None,
            margin_mm: Self::DEFAULT_MARGIN_MM,
            outline: PlateOutline::Rectangle,
            compression: CompressionMethod::default(),
            detail: DetailOptions::default(),
        }
    }
}

/// What [`fit_to_printer`] measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PrintReport {
    /// The profile's id.
    pub profile: String,
    /// Scale from the relief's units to mm.
    pub scale: Real,
    /// The object's width and height in mm (without the margin): its outline's, the cells of the mask.
    pub object_mm: [Real; 2],
    /// The raised part's extent along the asked side, mm (cells more than the maximum error off the plane),
    /// when a height or width was asked: the object is grown or shrunk by up to [`VISIBLE_GROWTH_MAX`] so that this is
    /// the asked size (the relief's rim, within the error of the plane, is not seen).
    pub visible_mm: Option<Real>,
    /// The thickness compression (absent for height maps kept as they are).
    pub compression: Option<CompressReport>,
    /// The relief's depth in mm.
    pub depth_mm: Real,
    /// The maximum vertical error asked for, mm.
    pub max_error_mm: Real,
    /// The plate thickness, mm.
    pub plate_mm: Real,
    /// The solid.
    pub solid: SolidReport,
    /// True when the solid is turned by 90° about z to fit the bed (its `origin` stays the unturned one's).
    pub rotated: bool,
    /// What the print could not do as asked (a depth capped or out of reach, a relief that prints flat).
    pub warnings: Vec<crate::Warning>,
}

/// A relief fitted to a printer: the relief in mm and its solid.
#[derive(Clone, Debug)]
pub struct Print {
    /// The relief scaled to mm and compressed.
    pub relief: Relief,
    /// The solid, on the bed.
    pub solid: Solid,
    /// The figures.
    pub report: PrintReport,
}

/// The most the object is grown (or shrunk) so that its raised part has the asked size: a rim a few cells
/// wide within the error of the plane, or a steep rim whose edge, between its last cell and the plane, lies
/// beyond the outline's cell centres. A raised part smaller than that is left as it is, with a warning.
pub const VISIBLE_GROWTH_MAX: Real = 0.05;

/// For an asked height or width, the growth `k` that makes the raised part (the surface more than
/// `tolerance` off the plane, its edge interpolated between a raised cell and the next one out, as the top
/// interpolates them) as long as the object's outline along that side (between the mask's cell centres, as
/// the size is measured), and the raised part's length now, mm.
fn visible_growth(field: &HeightField, tolerance: Real, size: PrintSize) -> Option<(Real, Real)> {
    let g = &field.grid;
    let along_rows = match size {
        PrintSize::Height(_) => true,
        PrintSize::Width(_) => false,
        PrintSize::FitBed => return None,
    };
    let off = |i: usize, j: usize| {
        let k = g.index(i, j);
        if field.mask[k] { field.height[k].abs() - tolerance } else { -tolerance }
    };
    let (mut lo, mut hi) = (Real::INFINITY, Real::NEG_INFINITY);
    let (mut mlo, mut mhi) = (usize::MAX, 0);
    for i in 0..g.height {
        for j in 0..g.width {
            let at = if along_rows { i } else { j };
            if field.mask[g.index(i, j)] {
                (mlo, mhi) = (mlo.min(at), mhi.max(at));
            }
            let d = off(i, j);
            if d <= 0.0 {
                continue;
            }
            // Where the surface comes down to the tolerance towards each neighbour along the side.
            let crossing = |n: Option<(usize, usize)>| {
                n.map_or(1.0, |(a, b)| {
                    let e = off(a, b);
                    if e > 0.0 { 0.0 } else { d / (d - e) }
                })
            };
            let (before, after) = if along_rows {
                (i.checked_sub(1).map(|a| (a, j)), (i + 1 < g.height).then_some((i + 1, j)))
            } else {
                (j.checked_sub(1).map(|b| (i, b)), (j + 1 < g.width).then_some((i, j + 1)))
            };
            lo = lo.min(at as Real - crossing(before));
            hi = hi.max(at as Real + crossing(after));
        }
    }
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) || mlo >= mhi {
        return None;
    }
    Some(((mhi - mlo) as Real / (hi - lo), (hi - lo) * g.cell_size))
}

/// The largest growth of the object (`object_mm` without the margin, cells of `cell` mm) that still fits
/// the bed with the margin, in either orientation (a silhouette plate reaches 1.5 cells beyond the mask).
fn growth_that_fits(
    object_mm: [Real; 2],
    cell: Real,
    printer: &PrinterProfile,
    options: &PrintOptions,
) -> Real {
    let [bed_x, bed_y, _] = printer.build_volume_mm;
    let margin = options.margin_mm;
    let cells = if options.outline == PlateOutline::Silhouette { 3.0 * cell } else { 0.0 };
    let [w, h] = object_mm;
    let fit = |bx: Real, by: Real| {
        ((bx - 2.0 * margin) / w).min((by - 2.0 * margin) / h).min(bx / (w + cells)).min(by / (h + cells))
    };
    fit(bed_x, bed_y).max(fit(bed_y, bed_x)) * (1.0 - 1e-9)
}

/// The bounding box of the mask in cells: `(row0, row1, col0, col1)` inclusive.
fn mask_box(field: &HeightField) -> Option<(usize, usize, usize, usize)> {
    let g = &field.grid;
    let mut b: Option<(usize, usize, usize, usize)> = None;
    for i in 0..g.height {
        for j in 0..g.width {
            if field.mask[g.index(i, j)] {
                b = Some(match b {
                    None => (i, i, j, j),
                    Some((r0, r1, c0, c1)) => (r0.min(i), r1.max(i), c0.min(j), c1.max(j)),
                });
            }
        }
    }
    b
}

/// Scales a relief to mm, compresses it to the depth, and builds the solid for a printer.
///
/// This keeps the relief; [`fit_to_printer_owned`] takes it and needs less memory.
pub fn fit_to_printer(
    relief: &Relief,
    printer: &PrinterProfile,
    options: &PrintOptions,
    solver: &mut PoissonSolver,
) -> Result<Print> {
    let (scaled, scale, object_mm) = scaled_relief(relief, printer, options, true)?;
    let mut warnings = Vec::new();
    let target = target_depth(printer, options, object_mm, &mut warnings)?;
    let (relief_mm, compression) = match target {
        Some(d) => {
            let (r, report) = compress_to_depth_owned(scaled, &options.compress_options(d), solver)?;
            (r, Some(report))
        }
        None => (scaled, None),
    };
    build_print(relief_mm, compression, (scale, object_mm, target, warnings), printer, options)
}

/// [`fit_to_printer`] on a relief it takes, with a solver of its own: the relief is dropped once cropped and
/// scaled, λ (when it follows from the weights, as in every relief folder) is left out during the solves and
/// formed again after them, and the solver is dropped before the solid is built.
pub fn fit_to_printer_owned(
    relief: Relief,
    printer: &PrinterProfile,
    options: &PrintOptions,
) -> Result<Print> {
    let f = &relief.field;
    let derived = relief.lambda.len() == f.mask.len()
        && relief
            .lambda
            .iter()
            .zip(&f.mask)
            .zip(&f.weight)
            .all(|((&l, &m), &w)| l == if m { relief.mode.lambda(w) } else { 0.0 });
    let (scaled, scale, object_mm) = scaled_relief_owned(relief, printer, options, !derived)?;
    let mut warnings = Vec::new();
    let target = target_depth(printer, options, object_mm, &mut warnings)?;
    let (relief_mm, compression) = match target {
        Some(d) => {
            let mut solver = PoissonSolver::new();
            let (r, report) = compress_to_depth_owned(scaled, &options.compress_options(d), &mut solver)?;
            (r, Some(report))
        }
        None => (scaled, None),
    };
    let mut print =
        build_print(relief_mm, compression, (scale, object_mm, target, warnings), printer, options)?;
    // λ again only now, so that it is not held beside the solid's triangulation.
    if derived {
        print.relief.lambda = lambda_field(&print.relief.field, print.relief.mode);
    }
    Ok(print)
}

/// Keeps the box `(r0, c0)` + `w × h` of a row-major grid `width` cells wide, in place: each row moves to
/// its place in the cropped grid, which never lies after where it comes from.
fn crop_in_place<T: Copy>(v: &mut Vec<T>, width: usize, (r0, c0): (usize, usize), (w, h): (usize, usize)) {
    if v.is_empty() || (r0, c0, w * h) == (0, 0, v.len()) {
        return; // Nothing to crop (λ left out, or the box is the whole grid).
    }
    for i in 0..h {
        let src = (r0 + i) * width + c0;
        v.copy_within(src..src + w, i * w);
    }
    v.truncate(w * h);
    v.shrink_to_fit();
}

/// [`scaled_relief`] on a relief it takes: its buffers are cropped and scaled in place, with no copy of the
/// grid (λ dropped unless `keep_lambda`).
fn scaled_relief_owned(
    mut relief: Relief,
    printer: &PrinterProfile,
    options: &PrintOptions,
    keep_lambda: bool,
) -> Result<(Relief, Real, [Real; 2])> {
    let ((r0, r1, c0, c1), scale, object_mm) = object_scale(&relief.field, printer, options)?;
    let (size, corner) = ((c1 - c0 + 1, r1 - r0 + 1), (r0, c0));
    let field = &mut relief.field;
    let width = field.grid.width;
    crop_in_place(&mut field.height, width, corner, size);
    field.height.iter_mut().for_each(|h| *h *= scale);
    crop_in_place(&mut field.mask, width, corner, size);
    crop_in_place(&mut field.weight, width, corner, size);
    if let Some(albedo) = field.albedo.as_mut() {
        crop_in_place(albedo, width, corner, size);
    }
    if keep_lambda {
        crop_in_place(&mut relief.lambda, width, corner, size);
    } else {
        relief.lambda = Vec::new();
    }
    field.grid = cropped_grid(&field.grid, corner, size, scale);
    Ok((relief, scale, object_mm))
}

/// The object's box in cells `(row0, row1, col0, col1)`, the scale to mm and the object's width and height
/// in mm.
type ObjectBox = ((usize, usize, usize, usize), Real, [Real; 2]);

/// Where the object is, and the scale that gives it the asked size on the printer's bed.
fn object_scale(field: &HeightField, printer: &PrinterProfile, options: &PrintOptions) -> Result<ObjectBox> {
    let (r0, r1, c0, c1) = mask_box(field).ok_or_else(|| {
        Error::new(ErrorKind::InvalidMesh, "the relief is empty (no cell inside the object)")
    })?;
    // Crop to the object.
    let (w, h) = (c1 - c0 + 1, r1 - r0 + 1);
    let s = field.grid.cell_size;
    // The solid spans the cell centres: (n − 1) cells along each side.
    let (width_src, height_src) = ((w.max(2) - 1) as Real * s, (h.max(2) - 1) as Real * s);
    let margin = options.margin_mm;
    if !(margin.is_finite() && margin >= 0.0) {
        return Err(Error::new(ErrorKind::InvalidOptions, "the margin must be 0 mm or more"));
    }
    let [bed_x, bed_y, _] = printer.build_volume_mm;
    // A silhouette plate reaches at least 1.5 cells beyond the mask, whatever the margin.
    let cells = if options.outline == PlateOutline::Silhouette { 3.0 * s } else { 0.0 };
    // The largest scale that fits the bed, in either orientation.
    let fit_scale = |rotated: bool| {
        let (bx, by) = if rotated { (bed_y, bed_x) } else { (bed_x, bed_y) };
        let with_margin = ((bx - 2.0 * margin) / width_src).min((by - 2.0 * margin) / height_src);
        with_margin.min(bx / (width_src + cells)).min(by / (height_src + cells))
    };
    let best_fit = fit_scale(false).max(fit_scale(true));
    let scale = match options.size {
        PrintSize::Height(mm) => mm / height_src,
        PrintSize::Width(mm) => mm / width_src,
        PrintSize::FitBed => best_fit * (1.0 - 1e-9),
    };
    if !(scale.is_finite() && scale > 0.0) {
        return Err(Error::new(ErrorKind::InvalidOptions, "the size must be a positive length in mm"));
    }
    if scale > best_fit * (1.0 + 1e-9) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!(
                "the object ({:.1} × {:.1} mm with a {margin} mm margin) does not fit the {} bed ({bed_x} × {bed_y} mm); the largest that fits is {:.1} mm high ({:.1} mm wide), or use --fit-bed",
                width_src * scale,
                height_src * scale,
                printer.name,
                height_src * best_fit,
                width_src * best_fit
            ),
        ));
    }
    Ok(((r0, r1, c0, c1), scale, [width_src * scale, height_src * scale]))
}

/// The grid of the box `(r0, c0)` + `w × h` of `grid`, scaled by `scale`.
fn cropped_grid(grid: &Grid, (r0, c0): (usize, usize), (w, h): (usize, usize), scale: Real) -> Grid {
    let s = grid.cell_size;
    Grid {
        width: w,
        height: h,
        cell_size: s * scale,
        origin_x: (grid.origin_x + c0 as Real * s) * scale,
        origin_y: (grid.origin_y - r0 as Real * s) * scale,
    }
}

/// The relief cropped to its object and scaled to mm (λ left empty unless `keep_lambda`), with the scale
/// and the object's width and height in mm.
fn scaled_relief(
    relief: &Relief,
    printer: &PrinterProfile,
    options: &PrintOptions,
    keep_lambda: bool,
) -> Result<(Relief, Real, [Real; 2])> {
    let field = &relief.field;
    let ((r0, r1, c0, c1), scale, object_mm) = object_scale(field, printer, options)?;
    let (w, h) = (c1 - c0 + 1, r1 - r0 + 1);
    let mut cropped = HeightField::empty(cropped_grid(&field.grid, (r0, c0), (w, h), scale));
    let mut lambda = vec![0.0; if keep_lambda { w * h } else { 0 }];
    cropped.albedo = field.albedo.as_ref().map(|_| vec![[0.0; 3]; w * h]);
    for i in 0..h {
        for j in 0..w {
            let (k, src) = (i * w + j, field.grid.index(r0 + i, c0 + j));
            cropped.mask[k] = field.mask[src];
            cropped.height[k] = field.height[src] * scale;
            cropped.weight[k] = field.weight[src];
            if keep_lambda {
                lambda[k] = relief.lambda[src];
            }
            if let (Some(dst), Some(a)) = (cropped.albedo.as_mut(), field.albedo.as_ref()) {
                dst[k] = a[src];
            }
        }
    }
    Ok((Relief { field: cropped, lambda, mode: relief.mode }, scale, object_mm))
}

/// The depth to compress to, mm (`None`: keep the heights), checked against the printer's layers and
/// capped at the deepest relief it carries (a depth from a ratio is capped with a warning, one in mm is an
/// error).
fn target_depth(
    printer: &PrinterProfile,
    options: &PrintOptions,
    object_mm: [Real; 2],
    warnings: &mut Vec<crate::Warning>,
) -> Result<Option<Real>> {
    let layer = printer.layer_height_mm;
    let mut target = match options.depth {
        PrintDepth::Millimetres(d) => Some(d),
        PrintDepth::Ratio(r) => {
            if !(r.is_finite() && r > 0.0 && r < 1.0) {
                return Err(Error::new(
                    ErrorKind::InvalidOptions,
                    format!("the depth ratio {r} must be between 0 and 1"),
                ));
            }
            Some(r * object_mm[1])
        }
        PrintDepth::AsIs => None,
    };
    if let (Some(d), Some(cap)) = (target, printer.max_depth_mm) {
        if d > cap && matches!(options.depth, PrintDepth::Ratio(_)) {
            warnings.push(crate::Warning::new(
                "print",
                format!(
                    "the depth ratio gives {d:.2} mm, deeper than the {} carries: capped at {cap} mm",
                    printer.name
                ),
            ));
            target = Some(cap);
        } else if d > cap {
            return Err(Error::new(
                ErrorKind::InvalidOptions,
                format!("a depth of {d} mm is deeper than the {} carries (at most {cap} mm)", printer.name),
            ));
        }
    }
    if let Some(d) = target {
        if !(d.is_finite() && d > 0.0) {
            return Err(Error::new(ErrorKind::InvalidOptions, "the depth must be a positive length in mm"));
        }
        if d < layer.min {
            return Err(Error::new(
                ErrorKind::InvalidOptions,
                format!(
                    "a depth of {d:.3} mm is below one layer of the {} ({} mm): print larger or deeper",
                    printer.name, layer.min
                ),
            ));
        }
    }
    Ok(target)
}

/// Sizing: the scale, the object's size in mm, the depth aimed at and the warnings so far.
type Sizing = (Real, [Real; 2], Option<Real>, Vec<crate::Warning>);

/// The largest slope error of the default top over the smallest feature the print has, degrees.
pub const DEFAULT_SLOPE_ERROR_DEG: Real = 2.5;

/// The default largest vertical error of a printed top, mm: the error that tilts the surface by at most
/// [`DEFAULT_SLOPE_ERROR_DEG`] over the smallest feature in the plane (the printer's nozzle or pixel, or
/// the relief's cell where that is coarser), and never more than just under half a layer.
///
/// The illusion lives in the shading, and shading follows the surface's normal: a vertical error `e`
/// over a feature `f` tilts the normal by `atan(e / f)`, so a bound on the height alone (half a layer,
/// 0.1 mm) flattens every detail finer than a few millimetres. With a 0.4 mm nozzle this gives 0.017 mm;
/// on the demo relief the top then keeps 0.96 of the band-pass detail and a Laplacian correlation of
/// 0.92 at the nozzle's scale against a top at 0.001 mm (`tests/integration/print_detail.rs`).
pub fn default_max_error_mm(printer: &PrinterProfile, cell_mm: Real) -> Real {
    let feature = printer.xy_resolution_mm.max(cell_mm);
    (DEFAULT_SLOPE_ERROR_DEG.to_radians().tan() * feature).min(0.49 * printer.layer_height_mm.default)
}

/// The solid of a relief in mm, placed on the bed, and the report.
fn build_print(
    mut relief_mm: Relief,
    compression: Option<CompressReport>,
    (scale, object_mm, target, mut warnings): Sizing,
    printer: &PrinterProfile,
    options: &PrintOptions,
) -> Result<Print> {
    let margin = options.margin_mm;
    let [bed_x, bed_y, bed_z] = printer.build_volume_mm;
    let layer = printer.layer_height_mm;
    let (lo, hi) = relief_mm.field.height_range();
    let mut depth_mm = hi - lo;
    if let (Some(cap), Some(_)) = (printer.max_depth_mm, target) {
        // The compression lands within 2 % of its target, which may be the cap: scale the rest away.
        if depth_mm > cap {
            relief_mm.field.height.iter_mut().for_each(|h| *h *= cap / depth_mm);
            depth_mm = cap;
        }
    }
    if let Some(c) =
        compression.as_ref().filter(|c| c.method == CompressionMethod::Detail && c.detail_retained < 1.0)
    {
        warnings.push(crate::Warning::new(
            "print",
            format!(
                "the detail compression kept only {:.2} of the detail linear scaling would keep (the relief's depth is mostly steps narrower than --detail-width-mm): try --compression linear, or a smaller --detail-width-mm",
                c.detail_retained
            ),
        ));
    }
    let max_error =
        options.max_error_mm.unwrap_or_else(|| default_max_error_mm(printer, relief_mm.field.grid.cell_size));
    // A height map kept as it is keeps its size too (its black border is part of the picture).
    let sized = if matches!(options.depth, PrintDepth::AsIs) { PrintSize::FitBed } else { options.size };
    let (object_mm, visible_mm) = match visible_growth(&relief_mm.field, max_error, sized) {
        Some((k, visible)) => {
            let k = k.min(growth_that_fits(object_mm, relief_mm.field.grid.cell_size, printer, options));
            if k > 1.0 + VISIBLE_GROWTH_MAX {
                warnings.push(crate::Warning::new(
                    "print",
                    format!(
                        "the raised part is only {visible:.1} mm of the {:.1} mm asked: the rest of the relief is within the maximum error of the plane",
                        visible * k
                    ),
                ));
            } else {
                // A raised part beyond its outline (a steep rim ends a cell out) shrinks it, on a coarse
                // grid by at most the same 5 %.
                let k = k.max(1.0 - VISIBLE_GROWTH_MAX);
                let g = &mut relief_mm.field.grid;
                (g.cell_size, g.origin_x, g.origin_y) = (g.cell_size * k, g.origin_x * k, g.origin_y * k);
            }
            let k = if k > 1.0 + VISIBLE_GROWTH_MAX { 1.0 } else { k.max(1.0 - VISIBLE_GROWTH_MAX) };
            (object_mm.map(|v| v * k), Some(visible * k))
        }
        None => (object_mm, None),
    };
    let plate = options.plate_mm.unwrap_or(printer.plate_thickness_mm);
    if !(plate.is_finite() && plate > 0.0) {
        return Err(Error::new(ErrorKind::InvalidOptions, "the plate must be thicker than 0 mm"));
    }
    let solid_options = SolidOptions::new(max_error, plate).with_margin(margin).with_outline(options.outline);
    if let (Some(cap), None) = (printer.max_depth_mm, target)
        && depth_mm > cap * (1.0 + 1e-9)
    {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!(
                "a depth of {depth_mm} mm is deeper than the {} carries (at most {cap} mm)",
                printer.name
            ),
        ));
    }
    if let Some(d) = target.filter(|&d| depth_mm < 0.98 * d) {
        warnings.push(crate::Warning::new(
            "print",
            format!(
                "a depth of {d} mm cannot be reached: the relief is {depth_mm:.2} mm deep uncompressed, and it is kept at that"
            ),
        ));
    }
    let (mut solid, solid_report) = build_solid(&relief_mm.field, &solid_options)?;
    // (A relief flat from the start, such as a blank height map, only gets the warning below.)
    if solid_report.top_depth <= 0.0 && depth_mm > 0.0 {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!(
                "a relief {depth_mm:.3} mm deep is within the maximum error ({max_error:.3} mm) of the plane everywhere: nothing of it would remain; print deeper or give a smaller --max-error-mm"
            ),
        ));
    }
    // Within the 2 % the compression lands in.
    if depth_mm <= 1.02 * layer.default.max(2.0 * max_error) {
        warnings.push(crate::Warning::new(
            "print",
            format!(
                "the relief is only {depth_mm:.3} mm deep, about one layer ({} mm) or less than twice the maximum error ({max_error:.3} mm): it will print almost flat ({} top triangles)",
                layer.default, solid_report.top_triangle_count
            ),
        ));
    }
    let [sx, sy, sz] = solid_report.size;
    let tolerance = 1e-6;
    let rotated = !(sx <= bed_x + tolerance && sy <= bed_y + tolerance);
    if rotated {
        if !(sy <= bed_x + tolerance && sx <= bed_y + tolerance) {
            return Err(Error::new(ErrorKind::Internal, "the solid does not fit the bed after sizing"));
        }
        // Turn by 90° about z and put it back on the origin.
        for p in &mut solid.positions {
            *p = crate::math::Vec3::new(sy - p.y, p.x, p.z);
        }
    }
    if sz > bed_z + tolerance {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!(
                "the solid is {sz:.1} mm tall but the {} builds at most {bed_z} mm: use a thinner plate or depth",
                printer.name
            ),
        ));
    }
    let report = PrintReport {
        profile: printer.id.clone(),
        scale,
        object_mm,
        visible_mm,
        compression,
        depth_mm,
        max_error_mm: max_error,
        plate_mm: plate,
        solid: solid_report,
        rotated,
        warnings,
    };
    Ok(Print { relief: relief_mm, solid, report })
}

/// A plain greyscale height map as a relief: every pixel inside, `v / max` of the sample range times
/// `depth`, one cell per pixel of side `cell_size` (mm).
pub fn height_map_relief(
    samples: &[u16],
    width: usize,
    height: usize,
    max_sample: Real,
    depth: Real,
    cell_size: Real,
) -> Result<Relief> {
    if width < 2 || height < 2 || samples.len() != width * height {
        return Err(Error::new(ErrorKind::InvalidOptions, "a height map needs at least 2 × 2 pixels"));
    }
    let grid = Grid { width, height, cell_size, origin_x: 0.0, origin_y: height as Real * cell_size };
    let mut field = HeightField::empty(grid);
    field.mask.iter_mut().for_each(|m| *m = true);
    for (h, &v) in field.height.iter_mut().zip(samples) {
        *h = v as Real / max_sample * depth;
    }
    let lambda = vec![1.0; width * height];
    Ok(Relief { field, lambda, mode: crate::relief::ReliefMode::Object })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::relief::ReliefMode;

    /// A relief whose object (a bumpy blob with colour) sits away from the grid's first row and column.
    fn blob() -> Relief {
        let grid = Grid { width: 40, height: 30, cell_size: 0.5, origin_x: -3.0, origin_y: 12.0 };
        let mut field = HeightField::empty(grid);
        field.albedo = Some(vec![[0.5; 3]; grid.cell_count()]);
        for i in 0..grid.height {
            for j in 0..grid.width {
                let (k, (y, x)) = (grid.index(i, j), (i as Real - 16.0, j as Real - 22.0));
                if x * x / 100.0 + y * y / 64.0 < 1.0 {
                    field.mask[k] = true;
                    field.height[k] = 3.0 + (x * 0.7).sin() * (y * 0.5).cos();
                    field.weight[k] = (j as Real / 40.0).clamp(0.0, 1.0);
                    field.albedo.as_mut().unwrap()[k] = [j as f32 / 40.0, i as f32 / 30.0, 0.2];
                }
            }
        }
        let lambda = lambda_field(&field, ReliefMode::Object);
        Relief { field, lambda, mode: ReliefMode::Object }
    }

    #[test]
    fn the_owned_print_crops_in_place_to_the_same_print() {
        let printer = match crate::io::profile::find_profile("prusa-mk4").unwrap() {
            crate::profile::Profile::Printer(p) => p,
            _ => unreachable!("prusa-mk4 is a printer"),
        };
        let options = PrintOptions::new(PrintSize::Height(40.0), PrintDepth::Millimetres(1.5));
        let mut edited = blob();
        // λ that does not follow from the weights is cropped and kept as it is.
        let k = edited.field.grid.index(16, 22);
        edited.lambda[k] = 0.25;
        for relief in [blob(), edited] {
            let kept = fit_to_printer(&relief, &printer, &options, &mut PoissonSolver::new()).unwrap();
            let owned = fit_to_printer_owned(relief, &printer, &options).unwrap();
            let (a, b) = (&kept.relief, &owned.relief);
            assert_eq!(a.field.grid, b.field.grid);
            assert_eq!(
                (&a.field.height, &a.field.mask, &a.field.weight),
                (&b.field.height, &b.field.mask, &b.field.weight)
            );
            assert_eq!((&a.field.albedo, a.lambda.len()), (&b.field.albedo, b.lambda.len()));
            // λ formed again from the weights, which the compression holds in f32, where it follows from them.
            assert!(
                a.lambda.iter().zip(&b.lambda).all(|(x, y)| (x - y).abs() < 1e-6 && x.signum() == y.signum())
            );
            assert_eq!(
                (&kept.solid.positions, &kept.solid.triangles),
                (&owned.solid.positions, &owned.solid.triangles)
            );
        }
    }
}

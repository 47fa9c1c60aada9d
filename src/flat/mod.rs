//! The flat print (DESIGN §4.8; the paper's §5, eq. 9): a poster of the planar part at true size on a paper
//! profile, with each raised region marked for cutting out, and one small watertight insert per region that
//! sits behind its hole.
//!
//! With `λ = −w` the cells that do not move are exactly planar ([`crate::relief::Relief::solve_mask`]), so
//! only the moving regions (the eyes of a portrait, the head of the bunny) need a 3-D part. Coordinates:
//! the poster's millimetres with x to the right from its left edge; the poster image and its sheets use y
//! down from the top edge (like SVG), the inserts' STL uses y up from the bottom edge, so an insert lies
//! exactly where its hole is. The report's coordinates (a region's bounds and cut line) are in the
//! inserts' frame, y up from the poster's bottom edge, so that they can be compared with the STLs; the
//! drawing uses [`Region::page_outline_mm`], y down.
//!
//! Regions whose inserts' flanges would overlap behind the poster share one insert (`join.rs`); the
//! inserts' backs are checked not to overlap before anything is returned.

pub mod card;
mod join;
mod poster;

pub use join::{back_triangles, check_no_overlap, grow, insert_groups, triangles_overlap};

pub use crate::heightfield::{RegionCells, find_regions, polygon_area, region_label};
pub use poster::{Sheet, crop_mm, draw_poster, draw_sheet, plan_sheets, sample_rect};

use crate::compress::{CompressOptions, CompressReport, CompressionMethod, DetailOptions, compress_to_depth};
use crate::error::{Error, ErrorKind, Result};
use crate::heightfield::{Grid, HeightField};
use crate::math::{Real, Vec3};
use crate::print::PrintDepth;
use crate::profile::{PaperProfile, PrinterProfile};
use crate::relief::{Relief, ReliefMode};
use crate::solid::{PlateOutline, Solid, SolidOptions, SolidReport, build_solid};
use crate::solver::PoissonSolver;

/// How big the poster is printed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PosterSize {
    /// The poster's height in mm (the whole picture, not only the object).
    Height(Real),
    /// The poster's width in mm.
    Width(Real),
    /// As large as one sheet's printable area allows, in portrait or landscape.
    FitPaper,
}

/// Options of [`make_flat`].
#[non_exhaustive]
#[derive(Clone, Debug)]
pub struct FlatOptions {
    /// The poster's size. Default value: [`PosterSize::FitPaper`].
    pub size: PosterSize,
    /// Depth of the raised regions (max − min height over the poster). Default value: 1/40 of the object's
    /// height, the paper's thin face. Shallower regions are deepened, deeper ones compressed ([`FlatOptions::compression`]).
    pub depth: PrintDepth,
    /// Width of each insert's flange beyond its hole, for gluing, mm. Default value: 5.
    pub flange_mm: Real,
    /// Thickness of the insert under its lowest point, mm. Default value: the printer's plate.
    pub plate_mm: Option<Real>,
    /// Largest vertical error of an insert's top, mm. Default value: just below half the layer height.
    pub max_error_mm: Option<Real>,
    /// Overlap between neighbouring sheets of a tiled poster, mm. Default value: 10.
    pub overlap_mm: Real,
    /// Regions smaller than this are flattened into the poster (noise), mm². Default value: 1.
    pub min_region_mm2: Real,
    /// How regions deeper than the depth are made shallower. Default value: [`CompressionMethod::Detail`].
    pub compression: CompressionMethod,
    /// The detail method's parameters.
    pub detail: DetailOptions,
}

impl Default for FlatOptions {
    fn default() -> Self {
        FlatOptions {
            size: PosterSize::FitPaper,
            depth: PrintDepth::Ratio(crate::print::PrintOptions::DEFAULT_DEPTH_RATIO),
            flange_mm: 5.0,
            plate_mm: None,
            max_error_mm: None,
            overlap_mm: 10.0,
            min_region_mm2: 1.0,
            compression: CompressionMethod::default(),
            detail: DetailOptions::default(),
        }
    }
}

/// A raised region as it is printed.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Region {
    /// Its label on the poster and on its insert (A, B, …).
    pub label: String,
    /// Area of the hole, mm².
    pub area_mm2: Real,
    /// Lowest and highest height inside it, mm (negative: behind the poster's plane).
    pub height_range_mm: [Real; 2],
    /// Bounding box in poster mm, in the inserts' frame (x from the poster's left edge, y up from its bottom
    /// edge, as in the STLs): x0, y0, x1, y1 with x0 < x1, y0 < y1.
    pub bounds_mm: [Real; 4],
    /// The cut line in poster mm, in the inserts' frame (y up), a closed polygon, counter-clockwise.
    pub outline_mm: Vec<[Real; 2]>,
    /// The label of the insert that sits behind this hole (`A`, or `A+B` when the flanges of two close
    /// regions would overlap and they share one insert).
    pub insert: String,
    /// The cut line on the page: poster mm with y down from the poster's top edge (for drawing).
    #[serde(skip)]
    pub page_outline_mm: Vec<[Real; 2]>,
    /// The bounding box on the page (y down): x0, y0, x1, y1.
    #[serde(skip)]
    pub page_bounds_mm: [Real; 4],
}

/// The insert of a region, or of regions too close for an insert each: a solid registered to the poster.
#[derive(Clone, Debug)]
pub struct Insert {
    /// Its label: the region's, or its regions' joined by `+` (`A+B`).
    pub label: String,
    /// The labels of the regions it sits behind.
    pub regions: Vec<String>,
    /// The solid in poster mm: x from the poster's left edge, y up from its bottom edge, its back at z = 0.
    pub solid: Solid,
    /// The solid's figures.
    pub report: SolidReport,
    /// Height of the poster's plane (the flange's top, where the poster's back is glued) in the solid, mm.
    pub plane_z_mm: Real,
    /// The insert's face colours over its footprint (region and flange), at the paper's resolution, with
    /// the rectangle they cover in poster mm (y down): x0, y0, x1, y1.
    pub decal: Option<(crate::io::image::RgbImage, [Real; 4])>,
}

/// What [`make_flat`] measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FlatReport {
    /// The paper profile's id.
    pub paper: String,
    /// The printer profile's id (for the inserts).
    pub printer: String,
    /// The poster's width and height, mm.
    pub poster_mm: [Real; 2],
    /// Scale from the relief's units to mm.
    pub scale: Real,
    /// The poster image's size in pixels, at the paper's resolution.
    pub poster_px: [usize; 2],
    /// Resolution, dots per inch.
    pub dpi: Real,
    /// Sheets (1 when the poster fits one), as columns × rows.
    pub sheets: [usize; 2],
    /// True when the sheets are used in landscape.
    pub landscape: bool,
    /// The raised regions.
    pub regions: Vec<Region>,
    /// Regions below the minimum area, flattened into the poster.
    pub flattened_specks: usize,
    /// Area of the raised regions over the object's area (its mask).
    pub non_planar_fraction: Real,
    /// Area of the raised regions over the poster's area.
    pub non_planar_fraction_of_poster: Real,
    /// Depth of the raised regions, mm (0 without any).
    pub depth_mm: Real,
    /// The thickness compression, when the regions were deeper than the target.
    pub compression: Option<CompressReport>,
    /// Factor the regions were deepened by, when they were shallower than the target.
    pub deepened_by: Option<Real>,
    /// Each insert's solid.
    pub inserts: Vec<SolidReport>,
    /// Each insert's label, in the order of `inserts` (`A+B` for regions joined into one insert).
    pub insert_labels: Vec<String>,
    /// The clearance kept between the flanges of separate inserts, mm: regions closer than two flanges and
    /// this share an insert.
    pub insert_clearance_mm: Real,
}

/// A flat print: the poster and its inserts.
#[derive(Clone, Debug)]
pub struct FlatPrint {
    /// The relief in poster mm (grid origin at the poster's top-left corner, y up).
    pub relief: Relief,
    /// The poster without marks (for embedding in vector pages), at the paper's resolution.
    pub poster: crate::io::image::RgbImage,
    /// The sheets the poster is printed on.
    pub sheets: Vec<Sheet>,
    /// One insert per region, or per group of regions whose flanges would overlap, in the order of their
    /// first region in `report.regions`.
    pub inserts: Vec<Insert>,
    /// The figures.
    pub report: FlatReport,
}

/// Makes the flat print of a relief made with λ = −w (`--mode flat`).
pub fn make_flat(
    relief: &Relief,
    paper: &PaperProfile,
    printer: &PrinterProfile,
    options: &FlatOptions,
    solver: &mut PoissonSolver,
) -> Result<FlatPrint> {
    if relief.mode != ReliefMode::Flat {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            "the relief was made for a 3-D object (λ = 1 − 2w): a flat print needs one made with `hollowface relief --mode flat`, where the still parts are exactly planar",
        ));
    }
    let field = &relief.field;
    let g = field.grid;
    if field.masked_count() == 0 {
        return Err(Error::new(ErrorKind::InvalidMesh, "the relief is empty (no cell inside the object)"));
    }
    for (name, v, min) in [
        ("flange", options.flange_mm, 0.0),
        ("overlap", options.overlap_mm, 0.0),
        ("minimum region area", options.min_region_mm2, 0.0),
    ] {
        if !(v.is_finite() && v >= min) {
            return Err(Error::new(
                ErrorKind::InvalidOptions,
                format!("the {name} must be 0 mm or more, not {v}"),
            ));
        }
    }
    // The poster is the whole grid; its size picks the scale.
    let (w_src, h_src) = (g.width as Real * g.cell_size, g.height as Real * g.cell_size);
    let [pw, ph] = paper.printable_size_mm();
    let fit = |landscape: bool| {
        let (a, b) = if landscape { (ph, pw) } else { (pw, ph) };
        (a / w_src).min(b / h_src)
    };
    let scale = match options.size {
        PosterSize::Height(mm) => mm / h_src,
        PosterSize::Width(mm) => mm / w_src,
        PosterSize::FitPaper => fit(false).max(fit(true)) * (1.0 - 1e-12),
    };
    if !(scale.is_finite() && scale > 0.0) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            "the poster's size must be a positive length in mm",
        ));
    }
    let poster_mm = [w_src * scale, h_src * scale];
    let cs = g.cell_size * scale;
    let px_per_mm = paper.dpi / 25.4;
    let poster_px =
        [(poster_mm[0] * px_per_mm).round() as usize, (poster_mm[1] * px_per_mm).round() as usize];
    if poster_px[0] == 0 || poster_px[1] == 0 {
        return Err(Error::new(ErrorKind::InvalidOptions, "the poster is smaller than one printed dot"));
    }
    if poster_px[0] as f64 * poster_px[1] as f64 > 4e8 {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!(
                "a {:.0} × {:.0} mm poster at {} dpi is {} × {} pixels, too many: print it smaller or use a paper profile with a lower dpi",
                poster_mm[0], poster_mm[1], paper.dpi, poster_px[0], poster_px[1]
            ),
        ));
    }
    // The relief in poster mm: the grid's top-left corner at (0, poster height), y up.
    let mut mm_field = HeightField {
        grid: Grid { width: g.width, height: g.height, cell_size: cs, origin_x: 0.0, origin_y: poster_mm[1] },
        height: field.height.iter().map(|h| h * scale).collect(),
        ..field.clone()
    };
    let moving = relief.solve_mask();
    // Specks: regions too small to cut out are flattened into the poster.
    let cell_area = cs * cs;
    let mut specks = 0;
    for r in find_regions(&mm_field, &moving) {
        if (r.count as Real) * cell_area < options.min_region_mm2 {
            specks += 1;
            for (k, _) in r.cells.iter().enumerate().filter(|(_, c)| **c) {
                mm_field.height[k] = 0.0;
                mm_field.weight[k] = 0.0;
            }
        }
    }
    let mut mm_relief = Relief { field: mm_field, lambda: relief.lambda.clone(), mode: ReliefMode::Flat };
    let moving = mm_relief.solve_mask();
    let object_height = mask_height_rows(&mm_relief.field) as Real * cs;
    let target = match options.depth {
        PrintDepth::Millimetres(d) => Some(d),
        PrintDepth::Ratio(r) if r.is_finite() && r > 0.0 && r < 1.0 => Some(r * object_height),
        PrintDepth::Ratio(r) => {
            return Err(Error::new(
                ErrorKind::InvalidOptions,
                format!("the depth ratio {r} must be between 0 and 1"),
            ));
        }
        PrintDepth::AsIs => None,
    };
    let (lo, hi) = mm_relief.field.height_range();
    let (mut compression, mut deepened_by) = (None, None);
    if let (Some(d), true) = (target, moving.iter().any(|&m| m) && hi > lo) {
        if !(d.is_finite() && d > 0.0) {
            return Err(Error::new(ErrorKind::InvalidOptions, "the depth must be a positive length in mm"));
        }
        if d < printer.layer_height_mm.min {
            return Err(Error::new(
                ErrorKind::InvalidOptions,
                format!(
                    "a depth of {d:.3} mm is below one layer of the {} ({} mm): print larger or deeper",
                    printer.name, printer.layer_height_mm.min
                ),
            ));
        }
        if hi - lo < d {
            // Scaling keeps the still cells exactly at 0.
            let k = d / (hi - lo);
            for h in &mut mm_relief.field.height {
                *h *= k;
            }
            deepened_by = Some(k);
        } else {
            let (r, report) = compress_to_depth(
                &mm_relief,
                &CompressOptions::new(d).with_method(options.compression).with_detail(options.detail),
                solver,
            )?;
            mm_relief = r;
            compression = Some(report);
        }
    }
    let (lo, hi) = mm_relief.field.height_range();
    let regions_cells = find_regions(&mm_relief.field, &moving);
    let poster_h = poster_mm[1];
    let to_mm = |p: &[f64; 2]| [(p[0] + 0.5) * cs, (p[1] + 0.5) * cs];
    let up = |p: [Real; 2]| [p[0], poster_h - p[1]];
    // Regions closer than two flanges and the clearance share an insert.
    let flange = flange_cells(options.flange_mm, cs);
    let clearance = clearance_cells(flange, cs);
    let groups = insert_groups(&regions_cells, reach_cells(flange, clearance));
    let mut regions: Vec<Region> = regions_cells
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let page_outline_mm: Vec<[Real; 2]> = r.outline.iter().map(to_mm).collect();
            let [r0, r1, c0, c1] = r.bounds;
            let page_bounds_mm =
                [c0 as Real * cs, r0 as Real * cs, (c1 + 1) as Real * cs, (r1 + 1) as Real * cs];
            // The cut line traced with y down and counter-clockwise in y up: mirrored, it turns the other way.
            let mut outline_mm: Vec<[Real; 2]> = page_outline_mm.iter().map(|p| up(*p)).collect();
            outline_mm.reverse();
            Region {
                label: region_label(k),
                area_mm2: polygon_area(&page_outline_mm).abs(),
                height_range_mm: r.height_range,
                bounds_mm: [
                    page_bounds_mm[0],
                    poster_h - page_bounds_mm[3],
                    page_bounds_mm[2],
                    poster_h - page_bounds_mm[1],
                ],
                outline_mm,
                insert: String::new(),
                page_outline_mm,
                page_bounds_mm,
            }
        })
        .collect();
    let mut inserts = Vec::with_capacity(groups.len());
    for group in &groups {
        let labels: Vec<String> = group.iter().map(|&k| regions[k].label.clone()).collect();
        let label = labels.join("+");
        for &k in group {
            regions[k].insert = label.clone();
        }
        let cells: Vec<&RegionCells> = group.iter().map(|&k| &regions_cells[k]).collect();
        let spec = InsertSpec { label, regions: labels, flange_cells: flange, clearance_cells: clearance };
        inserts.push(make_insert(&mm_relief.field, &cells, &spec, printer, options, paper.dpi)?);
    }
    let insert_labels: Vec<String> = inserts.iter().map(|i: &Insert| i.label.clone()).collect();
    let footprints: Vec<_> =
        inserts.iter().map(|i| back_triangles(&i.solid.positions, &i.solid.triangles, 1e-9)).collect();
    check_no_overlap(&insert_labels, &footprints, 1e-6)?;
    let moving_area: usize = regions_cells.iter().map(|r| r.count).sum();
    let poster = draw_poster(&mm_relief.field, poster_px);
    let (sheets, landscape, grid) = plan_sheets(paper, poster_mm, options.overlap_mm)?;
    let report = FlatReport {
        paper: paper.id.clone(),
        printer: printer.id.clone(),
        poster_mm,
        scale,
        poster_px,
        dpi: paper.dpi,
        sheets: grid,
        landscape,
        flattened_specks: specks,
        non_planar_fraction: moving_area as Real / mm_relief.field.masked_count() as Real,
        non_planar_fraction_of_poster: moving_area as Real / g.cell_count() as Real,
        depth_mm: hi - lo,
        compression,
        deepened_by,
        inserts: inserts.iter().map(|i| i.report.clone()).collect(),
        insert_labels,
        insert_clearance_mm: clearance as Real * cs,
        regions,
    };
    Ok(FlatPrint { relief: mm_relief, poster, sheets, inserts, report })
}

/// Rows spanned by the mask.
fn mask_height_rows(field: &HeightField) -> usize {
    let w = field.grid.width;
    let rows: Vec<usize> =
        (0..field.grid.height).filter(|&i| field.mask[i * w..(i + 1) * w].contains(&true)).collect();
    match (rows.first(), rows.last()) {
        (Some(a), Some(b)) => b - a + 1,
        _ => 0,
    }
}

/// The clearance kept between separate inserts' flanges for cutting and placing them, mm.
pub const INSERT_CLEARANCE_MM: Real = 1.0;

/// A flange's width in whole cells (at least one).
fn flange_cells(flange_mm: Real, cs: Real) -> usize {
    (flange_mm / cs).ceil().max(1.0) as usize
}

/// The growth radius of the silhouette plate for a margin of `flange` cells, as [`build_solid`] takes it.
fn plate_radius(flange: usize) -> Real {
    (flange as Real - 0.5 + 1e-9).floor().max(1.0)
}

/// The clearance in cells: [`INSERT_CLEARANCE_MM`], and no more than a joined insert's bridge allows (the
/// bridge's cells, within half the reach of two regions and two cells, must lie within two plate radii of
/// each).
fn clearance_cells(flange: usize, cs: Real) -> usize {
    let most = (1.8 * plate_radius(flange) - 4.0).floor().max(0.0) as usize;
    ((INSERT_CLEARANCE_MM / cs).ceil() as usize).min(most)
}

/// Two cut lines closer than this (cells) give overlapping inserts: each plate reaches its radius beyond its
/// cut line, and up to a tenth of it more where its outline is simplified.
fn reach_cells(flange: usize, clearance: usize) -> Real {
    2.2 * plate_radius(flange) + clearance as Real
}

/// What an insert is made of besides its regions' cells.
struct InsertSpec {
    label: String,
    regions: Vec<String>,
    flange_cells: usize,
    clearance_cells: usize,
}

/// One insert behind one or more regions: their relief inside the holes, a flat flange around them (and
/// across the paper between them), walls and a flat back.
fn make_insert(
    field: &HeightField,
    group: &[&RegionCells],
    spec: &InsertSpec,
    printer: &PrinterProfile,
    options: &FlatOptions,
    dpi: Real,
) -> Result<Insert> {
    let g = field.grid;
    let cs = g.cell_size;
    let flange_cells = spec.flange_cells;
    let pad = flange_cells + 2;
    let bounds = group.iter().map(|r| r.bounds).fold([usize::MAX, 0, usize::MAX, 0], |a, b| {
        [a[0].min(b[0]), a[1].max(b[1]), a[2].min(b[2]), a[3].max(b[3])]
    });
    let [r0, r1, c0, c1] = bounds;
    // The sub-grid may run past the poster's edge: those cells are simply outside the mask.
    let (w, h) = (c1 - c0 + 1 + 2 * pad, r1 - r0 + 1 + 2 * pad);
    let sub = Grid {
        width: w,
        height: h,
        cell_size: cs,
        origin_x: g.origin_x + (c0 as Real - pad as Real) * cs,
        origin_y: g.origin_y - (r0 as Real - pad as Real) * cs,
    };
    let cell_at = |i: usize, j: usize| {
        let (gi, gj) = (r0 as i64 + i as i64 - pad as i64, c0 as i64 + j as i64 - pad as i64);
        (gi >= 0 && gj >= 0 && gi < g.height as i64 && gj < g.width as i64)
            .then(|| g.index(gi as usize, gj as usize))
    };
    let mut f = HeightField::empty(sub);
    let mut own = vec![vec![false; w * h]; group.len()];
    for i in 0..h {
        for j in 0..w {
            let Some(k) = cell_at(i, j) else { continue };
            for (r, cells) in group.iter().zip(&mut own) {
                if r.cells[k] {
                    let s = i * w + j;
                    cells[s] = true;
                    f.mask[s] = true;
                    f.height[s] = field.height[k];
                }
            }
        }
    }
    if group.len() > 1 {
        // The bridge between two regions of the group closer than the reach: the cells within half their
        // distance (and two cells) of both, on the poster's plane (height 0), so that their flanges grow into
        // one plate; a lens no wider than the flanges around it.
        let reach = reach_cells(flange_cells, spec.clearance_cells);
        for a in 0..group.len() {
            for b in a + 1..group.len() {
                let d = join::outline_distance(&group[a].outline, &group[b].outline);
                if d > reach {
                    continue;
                }
                let (na, nb) = (grow(&own[a], w, h, 0.5 * d + 2.0), grow(&own[b], w, h, 0.5 * d + 2.0));
                for s in 0..w * h {
                    if !f.mask[s] && na[s] && nb[s] {
                        f.mask[s] = true;
                        f.height[s] = 0.0;
                    }
                }
            }
        }
    }
    let max_error = options.max_error_mm.unwrap_or_else(|| crate::print::default_max_error_mm(printer, cs));
    let plate = options.plate_mm.unwrap_or(printer.plate_thickness_mm);
    let solid_options = SolidOptions::new(max_error, plate)
        .with_outline(PlateOutline::Silhouette)
        .with_margin(flange_cells as Real * cs);
    let (mut solid, report) =
        build_solid(&f, &solid_options).map_err(|e| e.context(format!("insert {}", spec.label)))?;
    let [sx, sy, sz] = report.size;
    let [bx, by, bz] = printer.build_volume_mm;
    let fits = (sx <= bx && sy <= by) || (sx <= by && sy <= bx);
    if !fits || sz > bz {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!(
                "{} {sx:.1} × {sy:.1} × {sz:.1} mm, larger than the {} builds ({bx} × {by} × {bz} mm): print the poster smaller (--height-mm) or choose a larger printer",
                match spec.regions.as_slice() {
                    [one] => format!("region {one} needs an insert of"),
                    many => format!(
                        "regions {} are too close for an insert each (their flanges would overlap) and need one insert of",
                        many.join(", ")
                    ),
                },
                printer.name
            ),
        ));
    }
    // Register to the poster: x, y as on the poster (y up), the back on z = 0.
    let shift = Vec3::new(solid.origin.x, solid.origin.y, 0.0);
    for p in &mut solid.positions {
        *p += shift;
    }
    let plane_z_mm = -solid.origin.z;
    solid.origin = Vec3::new(0.0, 0.0, solid.origin.z);
    // The decal: the albedo over the insert's footprint.
    let (lo, hi) =
        solid.positions.iter().fold(([Real::INFINITY; 2], [Real::NEG_INFINITY; 2]), |(lo, hi), p| {
            ([lo[0].min(p.x), lo[1].min(p.y)], [hi[0].max(p.x), hi[1].max(p.y)])
        });
    let poster_h = g.origin_y;
    let rect = [lo[0], poster_h - hi[1], hi[0], poster_h - lo[1]];
    let decal = field.albedo.as_ref().map(|_| (poster::sample_rect(field, rect, dpi), rect));
    Ok(Insert { label: spec.label.clone(), regions: spec.regions.clone(), solid, report, plane_z_mm, decal })
}

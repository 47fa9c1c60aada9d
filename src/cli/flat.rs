//! `hollowface flat`: a flat-mode relief folder in, a poster (PNG and SVG sheets) and one insert STL per
//! raised region out.

use super::args::{FlatArgs, FlatTuning};
use super::ui::Ui;
use anyhow::Result;
use hollowface::flat::{FlatOptions, FlatPrint, PosterSize, crop_mm, draw_sheet, make_flat};
use hollowface::io::image::{encode_rgb8, encode_rgb8_dpi};
use hollowface::io::output::OutputSet;
use hollowface::io::poster_svg::sheet_svg;
use hollowface::io::profile::find_profile;
use hollowface::io::relief_dir::load_relief;
use hollowface::io::stl::encode_stl;
use hollowface::print::PrintDepth;
use hollowface::profile::{PaperProfile, PrinterProfile, Profile};
use hollowface::relief::Relief;
use hollowface::solver::PoissonSolver;
use hollowface::{Error, ErrorKind};
use serde_json::{Value, json};
use std::path::Path;
use std::time::Instant;

/// The paper and printer profiles a flat print needs.
pub fn profiles(tuning: &FlatTuning) -> Result<(PaperProfile, PrinterProfile)> {
    let paper = match find_profile(&tuning.paper)? {
        Profile::Paper(p) => p,
        other => {
            return Err(Error::new(
                ErrorKind::InvalidOptions,
                format!(
                    "--paper `{}` is a {} profile: give a paper (a4, letter, a3 or a .toml file)",
                    other.id(),
                    other.kind()
                ),
            )
            .into());
        }
    };
    let printer = match find_profile(&tuning.printer)? {
        Profile::Printer(p) => p,
        other => {
            return Err(Error::new(
                ErrorKind::InvalidOptions,
                format!("--printer `{}` is a {} profile: give a printer for the inserts (see `hollowface profiles`)", other.id(), other.kind()),
            )
            .into());
        }
    };
    Ok((paper, printer))
}

/// The flat-print options of the flags.
pub fn options(tuning: &FlatTuning) -> FlatOptions {
    let mut options = FlatOptions::default();
    options.size = match (tuning.height_mm, tuning.width_mm) {
        (Some(h), _) => PosterSize::Height(h),
        (None, Some(w)) => PosterSize::Width(w),
        (None, None) => PosterSize::FitPaper,
    };
    if let Some(d) = tuning.depth_mm {
        options.depth = PrintDepth::Millimetres(d);
    } else if let Some(r) = tuning.depth_ratio {
        options.depth = PrintDepth::Ratio(r);
    }
    options.flange_mm = tuning.flange_mm;
    options.plate_mm = tuning.plate_mm;
    options.overlap_mm = tuning.overlap_mm;
    (options.compression, options.detail) = super::print::compression(&tuning.compression);
    options
}

/// The one-line summary of a flat print.
pub fn summary(flat: &FlatPrint) -> String {
    let r = &flat.report;
    let regions = if r.regions.is_empty() {
        "no moving region: the poster only".to_string()
    } else {
        format!(
            "{} raised region{} ({:.1} % of the object), depth {:.2} mm",
            r.regions.len(),
            if r.regions.len() == 1 { "" } else { "s" },
            100.0 * r.non_planar_fraction,
            r.depth_mm
        ) + &joined_note(flat)
    };
    format!(
        "{:.1} × {:.1} mm poster on {} sheet{} of {}; {regions}",
        r.poster_mm[0],
        r.poster_mm[1],
        r.sheets[0] * r.sheets[1],
        if r.sheets[0] * r.sheets[1] == 1 { "" } else { "s" },
        r.paper
    )
}

/// Says which regions share an insert (their flanges would have overlapped), if any do.
fn joined_note(flat: &FlatPrint) -> String {
    let joined: Vec<&str> =
        flat.inserts.iter().filter(|i| i.regions.len() > 1).map(|i| i.label.as_str()).collect();
    if joined.is_empty() {
        return String::new();
    }
    format!(
        "; {} insert{} ({}: regions closer than two flanges share one)",
        flat.inserts.len(),
        if flat.inserts.len() == 1 { "" } else { "s" },
        flat.inserts.iter().map(|i| i.label.as_str()).collect::<Vec<_>>().join(", ")
    )
}

/// The files of a flat print: `(name, bytes)`.
pub fn flat_files(flat: &FlatPrint) -> Result<Vec<(String, Vec<u8>)>> {
    let r = &flat.report;
    let dpi = r.dpi;
    let mut files = Vec::new();
    let marked = draw_sheet(&flat.poster, r.poster_mm, &r.regions, None, dpi)?;
    files.push(("poster.png".to_string(), encode_rgb8_dpi(&marked, dpi)?));
    // The viewing guide's card on the first sheet, in a margin; in a text file where no margin holds it.
    let guide = flat_guide(flat);
    let lines = hollowface::preview::guide::card_lines(&guide);
    let card = flat.sheets.first().and_then(|s| hollowface::flat::card::place_card(s, &lines));
    if card.is_none() {
        files.push(("viewing-guide.txt".to_string(), (lines.join("\n") + "\n").into_bytes()));
    }
    for (k, sheet) in flat.sheets.iter().enumerate() {
        let mut page = draw_sheet(&flat.poster, r.poster_mm, &r.regions, Some(sheet), dpi)?;
        let card = card.as_ref().filter(|_| k == 0);
        if let Some(card) = card {
            hollowface::flat::card::draw_card(&mut page, card, dpi);
        }
        files.push((format!("sheet-{}.png", sheet.label), encode_rgb8_dpi(&page, dpi)?));
        let part = crop_mm(&flat.poster, sheet.poster_rect_mm, dpi);
        let png = encode_rgb8(&part)?;
        let mut svg = sheet_svg(sheet, &png, [part.width, part.height], dpi, &r.regions);
        if let Some(card) = card {
            svg = hollowface::io::poster_svg::add_card(&svg, card);
        }
        files.push((format!("sheet-{}.svg", sheet.label), svg.into_bytes()));
    }
    for insert in &flat.inserts {
        files.push((format!("insert-{}.stl", insert.label), encode_stl(&insert.solid)?));
        if let Some((decal, _)) = &insert.decal {
            files.push((format!("insert-{}-decal.png", insert.label), encode_rgb8_dpi(decal, dpi)?));
        }
    }
    Ok(files)
}

/// The viewing guide of a flat print: the poster's size, the inserts' depth, the flat relief's onsets.
pub fn flat_guide(flat: &FlatPrint) -> hollowface::preview::guide::ViewingGuide {
    let r = &flat.report;
    let occlusion = hollowface::preview::occlusion_onset(&flat.relief.field);
    hollowface::preview::guide::viewing_guide(&hollowface::preview::guide::GuideInput {
        width_mm: r.poster_mm[0],
        height_mm: r.poster_mm[1],
        depth_mm: r.depth_mm,
        yaw_onset_degrees: Some(occlusion.yaw_onset_degrees),
        pitch_onset_degrees: Some(occlusion.pitch_onset_degrees),
    })
}

/// Makes and writes a flat print of a relief into a folder; returns the file names.
pub fn write_flat(flat: &FlatPrint, out: &mut OutputSet) -> Result<Vec<String>> {
    let mut names = Vec::new();
    for (name, bytes) in flat_files(flat)? {
        out.write(&name, &bytes)?;
        names.push(name);
    }
    Ok(names)
}

/// The flat print of a loaded relief.
pub fn flat_of(relief: &Relief, tuning: &FlatTuning) -> Result<FlatPrint> {
    let (paper, printer) = profiles(tuning)?;
    Ok(make_flat(relief, &paper, &printer, &options(tuning), &mut PoissonSolver::new())?)
}

/// The pixels of a flat print's poster (at most: as large as asked, or as one sheet allows, upright or
/// turned) and of one sheet, at the paper's resolution, for a grid of `width` × `height` cells.
pub fn poster_pixels(
    width: usize,
    height: usize,
    paper: &PaperProfile,
    size: (Option<f64>, Option<f64>),
) -> (u64, u64) {
    let [top, right, bottom, left] = paper.margins_mm;
    let (pw, ph) = (paper.size_mm[0] - left - right, paper.size_mm[1] - top - bottom);
    let aspect = width as f64 / height.max(1) as f64;
    let fit = |w: f64, h: f64| aspect * h.min(w / aspect).powi(2);
    let poster_mm2 = match size {
        (Some(h), _) => h * h * aspect,
        (None, Some(w)) => w * w / aspect,
        (None, None) => fit(pw, ph).max(fit(ph, pw)),
    };
    let px_per_mm2 = (paper.dpi / 25.4).powi(2);
    let poster = (poster_mm2.max(0.0) * px_per_mm2).min(u64::MAX as f64 / 2.0) as u64;
    (poster, (paper.size_mm[0] * paper.size_mm[1] * px_per_mm2) as u64)
}

/// The memory budget of a flat print, checked before its solves.
fn flat_budget(relief: &Relief, paper: &PaperProfile, tuning: &FlatTuning) -> Result<Value> {
    let f = &relief.field;
    let g = f.grid;
    let (pixels, sheet) = poster_pixels(g.width, g.height, paper, (tuning.height_mm, tuning.width_mm));
    let object = f.mask.iter().filter(|&&m| m).count().max(1);
    let raised = (0..g.cell_count()).filter(|&k| f.mask[k] && f.weight[k] > 0.01).count();
    let bytes = hollowface::budget::flat_bytes(g.cell_count(), pixels, sheet, raised as f64 / object as f64);
    let what = format!(
        "a flat print of a relief of {} × {} cells on a poster of {pixels} pixels",
        g.width, g.height
    );
    let advice = "make the relief at a lower --resolution, or the poster smaller (--height-mm)".to_string();
    super::memory::check_budget(hollowface::budget::Estimate { bytes, what, advice })
}

pub fn run_flat(args: &FlatArgs, ui: &Ui) -> Result<Value> {
    let started = Instant::now();
    let (paper, printer) = profiles(&args.tuning)?;
    let stage = ui.stage("load", "reading the relief");
    let (relief, _) = load_relief(&args.input)?;
    stage.done(format!(
        "{}: {}×{} cells; paper {}, inserts on the {}",
        args.input.display(),
        relief.field.grid.width,
        relief.field.grid.height,
        paper.name,
        printer.name
    ));
    let memory = flat_budget(&relief, &paper, &args.tuning)?;
    let stage = ui.stage("flat", "sizing the poster, finding the raised regions, meshing the inserts");
    let flat = make_flat(&relief, &paper, &printer, &options(&args.tuning), &mut PoissonSolver::new())
        .map_err(|e| e.context(args.input.display()))?;
    stage.done(summary(&flat));
    if flat.inserts.is_empty() && !ui.quiet {
        super::ui::errln!(
            "note: {} has no moving region (every weight is below the threshold): only the poster is written",
            args.input.display()
        );
    }
    let stage = ui.stage("write", "writing the poster, sheets and inserts");
    let mut out = OutputSet::folder(&args.output, "flat")?;
    let mut files = write_flat(&flat, &mut out)?;
    let report = json!({
        "hollowface": env!("CARGO_PKG_VERSION"),
        "command": "flat",
        "input": args.input.display().to_string(),
        "flat": flat.report,
        "sheets": flat.sheets,
        "files": files.clone(),
        "timings_s": { "total": started.elapsed().as_secs_f64() },
        "memory": super::memory::with_peak(memory),
    });
    out.write("report.json", &serde_json::to_vec_pretty(&report)?)?;
    files.push("report.json".into());
    out.commit()?;
    stage.done(format!("{} ({} files)", Path::new(&args.output).display(), files.len()));
    Ok(report)
}

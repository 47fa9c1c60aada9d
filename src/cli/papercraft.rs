//! `hollowface papercraft`: a relief folder or a mesh in, SVG pages of nets and the net as JSON out.

use super::args::{PapercraftArgs, PapercraftTuning};
use super::ui::Ui;
use anyhow::Result;
use hollowface::io::image::{RgbImage, encode_rgb8};
use hollowface::io::net_dxf::page_dxf;
use hollowface::io::net_page::{overview_frame, regmarks};
use hollowface::io::net_svg::{overview_svg, page_svg};
use hollowface::io::output::OutputSet;
use hollowface::io::profile::find_profile;
use hollowface::io::relief_dir::load_relief;
use hollowface::mesh::Mesh;
use hollowface::papercraft::{Papercraft, PapercraftOptions, Step, TextureMapping, make_papercraft_with};
use hollowface::profile::{PaperProfile, Profile};
use hollowface::relief::Relief;
use hollowface::{Error, ErrorKind};
use serde_json::{Value, json};
use std::path::Path;
use std::time::Instant;

/// What is unfolded: positions, triangles, their texture mapping and the texture's picture.
pub type Source = (Vec<[f64; 3]>, Vec<[u32; 3]>, TextureMapping, Option<RgbImage>);

/// The paper profile of `--paper`.
pub fn paper(name: &str) -> Result<PaperProfile> {
    match find_profile(name)? {
        Profile::Paper(p) => Ok(p),
        other => Err(Error::new(
            ErrorKind::InvalidOptions,
            format!(
                "--paper `{}` is a {} profile: give a paper (a4, letter, a3 or a .toml file)",
                other.id(),
                other.kind()
            ),
        )
        .into()),
    }
}

/// The options of the flags for a paper; `relief` picks the defaults for a relief.
pub fn options(tuning: &PapercraftTuning, paper: &PaperProfile, relief: bool) -> Result<PapercraftOptions> {
    let [top, right, bottom, left] = paper.margins_mm;
    let mut options = PapercraftOptions::new(paper.size_mm, top.max(right).max(bottom).max(left));
    options.faces = tuning.faces.or((relief && tuning.max_error_mm.is_none()).then_some(500));
    options.max_error_mm = tuning.max_error_mm;
    options.size_mm = tuning.size_mm.or(relief.then_some(150.0));
    // A mesh finer than its print size allows is simplified to a buildable budget (a relief has its own).
    options.auto_faces = !relief;
    if !(tuning.tab_mm.is_finite() && tuning.tab_mm > 0.0) {
        return Err(Error::new(ErrorKind::InvalidOptions, "--tab-mm must be a positive length").into());
    }
    options.net.tab_mm = tuning.tab_mm;
    if !(tuning.min_feature_mm.is_finite() && tuning.min_feature_mm >= 0.0) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            "--min-feature-mm must be a length of 0 or more (0: no minimum)",
        )
        .into());
    }
    options.min_feature_mm = tuning.min_feature_mm;
    options.net.fold_threshold_deg = tuning.fold_threshold_deg;
    if !(tuning.label_mm.is_finite() && tuning.label_mm > 0.0) {
        return Err(Error::new(ErrorKind::InvalidOptions, "--label-mm must be a positive length").into());
    }
    options.net.label_mm = tuning.label_mm;
    if tuning.print_and_cut {
        // The registration marks' corners are kept free of pieces and of the footer.
        options.net.margin_mm = options.net.margin_mm.max(regmarks::margin_mm());
    }
    Ok(options)
}

/// A relief's surface as a mesh and its albedo as a texture seen from +Z.
pub fn relief_mesh(relief: &Relief) -> Result<Source> {
    let g = relief.field.grid;
    let (lo, hi) = relief.field.height_range();
    // Faithful to a thousandth of the relief's size before the face budget simplifies it.
    let size = (g.width.max(g.height) as f64 * g.cell_size).max(hi - lo);
    let (positions, triangles) = hollowface::papercraft::relief_surface(&relief.field, 1e-3 * size)?;
    let (w, h) = (g.width as f64 * g.cell_size, g.height as f64 * g.cell_size);
    let image = relief.field.albedo.as_ref().map(|a| RgbImage {
        width: g.width,
        height: g.height,
        pixels: a.iter().map(|c| c.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)).collect(),
    });
    let mapping = if image.is_some() {
        TextureMapping::Planar([g.origin_x, g.origin_y, w, h])
    } else {
        TextureMapping::None
    };
    Ok((positions, triangles, mapping, image))
}

/// A mesh's positions, triangles and (a single) texture.
fn mesh_parts(mesh: &Mesh) -> Source {
    let positions = mesh.positions().iter().map(|p| [p.x, p.y, p.z]).collect();
    let textures: Vec<_> = mesh.materials().iter().filter_map(|m| m.texture.as_ref()).collect();
    let (mapping, image) = match (mesh.corner_uv(), textures.as_slice()) {
        (Some(uv), [t]) => (
            TextureMapping::Corners(uv.to_vec()),
            Some(RgbImage { width: t.width(), height: t.height(), pixels: t.pixels().to_vec() }),
        ),
        _ => (TextureMapping::None, None),
    };
    (positions, mesh.triangles().to_vec(), mapping, image)
}

/// The one-line summary.
pub fn summary(p: &Papercraft) -> String {
    let r = &p.report;
    let n = &r.net;
    let simplified = match (&r.simplify, r.hausdorff_relative) {
        (Some(s), Some(h)) => format!(
            "{} → {} faces (Hausdorff {:.3} % of the diagonal), ",
            s.input_faces,
            p.triangles.len(),
            100.0 * h
        ),
        _ => String::new(),
    };
    let f = &r.features;
    let features = format!("; smallest altitude {:.1} mm, edge {:.1} mm", f.min_altitude_mm, f.min_edge_mm);
    format!(
        "{simplified}{:.0} × {:.0} × {:.0} mm; {} pieces on {} page{}, {} tabs, {} marks, {} folds, {} overlaps",
        r.size_mm[0],
        r.size_mm[1],
        r.size_mm[2],
        n.pieces,
        n.pages,
        if n.pages == 1 { "" } else { "s" },
        n.tabs,
        n.marks,
        n.folds_drawn,
        n.overlaps
    ) + &features
}

/// The warning for faces below the minimum feature, telling what to do; `None` when there are none.
pub fn feature_warning(p: &Papercraft, input: &str) -> Option<String> {
    let f = &p.report.features;
    if f.faces_below == 0 && f.edges_below == 0 {
        return None;
    }
    let [x, y, z] = f.thinnest_at_mm;
    let what = format!(
        "{} faces of the net are thinner than the {} mm minimum feature and {} edges shorter (smallest altitude {:.2} mm, shortest edge {:.2} mm; the thinnest, face {}, at ({x:.1}, {y:.1}, {z:.1}) mm): they are hard to cut and fold",
        f.faces_below, f.min_feature_mm, f.edges_below, f.min_altitude_mm, f.min_edge_mm, f.thinnest_face
    );
    let advice = if f.kept_input {
        format!(
            "{input} was unfolded as given: --faces {} keeps at most its faces and removes the thin ones (or a larger --size-mm, or a smaller --min-feature-mm to accept them)",
            p.triangles.len()
        )
    } else if p.report.error_bound_attempts > 0 {
        "the error bound does not allow removing them all: a larger --max-error-mm or --size-mm removes more (or a smaller --min-feature-mm accepts them)".to_string()
    } else {
        "the mesh's shape does not allow removing them all (locked or non-manifold parts, or a model too small for its features): a larger --size-mm or a smaller --min-feature-mm".to_string()
    };
    Some(format!("warning: {what}; {advice}"))
}

/// The name of page `page` (0-based) of `pages` with extension `ext`: zero-padded to at least two digits, so
/// they sort.
pub fn page_name(page: usize, pages: usize, ext: &str) -> String {
    let digits = pages.to_string().len().max(2);
    format!("page-{:0digits$}.{ext}", page + 1)
}

/// The files of a papercraft: the overview (the assembled model with the pieces' ids) and one SVG and one
/// DXF per page, the overview and all pages in one PDF, the net as JSON; `title`
/// names the model on every page; `print_and_cut` adds the registration marks to the SVG and PDF pages.
/// Puts the viewing guide's card on a relief's overview page (from the net's mesh in mm).
pub fn with_guide_card(craft: &mut hollowface::papercraft::Papercraft) {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in &craft.positions {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let guide = hollowface::preview::guide::guide_of_extent(lo, hi);
    craft.net.options.card = hollowface::preview::guide::card_lines(&guide);
}

pub fn papercraft_files(
    p: &Papercraft,
    texture: Option<&RgbImage>,
    title: &str,
    print_and_cut: bool,
) -> Result<Vec<(String, Vec<u8>)>> {
    let png = texture.map(encode_rgb8).transpose()?;
    let tex = match (&png, texture) {
        (Some(bytes), Some(t)) if !p.report.texture_dropped => {
            Some((bytes.as_slice(), t.width as u32, t.height as u32))
        }
        _ => None,
    };
    let mut files = Vec::new();
    let overview = p.assembly_view(overview_frame(&p.net));
    files.push(("overview.svg".into(), overview_svg(&p.net, &overview, title).into_bytes()));
    for page in 0..p.net.pages {
        let svg = page_svg(&p.net, page, tex, title, print_and_cut);
        files.push((page_name(page, p.net.pages, "svg"), svg.into_bytes()));
    }
    for page in 0..p.net.pages {
        files.push((page_name(page, p.net.pages, "dxf"), page_dxf(&p.net, page).into_bytes()));
    }
    let pdf_texture = texture.filter(|_| !p.report.texture_dropped);
    files.push((
        "nets.pdf".into(),
        hollowface::io::net_pdf::nets_pdf(&p.net, Some(&overview), pdf_texture, title, print_and_cut),
    ));
    let net = json!({
        "format": "hollowface-net",
        "version": 1,
        "units": "mm",
        "mesh": { "positions": p.positions, "triangles": p.triangles },
        "net": p.net,
    });
    files.push(("net.json".into(), serde_json::to_vec(&net)?));
    Ok(files)
}

pub fn run_papercraft(args: &PapercraftArgs, ui: &Ui) -> Result<Value> {
    let started = Instant::now();
    let paper = paper(&args.tuning.paper)?;
    let input = &args.input;
    let stage = ui.stage("load", "reading the input");
    let is_relief = input.is_dir();
    let mut memory = Value::Null;
    let (positions, triangles, mapping, texture) = if is_relief {
        let relief = load_relief(input)?.0;
        let g = relief.field.grid;
        let bytes = hollowface::budget::grid_estimate(
            g.cell_count(),
            hollowface::budget::PAPERCRAFT_BYTES_PER_CELL,
            0,
        );
        let what = format!("the papercraft of a relief of {} × {} cells", g.width, g.height);
        let advice = "make the relief at a lower --resolution".to_string();
        memory = super::memory::check_budget(hollowface::budget::Estimate { bytes, what, advice })?;
        relief_mesh(&relief)?
    } else {
        let name = input.display().to_string();
        let lower = name.to_ascii_lowercase();
        let mesh = if lower.ends_with(".stl") {
            hollowface::io::stl::decode_stl(
                &hollowface::io::fs::read_capped(input, hollowface::io::fs::MESH_CAP)?,
                &name,
            )?
        } else if lower.ends_with(".obj") {
            let (mesh, warnings) = hollowface::io::obj::load_obj(input)?;
            ui.warnings(&warnings);
            mesh
        } else {
            return Err(Error::new(
                ErrorKind::Io,
                format!("cannot read {name}: give a relief folder, an .obj or an .stl file"),
            )
            .into());
        };
        mesh_parts(&mesh)
    };
    stage.done(format!("{}: {} triangles; paper {}", input.display(), triangles.len(), paper.name));
    let stage = ui.steps("papercraft", Step::COUNT);
    let options = options(&args.tuning, &paper, is_relief)?;
    let mut progress = |step: Step| {
        let doing = match step {
            Step::Repair => "repairing degenerate and flipped faces".to_string(),
            Step::Simplify(1) => "simplifying".to_string(),
            Step::Simplify(n) => format!("simplifying again, within the error bound (try {n})"),
            Step::Measure => "measuring the Hausdorff distance".to_string(),
            Step::Unfold => "unfolding and laying out the nets".to_string(),
        };
        stage.step(step.index(), &doing);
    };
    let mut craft = make_papercraft_with(&positions, &triangles, &mapping, &options, &mut progress)
        .map_err(|e| e.context(input.display()))?;
    if is_relief {
        with_guide_card(&mut craft);
    }
    stage.done(summary(&craft));
    if let Some(faces) = craft.report.auto_faces.filter(|_| !ui.quiet) {
        super::ui::errln!(
            "note: {} has {} faces, finer than a {:.0} mm model can be cut and folded (features of {} mm, faces that hold their edge numbers): simplified to {faces} faces (--faces or --max-error-mm sets another)",
            input.display(),
            triangles.len(),
            craft.report.size_mm.iter().cloned().fold(0.0, f64::max),
            craft.report.features.min_feature_mm
        );
    }
    if let Some(warning) = feature_warning(&craft, &input.display().to_string()).filter(|_| !ui.quiet) {
        super::ui::errln!("{warning}");
    }
    if craft.report.reoriented_faces > 0 && !ui.quiet {
        super::ui::errln!(
            "note: {} faces of {} disagreed with their neighbours' orientation or faced inwards: they were turned so the printed side is the outside",
            craft.report.reoriented_faces,
            input.display()
        );
    }
    if craft.report.texture_dropped && !ui.quiet {
        super::ui::errln!(
            "note: the simplification drops the mesh's texture coordinates, so the nets are not textured (keep every face with a larger --faces to keep the texture)"
        );
    }
    let stage = ui.stage("write", "writing the pages");
    let mut out = OutputSet::folder(&args.output, "papercraft")?;
    let mut files = Vec::new();
    let title = input.file_stem().map_or_else(|| input.display().to_string(), |s| s.to_string_lossy().into());
    for (name, bytes) in papercraft_files(&craft, texture.as_ref(), &title, args.tuning.print_and_cut)? {
        out.write(&name, &bytes)?;
        files.push(name);
    }
    let report = json!({
        "hollowface": env!("CARGO_PKG_VERSION"),
        "command": "papercraft",
        "input": input.display().to_string(),
        "paper": paper.id,
        "papercraft": craft.report,
        "memory": super::memory::with_peak(memory),
        "files": files.clone(),
        "timings_s": { "total": started.elapsed().as_secs_f64() },
    });
    out.write("report.json", &serde_json::to_vec_pretty(&report)?)?;
    out.commit()?;
    let pages = craft.net.pages;
    let plural = if pages == 1 { "page" } else { "pages" };
    stage.done(format!("{} ({pages} {plural})", Path::new(&args.output).display()));
    Ok(report)
}

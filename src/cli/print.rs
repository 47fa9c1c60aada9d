//! `hollowface print`: a relief folder or a height map in, a watertight STL, 3MF or colour OBJ out.

use super::args::{PrintArgs, PrintFormat, PrintTuning};
use super::ui::Ui;
use anyhow::Result;
use hollowface::compress::{CompressionMethod, DetailOptions};
use hollowface::io::image::{RgbImage, decode_grey, encode_rgb8};
use hollowface::io::obj::{encode_mtl, encode_obj};
use hollowface::io::output::OutputSet;
use hollowface::io::profile::find_profile;
use hollowface::io::relief_dir::load_relief;
use hollowface::io::stl::encode_stl;
use hollowface::io::threemf::{ThreeMfColour, encode_3mf};
use hollowface::mesh::{Mesh, MeshParts, Texture};
use hollowface::palette::Palette;
use hollowface::print::{
    Print, PrintDepth, PrintOptions, PrintSize, fit_to_printer_owned, height_map_relief,
};
use hollowface::profile::{PrinterProfile, Profile};
use hollowface::{Error, ErrorKind, Warning};
use serde_json::{Value, json};
use std::path::Path;
use std::time::Instant;

/// The printer of a profile; a surface profile (a canvas) becomes a printer-like target of its size.
pub fn printer_of(profile: Profile) -> Result<(PrinterProfile, Option<f64>)> {
    Ok(match profile {
        Profile::Printer(p) => (p, None),
        Profile::Paper(p) => {
            return Err(Error::new(
                ErrorKind::InvalidOptions,
                format!(
                    "`{}` is a paper profile: use it with `hollowface papercraft` or `hollowface flat`, and give `print` a printer (see `hollowface profiles`)",
                    p.id
                ),
            )
            .into());
        }
        Profile::Surface(s) => (
            PrinterProfile {
                id: s.id,
                name: s.name,
                maker: s.maker,
                source: s.source,
                technology: hollowface::profile::Technology::Colour,
                build_volume_mm: [s.size_mm[0], s.size_mm[1], s.max_depth_mm + 10.0],
                nozzle_mm: None,
                xy_resolution_mm: s.min_feature_mm,
                layer_height_mm: hollowface::profile::LayerRange { min: 0.05, default: 0.1, max: 0.5 },
                min_wall_mm: s.min_feature_mm,
                plate_thickness_mm: 1.0,
                colour: true,
                max_depth_mm: Some(s.max_depth_mm),
            },
            Some(s.depth_ratio),
        ),
    })
}

/// The validated print options for a profile.
pub fn options(tuning: &PrintTuning, depth_ratio: Option<f64>, height_map: bool) -> Result<PrintOptions> {
    let size = match (tuning.height_mm, tuning.width_mm) {
        (Some(h), _) => PrintSize::Height(h),
        (None, Some(w)) => PrintSize::Width(w),
        (None, None) => PrintSize::FitBed,
    };
    let depth = match (tuning.depth_mm, tuning.depth_ratio) {
        (Some(d), _) => PrintDepth::Millimetres(d),
        (None, Some(r)) => PrintDepth::Ratio(r),
        (None, None) => PrintDepth::Ratio(depth_ratio.unwrap_or(PrintOptions::DEFAULT_DEPTH_RATIO)),
    };
    let mut options = PrintOptions::new(size, depth);
    options.max_error_mm = tuning.max_error_mm;
    options.plate_mm = tuning.plate_mm;
    options.outline = match tuning.outline {
        super::args::OutlineArg::Rectangle => hollowface::solid::PlateOutline::Rectangle,
        super::args::OutlineArg::Silhouette => hollowface::solid::PlateOutline::Silhouette,
    };
    (options.compression, options.detail) = compression(&tuning.compression);
    options.margin_mm =
        tuning.margin_mm.unwrap_or(if height_map { 0.0 } else { PrintOptions::DEFAULT_MARGIN_MM });
    for (name, v) in [
        ("--max-error-mm", tuning.max_error_mm),
        ("--plate-mm", tuning.plate_mm),
        ("--height-mm", tuning.height_mm),
        ("--width-mm", tuning.width_mm),
        ("--depth-mm", tuning.depth_mm),
    ] {
        if let Some(v) = v.filter(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(Error::new(
                ErrorKind::InvalidOptions,
                format!("{name} {v} must be a positive length"),
            )
            .into());
        }
    }
    Ok(options)
}

/// The compression method and its parameters of the flags.
pub fn compression(tuning: &super::args::CompressionTuning) -> (CompressionMethod, DetailOptions) {
    let method = match tuning.compression {
        super::args::CompressionArg::Detail => CompressionMethod::Detail,
        super::args::CompressionArg::Log => CompressionMethod::Log,
        super::args::CompressionArg::Linear => CompressionMethod::Linear,
    };
    let mut detail = DetailOptions::default();
    (detail.gain, detail.base_sigma, detail.rim) =
        (tuning.detail_gain, tuning.detail_width_mm, tuning.detail_rim);
    (method, detail)
}

/// The texture of a print's solid: the relief's albedo inside the object (clay where it has none), the
/// board's colour around it; one pixel per cell of the relief, row 0 at the top.
pub fn colour_texture(print: &Print) -> RgbImage {
    let f = &print.relief.field;
    let g = f.grid;
    let pixels: Vec<[u8; 3]> = (0..g.cell_count())
        .map(|k| {
            let c = match (&f.albedo, f.mask[k]) {
                (Some(a), true) => a[k],
                (None, true) => hollowface::render::CLAY,
                (_, false) => hollowface::render::BOARD,
            };
            c.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
        })
        .collect();
    RgbImage { width: g.width, height: g.height, pixels }
}

/// The texture coordinates of [`colour_texture`] for each vertex of the print's solid, from the vertex's
/// position over the relief (v = 0 at the bottom; the walls and the back take their top edge's).
pub fn vertex_uv(print: &Print) -> Vec<[f32; 2]> {
    let g = print.relief.field.grid;
    let solid = &print.solid;
    let (lo, hi) = solid.positions.iter().fold(
        (hollowface::math::Vec3::repeat(f64::INFINITY), hollowface::math::Vec3::repeat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    );
    // Back to the relief's world: undo the turn, then add the solid's origin.
    let (o, (w, h)) = (solid.origin, (g.width as f64 * g.cell_size, g.height as f64 * g.cell_size));
    let uv_of = |p: &hollowface::math::Vec3| {
        let (x, y) = if print.report.rotated { (p.y, hi.x - lo.x - p.x) } else { (p.x, p.y) };
        let (x, y) = (x + o.x - g.origin_x, y + o.y - (g.origin_y - h));
        let u = (x / w).clamp(0.0, 1.0) as f32;
        let v = (y / h).clamp(0.0, 1.0) as f32;
        [u, v]
    };
    solid.positions.iter().map(uv_of).collect()
}

/// The solid as a textured mesh for colour printers: texture coordinates from the position over the relief.
pub fn colour_files(print: &Print, stem: &str) -> Result<Vec<(String, Vec<u8>)>> {
    let texture = colour_texture(print);
    let uv = vertex_uv(print);
    let solid = &print.solid;
    let corner_uv = solid.triangles.iter().flat_map(|t| t.map(|i| uv[i as usize])).collect();
    let mesh = Mesh::new(MeshParts {
        positions: solid.positions.clone(),
        triangles: solid.triangles.clone(),
        corner_uv,
        ..Default::default()
    })
    .map_err(|e| Error::new(ErrorKind::Internal, e.to_string()))?;
    let obj = encode_obj(&mesh, "hollowface colour solid (mm)", Some((&format!("{stem}.mtl"), "relief")));
    Ok(vec![
        (format!("{stem}.obj"), obj.into_bytes()),
        (format!("{stem}.mtl"), encode_mtl("relief", &format!("{stem}.png")).into_bytes()),
        (format!("{stem}.png"), encode_rgb8(&texture)?),
    ])
}

/// Each triangle's colour in a palette of at most `count` colours quantised from [`colour_texture`]: the
/// colour at the triangle's centroid, and the most used colour (filament 1) on the back.
pub fn palette_colours(print: &Print, count: usize) -> Result<(Palette, Vec<u8>)> {
    let image = colour_texture(print);
    let palette = Palette::quantise(&image.pixels, count);
    let texture = Texture::new(image.width, image.height, image.pixels)
        .ok_or_else(|| Error::new(ErrorKind::Internal, "the print's texture is empty"))?;
    let uv = vertex_uv(print);
    let solid = &print.solid;
    let colours = solid
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| solid.positions[i as usize]);
            if (b - a).cross(&(c - a)).z < 0.0 && a.z == b.z && b.z == c.z {
                return 0;
            }
            let [u, v] = t.iter().fold([0.0; 2], |s, &i| {
                let [u, v] = uv[i as usize];
                [s[0] + u / 3.0, s[1] + v / 3.0]
            });
            palette.nearest(texture.sample(u, v)) as u8
        })
        .collect();
    Ok((palette, colours))
}

/// The 3MF of a print, plain, textured (`texture`) or painted with at most `colours` filament colours,
/// and what the report says of it.
pub fn three_mf(
    print: &Print,
    title: &str,
    texture: bool,
    colours: Option<usize>,
) -> Result<(Vec<u8>, Value)> {
    let hex = |c: &[u8; 3]| format!("#{:02X}{:02X}{:02X}", c[0], c[1], c[2]);
    let triangle_count = print.solid.triangles.len();
    let (bytes, colour) = match (colours, texture) {
        (Some(n), _) => {
            let (palette, triangle_colour) = palette_colours(print, n)?;
            let colour =
                ThreeMfColour::Palette { colours: &palette.colours, triangle_colour: &triangle_colour };
            let used: Vec<String> = palette.colours.iter().map(hex).collect();
            (encode_3mf(&print.solid, &colour, title)?, json!({ "palette": used, "asked": n }))
        }
        (None, true) => {
            let png = encode_rgb8(&colour_texture(print))?;
            let uv = vertex_uv(print);
            let colour = ThreeMfColour::Texture { png: &png, vertex_uv: &uv };
            (encode_3mf(&print.solid, &colour, title)?, json!("texture"))
        }
        (None, false) => (encode_3mf(&print.solid, &ThreeMfColour::None, title)?, Value::Null),
    };
    let report =
        json!({ "format": "3mf", "triangle_count": triangle_count, "colour": colour, "bytes": bytes.len() });
    Ok((bytes, report))
}

/// The one-line summary of a print.
pub fn summary(print: &Print) -> String {
    let r = &print.report;
    let beta = r.compression.as_ref().map_or(String::new(), |c| {
        format!(
            ", {} compression (β = {:.3}, fine detail {:.2}× linear scaling's)",
            c.method.name(),
            c.beta,
            c.detail_retained
        )
    });
    let visible = r.visible_mm.map_or(String::new(), |v| format!(" (raised part {v:.1} mm)"));
    format!(
        "{:.1} × {:.1} mm object{visible}, depth {:.2} mm{beta}; solid {:.1} × {:.1} × {:.1} mm, {} triangles ({} on top, error ≤ {:.3} mm){}",
        r.object_mm[0],
        r.object_mm[1],
        r.depth_mm,
        r.solid.size[0],
        r.solid.size[1],
        r.solid.size[2],
        r.solid.triangle_count,
        r.solid.top_triangle_count,
        r.solid.max_top_error,
        if r.rotated { ", turned 90° to fit" } else { "" }
    )
}

/// The output set of a print (the output, its report and colour files beside it), the output's name and stem.
fn output_set(path: &Path) -> Result<(OutputSet, String, String)> {
    let (Some(name), Some(stem)) = (path.file_name(), path.file_stem()) else {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!(
                "-o {}: give the output's file name, e.g. -o relief.stl or -o relief.3mf",
                path.display()
            ),
        )
        .into());
    };
    let (name, stem) = (name.to_string_lossy().into_owned(), stem.to_string_lossy().into_owned());
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    Ok((OutputSet::beside(dir, &format!("print {name}"))?, name, stem))
}

/// The memory budget of printing a relief, checked before its solves and its solid. A height map (already
/// in mm, with the top's error `height_map_error`) counts its top's vertices too; a relief folder, whose
/// heights the compression still changes, its grid alone.
pub fn print_budget(relief: &hollowface::relief::Relief, height_map_error: Option<f64>) -> Result<Value> {
    use hollowface::budget::{height_map_print_bytes, print_bytes};
    let g = relief.field.grid;
    let (bytes, what, advice) = match height_map_error {
        Some(e) => {
            let vertices = hollowface::solid::estimate_top_vertices(&relief.field, e);
            (
                height_map_print_bytes(g.cell_count(), vertices),
                format!(
                    "printing a height map of {} × {} pixels (about {vertices} top vertices at an error of {e:.4} mm)",
                    g.width, g.height
                ),
                "give a smaller or smoother height map, or a larger --max-error-mm".to_string(),
            )
        }
        None => (
            print_bytes(g.cell_count(), relief.field.albedo.is_some(), 0),
            format!("printing a relief of {} × {} cells", g.width, g.height),
            "make the relief at a lower --resolution".to_string(),
        ),
    };
    super::memory::check_budget(hollowface::budget::Estimate { bytes, what, advice })
}

/// The format of a print: `--format`, else the extension of `-o` (`.3mf`, `.obj`; STL for any other).
pub fn print_format(args: &PrintArgs) -> PrintFormat {
    let ext = args.output.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
    args.format.unwrap_or(match ext.as_deref() {
        Some("3mf") => PrintFormat::ThreeMf,
        Some("obj") => PrintFormat::Obj,
        _ => PrintFormat::Stl,
    })
}

fn format_name(format: PrintFormat) -> &'static str {
    match format {
        PrintFormat::Stl => "STL",
        PrintFormat::ThreeMf => "3MF",
        PrintFormat::Obj => "OBJ",
    }
}

/// `--colours`, checked: 2 to 16 filament colours, for a 3MF only.
fn palette_size(args: &PrintArgs, format: PrintFormat) -> Result<Option<usize>> {
    let Some(n) = args.colours else { return Ok(None) };
    let max = hollowface::io::threemf::MAX_PALETTE_COLOURS;
    let message = if !(2..=max as u32).contains(&n) {
        format!("--colours {n}: give 2 to {max} filament colours")
    } else if format != PrintFormat::ThreeMf {
        format!(
            "--colours {n} paints a 3MF, but -o {} is written as {}: use -o NAME.3mf or --format 3mf",
            args.output.display(),
            format_name(format)
        )
    } else {
        return Ok(Some(n as usize));
    };
    Err(Error::new(ErrorKind::InvalidOptions, message).into())
}

/// What a print writes: the format, the palette size, the output's name and stem.
struct Target {
    format: PrintFormat,
    colours: Option<usize>,
    name: String,
    stem: String,
}

/// Stages a print's output files (the colour OBJ beside an STL for colour printers); the report's
/// `output` and the names written.
fn write_print(
    out: &mut OutputSet,
    print: &Print,
    colour_printer: bool,
    target: &Target,
    ui: &Ui,
) -> Result<(Value, Vec<String>)> {
    let (name, stem) = (&target.name, &target.stem);
    let mut files = Vec::new();
    let triangle_count = print.solid.triangles.len();
    let output = match target.format {
        PrintFormat::Stl => {
            out.write(name, &encode_stl(&print.solid)?)?;
            files.push(name.clone());
            if colour_printer {
                for (n, bytes) in colour_files(print, stem)? {
                    out.write(&n, &bytes)?;
                    files.push(n);
                }
            }
            json!({ "format": "stl", "triangle_count": triangle_count, "colour": Value::Null })
        }
        PrintFormat::ThreeMf => {
            let texture = colour_printer || print.relief.field.albedo.is_some();
            let (bytes, output) = three_mf(print, stem, texture, target.colours)?;
            if let (Some(n), Some(used)) = (target.colours, output["colour"]["palette"].as_array())
                && used.len() < n
            {
                let k = used.len();
                let message = format!(
                    "the albedo has only {k} distinct colours, so the 3mf has {k} filaments, not {n}"
                );
                ui.warnings(&[Warning::new("print", message)]);
            }
            out.write(name, &bytes)?;
            files.push(name.clone());
            output
        }
        PrintFormat::Obj => {
            // The textured OBJ under the name asked for, its MTL and PNG beside it.
            for (n, bytes) in colour_files(print, stem)? {
                let n = if n == format!("{stem}.obj") { name.clone() } else { n };
                out.write(&n, &bytes)?;
                files.push(n);
            }
            json!({ "format": "obj", "triangle_count": triangle_count, "colour": "texture" })
        }
    };
    Ok((output, files))
}

pub fn run_print(args: &PrintArgs, ui: &Ui) -> Result<Value> {
    let started = Instant::now();
    let format = print_format(args);
    let colours = palette_size(args, format)?;
    let (printer, depth_ratio) = printer_of(find_profile(&args.tuning.profile)?)?;
    let input = &args.input;
    let stage = ui.stage("load", "reading the input");
    // Anything but a folder is read as a file, which refuses what is not a regular file by name.
    let height_map = input.exists() && !input.is_dir();
    let options = options(&args.tuning, depth_ratio, height_map)?;
    let relief = if input.is_dir() {
        load_relief(input)?.0
    } else if height_map {
        let bytes = hollowface::io::fs::read_capped(input, hollowface::io::fs::IMAGE_CAP)?;
        let image = decode_grey(&bytes).map_err(|e| e.context(input.display()))?;
        // The pixel size follows from the asked size; the depth from --depth-mm (or the ratio).
        let (w, h) = (image.width as f64, image.height as f64);
        // The solid spans the pixel centres, (n − 1) cells.
        let (w, h) = (w - 1.0, h - 1.0);
        let cell = match options.size {
            PrintSize::Height(mm) => mm / h,
            PrintSize::Width(mm) => mm / w,
            PrintSize::FitBed => {
                let [bx, by, _] = printer.build_volume_mm;
                let m = 2.0 * options.margin_mm;
                ((bx - m) / w).min((by - m) / h).max(((by - m) / w).min((bx - m) / h)) * (1.0 - 1e-9)
            }
        };
        let depth = match options.depth {
            PrintDepth::Millimetres(d) => d,
            PrintDepth::Ratio(r) => r * cell * h,
            PrintDepth::AsIs => 1.0,
        };
        height_map_relief(&image.samples, image.width, image.height, 65535.0, depth, cell)?
    } else {
        return Err(Error::new(
            ErrorKind::Io,
            format!("cannot read {}: no such relief folder or PNG file (check the path)", input.display()),
        )
        .into());
    };
    // The outputs are checked before the work: never over an input (the relief's own sidecar), never a device.
    let (mut out, name, stem) = output_set(&args.output)?;
    for n in [name.clone(), format!("{stem}.json")] {
        out.check(&n)?;
    }
    stage.done(format!(
        "{}: {}×{} cells; printer {}",
        input.display(),
        relief.field.grid.width,
        relief.field.grid.height,
        printer.name
    ));
    let stage = ui.stage("print", "sizing, compressing and meshing");
    let mut options = options;
    if height_map {
        // The height map already has its size and depth.
        options.size = PrintSize::Width((relief.field.grid.width - 1) as f64 * relief.field.grid.cell_size);
        options.depth = PrintDepth::AsIs;
    }
    let error = height_map.then(|| {
        let cell = relief.field.grid.cell_size;
        options.max_error_mm.unwrap_or_else(|| hollowface::print::default_max_error_mm(&printer, cell))
    });
    let memory = print_budget(&relief, error)?;
    let print = fit_to_printer_owned(relief, &printer, &options)?;
    stage.done(summary(&print));
    ui.warnings(&print.report.warnings);
    let stage = ui.stage("write", &format!("writing the {}", format_name(format)));
    let target = Target { format, colours, name, stem: stem.clone() };
    let (output, files) = write_print(&mut out, &print, printer.colour, &target, ui)?;
    let report = json!({
        "hollowface": env!("CARGO_PKG_VERSION"),
        "command": "print",
        "input": input.display().to_string(),
        "print": print.report,
        "output": output,
        "files": files,
        "timings_s": { "total": started.elapsed().as_secs_f64() },
        "memory": super::memory::with_peak(memory),
    });
    out.write(&format!("{stem}.json"), &serde_json::to_vec_pretty(&report)?)?;
    out.commit()?;
    stage.done(format!("{}", args.output.display()));
    Ok(report)
}

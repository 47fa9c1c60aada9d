//! `hollowface portrait`: a picture and its landmarks in; the fitted face's relief in the painting, its
//! colour solid for the canvas, the flat print with only the eyes raised, and previews out.

use super::args::PortraitArgs;
use super::ui::Ui;
use anyhow::Result;
use hollowface::budget;
use hollowface::face::align::{parse_landmark_map, parse_model_contours};
use hollowface::face::fit2d::LandmarkFitOptions;
use hollowface::face::{Alignment, FacePrior};
use hollowface::flat::{FlatOptions, make_flat};
use hollowface::heightfield::{RasterOptions, rasterize};
use hollowface::io::face_space::load_face_space;
use hollowface::io::fs::{IMAGE_CAP, read_capped, read_text};
use hollowface::io::image::decode_picture;
use hollowface::io::landmarks::decode_landmarks;
use hollowface::io::output::OutputSet;
use hollowface::io::profile::find_profile;
use hollowface::mesh::{Animation, Pose, Texture};
use hollowface::portrait::{
    PortraitPoses, check_landmarks, describe_expression, fit_portrait, portrait_scene,
};
use hollowface::print::{PrintDepth, PrintOptions, PrintSize, fit_to_printer};
use hollowface::relief::{ReliefMode, ReliefOptions, make_relief};
use hollowface::solver::PoissonSolver;
use hollowface::weights::{WeightsOptions, solve_weights};
use hollowface::{Error, ErrorKind};
use serde_json::{Value, json};
use std::time::Instant;

/// The memory budget of a portrait, checked before its raster: the relief with the face prior, then the
/// canvas print, the flat print and the preview of it, with the raster kept beside them, and the picture.
fn portrait_budget(
    animation: &Animation,
    options: &RasterOptions,
    resolution: usize,
    paper: &hollowface::profile::PaperProfile,
    picture_pixels: usize,
) -> Result<Value> {
    let Ok(grid) = hollowface::heightfield::raster_grid(animation.rest(), options) else {
        return Ok(Value::Null);
    };
    let cells = grid.cell_count();
    // The flat print raises the eyes only: a few per cent of the picture.
    let (poster, sheet) = super::flat::poster_pixels(grid.width, grid.height, paper, (None, None));
    let flat = budget::flat_bytes(cells, poster, sheet, 0.05);
    let rest = animation.rest();
    let mesh = (rest.vertex_count() * (animation.poses().len() + 1) + rest.triangle_count()) as u64
        * budget::MESH_BYTES_PER_ELEMENT;
    // The flat print is made while the portrait's raster, relief and eye relief are kept (about 240 bytes a cell), and
    // the picture is held as a picture and as a texture (16 bytes a pixel).
    let solves = budget::relief_bytes(cells, true, true).max(budget::print_bytes(cells, true, 0));
    let bytes = solves.max(flat + 200 * cells as u64) + 42 * cells as u64 + 16 * picture_pixels as u64;
    let what = format!("a portrait relief of {} × {} cells", grid.width, grid.height);
    let advice = format!("lower --resolution (now {resolution})");
    super::memory::check_budget(budget::Estimate { bytes: bytes + mesh, what, advice })
}

pub fn run_portrait(args: &PortraitArgs, ui: &Ui) -> Result<Value> {
    let started = Instant::now();
    let stage = ui.stage("load", "reading the picture, landmarks and face space");
    let image_name = args.image.display().to_string();
    let picture =
        decode_picture(&read_capped(&args.image, IMAGE_CAP)?).map_err(|e| e.context(&image_name))?;
    let (w, h) = (picture.width, picture.height);
    let texture = Texture::new(w, h, picture.pixels.clone())
        .ok_or_else(|| Error::new(ErrorKind::Parse, format!("{image_name} has no pixels")))?;
    let lm_name = args.landmarks.display().to_string();
    let points = decode_landmarks(&read_text(&args.landmarks)?, &lm_name)?;
    check_landmarks(&points, w, h, 68, &lm_name)?;
    let space = load_face_space(&args.face_space, args.blendshapes.as_deref())?;
    let map = parse_landmark_map(&read_text(&args.landmark_map)?)
        .map_err(|e| Error::new(ErrorKind::Parse, format!("{}: {e}", args.landmark_map.display())))?;
    let contours = match &args.contours {
        Some(p) => Some(
            parse_model_contours(&read_text(p)?)
                .map_err(|e| Error::new(ErrorKind::Parse, format!("{}: {e}", p.display())))?,
        ),
        None => None,
    };
    let (canvas, depth_ratio) = super::print::printer_of(find_profile(&args.canvas)?)?;
    let (paper, printer) =
        super::flat::profiles(&super::args::FlatTuning::with_profiles(&args.paper, &args.printer))?;
    stage.done(format!(
        "{image_name}: {w}×{h}; {} landmarks; face space {} vertices, {} components",
        points.len(),
        space.vertex_count(),
        space.num_components()
    ));

    let stage = ui.stage("fit", "fitting the face space to the landmarks");
    let mut expressions = Vec::new();
    if args.smile || (args.expressions.is_empty() && !args.eyes) {
        // The smile that comes and goes: the face smiling and the face sad, as the paper's Fig. 9.
        expressions.push(("happiness".to_string(), 1.0));
        expressions.push(("sadness".to_string(), 1.0));
    }
    for e in &args.expressions {
        let (name, v) = e.split_once('=').ok_or_else(|| {
            Error::new(ErrorKind::InvalidOptions, format!("--expression `{e}` is not NAME=WEIGHT"))
        })?;
        let v: f64 = v.trim().parse().map_err(|_| {
            Error::new(ErrorKind::InvalidOptions, format!("--expression `{e}`: the weight is not a number"))
        })?;
        expressions.push((name.trim().to_string(), v));
    }
    let poses = PortraitPoses { expressions, eye_angle_deg: args.eyes.then_some(args.eye_angle) };
    let contour_refs = contours.as_ref().map(|(r, l)| (r.as_slice(), l.as_slice()));
    let pf = fit_portrait(&space, &map, contour_refs, &points, h, &poses, &LandmarkFitOptions::default())?;
    let fit = &pf.fit;
    let (yaw, pitch, roll) = fit.camera.euler_deg();
    let shows = describe_expression(&pf.rest_expression);
    stage.done(format!(
        "reprojection error {:.2} px mean ({:.2} % of the {:.1} px between the eyes), yaw {yaw:.1}°, pitch {pitch:.1}°, roll {roll:.1}°, {:.3} px/mm; the picture shows {shows} (the poses add theirs to it)",
        fit.reprojection_mean_px,
        100.0 * fit.reprojection_mean_px / pf.inter_ocular_px,
        pf.inter_ocular_px,
        fit.camera.scale
    ));

    let stage = ui.stage("relief", "weights, raster, relief with the face prior");
    let scene = portrait_scene(&texture, &pf.face, &space.triangles, pf.poses.clone())?;
    let animation = &scene.animation;
    let weights = solve_weights(animation, &WeightsOptions::default())?;
    let raster_options = RasterOptions::default().with_resolution(args.resolution);
    let memory = portrait_budget(
        animation,
        &raster_options,
        args.resolution,
        &paper,
        texture.width() * texture.height(),
    )?;
    let (field, raster, warnings) = rasterize(animation.rest(), &weights.values, &raster_options)?;
    ui.warnings(&warnings);
    let mut options = ReliefOptions::default();
    if args.alpha > 0.0 {
        let placed = pf.face.iter().map(|p| [p.x, p.y, p.z - raster.base_z]).collect();
        options.prior = Some(FacePrior::new(space.clone(), args.alpha, Alignment::Correspondence(placed)));
    }
    let mut solver = PoissonSolver::new();
    let (relief, relief_report) = make_relief(&field, &options, &mut solver)?;
    stage.done(format!(
        "{}×{} cells, λ in [{:.2}, {:.2}], depth {:.1} px{}",
        field.grid.width,
        field.grid.height,
        relief_report.lambda_range[0],
        relief_report.lambda_range[1],
        relief_report.depth,
        relief_report.prior.as_ref().map_or(String::new(), |p| format!(
            "; face prior: distance {:.2} → {:.2} px",
            p.deform.distance_before, p.deform.distance_after
        ))
    ));

    let mut out = OutputSet::folder(&args.output, "portrait")?;
    let inputs = json!({
        "image": image_name, "landmarks": lm_name, "face_space": args.face_space.display().to_string(),
        "blendshapes": args.blendshapes.as_ref().map(|p| p.display().to_string()),
    });
    let mut files = hollowface::io::relief_dir::encode_relief(
        &relief,
        "source",
        inputs.clone(),
        json!({ "alpha": args.alpha }),
    )?
    .into_iter()
    .map(|(n, b)| (format!("relief/{n}"), b))
    .collect::<Vec<_>>();

    // The painting: the whole picture at the canvas' size, the face's relief 1/40 of the face's height deep.
    let stage = ui.stage("canvas", "fitting the relief to the canvas");
    let g = field.grid;
    let (wx, wy) = (g.width as f64 * g.cell_size, g.height as f64 * g.cell_size);
    let [cx, cy, _] = canvas.build_volume_mm;
    let mm_per_unit = (cx / wx).min(cy / wy) * (1.0 - 1e-9);
    let (lo, hi) =
        pf.face.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.y), hi.max(p.y)));
    let face_mm = (hi - lo) * mm_per_unit;
    let ratio = depth_ratio.unwrap_or(PrintOptions::DEFAULT_DEPTH_RATIO);
    let mut print_options = PrintOptions::new(PrintSize::FitBed, PrintDepth::Millimetres(ratio * face_mm));
    print_options.margin_mm = 0.0;
    let print = fit_to_printer(&relief, &canvas, &print_options, &mut solver)?;
    stage.done(format!(
        "{:.0} × {:.0} mm, the face {face_mm:.0} mm tall, depth {:.2} mm (target {:.2} mm)",
        print.report.object_mm[0],
        print.report.object_mm[1],
        print.report.depth_mm,
        ratio * face_mm
    ));
    files.push(("portrait_canvas.stl".into(), hollowface::io::stl::encode_stl(&print.solid)?));
    files.extend(super::print::colour_files(&print, "portrait_canvas")?);

    // The flat print: only the eyes raised.
    let mut flat_report = Value::Null;
    if !pf.eye_poses.is_empty() {
        let stage = ui.stage("flat", "the flat print with only the eyes raised");
        let n = scene.face_vertex_count;
        let eye_poses = pf
            .eye_poses
            .iter()
            .map(|(name, face)| {
                let mut positions = face.clone();
                positions.extend_from_slice(&animation.rest().positions()[n..]);
                Pose { name: name.clone(), positions }
            })
            .collect();
        let eyes = Animation::new(animation.rest().clone(), eye_poses)
            .map_err(|e| Error::new(ErrorKind::Internal, e.to_string()))?;
        let eye_weights = solve_weights(&eyes, &WeightsOptions::default())?;
        let (eye_field, _, _) = rasterize(eyes.rest(), &eye_weights.values, &raster_options)?;
        let (flat_relief, _) =
            make_relief(&eye_field, &ReliefOptions::default().with_mode(ReliefMode::Flat), &mut solver)?;
        let flat = make_flat(&flat_relief, &paper, &printer, &FlatOptions::default(), &mut solver)?;
        stage.done(super::flat::summary(&flat));
        for (name, bytes) in super::flat::flat_files(&flat)? {
            files.push((format!("flat/{name}"), bytes));
        }
        flat_report = serde_json::to_value(&flat.report)?;
    }

    let stage = ui.stage("preview", "rendering the preview");
    let preview_options = hollowface::preview::PreviewOptions::default();
    let (more, preview_report) =
        super::preview::relief_preview_files(&relief, Some(animation), &preview_options, 120, "preview/")?;
    stage.done(format!("{} files in preview/", more.len()));
    files.extend(more);

    let stage = ui.stage("write", "writing outputs");
    let names: Vec<String> = files.iter().map(|(n, _)| n.clone()).collect();
    for (name, bytes) in &files {
        out.write(name, bytes)?;
    }
    let report = json!({
        "hollowface": env!("CARGO_PKG_VERSION"),
        "command": "portrait",
        "inputs": inputs,
        "fit": {
            "reprojection_mean_px": fit.reprojection_mean_px,
            "reprojection_rms_px": fit.reprojection_rms_px,
            "inter_ocular_px": pf.inter_ocular_px,
            "reprojection_mean_relative": fit.reprojection_mean_px / pf.inter_ocular_px,
            "used_landmarks": fit.used_landmarks,
            "camera": { "scale_px_per_mm": fit.camera.scale, "yaw_pitch_roll_degrees": [yaw, pitch, roll], "tx": fit.camera.tx, "ty": fit.camera.ty },
            "shape": fit.shape,
            "expression": fit.expression,
            "rest_expression": pf.rest_expression,
            "shows": shows,
            "iterations": fit.iterations,
        },
        "poses": pf.poses.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>(),
        "weights": weights.report,
        "raster": raster,
        "relief": relief_report,
        "canvas": { "print": print.report, "face_height_mm": face_mm, "target_depth_mm": ratio * face_mm },
        "flat": flat_report,
        "preview": preview_report,
        "files": names,
        "timings_s": { "total": started.elapsed().as_secs_f64() },
        "memory": super::memory::with_peak(memory),
    });
    out.write("report.json", &serde_json::to_vec_pretty(&report)?)?;
    let dir = out.path().display().to_string();
    out.commit()?;
    stage.done(format!("{dir}: {} files", names.len() + 1));
    Ok(report)
}

//! `hollowface relief` and `hollowface demo`: mesh and poses in, a relief folder out.

use super::args::{DemoArgs, ModeArg, ReliefArgs, ReliefTuning};
use super::ui::Ui;
use anyhow::Result;
use hollowface::budget;
use hollowface::heatmap::{ColorScale, heat_map};
use hollowface::heightfield::{GridMeshOptions, RasterOptions, grid_to_mesh, rasterize};
use hollowface::io::image::encode_rgb8;
use hollowface::io::obj::{encode_mtl, encode_obj, load_obj, load_obj_positions};
use hollowface::io::output::OutputSet;
use hollowface::io::{relief_dir, weights as weights_io};
use hollowface::math::{Vec3, rotation};
use hollowface::mesh::{Animation, Pose};
use hollowface::relief::{ReliefMode, ReliefOptions, make_relief, make_relief_owned};
use hollowface::solver::PoissonSolver;
use hollowface::weights::{WeightsOptions, check_weights, solve_weights};
use hollowface::{Error, ErrorKind};
use serde_json::{Value, json};

use std::path::Path;
use std::time::Instant;

/// Where the animation and weights come from.
enum WeightSource {
    Solve,
    Given(Vec<f64>, String),
}

pub fn run_relief(args: &ReliefArgs, ui: &Ui) -> Result<Value> {
    let started = Instant::now();
    let stage = ui.stage("load", "reading meshes");
    let super::clip::Loaded { animation, warnings, pose_files, clip } =
        super::clip::load_animation(args, ui)?;
    ui.warnings(&warnings);
    let explicit_poses = !args.poses.is_empty() || args.clip.pose_sequence.is_some();
    if args.weights.is_some() && explicit_poses && !args.poses_for_preview {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            "--weights and --pose together: the given weights are used and the poses would not be; leave out \
             --weights to solve the weights from the poses, or add --poses-for-preview to keep the poses for the \
             preview only",
        )
        .into());
    }
    let source = match &args.weights {
        Some(path) => {
            let name = path.display().to_string();
            let values = weights_io::decode_weights(
                &hollowface::io::fs::read_text_capped(path, hollowface::io::fs::WEIGHTS_CAP)?,
                &name,
            )?;
            check_weights(&values, animation.rest().vertex_count(), &name)?;
            WeightSource::Given(values, name)
        }
        None if animation.poses().is_empty() => {
            return Err(Error::new(
                ErrorKind::InvalidWeights,
                "no poses and no weights: give at least one --pose POSE.obj, or --weights FILE",
            )
            .into());
        }
        None => WeightSource::Solve,
    };
    let rest = animation.rest();
    stage.done(format!(
        "{}: {} vertices, {} triangles{}; {} pose(s)",
        args.mesh.display(),
        rest.vertex_count(),
        rest.triangle_count(),
        if rest.has_texture() {
            ", textured"
        } else if rest.has_albedo() {
            ", coloured"
        } else {
            ""
        },
        animation.poses().len()
    ));
    let out = OutputSet::folder(&args.output, "relief")?;
    // Absolute paths, so that later commands run from elsewhere find the sources again.
    let absolute = |p: &std::path::Path| {
        std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf()).display().to_string()
    };
    let inputs = json!({
        "mesh": absolute(&args.mesh),
        "poses": pose_files.iter().map(|p| absolute(p)).collect::<Vec<_>>(),
        "weights": args.weights.as_ref().map(|p| absolute(p)),
        "clip": clip,
    });
    let run = Run { inputs, out, started, command: "relief", warnings };
    build(&animation, source, &args.tuning, run, ui, None)
}

pub fn run_demo(args: &DemoArgs, ui: &Ui) -> Result<Value> {
    let started = Instant::now();
    let stage = ui.stage("load", "building the built-in bunny");
    let animation = hollowface::demo::bunny_animation()?;
    stage.done(format!(
        "built-in bunny: {} vertices, {} triangles; head turns of 10°, 20° and 30°",
        animation.rest().vertex_count(),
        animation.rest().triangle_count()
    ));
    let out = OutputSet::folder(&args.output, "demo")?;
    let inputs = json!({ "builtin": "bunny", "mesh": "bunny.obj (built in)", "poses": ["head turn 10°", "head turn 20°", "head turn 30°"], "weights": null });
    let preview = super::preview::options(&args.preview)?;
    let run = Run { inputs, out, started, command: "demo", warnings: Vec::new() };
    build(&animation, WeightSource::Solve, &args.tuning, run, ui, Some((&preview, args.preview.frame_ms)))
}

/// What a run carries from loading to writing.
struct Run {
    inputs: Value,
    out: OutputSet,
    started: Instant,
    command: &'static str,
    warnings: Vec<hollowface::Warning>,
}

fn build(
    animation: &Animation,
    source: WeightSource,
    tuning: &ReliefTuning,
    run: Run,
    ui: &Ui,
    preview: Option<(&hollowface::preview::PreviewOptions, u32)>,
) -> Result<Value> {
    let Run { inputs, mut out, started, command, warnings: mut all_warnings } = run;
    let mut timings = serde_json::Map::new();
    timings.insert("load".into(), json!(started.elapsed().as_secs_f64()));

    let memory = relief_budget(animation, tuning, preview.is_some())?;
    let t = Instant::now();
    let stage = ui.stage("weights", "solving motion weights");
    let (weights, weights_report, residual) = match source {
        WeightSource::Given(values, name) => {
            stage.done(format!("{} weights read from {name}", values.len()));
            (values, json!({ "given": name }), None)
        }
        WeightSource::Solve => {
            let w = solve_weights(animation, &weights_options(&tuning.weights))?;
            stage.done(weights_summary(&w.report));
            ui.warnings(&w.warnings);
            all_warnings.extend(w.warnings);
            (w.values, serde_json::to_value(&w.report)?, Some(w.residual))
        }
    };
    timings.insert("weights".into(), json!(t.elapsed().as_secs_f64()));

    let t = Instant::now();
    let stage = ui.stage("raster", "rasterizing the height field");
    if !tuning.yaw.is_finite() || !tuning.pitch.is_finite() {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            "--yaw and --pitch must be finite angles in degrees",
        )
        .into());
    }
    let view = rotation(Vec3::x(), tuning.pitch.to_radians()) * rotation(Vec3::y(), tuning.yaw.to_radians());
    if !(tuning.fill_gaps.is_finite() && (0.0..=1.0).contains(&tuning.fill_gaps)) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!("--fill-gaps {} must be a fraction of the object's size in [0, 1]", tuning.fill_gaps),
        )
        .into());
    }
    let raster_options = RasterOptions::default()
        .with_resolution(tuning.resolution)
        .with_view_rotation(view)
        .with_max_hole_width(tuning.fill_gaps);
    let (field, raster_report, warnings) = rasterize(animation.rest(), &weights, &raster_options)?;
    let gaps = match raster_report.holes_filled {
        0 => String::new(),
        n => format!(
            "; {n} gap{} in the mesh covered ({} cells; --fill-gaps 0 keeps them)",
            if n == 1 { "" } else { "s" },
            raster_report.hole_cells_filled
        ),
    };
    stage.done(format!(
        "{}×{} cells of {:.4}, {} covered{gaps}",
        raster_report.width, raster_report.height, raster_report.cell_size, raster_report.covered_cells
    ));
    ui.warnings(&warnings);
    all_warnings.extend(warnings);
    timings.insert("raster".into(), json!(t.elapsed().as_secs_f64()));

    let t = Instant::now();
    let stage = ui.stage("relief", "integrating the relief");
    let mode = match tuning.mode {
        ModeArg::Object => ReliefMode::Object,
        ModeArg::Flat => ReliefMode::Flat,
    };
    if !(tuning.tolerance.is_finite() && tuning.tolerance > 0.0 && tuning.tolerance < 1.0) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!("--tolerance {} must be in (0, 1)", tuning.tolerance),
        )
        .into());
    }
    if !tuning.discontinuity_slope.is_finite() || tuning.discontinuity_slope <= 0.0 {
        return Err(Error::new(ErrorKind::InvalidOptions, "--discontinuity-slope must be positive").into());
    }
    let mut options = ReliefOptions::default()
        .with_mode(mode)
        .with_tolerance(tuning.tolerance)
        .with_weight_threshold(tuning.weight_threshold);
    if let Some(path) = &tuning.face_space {
        if !(tuning.alpha.is_finite() && tuning.alpha >= 0.0) {
            return Err(Error::new(ErrorKind::InvalidOptions, "--alpha must be 0 or more").into());
        }
        let space = hollowface::io::face_space::load_face_space(path, tuning.blendshapes.as_deref())?;
        // A source that is itself an instance of the face space (its vertex count, triangles and, after a
        // similarity, its shape) is placed by its vertices; any other face mesh by the search and the fit.
        let placed_vertex = |k: usize| {
            let p = view * animation.rest().positions()[k];
            [p.x, p.y, p.z - raster_report.base_z]
        };
        let rest_placed = || (0..animation.rest().vertex_count()).map(placed_vertex).collect::<Vec<_>>();
        let alignment = if let (Some(file), Some(map_file)) = (&tuning.face_landmarks, &tuning.landmark_map) {
            let name = file.display().to_string();
            let pairs = hollowface::io::landmarks::decode_vertex_landmarks(
                &hollowface::io::fs::read_text(file)?,
                &name,
            )?;
            let map = hollowface::face::align::parse_landmark_map(&hollowface::io::fs::read_text(map_file)?)
                .map_err(|e| Error::new(ErrorKind::Parse, format!("{}: {e}", map_file.display())))?;
            let n = animation.rest().vertex_count();
            if let Some((ib, v)) = pairs.iter().find(|(_, v)| *v >= n) {
                return Err(Error::new(
                    ErrorKind::Parse,
                    format!("{name}: landmark {ib} names vertex {v}, but the mesh has {n} vertices"),
                )
                .into());
            }
            let points = pairs.iter().map(|&(ib, v)| (ib, placed_vertex(v))).collect();
            hollowface::face::Alignment::Landmarks { map, points }
        } else if hollowface::face::place::is_instance(&space, &rest_placed(), animation.rest().triangles()) {
            hollowface::face::Alignment::Correspondence(rest_placed())
        } else {
            hollowface::face::Alignment::Icp
        };
        options.prior = Some(hollowface::face::FacePrior::new(space, tuning.alpha, alignment));
    }
    options.gradient = options.gradient.with_discontinuity_slope(tuning.discontinuity_slope);
    // The relief takes the field (the demo keeps a copy for its flat print); the solver is dropped before
    // the outputs are formed.
    let demo_field = preview.is_some().then(|| field.clone());
    let (relief, relief_report) = make_relief_owned(field, &options, &mut PoissonSolver::new())?;
    let prior_warnings = relief_report.prior.as_ref().map(|p| p.warnings.clone()).unwrap_or_default();
    // The face prior, when given: how it was placed and what it did, so that a run shows it engaged.
    let prior_summary = relief_report.prior.as_ref().map_or(String::new(), |p| {
        let d = &p.deform;
        let pulled = if d.distance_before > 0.0 { 1.0 - d.distance_after / d.distance_before } else { 0.0 };
        format!(
            "; face prior placed by {}, scale {:.3}, over {:.0} % of the surface: distance to the face {:.3} → {:.3} ({:.0} % at α = {}), Laplacian change {:.2}",
            p.alignment,
            p.scale,
            100.0 * p.footprint_of_surface,
            d.distance_before,
            d.distance_after,
            100.0 * pulled,
            d.alpha,
            d.relative_laplacian_change
        )
    });
    stage.done(format!(
        "{} mode, λ in [{:.2}, {:.2}], depth {:.4}, {} jumps flattened ({} steep edges kept); solver {} iterations, residual {:.1e}{prior_summary}",
        mode.name(),
        relief_report.lambda_range[0],
        relief_report.lambda_range[1],
        relief_report.depth,
        relief_report.gradient.discontinuity_edges,
        relief_report.gradient.steep_edges_kept,
        relief_report.solver.iterations,
        relief_report.solver.relative_residual
    ));
    ui.warnings(&prior_warnings);
    all_warnings.extend(prior_warnings);
    timings.insert("relief".into(), json!(t.elapsed().as_secs_f64()));

    let t = Instant::now();
    let stage = ui.stage("write", "writing outputs");
    let options_json = json!({
        "mode": mode.name(),
        "resolution": tuning.resolution,
        "tolerance": tuning.tolerance,
        "discontinuity_slope": tuning.discontinuity_slope,
        "weight_threshold": tuning.weight_threshold,
        "face_space": tuning.face_space.as_ref().map(|p| p.display().to_string()),
        "blendshapes": tuning.blendshapes.as_ref().map(|p| p.display().to_string()),
        "alpha": tuning.face_space.as_ref().map(|_| tuning.alpha),
        "mesh_resolution": tuning.mesh_resolution,
        "yaw_degrees": tuning.yaw,
        "pitch_degrees": tuning.pitch,
    });
    let mut files = relief_dir::encode_relief(&relief, "source", inputs.clone(), options_json.clone())?;
    let g = relief.field.grid;
    let heat_w = heat_map(&g, &relief.field.weight, &relief.field.mask, ColorScale::Sequential, 0.0, 1.0);
    let heat_l = heat_map(&g, &relief.lambda, &relief.field.mask, ColorScale::Diverging, -1.0, 1.0);
    files.push(("heat_w.png".into(), encode_rgb8(&heat_w)?));
    files.push(("heat_lambda.png".into(), encode_rgb8(&heat_l)?));
    let mut residual_map = None;
    if let Some(residual) = &residual {
        // The per-vertex residual on the relief's grid, 0 to RESIDUAL_SCALE of the largest vertex motion.
        let (field, _, _) = rasterize(animation.rest(), residual, &raster_options)?;
        let heat = heat_map(&g, &field.weight, &field.mask, ColorScale::Sequential, 0.0, RESIDUAL_SCALE);
        files.push(("heat_residual.png".into(), encode_rgb8(&heat)?));
        residual_map = Some(heat);
    }
    let mesh =
        grid_to_mesh(&relief.field, &GridMeshOptions::default().with_max_resolution(tuning.mesh_resolution))?;
    let textured = relief.field.albedo.is_some();
    let header = "hollowface relief (heights in the source mesh's units; the object faces +Z)";
    let obj = encode_obj(&mesh, header, textured.then_some(("relief.mtl", "relief")));
    files.push(("relief.obj".into(), obj.into_bytes()));
    if textured {
        files.push(("relief.mtl".into(), encode_mtl("relief", "albedo.png").into_bytes()));
    }
    let header = format!(
        "hollowface motion weights: one per vertex of {}, in vertex order, in [0, 1]\nedit and reuse with: hollowface relief --mesh ... --weights weights.txt",
        inputs["mesh"].as_str().unwrap_or("the mesh")
    );
    files.push(("weights.txt".into(), weights_io::encode_weights(&weights, &header).into_bytes()));
    let mut preview_report = Value::Null;
    let mut print_report = Value::Null;
    let mut flat_report = Value::Null;
    let mut papercraft_report = Value::Null;
    let flat_relief_options = options.clone().with_mode(ReliefMode::Flat);
    if let (Some((options, frame_ms)), Some(field)) = (preview, demo_field) {
        let mut solver = PoissonSolver::new();
        let stage = ui.stage("preview", "rendering the preview");
        let options = options.clone().with_residual_map(residual_map);
        let (more, report) =
            super::preview::relief_preview_files(&relief, Some(animation), &options, frame_ms, "preview/")?;
        stage.done(format!("{} files in preview/", more.len()));
        files.extend(more);
        preview_report = report;
        // The demo also prints: 100 mm tall on the Original Prusa MK4, the paper's thin depth (1/40).
        let stage = ui.stage("print", "fitting the relief to the Prusa MK4");
        let (printer, _) = super::print::printer_of(hollowface::io::profile::find_profile("prusa-mk4")?)?;
        let print_options = hollowface::print::PrintOptions::new(
            hollowface::print::PrintSize::Height(100.0),
            hollowface::print::PrintDepth::Ratio(hollowface::print::PrintOptions::DEFAULT_DEPTH_RATIO),
        );
        let print = hollowface::print::fit_to_printer(&relief, &printer, &print_options, &mut solver)?;
        stage.done(super::print::summary(&print));
        files.push(("bunny_prusa-mk4.stl".into(), hollowface::io::stl::encode_stl(&print.solid)?));
        print_report = serde_json::to_value(&print.report)?;
        // And a flat print on A4: the same bunny with λ = −w, only the turning head raised.
        let stage = ui.stage("flat", "making the flat print on A4");
        let (flat_relief, _) = make_relief(&field, &flat_relief_options, &mut solver)?;
        let flat_tuning = super::args::FlatTuning::with_profiles("a4", "prusa-mk4");
        let flat = super::flat::flat_of(&flat_relief, &flat_tuning)?;
        stage.done(super::flat::summary(&flat));
        for (name, bytes) in super::flat::flat_files(&flat)? {
            files.push((format!("flat/{name}"), bytes));
        }
        flat_report = serde_json::to_value(&flat.report)?;
        // And papercraft: the relief made low-poly (500 faces), 150 mm wide, unfolded on A4.
        let stage = ui.stage("papercraft", "unfolding the relief into nets on A4");
        let paper = super::papercraft::paper("a4")?;
        let tuning = super::args::PapercraftTuning {
            paper: "a4".into(),
            faces: None,
            max_error_mm: None,
            size_mm: None,
            tab_mm: 5.0,
            fold_threshold_deg: 1.0,
            label_mm: 2.0,
            print_and_cut: false,
            min_feature_mm: hollowface::papercraft::MIN_FEATURE_MM,
        };
        let (positions, triangles, mapping, texture) = super::papercraft::relief_mesh(&relief)?;
        let mut craft = hollowface::papercraft::make_papercraft(
            &positions,
            &triangles,
            &mapping,
            &super::papercraft::options(&tuning, &paper, true)?,
        )?;
        super::papercraft::with_guide_card(&mut craft);
        stage.done(super::papercraft::summary(&craft));
        for (name, bytes) in
            super::papercraft::papercraft_files(&craft, texture.as_ref(), "hollowface bunny", false)?
        {
            files.push((format!("papercraft/{name}"), bytes));
        }
        papercraft_report = serde_json::to_value(&craft.report)?;
    }
    let mut names: Vec<String> = files.iter().map(|(n, _)| n.clone()).collect();
    names.push("report.json".into());
    for (name, bytes) in &files {
        out.write(name, bytes)?;
    }
    timings.insert("write".into(), json!(t.elapsed().as_secs_f64()));
    timings.insert("total".into(), json!(started.elapsed().as_secs_f64()));
    let report = json!({
        "hollowface": env!("CARGO_PKG_VERSION"),
        "command": command,
        "inputs": inputs,
        "options": options_json,
        "mesh": {
            "vertex_count": animation.rest().vertex_count(),
            "triangle_count": animation.rest().triangle_count(),
            "degenerate_count": animation.rest().degenerate_count(),
            "has_albedo": animation.rest().has_albedo(),
            "has_texture": animation.rest().has_texture(),
            "pose_count": animation.poses().len(),
        },
        "weights": weights_report,
        "raster": raster_report,
        "relief": relief_report,
        "relief_mesh": { "vertex_count": mesh.vertex_count(), "triangle_count": mesh.triangle_count() },
        "preview": preview_report,
        "print": print_report,
        "flat": flat_report,
        "papercraft": papercraft_report,
        "timings_s": timings,
        "memory": super::memory::with_peak(memory),
        "warnings": all_warnings,
        "output": out.path().display().to_string(),
        "files": names,
    });
    out.write("report.json", &serde_json::to_vec_pretty(&report)?)?;
    let dir = out.path().display().to_string();
    out.commit()?;
    stage.done(format!("{dir}: {} files", names.len()));
    Ok(report)
}

/// The residual at which `heat_residual.png` saturates, relative to the largest vertex motion.
const RESIDUAL_SCALE: f64 = 0.2;

fn weights_options(tuning: &super::args::WeightsTuning) -> WeightsOptions {
    WeightsOptions::default().with_max_parts(tuning.max_parts).with_smoothness(tuning.weight_smoothness)
}

/// The weights stage's line: the parts (model, angles relative to their parent), the residual.
fn weights_summary(report: &hollowface::weights::WeightsReport) -> String {
    let parts: Vec<String> = report
        .parts
        .iter()
        .enumerate()
        .map(|(p, part)| {
            let angles: Vec<String> =
                part.relative_motions.iter().map(|m| format!("{:.1}°", m.angle_degrees)).collect();
            let from = part.parent.map_or("the body".to_string(), |q| format!("part {}", q + 1));
            match part.model {
                hollowface::weights::RegionModel::Rigid => {
                    format!(
                        "part {} ({} moving, rotations {} from {from})",
                        p + 1,
                        part.moving_vertex_count,
                        angles.join(", ")
                    )
                }
                hollowface::weights::RegionModel::Displacement => {
                    format!(
                        "part {} ({} moving, not rigid: w from displacement)",
                        p + 1,
                        part.moving_vertex_count
                    )
                }
            }
        })
        .collect();
    let poses: Vec<String> = report.pose_residuals.iter().map(|r| format!("{r:.2e}")).collect();
    format!(
        "{} pose(s), {}; relative residual {:.2e} (per pose {}), {} moving vertices ({} rounds)",
        report.pose_residuals.len(),
        parts.join(", "),
        report.relative_residual,
        poses.join(", "),
        report.moving_vertex_count,
        report.iterations
    )
}

/// The memory budget of a relief (or the demo) at the asked resolution, checked before the first grid is
/// allocated (`null` when the grid cannot be formed: the raster stage then says why).
fn relief_budget(animation: &Animation, tuning: &ReliefTuning, demo: bool) -> Result<Value> {
    let rest = animation.rest();
    let view = rotation(Vec3::x(), tuning.pitch.to_radians()) * rotation(Vec3::y(), tuning.yaw.to_radians());
    let at = |resolution: usize| {
        let options = RasterOptions::default().with_resolution(resolution).with_view_rotation(view);
        let grid = hollowface::heightfield::raster_grid(rest, &options).ok()?;
        let elements = rest.vertex_count() * (animation.poses().len() + 1) + rest.triangle_count();
        let mesh = elements as u64 * budget::MESH_BYTES_PER_ELEMENT;
        let cells = grid.cell_count();
        let relief = budget::relief_bytes(cells, rest.has_albedo(), tuning.face_space.is_some()) + mesh;
        // The demo keeps the raster for its flat print beside the relief, then prints and previews it.
        let bytes = if demo {
            relief.max(budget::print_bytes(cells, rest.has_albedo(), 0)) + 42 * cells as u64
        } else {
            relief
        };
        Some((grid, bytes))
    };
    if !(tuning.yaw.is_finite() && tuning.pitch.is_finite()) {
        return Ok(Value::Null);
    }
    let Some((grid, bytes)) = at(tuning.resolution) else { return Ok(Value::Null) };
    let half = tuning.resolution / 2;
    let advice = match at(half) {
        Some((_, smaller)) => {
            format!("lower --resolution (at {half} it needs about {})", budget::format_bytes(smaller))
        }
        None => "lower --resolution".to_string(),
    };
    let what =
        format!("{} of {} × {} cells", if demo { "the demo" } else { "a relief" }, grid.width, grid.height);
    super::memory::check_budget(budget::Estimate { bytes, what, advice })
}

/// The animation a relief was made from, read back from its sidecar's `source`, or a note saying why not.
pub fn source_animation(source: &Value) -> (Option<Animation>, Option<String>) {
    if source["builtin"] == "bunny" {
        return (hollowface::demo::bunny_animation().ok(), None);
    }
    if let Some(result) = super::clip::source_animation(source) {
        let note = |e| {
            format!(
                "the source animation could not be read again ({e}); the contact sheet shows the relief only"
            )
        };
        return result.map_or_else(|e| (None, Some(note(e))), |a| (Some(a), None));
    }
    let Some(mesh) = source["mesh"].as_str() else {
        return (
            None,
            Some("the relief does not name its source mesh; the contact sheet shows the relief only".into()),
        );
    };
    let load = || -> hollowface::Result<Animation> {
        let (rest, _) = load_obj(Path::new(mesh))?;
        let mut poses = Vec::new();
        for p in source["poses"].as_array().into_iter().flatten().filter_map(Value::as_str) {
            poses.push(Pose { name: p.to_string(), positions: load_obj_positions(Path::new(p))? });
        }
        Animation::new(rest, poses).map_err(|e| Error::new(ErrorKind::PoseMismatch, e.to_string()))
    };
    match load() {
        Ok(a) => (Some(a), None),
        Err(e) => (
            None,
            Some(format!(
                "the source animation could not be read again ({e}); the contact sheet shows the relief only"
            )),
        ),
    }
}

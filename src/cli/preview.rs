//! `hollowface preview`: a relief folder or a mesh in, PNG frames, a contact sheet and a GIF out.

use super::args::{PreviewArgs, PreviewTuning};
use super::ui::Ui;
use anyhow::Result;
use hollowface::io::gif::GifEncoder;
use hollowface::io::image::encode_rgb8;
use hollowface::io::output::OutputSet;
use hollowface::mesh::Animation;
use hollowface::preview::viewer::{RealSize, ViewerOptions, viewer_scene};
use hollowface::preview::{
    Frame, PreviewOptions, PreviewReport, PreviewSheet, angle_label, parse_angles, preview_mesh_each,
    preview_relief_each, preview_relief_owned,
};
use hollowface::relief::Relief;
use hollowface::render::Projection;
use hollowface::{Error, ErrorKind};
use serde_json::{Value, json};
use std::time::Instant;

/// Named file contents, ready for an [`OutputSet`].
pub type Files = Vec<(String, Vec<u8>)>;

/// The validated preview options.
pub fn options(tuning: &PreviewTuning) -> Result<PreviewOptions> {
    let mut options =
        PreviewOptions::default().with_angles(parse_angles(&tuning.angles)?).with_size(tuning.size);
    if !tuning.view_pitch.is_finite() || tuning.view_pitch.abs() >= 90.0 {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            "--view-pitch must lie strictly between -90 and 90 degrees",
        )
        .into());
    }
    options.pitch_degrees = tuning.view_pitch;
    if !(tuning.hidden_share > 0.0 && tuning.hidden_share < 1.0) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!(
                "--hidden-share {} must lie strictly between 0 and 1 (0.005 is 0.5 %)",
                tuning.hidden_share
            ),
        )
        .into());
    }
    options = options.with_hidden_share(tuning.hidden_share);
    if !(16..=8192).contains(&tuning.size) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!("--size {} must be 16 to 8192 pixels", tuning.size),
        )
        .into());
    }
    if let Some(fov) = tuning.perspective {
        if !(fov > 0.0 && fov < 170.0) {
            return Err(Error::new(
                ErrorKind::InvalidOptions,
                "--perspective needs a field of view between 0 and 170 degrees",
            )
            .into());
        }
        options.projection = Projection::Perspective { fov_degrees: fov };
    }
    options.real_size = real_size(tuning)?;
    Ok(options)
}

/// The print's real size from `--height-mm` or `--width-mm` (100 mm tall by default).
fn real_size(tuning: &PreviewTuning) -> Result<RealSize> {
    let (size, mm) = match (tuning.height_mm, tuning.width_mm) {
        (_, Some(mm)) => (RealSize::WidthMm(mm), mm),
        (Some(mm), None) => (RealSize::HeightMm(mm), mm),
        (None, None) => (RealSize::HeightMm(100.0), 100.0),
    };
    if !(mm.is_finite() && mm > 0.0 && mm <= 100_000.0) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!("--height-mm or --width-mm {mm} must be a length in mm, above 0 and at most 100000"),
        )
        .into());
    }
    Ok(size)
}

/// The viewer page of a relief (before the preview takes it).
pub fn viewer_file(
    relief: &Relief,
    animation: Option<&Animation>,
    options: &PreviewOptions,
) -> Result<Vec<u8>> {
    let occlusion = hollowface::preview::occlusion_onset(&relief.field);
    let viewer_options = ViewerOptions::default().with_size(options.real_size);
    let scene = viewer_scene(relief, animation, Some(&occlusion), &viewer_options)?;
    Ok(hollowface::io::viewer_html::encode_viewer(&scene, "hollowface: walk past the relief")?)
}

/// Renders a relief's preview and returns the files to write (names under `prefix`) and the report.
pub fn relief_preview_files(
    relief: &Relief,
    animation: Option<&Animation>,
    options: &PreviewOptions,
    frame_ms: u32,
    prefix: &str,
) -> Result<(Files, Value)> {
    let mut files = Vec::new();
    let mut put = |name: String, bytes: Vec<u8>| {
        files.push((name, bytes));
        Ok(())
    };
    let viewer = viewer_file(relief, animation, options)?;
    let viewer_bytes = viewer.len();
    put(format!("{prefix}viewer.html"), viewer)?;
    let mut writer = PreviewWriter::new(prefix, "relief", frame_ms, &mut put);
    let sheet = preview_relief_each(relief, animation, options, &mut |f| writer.frame(f))?;
    let mut report = writer.finish(sheet)?;
    report["viewer"] = json!({ "file": format!("{prefix}viewer.html"), "bytes": viewer_bytes });
    files.push((format!("{prefix}preview.json"), serde_json::to_vec_pretty(&report)?));
    Ok((files, report))
}

/// Where a preview's encoded files go as they are made: a name and the file's bytes.
type Put<'a> = &'a mut dyn FnMut(String, Vec<u8>) -> hollowface::Result<()>;

/// Encodes a preview's files as its frames come: each frame's PNG is handed on at once and the frame added
/// to the GIF (which keeps it compressed only), so that no frame's pixels outlive the next render.
struct PreviewWriter<'a> {
    prefix: String,
    stem: &'static str,
    frame_ms: u32,
    put: Put<'a>,
    gif: Option<GifEncoder>,
    names: Vec<String>,
}

impl<'a> PreviewWriter<'a> {
    fn new(prefix: &str, stem: &'static str, frame_ms: u32, put: Put<'a>) -> Self {
        PreviewWriter { prefix: prefix.to_string(), stem, frame_ms, put, gif: None, names: Vec::new() }
    }

    /// The next frame of the sweep: its PNG, and its place in the GIF.
    fn frame(&mut self, frame: Frame) -> hollowface::Result<()> {
        let angle = angle_label(frame.angle_degrees).trim_end_matches('°').replace('.', "_");
        let name = format!("{}{}_{angle}.png", self.prefix, self.stem);
        (self.put)(name.clone(), encode_rgb8(&frame.image)?)?;
        self.names.push(name);
        let gif = match &mut self.gif {
            Some(gif) => gif,
            None => {
                self.gif.insert(GifEncoder::new(frame.image.width, frame.image.height, self.frame_ms, true)?)
            }
        };
        gif.add(&frame.image)
    }

    /// The contact sheet and the GIF; returns the report.
    fn finish(self, sheet: PreviewSheet) -> Result<Value> {
        let gif = self.gif.ok_or_else(|| Error::new(ErrorKind::Internal, "a preview without frames"))?;
        (self.put)(format!("{}contact_sheet.png", self.prefix), encode_rgb8(&sheet.contact_sheet)?)?;
        (self.put)(format!("{}sweep.gif", self.prefix), gif.finish()?)?;
        Ok(json!({ "preview": sheet.report, "frames": self.names }))
    }
}

/// The relief folder's `heat_residual.png` (written when the weights were solved from poses) for the
/// contact sheet, when there is one.
fn with_residual_map(options: PreviewOptions, folder: &std::path::Path) -> Result<PreviewOptions> {
    let path = folder.join("heat_residual.png");
    if !path.is_file() {
        return Ok(options);
    }
    let bytes = hollowface::io::fs::read_capped(&path, hollowface::io::fs::IMAGE_CAP)?;
    let map = hollowface::io::image::decode_png_rgb8(&bytes).map_err(|e| e.context(path.display()))?;
    Ok(options.with_residual_map(Some(map)))
}

pub fn run_preview(args: &PreviewArgs, ui: &Ui) -> Result<Value> {
    let started = Instant::now();
    let options = options(&args.tuning)?;
    let input = &args.input;
    let stage = ui.stage("load", "reading the input");
    let mut memory = Value::Null;
    let mut out = OutputSet::folder(&args.output, "preview")?;
    let mut files = 0;
    let mut put = |name: String, bytes: Vec<u8>| {
        out.write(&name, &bytes)?;
        files += 1;
        Ok(())
    };
    // The frames are encoded and staged as they are rendered, within the render stage.
    let mut report = if input.is_dir() {
        let (relief, sidecar) = hollowface::io::relief_dir::load_relief(input)?;
        let options = with_residual_map(options.clone(), input)?;
        let (animation, note) = super::relief::source_animation(&sidecar.source);
        if let Some(note) = &note {
            ui.warnings(&[hollowface::Warning::new("preview", note.clone())]);
        }
        stage.done(format!(
            "{}: relief {}×{}",
            input.display(),
            relief.field.grid.width,
            relief.field.grid.height
        ));
        let g = relief.field.grid;
        let samples = (options.size * options.supersampling).pow(2);
        let vertices = hollowface::preview::decimated_vertices(&relief.field, &options);
        let colour = relief.field.albedo.is_some();
        let bytes = hollowface::budget::preview_bytes(g.cell_count(), colour, samples, vertices);
        memory = super::memory::check_budget(hollowface::budget::Estimate {
            bytes,
            what: format!("a preview of a relief of {} × {} cells", g.width, g.height),
            advice: "lower --size, or make the relief at a lower --resolution".into(),
        })?;
        let mut viewer = Value::Null;
        if args.tuning.html {
            let stage = ui.stage("viewer", "making the viewer page");
            let page = viewer_file(&relief, animation.as_ref(), &options)?;
            stage.done(format!("viewer.html: {:.1} MB", page.len() as f64 / 1e6));
            viewer = json!({ "file": "viewer.html", "bytes": page.len() });
            put("viewer.html".into(), page)?;
        }
        let stage = ui.stage("render", "rendering and encoding the sweep");
        let mut writer = PreviewWriter::new("", "relief", args.tuning.frame_ms, &mut put);
        let sheet = preview_relief_owned(relief, animation.as_ref(), &options, &mut |f| writer.frame(f))?;
        stage.done(render_summary(&sheet.report));
        let mut report = writer.finish(sheet)?;
        report["viewer"] = viewer;
        report
    } else if input.exists() {
        if args.tuning.html {
            return Err(Error::new(
                ErrorKind::InvalidOptions,
                format!(
                    "--html needs a relief folder (made by `hollowface relief`), not the mesh {}",
                    input.display()
                ),
            )
            .into());
        }
        let is_stl = input.extension().is_some_and(|e| e.eq_ignore_ascii_case("stl"));
        let mesh = if is_stl {
            {
                let bytes = hollowface::io::fs::read_capped(input, hollowface::io::fs::MESH_CAP)?;
                hollowface::io::stl::decode_stl(&bytes, &input.display().to_string())?
            }
        } else if hollowface::io::gltf::is_gltf_path(input) {
            let (scene, warnings) = hollowface::io::gltf::load_gltf(input)?;
            ui.warnings(&warnings);
            scene.mesh(scene.rig.evaluate(None, 0.0))?
        } else {
            let (mesh, warnings) = hollowface::io::obj::load_obj(input)?;
            ui.warnings(&warnings);
            mesh
        };
        stage.done(format!(
            "{}: {} vertices, {} triangles",
            input.display(),
            mesh.vertex_count(),
            mesh.triangle_count()
        ));
        let stage = ui.stage("render", "rendering and encoding the sweep");
        let mut writer = PreviewWriter::new("", "mesh", args.tuning.frame_ms, &mut put);
        let sheet = preview_mesh_each(&mesh, &options, &mut |f| writer.frame(f))?;
        stage.done(render_summary(&sheet.report));
        writer.finish(sheet)?
    } else {
        return Err(Error::new(
            ErrorKind::Io,
            format!("cannot read {}: no such relief folder or mesh file (check the path)", input.display()),
        )
        .into());
    };
    let stage = ui.stage("write", "writing the report and the output folder");
    report["input"] = json!(input.display().to_string());
    report["timings_s"] = json!({ "total": started.elapsed().as_secs_f64() });
    report["memory"] = super::memory::with_peak(memory);
    out.write("preview.json", &serde_json::to_vec_pretty(&report)?)?;
    let dir = out.path().display().to_string();
    out.commit()?;
    stage.done(format!("{dir}: {} files", files + 1));
    Ok(report)
}

/// The one-line summary of a preview.
pub fn render_summary(r: &PreviewReport) -> String {
    let occlusion = r.occlusion.map_or(String::new(), |o| {
        format!(
            "; self-occlusion from {:.1}° (yaw) and {:.1}° (pitch) at one cell, {}% of the area hidden from {:.1}° (yaw) and {:.1}° (pitch), max slope {:.2}",
            o.yaw_onset_degrees,
            o.pitch_onset_degrees,
            o.hidden_share * 100.0,
            o.yaw_area_onset_degrees,
            o.pitch_area_onset_degrees,
            o.max_slope
        )
    });
    format!("{} frames of {}² px, {} triangles{occlusion}", r.angles.len(), r.size, r.triangle_count)
}

//! `hollowface preview`: a relief folder or a mesh in, PNG frames, a contact sheet and a GIF out.

use super::args::{PreviewArgs, PreviewTuning};
use super::ui::Ui;
use anyhow::Result;
use hollowface::io::gif::encode_gif;
use hollowface::io::image::encode_rgb8;
use hollowface::io::output::OutputSet;
use hollowface::mesh::Animation;
use hollowface::preview::{
    Preview, PreviewOptions, angle_label, parse_angles, preview_mesh, preview_relief, preview_relief_owned,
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
    Ok(options)
}

/// Renders a relief's preview and returns the files to write (names under `prefix`) and the report.
pub fn relief_preview_files(
    relief: &Relief,
    animation: Option<&Animation>,
    options: &PreviewOptions,
    frame_ms: u32,
    prefix: &str,
) -> Result<(Files, Value)> {
    let preview = preview_relief(relief, animation, options)?;
    files(preview, frame_ms, prefix, "relief")
}

fn files(preview: Preview, frame_ms: u32, prefix: &str, stem: &str) -> Result<(Files, Value)> {
    let mut files = Vec::new();
    let (angles, images): (Vec<_>, Vec<_>) =
        preview.frames.into_iter().map(|f| (f.angle_degrees, f.image)).unzip();
    let mut names = Vec::new();
    for (angle, image) in angles.iter().zip(&images) {
        let name =
            format!("{prefix}{stem}_{}.png", angle_label(*angle).trim_end_matches('°').replace('.', "_"));
        names.push(name.clone());
        files.push((name, encode_rgb8(image)?));
    }
    files.push((format!("{prefix}contact_sheet.png"), encode_rgb8(&preview.contact_sheet)?));
    files.push((format!("{prefix}sweep.gif"), encode_gif(&images, frame_ms, true)?));
    let report = json!({ "preview": preview.report, "frames": names });
    Ok((files, report))
}

pub fn run_preview(args: &PreviewArgs, ui: &Ui) -> Result<Value> {
    let started = Instant::now();
    let options = options(&args.tuning)?;
    let input = &args.input;
    let stage = ui.stage("load", "reading the input");
    let mut memory = Value::Null;
    let (preview, what) = if input.is_dir() {
        let (relief, sidecar) = hollowface::io::relief_dir::load_relief(input)?;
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
        let bytes = hollowface::budget::preview_bytes(g.cell_count(), relief.field.albedo.is_some(), samples);
        memory = super::memory::check_budget(hollowface::budget::Estimate {
            bytes,
            what: format!("a preview of a relief of {} × {} cells", g.width, g.height),
            advice: "lower --size, or make the relief at a lower --resolution".into(),
        })?;
        let stage = ui.stage("render", "rendering the sweep");
        let preview = preview_relief_owned(relief, animation.as_ref(), &options)?;
        stage.done(render_summary(&preview));
        (preview, "relief")
    } else if input.exists() {
        let is_stl = input.extension().is_some_and(|e| e.eq_ignore_ascii_case("stl"));
        let mesh = if is_stl {
            {
                let bytes = hollowface::io::fs::read_capped(input, hollowface::io::fs::MESH_CAP)?;
                hollowface::io::stl::decode_stl(&bytes, &input.display().to_string())?
            }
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
        let stage = ui.stage("render", "rendering the sweep");
        let preview = preview_mesh(&mesh, &options)?;
        stage.done(render_summary(&preview));
        (preview, "mesh")
    } else {
        return Err(Error::new(
            ErrorKind::Io,
            format!("cannot read {}: no such relief folder or mesh file (check the path)", input.display()),
        )
        .into());
    };
    let mut out = OutputSet::folder(&args.output, "preview")?;
    let stage = ui.stage("write", "encoding frames and the GIF");
    let (files, mut report) = files(preview, args.tuning.frame_ms, "", what)?;
    report["input"] = json!(input.display().to_string());
    report["timings_s"] = json!({ "total": started.elapsed().as_secs_f64() });
    report["memory"] = super::memory::with_peak(memory);
    for (name, bytes) in &files {
        out.write(name, bytes)?;
    }
    out.write("preview.json", &serde_json::to_vec_pretty(&report)?)?;
    let dir = out.path().display().to_string();
    out.commit()?;
    stage.done(format!("{dir}: {} files", files.len() + 1));
    Ok(report)
}

/// The one-line summary of a preview.
pub fn render_summary(preview: &Preview) -> String {
    let r = &preview.report;
    let occlusion = r.occlusion.map_or(String::new(), |o| {
        format!(
            "; self-occlusion from {:.1}° (yaw) and {:.1}° (pitch), max slope {:.2}",
            o.yaw_onset_degrees, o.pitch_onset_degrees, o.max_slope
        )
    });
    format!("{} frames of {}² px, {} triangles{occlusion}", r.angles.len(), r.size, r.triangle_count)
}

//! The rest mesh and example poses of `hollowface relief`: OBJ files, a glTF mesh with its clip, or a frame
//! sequence, with the poses chosen from a clip or a sequence by farthest-point sampling.

use super::args::{ReliefArgs, RestArg};
use super::ui::Ui;
use anyhow::Result;
use hollowface::animation::{Clip, choose_poses};
use hollowface::io::gltf::{GltfScene, is_gltf_path, load_gltf};
use hollowface::io::obj::{load_obj, load_obj_positions};
use hollowface::math::{Real, Vec3};
use hollowface::mesh::{Animation, Pose};
use hollowface::{Error, ErrorKind, Warning};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

/// The default number of example poses chosen from a clip or a sequence.
pub const DEFAULT_POSES: usize = 3;
/// The most candidate poses a clip is sampled at (its key times, or this many evenly spaced times).
pub const MAX_CANDIDATES: usize = 120;
/// A clip's candidates include this many even steps over its range (besides its key times), so that a clip
/// of few keys also offers the poses between them.
pub const EVEN_CANDIDATES: usize = 30;

/// What `relief` loaded: the animation, the warnings, the pose files, and the `clip` entry of the inputs.
pub struct Loaded {
    pub animation: Animation,
    pub warnings: Vec<Warning>,
    pub pose_files: Vec<PathBuf>,
    pub clip: Value,
}

fn options_error(message: impl Into<String>) -> anyhow::Error {
    Error::new(ErrorKind::InvalidOptions, message).into()
}

fn mismatch(e: hollowface::mesh::PoseMismatch) -> anyhow::Error {
    Error::new(ErrorKind::PoseMismatch, e.to_string()).into()
}

/// Loads the rest mesh and the poses the arguments name.
pub fn load_animation(args: &ReliefArgs, ui: &Ui) -> Result<Loaded> {
    let c = &args.clip;
    let gltf = is_gltf_path(&args.mesh);
    if !gltf && (c.animation.is_some() || !c.times.is_empty() || c.rest != RestArg::Bind) {
        return Err(options_error(format!(
            "--animation, --times and --rest need a glTF mesh (.gltf or .glb), and {} is not one",
            args.mesh.display()
        )));
    }
    if c.pose_count.is_some() && !gltf && c.pose_sequence.is_none() {
        return Err(options_error(
            "--poses N chooses poses from a glTF clip or a --pose-sequence; give one of them",
        ));
    }
    if c.pose_count == Some(0) {
        return Err(options_error("--poses must be at least 1"));
    }
    if gltf {
        if !args.poses.is_empty() || c.pose_sequence.is_some() {
            return Err(options_error(
                "a glTF mesh's poses come from its clip (--animation, --times, --poses), not from --pose or --pose-sequence files",
            ));
        }
        return gltf_animation(args, ui);
    }
    let (mesh, warnings) = load_obj(&args.mesh)?;
    if let Some(pattern) = &c.pose_sequence {
        return sequence_animation(mesh, warnings, pattern, c.pose_count.unwrap_or(DEFAULT_POSES), ui);
    }
    let mut poses = Vec::new();
    for path in &args.poses {
        poses.push(Pose { name: path.display().to_string(), positions: load_obj_positions(path)? });
    }
    let animation = Animation::new(mesh, poses).map_err(mismatch)?;
    Ok(Loaded { animation, warnings, pose_files: args.poses.clone(), clip: Value::Null })
}

/// The frames of a sequence, the chosen ones as the poses.
fn sequence_animation(
    mesh: hollowface::mesh::Mesh,
    mut warnings: Vec<Warning>,
    pattern: &str,
    count: usize,
    ui: &Ui,
) -> Result<Loaded> {
    let stage = ui.stage("poses", "reading the frame sequence");
    let files = hollowface::io::frames::list_frames(pattern)?;
    let mut frames = Vec::with_capacity(files.len());
    for file in &files {
        let positions = load_obj_positions(file)?;
        if positions.len() != mesh.vertex_count() {
            let name = file.display().to_string();
            return Err(mismatch(hollowface::mesh::PoseMismatch {
                name,
                expected: mesh.vertex_count(),
                got: positions.len(),
            }));
        }
        frames.push(positions);
    }
    let what = format!("the {} frames of {pattern}", files.len());
    let picked = pick(mesh.positions(), &frames, count, &what, &mut warnings)?;
    let names: Vec<String> = picked.iter().map(|&k| file_name(&files[k])).collect();
    stage.done(format!(
        "{} of {} frames chosen (farthest-point sampling): frames {} ({})",
        picked.len(),
        files.len(),
        picked.iter().map(|k| k.to_string()).collect::<Vec<_>>().join(", "),
        names.join(", ")
    ));
    let clip = json!({
        "kind": "sequence",
        "pattern": pattern,
        "frame_count": files.len(),
        "chosen_by": "farthest-point sampling",
        "frames": picked,
        "files": names,
    });
    let pose_files: Vec<PathBuf> = picked.iter().map(|&k| files[k].clone()).collect();
    let poses = picked
        .iter()
        .zip(&pose_files)
        .map(|(&k, f)| Pose { name: f.display().to_string(), positions: std::mem::take(&mut frames[k]) })
        .collect();
    let animation = Animation::new(mesh, poses).map_err(mismatch)?;
    Ok(Loaded { animation, warnings, pose_files, clip })
}

fn file_name(path: &Path) -> String {
    path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
}

/// Farthest-point sampling of `count` candidates, returned in candidate order; an error when none moves.
fn pick(
    rest: &[Vec3],
    candidates: &[Vec<Vec3>],
    count: usize,
    what: &str,
    warnings: &mut Vec<Warning>,
) -> Result<Vec<usize>> {
    let choice = choose_poses(rest, candidates, count);
    if !choice.picked.is_empty() && choice.picked.len() < count {
        let message = format!(
            "{what} hold only {} distinct pose(s) besides the rest pose, so {} of the {count} asked for are used",
            choice.picked.len(),
            choice.picked.len()
        );
        warnings.push(Warning::new("poses", message));
    }
    if choice.picked.is_empty() {
        return Err(Error::new(
            ErrorKind::PoseMismatch,
            format!("{what} do not move the mesh: every one equals the rest pose; choose a clip or frames that move"),
        )
        .into());
    }
    let mut picked = choice.picked;
    picked.sort_unstable();
    Ok(picked)
}

/// The rest mesh and poses of a glTF file's clip.
fn gltf_animation(args: &ReliefArgs, ui: &Ui) -> Result<Loaded> {
    let (scene, mut warnings) = load_gltf(&args.mesh)?;
    let c = &args.clip;
    if scene.rig.clips.is_empty() && c.animation.is_none() && args.weights.is_some() {
        let rest = scene.mesh(scene.rig.evaluate(None, 0.0))?;
        let animation = Animation::new(rest, Vec::new()).map_err(mismatch)?;
        return Ok(Loaded { animation, warnings, pose_files: Vec::new(), clip: json!({ "kind": "gltf" }) });
    }
    let stage = ui.stage("poses", "evaluating the glTF clip");
    let clip = scene.clip(c.animation.as_deref())?;
    let index = scene.rig.clips.iter().position(|k| std::ptr::eq(k, clip)).unwrap_or(0);
    let (times, chosen_by, candidates) = if c.times.is_empty() {
        let (times, n) = choose_times(
            &scene,
            clip,
            (c.rest, c.pose_count.unwrap_or(DEFAULT_POSES)),
            &args.mesh,
            &mut warnings,
        )?;
        (times, "farthest-point sampling", n)
    } else {
        check_times(&c.times, clip, &args.mesh)?;
        (c.times.clone(), "--times", c.times.len())
    };
    let animation = evaluate(&scene, clip, c.rest, &times, &args.mesh)?;
    let shown: Vec<String> = times.iter().map(|t| format!("{t:.3} s")).collect();
    stage.done(format!(
        "clip `{}` ({:.3} to {:.3} s, {} channels): poses at {} (by {chosen_by}{}), rest: {}",
        clip.name,
        clip.range().0,
        clip.range().1,
        clip.channels.len(),
        shown.join(", "),
        if candidates > times.len() { format!(" of {candidates} candidates") } else { String::new() },
        rest_name(c.rest)
    ));
    let clip_json = json!({
        "kind": "gltf",
        "animation": clip.name,
        "animation_index": index,
        "range_s": [clip.range().0, clip.range().1],
        "rest": rest_name(c.rest),
        "chosen_by": chosen_by,
        "candidates": candidates,
        "times_s": times,
    });
    Ok(Loaded { animation, warnings, pose_files: Vec::new(), clip: clip_json })
}

fn rest_name(rest: RestArg) -> &'static str {
    match rest {
        RestArg::Bind => "bind",
        RestArg::First => "first",
    }
}

/// The rest pose's positions.
fn rest_positions(scene: &GltfScene, clip: &Clip, rest: RestArg) -> Vec<Vec3> {
    match rest {
        RestArg::Bind => scene.rig.evaluate(None, 0.0),
        RestArg::First => scene.rig.evaluate(Some(clip), clip.range().0),
    }
}

/// The rest mesh and the poses at `times`.
fn evaluate(scene: &GltfScene, clip: &Clip, rest: RestArg, times: &[Real], path: &Path) -> Result<Animation> {
    let rest = scene.mesh(rest_positions(scene, clip, rest))?;
    let poses = times
        .iter()
        .map(|&t| Pose {
            name: format!("{} `{}` at {t:.3} s", path.display(), clip.name),
            positions: scene.rig.evaluate(Some(clip), t),
        })
        .collect();
    Animation::new(rest, poses).map_err(mismatch)
}

/// Times inside the clip's range, or an error naming the range.
fn check_times(times: &[Real], clip: &Clip, path: &Path) -> Result<()> {
    let (lo, hi) = clip.range();
    if let Some(t) = times.iter().find(|t| !(t.is_finite() && **t >= lo - 1e-9 && **t <= hi + 1e-9)) {
        return Err(options_error(format!(
            "--times {t}: the clip `{}` of {} runs from {lo} to {hi} s; give times inside it",
            clip.name,
            path.display()
        )));
    }
    Ok(())
}

/// The candidate times of a clip (its key times and [`EVEN_CANDIDATES`] + 1 evenly spaced times, or
/// [`MAX_CANDIDATES`] evenly spaced ones where that makes more) and the `count` chosen by farthest-point
/// sampling, in time order; also the number of candidates.
fn choose_times(
    scene: &GltfScene,
    clip: &Clip,
    (rest, count): (RestArg, usize),
    path: &Path,
    warnings: &mut Vec<Warning>,
) -> Result<(Vec<Real>, usize)> {
    let mut times = clip.key_times();
    let (lo, hi) = clip.range();
    times.extend((0..=EVEN_CANDIDATES).map(|i| lo + (hi - lo) * i as Real / EVEN_CANDIDATES as Real));
    times.sort_by(Real::total_cmp);
    times.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * (1.0 + b.abs()));
    if times.len() > MAX_CANDIDATES {
        times =
            (0..MAX_CANDIDATES).map(|i| lo + (hi - lo) * i as Real / (MAX_CANDIDATES - 1) as Real).collect();
    }
    let rest_positions = rest_positions(scene, clip, rest);
    let candidates: Vec<Vec<Vec3>> = times.iter().map(|&t| scene.rig.evaluate(Some(clip), t)).collect();
    let what = format!("the poses of the clip `{}` of {}", clip.name, path.display());
    let picked = pick(&rest_positions, &candidates, count, &what, warnings)?;
    Ok((picked.iter().map(|&k| times[k]).collect(), times.len()))
}

/// The animation a relief's sidecar names as a glTF clip (`source.clip.kind == "gltf"`), or `None` for
/// other sources.
pub fn source_animation(source: &Value) -> Option<hollowface::Result<Animation>> {
    if source["clip"]["kind"] != "gltf" {
        return None;
    }
    let mesh = Path::new(source["mesh"].as_str()?);
    let load = || -> hollowface::Result<Animation> {
        let (scene, _) = load_gltf(mesh)?;
        let rest = if source["clip"]["rest"] == "first" { RestArg::First } else { RestArg::Bind };
        let times: Vec<Real> =
            source["clip"]["times_s"].as_array().into_iter().flatten().filter_map(Value::as_f64).collect();
        let Some(index) = source["clip"]["animation_index"].as_u64() else {
            let rest = scene.mesh(scene.rig.evaluate(None, 0.0))?;
            return Animation::new(rest, Vec::new())
                .map_err(|e| Error::new(ErrorKind::PoseMismatch, e.to_string()));
        };
        let clip = scene.clip(Some(&index.to_string()))?;
        evaluate(&scene, clip, rest, &times, mesh).map_err(|e| Error::new(ErrorKind::Parse, e.to_string()))
    };
    Some(load())
}

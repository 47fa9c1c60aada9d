//! `hollowface face-space`: inspect, convert, or write a face of a face space.

use super::args::FaceSpaceArgs;
use super::ui::Ui;
use anyhow::Result;
use hollowface::face::{Expression, FaceSpace};
use hollowface::io::face_space::{encode_face_space, load_face_space};
use hollowface::io::output::OutputSet;
use hollowface::{Error, ErrorKind};
use serde_json::{Value, json};

/// Parses `KEY=VALUE`.
fn pair<'a>(text: &'a str, flag: &str) -> Result<(&'a str, f64)> {
    let bad =
        || Error::new(ErrorKind::InvalidOptions, format!("{flag} `{text}` is not KEY=VALUE with a number"));
    let (k, v) = text.split_once('=').ok_or_else(bad)?;
    let v: f64 = v.trim().parse().map_err(|_| bad())?;
    if !v.is_finite() {
        return Err(bad().into());
    }
    Ok((k.trim(), v))
}

/// The expression names of a face space.
fn expression_names(fs: &FaceSpace) -> Vec<String> {
    match &fs.expression {
        Some(Expression::Blendshapes(b)) => b.iter().map(|s| s.name.clone()).collect(),
        Some(Expression::Pca(p)) => (0..p.num_components()).map(|k| format!("{k}")).collect(),
        None => Vec::new(),
    }
}

/// A flag that names the same coefficient or expression twice: an error, not the last one silently kept.
fn repeated(flag: &str, what: &str) -> anyhow::Error {
    Error::new(
        ErrorKind::InvalidOptions,
        format!(
            "{flag} names `{what}` twice: give each once, with the weight you want (weights are not added up)"
        ),
    )
    .into()
}

/// The face of `--coefficient` and `--expression` flags (each coefficient and expression at most once).
pub fn face_of(fs: &FaceSpace, coefficients: &[String], expressions: &[String]) -> Result<Vec<[f64; 3]>> {
    let mut alpha = vec![0.0; fs.num_components()];
    let mut set_alpha = vec![false; alpha.len()];
    for c in coefficients {
        let (k, v) = pair(c, "--coefficient")?;
        let k: usize = k.parse().ok().filter(|&k| k < alpha.len()).ok_or_else(|| {
            Error::new(
                ErrorKind::InvalidOptions,
                format!("--coefficient `{c}`: the index must be 0 to {}", alpha.len().saturating_sub(1)),
            )
        })?;
        if std::mem::replace(&mut set_alpha[k], true) {
            return Err(repeated("--coefficient", &k.to_string()));
        }
        alpha[k] = v;
    }
    let names = expression_names(fs);
    let mut beta = vec![0.0; names.len()];
    let mut set_beta = vec![false; names.len()];
    for e in expressions {
        let (name, v) = pair(e, "--expression")?;
        let k = names
            .iter()
            .position(|n| n == name)
            .or_else(|| name.parse().ok().filter(|&k: &usize| k < names.len()));
        let k = k.ok_or_else(|| {
            Error::new(
                ErrorKind::InvalidOptions,
                if names.is_empty() {
                    format!("--expression `{e}`: the face space has no expressions (give --blendshapes)")
                } else {
                    format!("--expression `{e}`: use one of {}", names.join(", "))
                },
            )
        })?;
        if std::mem::replace(&mut set_beta[k], true) {
            return Err(repeated("--expression", &names[k]));
        }
        beta[k] = v;
    }
    Ok(fs.instance(&alpha, &beta).map_err(|e| Error::new(ErrorKind::InvalidOptions, e.to_string()))?)
}

/// One output file, staged and ready to commit.
fn single(path: &std::path::Path, bytes: &[u8]) -> Result<OutputSet> {
    let Some(name) = path.file_name().map(|n| n.to_string_lossy().into_owned()) else {
        return Err(
            Error::new(ErrorKind::InvalidOptions, format!("{}: give a file name", path.display())).into()
        );
    };
    let mut set = OutputSet::single(path)?;
    set.write(&name, bytes)?;
    Ok(set)
}

pub fn run_face_space(args: &FaceSpaceArgs, ui: &Ui) -> Result<Value> {
    let fs = load_face_space(&args.input, args.blendshapes.as_deref())?;
    let names = expression_names(&fs);
    let summary = json!({
        "vertices": fs.vertex_count(),
        "triangles": fs.triangles.len(),
        "shape_components": fs.num_components(),
        "expressions": names,
        "landmarks": fs.landmarks.as_ref().map(|l| l.len()).unwrap_or(0),
        "texture_coordinates": fs.texcoords.is_some(),
        "orthonormality_error": fs.orthonormality_error(),
    });
    if !ui.quiet {
        super::ui::outln!(
            "{}: {} vertices, {} triangles, {} shape components, {} expressions{}",
            args.input.display(),
            fs.vertex_count(),
            fs.triangles.len(),
            fs.num_components(),
            names.len(),
            if names.is_empty() { String::new() } else { format!(" ({})", names.join(", ")) }
        );
    }
    let mut written = Vec::new();
    let mut sets = Vec::new();
    if let Some(obj) = &args.obj {
        let face = face_of(&fs, &args.coefficients, &args.expressions)?;
        let text = hollowface::face::space::write_obj(&face, None, &fs.triangles);
        sets.push(single(obj, text.as_bytes())?);
        written.push(obj.display().to_string());
    } else if !args.coefficients.is_empty() || !args.expressions.is_empty() {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            "--coefficient and --expression shape the face written by --obj: give --obj FACE.obj",
        )
        .into());
    }
    if let Some(out) = &args.output {
        let name = out.display().to_string();
        sets.push(single(out, &encode_face_space(&fs, &name)?)?);
        written.push(name);
    }
    // Both files are complete before either replaces an earlier one.
    for set in sets {
        set.commit()?;
    }
    if !ui.quiet {
        for w in &written {
            super::ui::outln!("wrote {w}");
        }
    }
    Ok(json!({ "face_space": summary, "files": written }))
}

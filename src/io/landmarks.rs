//! Face landmark files: the iBUG `.pts` format (the format of eos and the iBUG 300-W datasets) and a plain
//! JSON list.
//!
//! `.pts`:
//! ```text
//! version: 1
//! n_points: 68
//! {
//! 186.850 178.792
//! …
//! }
//! ```
//! Points are `x y` in pixels (x to the right, y down from the top-left of the image), in the iBUG 68-point
//! order. The JSON form is `[[x, y], …]` or `{"points": [[x, y], …]}`.

use crate::error::{Error, ErrorKind, Result};

/// Parses landmarks; `name` names the file in messages. The format is told from the text (`{`/`[` first
/// for JSON, else `.pts`).
pub fn decode_landmarks(text: &str, name: &str) -> Result<Vec<[f64; 2]>> {
    let trimmed = text.trim_start();
    let points = if trimmed.starts_with('[') || (trimmed.starts_with('{') && trimmed.contains("\"points\"")) {
        decode_json(trimmed, name)?
    } else {
        decode_pts(text, name)?
    };
    for (k, p) in points.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(Error::new(
                ErrorKind::Parse,
                format!("{name}: point {} is not a finite number", k + 1),
            ));
        }
    }
    Ok(points)
}

fn decode_json(text: &str, name: &str) -> Result<Vec<[f64; 2]>> {
    #[derive(serde::Deserialize)]
    #[serde(untagged)]
    enum Form {
        List(Vec<[f64; 2]>),
        Object { points: Vec<[f64; 2]> },
    }
    let form: Form = serde_json::from_str(text).map_err(|e| {
        Error::with_source(ErrorKind::Parse, format!("{name}: not a JSON list of [x, y] points"), e)
    })?;
    Ok(match form {
        Form::List(p) | Form::Object { points: p } => p,
    })
}

fn decode_pts(text: &str, name: &str) -> Result<Vec<[f64; 2]>> {
    let bad = |line: usize, why: String| Error::new(ErrorKind::Parse, format!("{name}: line {line}: {why}"));
    let mut declared: Option<usize> = None;
    let mut points = Vec::new();
    let mut open = false;
    let mut closed = false;
    for (k, raw) in text.lines().enumerate() {
        let line_no = k + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with("//") || line.starts_with('#') {
            continue;
        }
        if closed {
            return Err(bad(line_no, "text after the closing `}`".into()));
        }
        if !open {
            if let Some(v) = line.strip_prefix("n_points:") {
                let n = v
                    .trim()
                    .parse::<usize>()
                    .map_err(|_| bad(line_no, format!("`{}` is not a point count", v.trim())))?;
                declared = Some(n);
            } else if line.starts_with("version:") {
                // Any version: the layout has not changed.
            } else if line == "{" {
                open = true;
            } else {
                return Err(bad(
                    line_no,
                    format!("expected `version:`, `n_points:` or `{{`, found `{line}`"),
                ));
            }
            continue;
        }
        if line == "}" {
            closed = true;
            continue;
        }
        let mut it = line.split_whitespace().map(str::parse::<f64>);
        match (it.next(), it.next(), it.next()) {
            (Some(Ok(x)), Some(Ok(y)), None) => points.push([x, y]),
            _ => return Err(bad(line_no, format!("expected two numbers `x y`, found `{line}`"))),
        }
    }
    if !open {
        return Err(Error::new(
            ErrorKind::Parse,
            format!("{name}: not a .pts file (no `{{` line opens the points)"),
        ));
    }
    if !closed {
        return Err(Error::new(ErrorKind::Parse, format!("{name}: the points are not closed by `}}`")));
    }
    if let Some(n) = declared
        && n != points.len()
    {
        return Err(Error::new(
            ErrorKind::Parse,
            format!("{name}: n_points says {n} but the file has {} points", points.len()),
        ));
    }
    Ok(points)
}

/// Parses landmarks on a mesh: one `IBUG VERTEX` pair per line (the iBUG number 1 to 68 and the 0-based
/// index of the mesh vertex at that landmark), `#` comments; `name` names the file in messages.
pub fn decode_vertex_landmarks(text: &str, name: &str) -> Result<Vec<(u32, usize)>> {
    let mut out = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut it = line.split_whitespace();
        match (it.next().map(str::parse::<u32>), it.next().map(str::parse::<usize>), it.next()) {
            (Some(Ok(n)), Some(Ok(v)), None) if (1..=68).contains(&n) => out.push((n, v)),
            _ => {
                return Err(Error::new(
                    ErrorKind::Parse,
                    format!(
                        "{name}: line {}: expected `IBUG VERTEX` (an iBUG number 1 to 68 and a vertex index), found `{line}`",
                        k + 1
                    ),
                ));
            }
        }
    }
    if out.is_empty() {
        return Err(Error::new(ErrorKind::Parse, format!("{name}: no landmarks")));
    }
    Ok(out)
}

/// Writes landmarks in the `.pts` format.
pub fn encode_pts(points: &[[f64; 2]]) -> String {
    let mut s = format!("version: 1\nn_points: {}\n{{\n", points.len());
    for p in points {
        s.push_str(&format!("{:.3} {:.3}\n", p[0], p[1]));
    }
    s.push_str("}\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pts_and_json_read_the_same_points() {
        let pts = "version: 1\nn_points: 3\n{\n1.5 2\n3 4.25\n5 6\n}\n";
        let a = decode_landmarks(pts, "a.pts").unwrap();
        assert_eq!(a, vec![[1.5, 2.0], [3.0, 4.25], [5.0, 6.0]]);
        assert_eq!(decode_landmarks("[[1.5, 2], [3, 4.25], [5, 6]]", "a.json").unwrap(), a);
        assert_eq!(decode_landmarks("{\"points\": [[1.5, 2], [3, 4.25], [5, 6]]}", "a.json").unwrap(), a);
        assert_eq!(decode_landmarks(&encode_pts(&a), "b.pts").unwrap(), a);
    }

    #[test]
    fn vertex_landmarks_pair_ibug_numbers_with_vertices() {
        let l = decode_vertex_landmarks("# nose tip\n31 114\n 9 33 \n", "l.txt").unwrap();
        assert_eq!(l, vec![(31, 114), (9, 33)]);
        let e = decode_vertex_landmarks("69 1\n", "l.txt").unwrap_err().to_string();
        assert!(e.contains("l.txt: line 1"), "{e}");
        assert!(decode_vertex_landmarks("# nothing\n", "l.txt").is_err());
    }

    #[test]
    fn bad_files_say_what_is_wrong() {
        let check = |text: &str, needle: &str| {
            let e = decode_landmarks(text, "x.pts").unwrap_err().to_string();
            assert!(e.contains("x.pts") && e.contains(needle), "`{e}` lacks `{needle}`");
        };
        check("version: 1\nn_points: 3\n{\n1 2\n3 4\n}\n", "n_points says 3 but the file has 2");
        check("version: 1\nn_points: 1\n{\n1 2 3\n}\n", "line 4");
        check("version: 1\nn_points: 1\n{\n1 x\n}\n", "two numbers");
        check("version: 1\nn_points: 1\n{\n1 2\n", "not closed");
        check("hello", "expected `version:`");
        check("[[1, 2], [3]]", "JSON");
        check("version: 1\nn_points: 1\n{\nNaN 2\n}\n", "finite");
    }
}

//! Frame sequences: the files a pattern (`frames/walk_*.obj`) or a folder names, in natural order.
//!
//! A pattern's wildcards (`*`: any run of characters, `?`: one character) are allowed in its last part,
//! the file name, only; a folder stands for every `.obj` file in it. Files are sorted in natural order:
//! runs of digits compare as numbers, so `walk_2.obj` comes before `walk_10.obj`.

use crate::{Error, ErrorKind, Result};
use std::cmp::Ordering;
use std::path::{Path, PathBuf};

/// The regular files that `pattern` names, in natural order, or an error when there are none.
pub fn list_frames(pattern: &str) -> Result<Vec<PathBuf>> {
    let path = Path::new(pattern);
    let bad = |message: String| {
        Error::new(ErrorKind::InvalidOptions, format!("--pose-sequence {pattern}: {message}"))
    };
    let (dir, name_pattern) = if path.is_dir() {
        (path.to_path_buf(), "*.obj".to_string())
    } else {
        let name =
            path.file_name().and_then(|n| n.to_str()).ok_or_else(|| bad("no file name to match".into()))?;
        let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        if dir.to_string_lossy().contains(['*', '?']) {
            return Err(bad("wildcards are allowed in the file name only, not in its folder".into()));
        }
        (dir.to_path_buf(), name.to_string())
    };
    let entries = std::fs::read_dir(&dir)
        .map_err(|e| bad(format!("the folder {} cannot be read ({e})", dir.display())))?;
    let mut files: Vec<(String, PathBuf)> = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let is_file =
            entry.file_type().is_ok_and(|t| t.is_file() || t.is_symlink()) && entry.path().is_file();
        if is_file && wildcard_match(&name_pattern.to_lowercase(), &name.to_lowercase()) {
            files.push((name, entry.path()));
        }
    }
    if files.is_empty() {
        return Err(bad(format!("no file in {} matches `{name_pattern}`", dir.display())));
    }
    files.sort_by(|a, b| natural_cmp(&a.0, &b.0));
    Ok(files.into_iter().map(|(_, p)| p).collect())
}

/// True when `name` matches `pattern` (`*`: any run, `?`: one character), by greedy matching with
/// backtracking to the last `*` (linear for patterns with one `*`).
pub fn wildcard_match(pattern: &str, name: &str) -> bool {
    let (p, n): (Vec<char>, Vec<char>) = (pattern.chars().collect(), name.chars().collect());
    let (mut i, mut j) = (0, 0);
    let mut star: Option<(usize, usize)> = None;
    while j < n.len() {
        if i < p.len() && (p[i] == '?' || p[i] == n[j]) {
            i += 1;
            j += 1;
        } else if i < p.len() && p[i] == '*' {
            star = Some((i, j));
            i += 1;
        } else if let Some((si, sj)) = star {
            i = si + 1;
            j = sj + 1;
            star = Some((si, sj + 1));
        } else {
            return false;
        }
    }
    p[i..].iter().all(|&c| c == '*')
}

/// Natural order: digit runs compare as numbers (then by length, so `01` after `1`), other characters as
/// they are; equal keys fall back to plain order.
pub fn natural_cmp(a: &str, b: &str) -> Ordering {
    let (mut x, mut y) = (a.as_bytes(), b.as_bytes());
    while let (Some(&c), Some(&d)) = (x.first(), y.first()) {
        let order = if c.is_ascii_digit() && d.is_ascii_digit() {
            let (dx, dy) = (digit_run(x), digit_run(y));
            let (nx, ny) = (trim_zeros(&x[..dx]), trim_zeros(&y[..dy]));
            let o = nx.len().cmp(&ny.len()).then(nx.cmp(ny)).then(dx.cmp(&dy));
            (x, y) = (&x[dx..], &y[dy..]);
            o
        } else {
            (x, y) = (&x[1..], &y[1..]);
            c.cmp(&d)
        };
        if order != Ordering::Equal {
            return order;
        }
    }
    x.len().cmp(&y.len()).then_with(|| a.cmp(b))
}

fn digit_run(s: &[u8]) -> usize {
    s.iter().take_while(|c| c.is_ascii_digit()).count()
}

fn trim_zeros(s: &[u8]) -> &[u8] {
    let zeros = s.iter().take_while(|&&c| c == b'0').count();
    &s[zeros..]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn natural_order() {
        let mut names = vec!["walk_10.obj", "walk_2.obj", "walk_1.obj", "walk_02.obj", "run_3.obj"];
        names.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(names, vec!["run_3.obj", "walk_1.obj", "walk_2.obj", "walk_02.obj", "walk_10.obj"]);
    }

    #[test]
    fn wildcards() {
        assert!(wildcard_match("walk_*.obj", "walk_12.obj"));
        assert!(wildcard_match("*", "anything"));
        assert!(wildcard_match("f?.obj", "f1.obj"));
        assert!(!wildcard_match("f?.obj", "f12.obj"));
        assert!(!wildcard_match("walk_*.obj", "walk_12.obj.bak"));
        assert!(wildcard_match("a*b*c", "axxbyyc"));
    }
}

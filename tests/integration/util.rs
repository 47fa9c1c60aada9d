//! Shared helpers: the shared test data, temporary folders, running the binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The shared test data folder (`../shared/data` beside the repository, or `$HOLLOWFACE_SHARED_DATA`),
/// or `None` with a printed reason, so that tests which need it skip on a fresh clone.
pub fn shared_data(test: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("HOLLOWFACE_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join("shared").join("data"));
    if dir.join("bunny").join("bunny.obj").is_file() {
        Some(dir)
    } else {
        eprintln!(
            "skipping {test}: the shared test data is absent ({} has no bunny/bunny.obj)",
            dir.display()
        );
        None
    }
}

/// A fresh temporary folder, removed when dropped.
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn new(name: &str) -> TempDir {
        use std::sync::atomic::{AtomicUsize, Ordering};
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::SeqCst);
        let dir = std::env::temp_dir().join(format!("hollowface-test-{}-{name}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }

    pub fn path(&self) -> &Path {
        &self.0
    }

    pub fn join(&self, p: &str) -> PathBuf {
        self.0.join(p)
    }

    /// Every file below the folder, as sorted relative paths.
    pub fn files(&self) -> Vec<String> {
        fn walk(base: &Path, dir: &Path, out: &mut Vec<String>) {
            for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
                let p = entry.path();
                if p.is_dir() {
                    walk(base, &p, out);
                } else {
                    out.push(p.strip_prefix(base).unwrap().display().to_string());
                }
            }
        }
        let mut out = Vec::new();
        walk(&self.0, &self.0, &mut out);
        out.sort();
        out
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs the `hollowface` binary in a folder.
pub fn hollowface(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hollowface")).current_dir(dir).args(args).output().unwrap()
}

/// Runs admesh on an STL and checks it reports no open edge, no disconnected or reversed facet, one part.
/// Skips (saying so) when admesh is not installed; `.ci/run` installs it.
pub fn check_admesh(stl: &Path) {
    let Ok(out) = Command::new("admesh").arg(stl).output() else {
        eprintln!(
            "skipping the admesh check of {}: admesh is not installed (apt-get install admesh)",
            stl.display()
        );
        return;
    };
    let text = String::from_utf8_lossy(&out.stdout);
    let value = |label: &str| -> i64 {
        let line = text
            .lines()
            .find(|l| l.contains(label))
            .unwrap_or_else(|| panic!("admesh printed no `{label}`:\n{text}"));
        // "Label : original final" or "Label : value   Other : value": the first number after the colon.
        line.split(':')
            .nth(1)
            .and_then(|r| r.split_whitespace().next())
            .and_then(|v| v.parse().ok())
            .unwrap_or(-1)
    };
    assert!(out.status.success(), "admesh failed on {}:\n{text}", stl.display());
    assert_eq!(value("Total disconnected facets"), 0, "{text}");
    assert_eq!(value("Facets with 1 disconnected edge"), 0, "{text}");
    assert_eq!(value("Facets reversed"), 0, "{text}");
    assert_eq!(value("Backwards edges"), 0, "{text}");
    assert_eq!(value("Degenerate facets"), 0, "{text}");
    assert_eq!(value("Number of parts"), 1, "{text}");
}

/// A small demo relief (96 cells, 32 mm, one view) written to `tmp/d`, for the commands that print it.
pub fn small_relief(tmp: &TempDir) {
    let out = hollowface(
        tmp.path(),
        &["demo", "-q", "--resolution", "96", "--size", "32", "--angles", "0", "-o", "d"],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

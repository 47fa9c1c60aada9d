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

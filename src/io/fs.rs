//! File-system helpers: reads with clear messages, and writes that never leave a half-written file.

use crate::error::{Error, ErrorKind, Result};
use std::path::{Path, PathBuf};

/// Reads a whole file; the error names the file and the reason.
pub fn read(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| {
        let hint = match e.kind() {
            std::io::ErrorKind::NotFound => " (check the path)",
            std::io::ErrorKind::PermissionDenied => " (check the file's permissions)",
            _ => "",
        };
        Error::new(ErrorKind::Io, format!("cannot read {}: {e}{hint}", path.display()))
    })
}

/// Reads a whole file as UTF-8 text.
pub fn read_text(path: &Path) -> Result<String> {
    String::from_utf8(read(path)?)
        .map_err(|_| Error::new(ErrorKind::Parse, format!("{}: not a text file", path.display())))
}

/// Writes files into an output folder atomically, and removes what it wrote if it is dropped before
/// [`OutputDir::commit`].
///
/// Each file goes to a temporary name first and is renamed when complete, so a failed run never leaves a
/// half-written file, nor replaces a good one from an earlier run.
#[derive(Debug)]
pub struct OutputDir {
    root: PathBuf,
    /// The folders this writer created, innermost first, removed again if nothing is committed.
    created: Vec<PathBuf>,
    written: Vec<PathBuf>,
    committed: bool,
}

impl OutputDir {
    /// Creates the folder (and its parents) if needed; the error says why it cannot be written.
    pub fn create(root: &Path) -> Result<OutputDir> {
        if root.exists() && !root.is_dir() {
            return Err(Error::new(
                ErrorKind::Io,
                format!("cannot write to {}: it exists and is not a folder", root.display()),
            ));
        }
        let created: Vec<PathBuf> = root
            .ancestors()
            .take_while(|a| !a.as_os_str().is_empty() && !a.exists())
            .map(Path::to_path_buf)
            .collect();
        std::fs::create_dir_all(root).map_err(|e| {
            Error::new(ErrorKind::Io, format!("cannot create the output folder {}: {e}", root.display()))
        })?;
        let out = OutputDir { root: root.to_path_buf(), created, written: Vec::new(), committed: false };
        // Probe that the folder is writable before any work is written.
        let probe = root.join(".hollowface-write-test");
        std::fs::write(&probe, b"").and_then(|_| std::fs::remove_file(&probe)).map_err(|e| {
            Error::new(ErrorKind::Io, format!("cannot write to the output folder {}: {e}", root.display()))
        })?;
        Ok(out)
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.root
    }

    /// Writes one file (a name inside the folder, possibly in a subfolder) atomically.
    pub fn write(&mut self, name: &str, bytes: &[u8]) -> Result<PathBuf> {
        let path = self.root.join(name);
        if let Some(parent) = path.parent().filter(|p| !p.exists()) {
            let missing: Vec<PathBuf> =
                parent.ancestors().take_while(|a| !a.exists()).map(Path::to_path_buf).collect();
            std::fs::create_dir_all(parent).map_err(|e| {
                Error::new(ErrorKind::Io, format!("cannot create the folder {}: {e}", parent.display()))
            })?;
            // Innermost first, ahead of the folders created before.
            self.created.splice(0..0, missing);
        }
        write_atomic(&path, bytes)?;
        self.written.push(path.clone());
        Ok(path)
    }

    /// Keeps what was written.
    pub fn commit(mut self) -> Vec<PathBuf> {
        self.committed = true;
        std::mem::take(&mut self.written)
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if self.committed {
            return;
        }
        for path in &self.written {
            let _ = std::fs::remove_file(path);
        }
        for dir in &self.created {
            let _ = std::fs::remove_dir(dir);
        }
    }
}

/// Writes a file through a temporary name in the same folder, then renames it.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let file_name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = path.with_file_name(format!(".{file_name}.tmp-{}", std::process::id()));
    let fail = |e: std::io::Error| Error::new(ErrorKind::Io, format!("cannot write {}: {e}", path.display()));
    std::fs::write(&tmp, bytes).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        fail(e)
    })?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        fail(e)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dropped_output_removes_its_files() {
        let base = std::env::temp_dir().join(format!("hollowface-fs-test-{}", std::process::id()));
        let dir = base.join("deep").join("out");
        {
            let mut out = OutputDir::create(&dir).unwrap();
            out.write("a.txt", b"x").unwrap();
            assert!(dir.join("a.txt").exists());
        }
        assert!(!base.exists());
        let mut out = OutputDir::create(&dir).unwrap();
        out.write("a.txt", b"x").unwrap();
        out.commit();
        assert_eq!(std::fs::read(dir.join("a.txt")).unwrap(), b"x");
        std::fs::remove_dir_all(&base).unwrap();
    }

    #[test]
    fn read_names_the_file() {
        let err = read(Path::new("/nonexistent/x.obj")).unwrap_err();
        assert!(err.to_string().contains("/nonexistent/x.obj"), "{err}");
    }
}

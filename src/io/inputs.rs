//! The files this process has read as inputs, so that no output is ever written over one of them.
//!
//! Every read through [`crate::io::fs`] notes its file here (by device and inode, so a hard link or another
//! spelling of the same path is recognised); [`crate::io::output`] refuses to replace a noted file.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// One input: its identity on disk and the path it was read by.
#[derive(Clone, Debug)]
struct Input {
    id: FileId,
    path: PathBuf,
}

/// A file's identity: device and inode on unix, the canonical path elsewhere.
#[derive(Clone, Debug, PartialEq, Eq)]
enum FileId {
    #[cfg(unix)]
    Inode(u64, u64),
    #[cfg(not(unix))]
    Path(PathBuf),
}

static INPUTS: Mutex<Vec<Input>> = Mutex::new(Vec::new());

fn file_id(path: &Path) -> Option<FileId> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let m = std::fs::metadata(path).ok()?;
        Some(FileId::Inode(m.dev(), m.ino()))
    }
    #[cfg(not(unix))]
    {
        std::fs::canonicalize(path).ok().map(FileId::Path)
    }
}

/// Notes that `path` was read as an input of this run (a file that no longer exists is not noted).
pub fn note(path: &Path) {
    let Some(id) = file_id(path) else { return };
    let mut inputs = INPUTS.lock().unwrap_or_else(|e| e.into_inner());
    // An entry whose file is gone (its inode free for reuse) is dropped.
    inputs.retain(|i| file_id(&i.path).as_ref() == Some(&i.id));
    if !inputs.iter().any(|i| i.id == id) {
        inputs.push(Input { id, path: path.to_path_buf() });
    }
}

/// The path by which this run read `path` as an input, if it did (the same file under any name). An input
/// must still be there under its own name: a file that reuses a deleted input's inode is not that input.
pub fn read_as(path: &Path) -> Option<PathBuf> {
    let id = file_id(path)?;
    let inputs = INPUTS.lock().unwrap_or_else(|e| e.into_inner());
    let input = inputs.iter().find(|i| i.id == id && file_id(&i.path).as_ref() == Some(&id))?;
    Some(input.path.clone())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_noted_file_is_found_under_another_name() {
        let dir = std::env::temp_dir().join(format!("hollowface-inputs-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("mesh.obj");
        std::fs::write(&file, b"v 0 0 0\n").unwrap();
        assert!(read_as(&file).is_none());
        note(&file);
        let other = dir.join(".").join("mesh.obj");
        assert_eq!(read_as(&other), Some(file.clone()));
        assert!(read_as(&dir.join("missing.obj")).is_none());
        // Deleted, its inode may be reused by a new file, which is not the input.
        std::fs::remove_file(&file).unwrap();
        let new = dir.join("new.obj");
        std::fs::write(&new, b"v 1 1 1\n").unwrap();
        assert!(read_as(&new).is_none());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

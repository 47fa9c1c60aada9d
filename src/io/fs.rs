//! File-system helpers: bounded reads of regular files with clear messages, each noted as an input of the run
//! ([`crate::io::inputs`]); outputs are written through [`crate::io::output`].
//!
//! Every input goes through [`read_capped`] (or [`read`], [`read_text`], which use a default cap): only
//! regular files are read (a FIFO, a device or a folder is refused by name, before it is opened, and again
//! on the opened file, which is opened non-blocking so that a FIFO swapped in meanwhile cannot block), and
//! never more than the cap of the input's kind, even when the file grows while it is read.

use crate::error::{Error, ErrorKind, Result};
use std::io::Read;
use std::path::Path;

/// The most bytes read from one input of a kind; a larger file is refused before it is read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReadCap {
    /// The most bytes.
    pub bytes: u64,
    /// The kind of input, for messages (`"a mesh"`).
    pub what: &'static str,
}

/// Meshes (OBJ, STL) and poses: 2 GiB.
pub const MESH_CAP: ReadCap = ReadCap { bytes: 2 << 30, what: "a mesh" };
/// Images (PNG, JPEG): 1 GiB of compressed data (their pixels have their own budget, see `io::image`).
pub const IMAGE_CAP: ReadCap = ReadCap { bytes: 1 << 30, what: "an image" };
/// Face spaces and blendshapes: 2 GiB.
pub const FACE_SPACE_CAP: ReadCap = ReadCap { bytes: 2 << 30, what: "a face space" };
/// Per-vertex weight files: 1 GiB.
pub const WEIGHTS_CAP: ReadCap = ReadCap { bytes: 1 << 30, what: "a weight file" };
/// Small text inputs: sidecars, material libraries, landmarks, landmark maps, profiles: 64 MiB.
pub const TEXT_CAP: ReadCap = ReadCap { bytes: 64 << 20, what: "a text file of this kind" };
/// Any other input: 2 GiB.
pub const ANY_CAP: ReadCap = ReadCap { bytes: 2 << 30, what: "an input" };

fn cannot_read(path: &Path, e: &std::io::Error) -> Error {
    let hint = match e.kind() {
        std::io::ErrorKind::NotFound => " (check the path)",
        std::io::ErrorKind::PermissionDenied => " (check the file's permissions)",
        _ => "",
    };
    Error::new(ErrorKind::Io, format!("cannot read {}: {e}{hint}", path.display()))
}

/// What a file that is not a regular file is, in words; `None` for a regular file.
fn not_regular(file_type: std::fs::FileType) -> Option<&'static str> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if file_type.is_fifo() {
            return Some("a FIFO (named pipe)");
        }
        if file_type.is_char_device() {
            return Some("a character device");
        }
        if file_type.is_block_device() {
            return Some("a block device");
        }
        if file_type.is_socket() {
            return Some("a socket");
        }
    }
    if file_type.is_dir() {
        Some("a folder")
    } else if file_type.is_file() {
        None
    } else {
        Some("not a regular file")
    }
}

/// Checks the metadata of an input: a regular file no larger than the cap.
fn check_input(path: &Path, meta: &std::fs::Metadata, cap: ReadCap) -> Result<()> {
    if let Some(kind) = not_regular(meta.file_type()) {
        return Err(Error::new(
            ErrorKind::Io,
            format!(
                "cannot read {}: it is {kind}, not a regular file (give the path of a file)",
                path.display()
            ),
        ));
    }
    if meta.len() > cap.bytes {
        return Err(too_large(path, &format!("it has {} bytes", meta.len()), cap));
    }
    Ok(())
}

fn too_large(path: &Path, size: &str, cap: ReadCap) -> Error {
    Error::new(
        ErrorKind::Io,
        format!(
            "cannot read {}: {size}, more than the {} that hollowface reads for {} (is it the right file?)",
            path.display(),
            human_bytes(cap.bytes),
            cap.what
        ),
    )
}

/// A byte count in words: `64 MiB`, `2 GiB`, `512 bytes`.
pub fn human_bytes(bytes: u64) -> String {
    match bytes {
        b if b >= 1 << 30 && b % (1 << 30) == 0 => format!("{} GiB", b >> 30),
        b if b >= 1 << 30 => format!("{:.1} GiB", b as f64 / (1u64 << 30) as f64),
        b if b >= 1 << 20 => format!("{} MiB", b >> 20),
        b if b >= 1 << 10 => format!("{} KiB", b >> 10),
        b => format!("{b} bytes"),
    }
}

/// Opens an input for reading: a regular file, checked before and after it is opened.
fn open_input(path: &Path, cap: ReadCap) -> Result<std::fs::File> {
    let meta = std::fs::metadata(path).map_err(|e| cannot_read(path, &e))?;
    check_input(path, &meta, cap)?;
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    // Non-blocking: a FIFO that replaced the file since the check cannot block the open.
    #[cfg(target_os = "linux")]
    std::os::unix::fs::OpenOptionsExt::custom_flags(&mut options, libc::O_NONBLOCK);
    let file = options.open(path).map_err(|e| cannot_read(path, &e))?;
    let meta = file.metadata().map_err(|e| cannot_read(path, &e))?;
    check_input(path, &meta, cap)?;
    Ok(file)
}

/// Reads a whole regular file of at most `cap.bytes` bytes; the error names the file and the reason.
pub fn read_capped(path: &Path, cap: ReadCap) -> Result<Vec<u8>> {
    let file = open_input(path, cap)?;
    crate::io::inputs::note(path);
    let expected = file.metadata().map(|m| m.len()).unwrap_or(0).min(cap.bytes);
    let mut bytes = Vec::with_capacity(expected as usize);
    // One byte more than the cap tells a file that grew past it.
    file.take(cap.bytes + 1).read_to_end(&mut bytes).map_err(|e| cannot_read(path, &e))?;
    if bytes.len() as u64 > cap.bytes {
        return Err(too_large(path, "it grew while it was read", cap));
    }
    Ok(bytes)
}

/// Reads a whole regular file of at most [`ANY_CAP`]; the error names the file and the reason.
pub fn read(path: &Path) -> Result<Vec<u8>> {
    read_capped(path, ANY_CAP)
}

/// Reads a whole regular file as UTF-8 text, at most `cap.bytes` bytes.
pub fn read_text_capped(path: &Path, cap: ReadCap) -> Result<String> {
    String::from_utf8(read_capped(path, cap)?).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        Error::new(
            ErrorKind::Parse,
            format!("{}: not a text file (the bytes at offset {at} are not UTF-8 text)", path.display()),
        )
    })
}

/// Reads a whole regular file as UTF-8 text, at most [`TEXT_CAP`].
pub fn read_text(path: &Path) -> Result<String> {
    read_text_capped(path, TEXT_CAP)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn read_names_the_file() {
        let err = read(Path::new("/nonexistent/x.obj")).unwrap_err();
        assert!(err.to_string().contains("/nonexistent/x.obj"), "{err}");
    }

    #[test]
    fn reads_regular_files_within_their_cap() {
        let dir = std::env::temp_dir().join(format!("hollowface-fs-cap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("x.txt");
        std::fs::write(&file, b"0123456789").unwrap();
        let cap = |bytes| ReadCap { bytes, what: "a test file" };
        assert_eq!(read_capped(&file, cap(10)).unwrap(), b"0123456789");
        let err = read_capped(&file, cap(9)).unwrap_err().to_string();
        assert!(err.contains("x.txt") && err.contains("10 bytes") && err.contains("9 bytes"), "{err}");
        let err = read(&dir).unwrap_err().to_string();
        assert!(err.contains("it is a folder"), "{err}");
        std::fs::write(&file, b"ok\xff").unwrap();
        let err = read_text(&file).unwrap_err().to_string();
        assert!(err.contains("offset 2"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn devices_are_refused_by_name() {
        let err = read(Path::new("/dev/zero")).unwrap_err().to_string();
        assert!(err.contains("/dev/zero") && err.contains("character device"), "{err}");
    }
}

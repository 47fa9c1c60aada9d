//! File-system helpers: reads with clear messages, each noted as an input of the run ([`crate::io::inputs`]).
//! Outputs are written through [`crate::io::output`].

use crate::error::{Error, ErrorKind, Result};
use std::path::Path;

/// Reads a whole file; the error names the file and the reason.
pub fn read(path: &Path) -> Result<Vec<u8>> {
    crate::io::inputs::note(path);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn read_names_the_file() {
        let err = read(Path::new("/nonexistent/x.obj")).unwrap_err();
        assert!(err.to_string().contains("/nonexistent/x.obj"), "{err}");
    }
}

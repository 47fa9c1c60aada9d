//! The library's error and warning types.
//!
//! Every error says what went wrong, on which file or value, and where possible how to fix it.
//! [`Error::is_bad_input`] separates bad input (the user can fix it) from internal errors (a bug: please file an issue).

use std::fmt;

/// What kind of problem an [`Error`] is.
#[non_exhaustive]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// A file could not be read or written.
    Io,
    /// A file is not in the expected format, or is malformed.
    Parse,
    /// A mesh is invalid (non-finite coordinates, indices out of range, no usable triangle).
    InvalidMesh,
    /// A pose does not match the rest mesh.
    PoseMismatch,
    /// The motion weights are invalid or cannot be computed from the poses.
    InvalidWeights,
    /// An option has an impossible value.
    InvalidOptions,
    /// A numerical solve did not reach its tolerance.
    Solver,
    /// A bug in hollowface: please file an issue.
    Internal,
}

/// An error of any hollowface stage or codec.
#[derive(Debug)]
pub struct Error {
    kind: ErrorKind,
    message: String,
    source: Option<Box<dyn std::error::Error + Send + Sync + 'static>>,
}

impl Error {
    /// A new error of the given kind; the message is lowercase and names the offending file or value.
    pub fn new(kind: ErrorKind, message: impl Into<String>) -> Error {
        Error { kind, message: message.into(), source: None }
    }

    /// A new error that keeps its cause.
    pub fn with_source(
        kind: ErrorKind,
        message: impl Into<String>,
        source: impl std::error::Error + Send + Sync + 'static,
    ) -> Error {
        Error { kind, message: message.into(), source: Some(Box::new(source)) }
    }

    /// The kind of problem.
    pub fn kind(&self) -> ErrorKind {
        self.kind
    }

    /// True when the user can fix the problem (bad file, bad option); false for internal errors.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self.kind, ErrorKind::Internal)
    }

    /// Prefixes the message with a context, e.g. the file name.
    pub fn context(mut self, context: impl fmt::Display) -> Error {
        self.message = format!("{context}: {}", self.message);
        self
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)?;
        if let Some(source) = &self.source {
            write!(f, ": {source}")?;
        }
        if self.kind == ErrorKind::Internal {
            f.write_str(" (this is a bug in hollowface: please file an issue)")?;
        }
        Ok(())
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.source.as_deref().map(|e| e as &(dyn std::error::Error + 'static))
    }
}

/// A non-fatal finding of a stage, returned beside its result, e.g. a texture that could not be read.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Warning {
    /// The stage that found it (`"obj"`, `"raster"`, …).
    pub stage: &'static str,
    /// What was found, as a full lowercase sentence without the final period.
    pub message: String,
}

impl Warning {
    /// A new warning of a stage.
    pub fn new(stage: &'static str, message: impl Into<String>) -> Warning {
        Warning { stage, message: message.into() }
    }
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.stage, self.message)
    }
}

/// The result type of the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

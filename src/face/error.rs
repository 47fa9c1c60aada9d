//! The error of the face-space readers, alignment and fits (converted into [`crate::Error`] at the stage).

use thiserror::Error;

/// Every failure of parsing, validation, alignment or fitting.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FaceSpaceError {
    /// The input ended inside a field.
    #[error("truncated at byte {offset} while reading {field}: need {need} bytes, have {have}")]
    Truncated {
        /// Byte offset where the field starts.
        offset: usize,
        /// The field's name.
        field: String,
        /// Bytes the field needs.
        need: u64,
        /// Bytes left.
        have: u64,
    },
    /// A field holds a value that is not allowed (bad version, variant index, size, index, ...).
    #[error("invalid {field} at byte {offset}: {reason}")]
    Invalid {
        /// Byte offset of the field.
        offset: usize,
        /// The field's name.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// Bytes were left over after the last field.
    #[error("{extra} trailing bytes after the last field, at byte {offset}")]
    TrailingBytes {
        /// Where the last field ended.
        offset: usize,
        /// Bytes left over.
        extra: usize,
    },
    /// The header of our own format is malformed.
    #[error("facespace header, line {line}: {reason}")]
    Header {
        /// 1-based header line.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A text input (landmark map, contour list) is malformed.
    #[error("{what}{}: {reason}", at_line(*.line))]
    Text {
        /// Which input.
        what: String,
        /// 1-based line, or 0 for the file as a whole.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A model is internally inconsistent (dimensions, indices, values).
    #[error("inconsistent model: {0}")]
    Model(String),
    /// Wrong argument for an operation (lengths, empty input, degenerate geometry).
    #[error("{0}")]
    Argument(String),
}

/// `, line N` for a 1-based line; nothing for 0 (the file as a whole).
fn at_line(line: usize) -> String {
    if line == 0 { String::new() } else { format!(", line {line}") }
}

pub(crate) fn model_err(s: impl Into<String>) -> FaceSpaceError {
    FaceSpaceError::Model(s.into())
}

pub(crate) fn arg_err(s: impl Into<String>) -> FaceSpaceError {
    FaceSpaceError::Argument(s.into())
}

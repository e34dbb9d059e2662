//! Readers of recorded sonar logs. Each is a plain library type over a byte slice or a file,
//! independent of the runtime; the source operators in `sources/` put them in graphs.
//!
//! Readers never panic on bad input. A fault (truncation, a garbled record, trailing bytes)
//! ends the stream: everything before it is kept and the fault is reported once as a
//! [`ReadWarning`] with its byte offset. A file with nothing readable is a [`FormatError`].

pub mod bytes;
pub mod detect;
pub mod humminbird;
pub mod imagenex852;
pub mod inspect;
pub mod sl2;
pub mod time;
pub mod xtf;

use std::fmt;
use std::path::{Path, PathBuf};

/// A fault found while reading; what came before it was kept.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ReadWarning {
    pub file: String,
    pub offset: u64,
    pub message: String,
}

impl ReadWarning {
    /// A fault in `file` at byte `offset` (a reader stops there).
    pub fn at(file: &str, offset: usize, message: String) -> Self {
        ReadWarning {
            file: file.to_string(),
            offset: offset as u64,
            message,
        }
    }
}

impl fmt::Display for ReadWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: byte {}: {}", self.file, self.offset, self.message)
    }
}

/// A file that cannot be read as the format at all.
#[derive(Clone, Debug, PartialEq)]
pub struct FormatError {
    pub file: String,
    pub offset: u64,
    pub message: String,
}

impl fmt::Display for FormatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: byte {}: {}", self.file, self.offset, self.message)
    }
}

impl std::error::Error for FormatError {}

impl FormatError {
    pub fn new(file: &str, offset: u64, message: impl Into<String>) -> Self {
        FormatError {
            file: file.to_string(),
            offset,
            message: message.into(),
        }
    }

    pub fn io(path: &Path, e: std::io::Error) -> Self {
        FormatError::new(&path.display().to_string(), 0, format!("cannot read: {e}"))
    }
}

/// Reads a whole file, naming it in the error.
pub fn read_file(path: &Path) -> Result<Vec<u8>, FormatError> {
    std::fs::read(path).map_err(|e| FormatError::io(path, e))
}

/// The display name of a path in warnings and errors.
pub fn display_name(path: &Path) -> String {
    path.display().to_string()
}

/// A path given in a graph or on the command line, resolved.
pub fn path_buf(p: &Path) -> PathBuf {
    p.to_path_buf()
}

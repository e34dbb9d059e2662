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
pub mod labelled;
pub mod oculus;
pub mod ping;
pub mod sl2;
pub mod time;
pub mod xtf;

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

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

/// Opens a log file for reading as bytes, naming it in the error. The file is mapped, not
/// read: a reader touches only the pages it parses (a huge file with a bad header costs its
/// header), and a source that reads it once from start to end gives pages back as it moves on
/// ([`Mapped::release_before`]), so memory stays flat in the file's size.
///
/// A mapped file must not shrink while it is read: a log truncated by another program under
/// a reader ends the process (SIGBUS). Copy a log that is still being written first.
pub fn read_file(path: &Path) -> Result<Mapped, FormatError> {
    let file = std::fs::File::open(path).map_err(|e| FormatError::io(path, e))?;
    let len = file.metadata().map_err(|e| FormatError::io(path, e))?.len();
    if len == 0 {
        return Ok(Mapped {
            map: None,
            released: AtomicUsize::new(0),
        });
    }
    // SAFETY: the mapping is read-only; its contents change only if another program writes
    // the file meanwhile (see above), which the readers tolerate as bad bytes.
    let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| FormatError::io(path, e))?;
    Ok(Mapped {
        map: Some(map),
        released: AtomicUsize::new(0),
    })
}

/// A log file as bytes (see [`read_file`]).
pub struct Mapped {
    map: Option<memmap2::Mmap>,
    /// Bytes before this offset have been given back.
    released: AtomicUsize,
}

/// Pages are given back in steps of this many bytes (a multiple of every page size).
const RELEASE_STEP: usize = 16 << 20;

impl Mapped {
    /// A new pass from the start: [`Mapped::release_before`] counts from 0 again.
    pub fn rewind(&self) {
        self.released.store(0, Ordering::Relaxed);
    }

    /// Gives back the pages before `offset`, once a reader has passed them for good; they are
    /// read again from the file if touched later. Cheap to call per record.
    pub fn release_before(&self, offset: usize) {
        let start = self.released.load(Ordering::Relaxed);
        let end = offset / RELEASE_STEP * RELEASE_STEP;
        if end <= start {
            return;
        }
        self.released.store(end, Ordering::Relaxed);
        #[cfg(unix)]
        if let Some(map) = &self.map {
            // SAFETY: a read-only file mapping: dropped pages come back from the file
            // unchanged on the next access.
            let _ = unsafe {
                map.unchecked_advise_range(memmap2::UncheckedAdvice::DontNeed, start, end - start)
            };
        }
    }
}

impl std::ops::Deref for Mapped {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        self.map.as_deref().unwrap_or(&[])
    }
}

/// The display name of a path in warnings and errors.
pub fn display_name(path: &Path) -> String {
    path.display().to_string()
}

/// A path given in a graph or on the command line, resolved.
pub fn path_buf(p: &Path) -> PathBuf {
    p.to_path_buf()
}

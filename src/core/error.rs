//! Errors as values: every user-facing failure names the file and the JSON path.

use std::fmt;
use std::path::{Path, PathBuf};

/// A failure the user can act on: bad input, a missing file, an impossible size.
#[derive(Debug, Clone, PartialEq)]
pub struct Error {
    /// The file the problem is in, when there is one.
    pub file: Option<PathBuf>,
    /// The JSON path inside that file (`shapes[2].radius`), when there is one.
    pub path: Option<String>,
    /// What is wrong, in one line.
    pub message: String,
}

/// Result type used throughout the crate.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An error with only a message.
    pub fn msg(message: impl Into<String>) -> Self {
        Error {
            file: None,
            path: None,
            message: message.into(),
        }
    }

    /// An error at a JSON path.
    pub fn at(path: impl Into<String>, message: impl Into<String>) -> Self {
        Error {
            file: None,
            path: Some(path.into()),
            message: message.into(),
        }
    }

    /// An I/O failure on `file`.
    pub fn io(file: &Path, err: impl fmt::Display) -> Self {
        Error {
            file: Some(file.to_path_buf()),
            path: None,
            message: err.to_string(),
        }
    }

    /// Sets the file if none is set yet (the innermost file wins).
    pub fn in_file(mut self, file: &Path) -> Self {
        if self.file.is_none() {
            self.file = Some(file.to_path_buf());
        }
        self
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(file) = &self.file {
            write!(f, "{}: ", file.display())?;
        }
        if let Some(path) = &self.path {
            write!(f, "{path}: ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for Error {}

/// A serde_json error as "line L, column C: what" (serde's own text ends with the position,
/// which would otherwise be said twice).
pub fn json_message(e: &serde_json::Error) -> String {
    let text = e.to_string();
    let at = format!(" at line {} column {}", e.line(), e.column());
    let what = text.strip_suffix(&at).unwrap_or(&text);
    if e.line() == 0 {
        return what.to_string();
    }
    format!("line {}, column {}: {what}", e.line(), e.column())
}

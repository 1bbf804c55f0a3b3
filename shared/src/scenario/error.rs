//! What is wrong with a scenario file, and where.

use std::fmt;
use std::path::PathBuf;

/// What is wrong with a scenario file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// The file cannot be read.
    Io,
    /// The file has no settings at all.
    Empty,
    /// Not valid TOML.
    Syntax,
    /// A key the scenario format does not have.
    UnknownKey,
    /// A required key is absent.
    MissingKey,
    /// A value of the wrong type (a string for a number, …).
    WrongType,
    /// A value outside its allowed range or set of names.
    OutOfRange,
    /// Values that contradict each other (rates that do not divide, counts that do not add up).
    Inconsistent,
}

/// One failure, located in the file.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub struct ScenarioError {
    pub file: PathBuf,
    /// 1-based; 0 when the failure has no place in the file (unreadable, empty).
    pub line: usize,
    /// Dotted key, e.g. `physics.control_hz` or `team[1].max_speed`.
    pub key: String,
    pub kind: ErrorKind,
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if self.line > 0 {
            write!(f, ":{}", self.line)?;
        }
        if !self.key.is_empty() {
            write!(f, ": key `{}`", self.key)?;
        }
        write!(f, ": {}", self.message)
    }
}

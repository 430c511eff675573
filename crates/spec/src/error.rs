//! [`SpecError`]: every way a robot file can be wrong, as one line.

use crate::syntax::Format;
use thiserror::Error;

/// The name used in errors for text that did not come from a file.
pub(crate) const NO_FILE: &str = "<input>";

/// Why a robot file cannot be used. Every variant displays as a single line
/// that says where the problem is (file, line, field path) and what is allowed.
///
/// Field paths use the file's own names with 1-based positions, the way a user
/// counts joints: `joint[2].limits` is the `limits` of the second `[[joint]]`
/// table, `failure_prone[1]` the first entry of that list.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SpecError {
    /// The file cannot be read (missing, a directory, not UTF-8, no permission).
    #[error("{file}: cannot read the robot file: {reason}")]
    Read {
        /// The path as given.
        file: String,
        /// What the operating system said.
        reason: String,
    },
    /// Not well-formed TOML or JSON.
    #[error("{file}:{line}:{column}: malformed {format}: {reason}")]
    Syntax {
        /// The path as given, or `<input>` for text without a file.
        file: String,
        /// The syntax the text was read as.
        format: Format,
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        column: usize,
        /// What the parser expected, on one line.
        reason: String,
    },
    /// A well-formed file of another kind than the one read: a job file
    /// where a robot file is wanted, a robot file where a job file is, or
    /// XML (a URDF) for either. The message says what it is and which
    /// commands take it.
    #[error("{file}: {message}")]
    WrongKind {
        /// The path as given, or `<input>` for text without a file.
        file: String,
        /// What the file is and which commands take it, on one line.
        message: String,
    },
    /// A field that is missing, unknown, of the wrong type, out of its range or
    /// inconsistent with another field.
    #[error("{}{field}: {reason}", location(.file.as_deref(), *.line))]
    Field {
        /// The file, when known.
        file: Option<String>,
        /// 1-based line of the offending value, when the parser knows it.
        line: Option<usize>,
        /// Field path, e.g. `joint[2].limits`.
        field: String,
        /// What is wrong and what is allowed, e.g.
        /// `hi - lo must be in [0, 360] degrees, got 400`.
        reason: String,
    },
}

impl SpecError {
    /// A field error without a location (the caller adds the file).
    pub(crate) fn field(field: impl Into<String>, reason: impl Into<String>) -> SpecError {
        SpecError::Field {
            file: None,
            line: None,
            field: field.into(),
            reason: reason.into(),
        }
    }

    /// The field path, for field errors.
    pub fn field_path(&self) -> Option<&str> {
        match self {
            SpecError::Field { field, .. } => Some(field),
            _ => None,
        }
    }

    /// The same error attributed to `file` (field errors and syntax errors).
    pub fn in_file(self, name: &str) -> SpecError {
        match self {
            SpecError::Field {
                line,
                field,
                reason,
                ..
            } => SpecError::Field {
                file: Some(name.to_string()),
                line,
                field,
                reason,
            },
            SpecError::Syntax {
                format,
                line,
                column,
                reason,
                ..
            } => SpecError::Syntax {
                file: name.to_string(),
                format,
                line,
                column,
                reason,
            },
            SpecError::WrongKind { message, .. } => SpecError::WrongKind {
                file: name.to_string(),
                message,
            },
            read @ SpecError::Read { .. } => read,
        }
    }
}

/// `file:line: `, `file: ` or nothing.
fn location(file: Option<&str>, line: Option<usize>) -> String {
    match (file, line) {
        (Some(f), Some(l)) => format!("{f}:{l}: "),
        (Some(f), None) => format!("{f}: "),
        (None, Some(l)) => format!("line {l}: "),
        (None, None) => String::new(),
    }
}

/// Joins a possibly multi-line parser message into one line.
pub(crate) fn one_line(message: &str) -> String {
    message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

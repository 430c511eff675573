//! [`Format`]: the syntax a robot or job file is written in (TOML or JSON), and how it is
//! told from the file's name and text. Its own module because both the errors
//! ([`crate::SpecError`] names the syntax that failed) and the readers use it.

use std::fmt;
use std::path::Path;

/// The syntax of a robot file. Both carry the same fields.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// TOML, the default.
    Toml,
    /// JSON.
    Json,
}

impl Format {
    /// JSON for a `.json` extension or, for any other name, text whose first
    /// non-blank character is `{` (never valid TOML); TOML otherwise.
    pub fn detect(path: &Path, text: &str) -> Format {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("json") => Format::Json,
            Some("toml") => Format::Toml,
            _ if text.trim_start().starts_with('{') => Format::Json,
            _ => Format::Toml,
        }
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::Toml => "TOML",
            Format::Json => "JSON",
        })
    }
}

//! The entry points that read a robot file or a job file from text or a
//! path: [`parse_str`], [`parse_job`] and [`load_job`] (the crate root's
//! `load` builds on [`parse_str`]). Each reads the file as its kind
//! (`format.rs`) and, when that fails, tells a file of the other kind or
//! XML apart (`kind.rs`), so that a job file given to `ftw evaluate` says
//! so instead of `seed: unknown field`.

use crate::error::SpecError;
use crate::file::RobotFile;
use crate::format::parse_file;
use crate::job::{DesignJob, JobFile};
use crate::kind::{markup, wrong_kind};
use crate::shape::FileShape;
use crate::syntax::Format;
use std::path::Path;

/// Parses the text of a robot file into its fields (shape only: known fields
/// and types). Syntax errors come first, as [`SpecError::Syntax`]; then
/// missing, unknown and mistyped fields as [`SpecError::Field`] with the
/// line; a job file or XML is [`SpecError::WrongKind`].
pub fn parse_str(text: &str, format: Format) -> Result<RobotFile, SpecError> {
    read_as::<RobotFile, JobFile>(text, format)
}

/// Parses job-file text (shape only), as [`parse_str`] does a robot file.
pub fn parse_job(text: &str, format: Format) -> Result<JobFile, SpecError> {
    read_as::<JobFile, RobotFile>(text, format)
}

/// Reads, parses and validates the job file at `path` (TOML, or JSON by
/// extension or content); errors start with the path.
pub fn load_job(path: &Path) -> Result<DesignJob, SpecError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| SpecError::Read {
        file: name.clone(),
        reason: e.to_string(),
    })?;
    parse_job(&text, Format::detect(path, &text))
        .and_then(|j| j.validate())
        .map_err(|e| e.in_file(&name))
}

/// `text` read as a `T`; when its fields are wrong for a `T` but right for
/// an `Other`, the error says that it is an `Other`. XML is neither.
fn read_as<T: FileShape, Other: FileShape>(text: &str, format: Format) -> Result<T, SpecError> {
    if let Some(e) = markup(text, T::KIND) {
        return Err(e);
    }
    parse_file::<T>(text, format).map_err(|e| match e {
        SpecError::Field { .. } if parse_file::<Other>(text, format).is_ok() => {
            wrong_kind(Other::KIND, T::KIND)
        }
        other => other,
    })
}

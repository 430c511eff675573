//! The kind of a file, told from its text when it cannot be read as the kind
//! asked for: a job file given to `ftw evaluate`, a robot file given to `ftw
//! design`, a URDF or other XML given to either. Without this the user read
//! `seed: unknown field`, `seed: required field is missing` or `malformed
//! TOML` about a file that is well formed, only of another kind.
//!
//! The key decision: the kind is looked at only after the file failed to read
//! as the kind asked for, so a good file is never second-guessed, and the
//! evidence is the whole file, not a field: it is called a job file only when
//! it reads as one (fields and types), and a robot file likewise. A job file
//! with an error of its own (a missing `seed` beside ranges) still gets that
//! error, not a guess.

use crate::error::{SpecError, NO_FILE};

/// The file kinds FTW reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    /// A robot file (DESIGN.md section 7).
    Robot,
    /// A job file for the designer.
    Job,
}

impl Kind {
    /// The kind in a sentence: `a robot file`.
    fn what(self) -> &'static str {
        match self {
            Kind::Robot => "a robot file",
            Kind::Job => "a job file",
        }
    }

    /// The commands that take a file of this kind.
    fn read_by(self) -> &'static str {
        match self {
            Kind::Robot => "`ftw evaluate` and `ftw convergence` take a robot file",
            Kind::Job => "`ftw design`, `ftw submit` and `ftw seed-study` take a job file",
        }
    }
}

/// The error for a file that failed to read as `wanted` and reads as
/// `found` (shape only: fields and types).
pub(crate) fn wrong_kind(found: Kind, wanted: Kind) -> SpecError {
    let evidence = match found {
        Kind::Job => "it has a `seed`",
        Kind::Robot => "fixed values and no `seed`",
    };
    SpecError::WrongKind {
        file: NO_FILE.to_string(),
        message: format!(
            "this is {} ({evidence}), not {}: {}, {}",
            found.what(),
            wanted.what(),
            found.read_by(),
            wanted.read_by()
        ),
    }
}

/// The error for XML text (a URDF or any other document), which is neither
/// TOML nor JSON; `None` for text that does not start with `<`.
pub(crate) fn markup(text: &str, wanted: Kind) -> Option<SpecError> {
    let body = text.trim_start_matches('\u{feff}').trim_start();
    if !body.starts_with('<') {
        return None;
    }
    let message = if body.contains("<robot") {
        format!(
            "this is a URDF robot description (XML), not {}: `ftw evaluate ARM.urdf --task KIND` reads a URDF serial chain, \
             `ftw urdf ROBOT.toml` writes one; {}, {}",
            wanted.what(),
            Kind::Robot.read_by(),
            Kind::Job.read_by()
        )
    } else {
        format!(
            "this is an XML document, not {}: FTW reads robot and job files in TOML or JSON \
             (and URDF with `ftw evaluate ARM.urdf --task KIND`); {}, {}",
            wanted.what(),
            Kind::Robot.read_by(),
            Kind::Job.read_by()
        )
    };
    Some(SpecError::WrongKind {
        file: NO_FILE.to_string(),
        message,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_that_is_not_xml_is_left_to_the_parser() {
        assert!(markup("task = \"planar-position\"", Kind::Robot).is_none());
        assert!(markup("\u{feff}  <?xml version=\"1.0\"?><robot/>", Kind::Robot).is_some());
    }
}

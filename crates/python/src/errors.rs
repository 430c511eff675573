//! The package's exceptions: `ftw.SpecError` (a robot or job that cannot be
//! used: the field path and the line the CLI prints) and `ftw.FarmError` (a
//! farm call that failed: the gRPC status name and the coordinator's message).

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    ftw,
    SpecError,
    PyValueError,
    "A robot or job description that cannot be used: `field` is the field path (None for syntax and read errors), `message` the line the CLI prints."
);
pyo3::create_exception!(
    ftw,
    FarmError,
    PyRuntimeError,
    "A farm call that failed: `code` is the gRPC status name, `message` what the coordinator said, `field` the field it names (if any)."
);

/// A `SpecError` with its `field` and `message` attributes.
pub fn spec_error(py: Python<'_>, field: Option<&str>, message: String) -> PyErr {
    let err = SpecError::new_err(message.clone());
    let value = err.value(py);
    // Setting attributes on a fresh exception instance cannot fail.
    let _ = value.setattr("field", field);
    let _ = value.setattr("message", message);
    err
}

/// The `SpecError` of a robot-file or job-file error, as the CLI prints it.
pub fn from_spec(py: Python<'_>, e: &ftw_spec::SpecError) -> PyErr {
    spec_error(py, e.field_path(), e.to_string())
}

/// The `SpecError` of a dict's fields: as [`from_spec`] without the line of
/// the JSON text the dict was written to (a line the user never wrote).
pub fn from_dict_spec(py: Python<'_>, e: ftw_spec::SpecError) -> PyErr {
    let e = match e {
        ftw_spec::SpecError::Field {
            file,
            field,
            reason,
            ..
        } => ftw_spec::SpecError::Field {
            file,
            line: None,
            field,
            reason,
        },
        other => other,
    };
    from_spec(py, &e)
}

/// A `FarmError` with its `code`, `message` and `field` attributes.
pub fn farm_error(py: Python<'_>, code: &str, message: String) -> PyErr {
    let field = named_field(&message).map(str::to_string);
    let err = FarmError::new_err(format!("{code}: {message}"));
    let value = err.value(py);
    let _ = value.setattr("code", code);
    let _ = value.setattr("message", message);
    let _ = value.setattr("field", field);
    err
}

/// The `FarmError` of a client error: its gRPC status name and message
/// (connection, address and TLS problems name the setting, as the CLI
/// prints them; the CLI's `--coordinator` is this package's `url`).
pub fn from_client(py: Python<'_>, e: ftw_farm::ClientError) -> PyErr {
    let message = match e {
        ftw_farm::ClientError::Scheme(_) | ftw_farm::ClientError::Address { .. } => {
            e.to_string().replacen("--coordinator", "url", 1)
        }
        _ => e.message(),
    };
    farm_error(py, e.code(), message)
}

/// The field path a coordinator message starts with (`joint[2].l: ...` or
/// `job.toml:3: joint[2].l: ...`), if it names one.
fn named_field(message: &str) -> Option<&str> {
    let is_path = |s: &str| {
        !s.is_empty()
            && s.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '[' | ']' | '-'))
            && !s.ends_with(".toml")
            && !s.ends_with(".json")
    };
    message.split(": ").find(|part| {
        is_path(part) && (part.contains('.') || part.contains('[') || part.contains('_'))
    })
}

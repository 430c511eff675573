//! Reading a robot or job file's text: TOML or JSON into the file's fields,
//! with one-line errors that name the file, the line (and for a syntax
//! error the column) and the field path.
//!
//! The key decision: one reader for every file type ([`parse_file`], generic
//! over the type), told what its type needs beyond serde's shape by
//! [`crate::shape::FileShape`]: which entries must be tables, how its types are written,
//! what a missing required field holds. So a robot file and a job file are
//! read, checked and reported the same way.

use crate::error::{one_line, SpecError, NO_FILE};
use crate::shape::FileShape;
use crate::syntax::Format;
use serde_path_to_error::Segment;

/// Parses the text of a file of type `T` into its fields (shape only:
/// known fields and types). Syntax errors come first, as
/// [`SpecError::Syntax`]; then missing, unknown and mistyped fields as
/// [`SpecError::Field`] with the line. (`read.rs` adds the kind of a file
/// that is of another kind.)
pub(crate) fn parse_file<T: FileShape>(text: &str, format: Format) -> Result<T, SpecError> {
    match format {
        Format::Toml => parse_toml(text),
        Format::Json => parse_json(text),
    }
}

fn parse_toml<T: FileShape>(text: &str) -> Result<T, SpecError> {
    // Syntax first, so that a typo is reported as such and not as a missing field.
    let table = text.parse::<toml::Table>().map_err(|e| {
        let (line, column) = e.span().map_or((1, 1), |s| line_column(text, s.start));
        SpecError::Syntax {
            file: NO_FILE.to_string(),
            format: Format::Toml,
            line,
            column,
            reason: one_line(e.message()),
        }
    })?;
    check_tables::<T, _>(
        |key| table.get(key),
        |v| (!v.is_table()).then(|| v.type_str()),
        |v| v.as_array().map(|a| a.iter().collect()),
    )?;
    serde_path_to_error::deserialize(toml::Deserializer::new(text)).map_err(|e| {
        let segments: Vec<Segment> = e.path().iter().cloned().collect();
        let inner = e.into_inner();
        let line = inner.span().map(|s| line_column(text, s.start).0);
        shape_error::<T>(&segments, inner.message(), line)
    })
}

fn parse_json<T: FileShape>(text: &str) -> Result<T, SpecError> {
    let value = match serde_json::from_str::<serde_json::Value>(text) {
        Ok(value) => value,
        Err(e) => {
            return Err(SpecError::Syntax {
                file: NO_FILE.to_string(),
                format: Format::Json,
                line: e.line().max(1),
                column: e.column().max(1),
                reason: json_message(&e),
            })
        }
    };
    let Some(object) = value.as_object() else {
        return Err(SpecError::field(
            "(top level)",
            format!("{} is a JSON object, got {}", T::WHAT, json_kind(&value)),
        ));
    };
    check_tables::<T, _>(
        |key| object.get(key),
        |v| (!v.is_object()).then(|| json_kind(v)),
        |v| v.as_array().map(|a| a.iter().collect()),
    )?;
    let mut de = serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let segments: Vec<Segment> = e.path().iter().cloned().collect();
        let inner = e.into_inner();
        let line = (inner.line() > 0).then_some(inner.line());
        shape_error::<T>(&segments, &json_message(&inner), line)
    })
}

/// The entries of `T::TABLES` must be tables: `get` finds a top-level
/// entry, `not_table` names the kind of a value that is not a table, and
/// `items` lists an array's values.
fn check_tables<'a, T: FileShape, V: 'a>(
    get: impl Fn(&str) -> Option<&'a V>,
    not_table: impl Fn(&V) -> Option<&'static str>,
    items: impl Fn(&'a V) -> Option<Vec<&'a V>>,
) -> Result<(), SpecError> {
    for table in T::TABLES {
        let Some(value) = get(table.key) else {
            continue;
        };
        let must_be = |field: String, kind: &str| {
            SpecError::field(
                field,
                format!(
                    "must be a table of named fields ({}), got {kind}",
                    table.written
                ),
            )
        };
        if table.array {
            for (k, item) in items(value).unwrap_or_default().into_iter().enumerate() {
                if let Some(kind) = not_table(item) {
                    return Err(must_be(format!("{}[{}]", table.key, k + 1), kind));
                }
            }
        } else if let Some(kind) = not_table(value) {
            return Err(must_be(table.key.to_string(), kind));
        }
    }
    Ok(())
}

/// The JSON kind of a value, for messages.
fn json_kind(v: &serde_json::Value) -> &'static str {
    match v {
        serde_json::Value::Null => "null",
        serde_json::Value::Bool(_) => "a boolean",
        serde_json::Value::Number(_) => "a number",
        serde_json::Value::String(_) => "a string",
        serde_json::Value::Array(_) => "an array",
        serde_json::Value::Object(_) => "an object",
    }
}

/// serde_json's message without its " at line L column C" suffix (the
/// location is reported separately).
fn json_message(e: &serde_json::Error) -> String {
    let full = e.to_string();
    let suffix = format!(" at line {} column {}", e.line(), e.column());
    one_line(full.strip_suffix(&suffix).unwrap_or(&full))
}

/// 1-based line and column of a byte offset.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// The field path of the file: `joint[2].limits`, positions 1-based.
fn render_path(segments: &[Segment]) -> String {
    let mut out = String::new();
    for s in segments {
        match s {
            Segment::Seq { index } => out.push_str(&format!("[{}]", index + 1)),
            Segment::Map { key } | Segment::Enum { variant: key } => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(key);
            }
            Segment::Unknown => out.push_str(if out.is_empty() { "?" } else { ".?" }),
        }
    }
    out
}

/// A deserializer message turned into a field error. serde reports a missing
/// or unknown field at the enclosing table; the field's own path is more
/// useful, so it is appended here.
fn shape_error<T: FileShape>(
    segments: &[Segment],
    message: &str,
    line: Option<usize>,
) -> SpecError {
    let path = render_path(segments);
    let join = |name: &str| {
        if path.is_empty() {
            name.to_string()
        } else {
            format!("{path}.{name}")
        }
    };
    let message = plain_types::<T>(&one_line(message));
    let (field, reason) = if let Some(name) = backticked(&message, "missing field ") {
        let reason = match T::required_hint(name) {
            Some(hint) => format!("required field is missing ({hint})"),
            None => "required field is missing".to_string(),
        };
        (join(name), reason)
    } else if let Some(name) = backticked(&message, "unknown field ") {
        let allowed = message
            .split_once(", expected ")
            .map(|(_, rest)| rest.replace('`', "").replace("one of ", ""))
            .unwrap_or_else(|| "none".to_string());
        // Some deserializers have already entered the unknown key.
        let field = match segments.last() {
            Some(Segment::Map { key }) if key == name => path.clone(),
            _ => join(name),
        };
        (field, format!("unknown field; allowed: {allowed}"))
    } else {
        let field = if path.is_empty() {
            "(top level)".to_string()
        } else {
            path
        };
        (field, message)
    };
    SpecError::Field {
        file: None,
        line,
        field,
        reason,
    }
}

/// serde's Rust type names in the words of the file format.
fn plain_types<T: FileShape>(message: &str) -> String {
    let mut out = message
        .replace("expected f64", "expected a number")
        .replace("expected usize", "expected a non-negative integer")
        .replace("expected u64", "expected a non-negative integer");
    for (rust, words) in T::TYPES {
        out = out.replace(&format!("expected {rust}"), &format!("expected {words}"));
    }
    out
}

/// The name in "`prefix`name`...".
fn backticked<'a>(message: &'a str, prefix: &str) -> Option<&'a str> {
    let rest = message.strip_prefix(prefix)?.strip_prefix('`')?;
    rest.split('`').next()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn line_column_counts_from_one() {
        let text = "a = 1\nbc = 2\n";
        assert_eq!(line_column(text, 0), (1, 1));
        assert_eq!(line_column(text, 6), (2, 1));
        assert_eq!(line_column(text, 8), (2, 3));
    }

    #[test]
    fn paths_are_one_based() {
        let segments = [
            Segment::Map {
                key: "joint".into(),
            },
            Segment::Seq { index: 1 },
            Segment::Map {
                key: "limits".into(),
            },
        ];
        assert_eq!(render_path(&segments), "joint[2].limits");
    }

    #[test]
    fn detect_uses_extension_then_content() {
        assert_eq!(
            Format::detect(Path::new("r.json"), "task = 1"),
            Format::Json
        );
        assert_eq!(Format::detect(Path::new("r.toml"), "{}"), Format::Toml);
        assert_eq!(
            Format::detect(Path::new("robot"), "  {\"task\": 1}"),
            Format::Json
        );
        assert_eq!(Format::detect(Path::new("robot"), "task = 1"), Format::Toml);
    }
}

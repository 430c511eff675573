//! Text a peer chose (job and worker names, job ids) on its way into the
//! coordinator and out of it again: its length is checked where it comes
//! in ([`check_chars`]), and wherever it is shown (an error message, a log
//! line, a terminal) it is cut ([`echoed`]) and its control characters are
//! replaced ([`printable`]), so that a name cannot make the coordinator
//! write megabytes nor move a terminal's cursor.

use tonic::Status;

/// Longest piece of a peer's text echoed back in an error message or
/// written to a log line.
const ECHO_MAX_CHARS: usize = 64;

/// `INVALID_ARGUMENT` naming `field` and the maximum when `text` has more
/// than `max` characters.
pub(crate) fn check_chars(field: &str, text: &str, max: usize) -> Result<(), Status> {
    // Bytes bound characters from above: most texts need no count.
    if text.len() <= max {
        return Ok(());
    }
    let count = text.chars().count();
    if count <= max {
        return Ok(());
    }
    Err(Status::invalid_argument(format!(
        "{field}: at most {max} characters, got {count}"
    )))
}

/// `text` quoted (its control characters escaped) for an error message or
/// a log line, cut to [`ECHO_MAX_CHARS`] characters (a client's
/// 100,000-character id must not come back in the status metadata, where
/// it would exceed the header limit, nor fill a log).
pub(crate) fn echoed(text: &str) -> String {
    let count = text.chars().count();
    if count <= ECHO_MAX_CHARS {
        format!("{text:?}")
    } else {
        let head: String = text.chars().take(ECHO_MAX_CHARS).collect();
        format!("{head:?}... ({count} characters)")
    }
}

/// True for a character that changes how a terminal shows what follows:
/// C0 and C1 controls (ESC starts every escape sequence), DEL, and the
/// bidirectional overrides and isolates.
fn is_unprintable(c: char) -> bool {
    c.is_control()
        || matches!(c, '\u{200e}' | '\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
}

/// `text` with every control character (tab and newline too) and every
/// bidirectional override replaced by U+FFFD, for a terminal
/// (`ftw jobs`, `ftw watch`); the text is unchanged when it has none.
pub fn printable(text: &str) -> std::borrow::Cow<'_, str> {
    if !text.chars().any(is_unprintable) {
        return std::borrow::Cow::Borrowed(text);
    }
    std::borrow::Cow::Owned(
        text.chars()
            .map(|c| if is_unprintable(c) { '\u{fffd}' } else { c })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_sequences_and_overrides_are_replaced() {
        assert_eq!(printable("job-1"), "job-1");
        assert_eq!(
            printable("a\u{1b}[2Jb\u{7}\r\n\u{9b}c\u{202e}d"),
            "a\u{fffd}[2Jb\u{fffd}\u{fffd}\u{fffd}\u{fffd}c\u{fffd}d"
        );
    }

    #[test]
    fn a_long_text_is_refused_naming_the_field_and_the_maximum() {
        assert!(check_chars("name", &"é".repeat(200), 200).is_ok());
        let e = check_chars("name", &"x".repeat(201), 200).unwrap_err();
        assert_eq!(e.code(), tonic::Code::InvalidArgument);
        assert_eq!(e.message(), "name: at most 200 characters, got 201");
    }

    #[test]
    fn an_echo_is_cut_and_escaped() {
        assert_eq!(echoed("a\u{1b}b"), "\"a\\u{1b}b\"");
        let long = echoed(&"x".repeat(100_000));
        assert!(
            long.len() < 100 && long.ends_with("(100000 characters)"),
            "{long}"
        );
    }
}

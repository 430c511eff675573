//! The progress bars of the long commands (`ftw design`, `ftw watch`, `ftw
//! seed-study`), on stderr.
//!
//! A command makes its bar here and drives it (`set_position`, `inc`,
//! `set_message`, `suspend` around log lines). The key decision: a bar is
//! drawn only when stderr is a terminal; otherwise it is hidden, so logs and
//! scripts that capture stderr see exactly the `error:` line and the logs.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// The bar of a GA run, one step per generation (`ftw design`, `ftw watch`).
pub(crate) const GENERATIONS: &str =
    "generation {pos}/{len} [{bar:30}] {msg} | ETA {eta} (at most)";

/// A bar of `len` steps in `template` (indicatif's syntax), hidden unless
/// stderr is a terminal.
pub(crate) fn bar(len: u64, template: &str) -> ProgressBar {
    let target = if std::io::stderr().is_terminal() {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let bar = ProgressBar::with_draw_target(Some(len), target);
    bar.set_style(
        ProgressStyle::with_template(template)
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar
}

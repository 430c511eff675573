//! The progress of the long commands (`ftw design`, `ftw watch`, `ftw
//! seed-study`, and `ftw evaluate` once it has run [`SHOW_AFTER`]), on stderr.
//!
//! A command makes its [`Progress`] here and drives it (`update`, `note`,
//! `suspend` around log lines). The key decision: on a terminal it is an
//! indicatif bar; otherwise (a log file, a pipe, CI) it is plain lines, one
//! per step but at most one every [`LINE_EVERY`] (the first and the last
//! step always), so that a redirected run still shows that it is alive and
//! how far it got, and a script that captures stderr reads whole lines.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::RecvTimeoutError;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The bar of a GA run, one step per generation (`ftw design`, `ftw watch`);
/// its message ends with the whole job's time left ([`eta_text`]), which
/// the bar cannot know (the phases after the search).
pub(crate) const GENERATIONS: &str = "generation {pos}/{len} [{bar:30}] {msg}";

/// The bar of one evaluation, one step per task point (`ftw evaluate`).
pub(crate) const TASK_POINTS: &str =
    "task points {pos}/{len} [{bar:30}] {percent}% | ETA {eta} (about)";

/// How long an evaluation runs before its progress is shown: a short one
/// prints nothing but its result.
pub(crate) const SHOW_AFTER: Duration = Duration::from_secs(2);

/// How often the progress of an evaluation is looked at.
const TICK: Duration = Duration::from_millis(100);

/// The least time between two plain progress lines.
pub(crate) const LINE_EVERY: Duration = Duration::from_secs(2);

/// A bar on a terminal, plain lines elsewhere.
pub(crate) struct Progress {
    bar: Option<ProgressBar>,
    len: u64,
    /// The word before `pos/len` on a plain line (`generation`).
    unit: &'static str,
    start: Instant,
    /// When the last plain line was written.
    last_line: Mutex<Option<Instant>>,
    /// The last phase note written as a line (not repeated).
    last_note: Mutex<String>,
    /// What the ETA is on a plain line: ` (about)` for an estimate from the
    /// steps' pace; `None` when the message carries the ETA (generations).
    eta_is: Option<&'static str>,
}

impl Progress {
    /// Progress over `len` steps: a bar in `template` (indicatif's syntax)
    /// on a terminal, else lines naming each step `unit pos/len`.
    pub(crate) fn new(len: u64, template: &str, unit: &'static str) -> Progress {
        Progress::to(std::io::stderr().is_terminal(), len, template, unit)
    }

    /// As [`Progress::new`], drawing a bar or not as told.
    fn to(terminal: bool, len: u64, template: &str, unit: &'static str) -> Progress {
        let bar = terminal.then(|| {
            let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
            bar.set_style(
                ProgressStyle::with_template(template)
                    .expect("a valid template")
                    .progress_chars("=> "),
            );
            bar
        });
        Progress {
            bar,
            len,
            unit,
            start: Instant::now(),
            last_line: Mutex::new(None),
            last_note: Mutex::new(String::new()),
            eta_is: None,
        }
    }

    /// The same progress for work that began at `start` (its ETA is an
    /// estimate, not a bound).
    fn since(mut self, start: Instant) -> Progress {
        self.start = start;
        self.eta_is = Some(" (about)");
        self.bar = self.bar.map(|b| b.with_elapsed(start.elapsed()));
        self
    }

    /// Step `pos` (1-based) is done; `msg` says how it went.
    pub(crate) fn update(&self, pos: u64, msg: &str) {
        if let Some(bar) = &self.bar {
            bar.set_position(pos);
            bar.set_message(msg.to_string());
            return;
        }
        if let Some(line) = self.line(pos, msg, Instant::now()) {
            let _ = writeln!(std::io::stderr(), "{line}");
        }
    }

    /// The plain line for step `pos` at `now`, or `None` when the last one
    /// was under [`LINE_EVERY`] ago (the first and last steps always get
    /// one):
    ///
    /// `unit pos/len: msg | elapsed s, ETA e s (about)`, with
    /// `e = elapsed / pos * (len - pos)`, or `unit pos/len: msg | elapsed s`
    /// when the message carries the ETA.
    fn line(&self, pos: u64, msg: &str, now: Instant) -> Option<String> {
        let mut last = self.last_line.lock().unwrap_or_else(|p| p.into_inner());
        let due =
            pos <= 1 || pos >= self.len || last.is_none_or(|t| now.duration_since(t) >= LINE_EVERY);
        if !due {
            return None;
        }
        *last = Some(now);
        let elapsed = now.duration_since(self.start).as_secs_f64();
        let Some(eta_is) = self.eta_is else {
            return Some(format!(
                "{} {pos}/{}: {msg} | {elapsed:.0} s",
                self.unit, self.len
            ));
        };
        let eta = elapsed / pos.max(1) as f64 * self.len.saturating_sub(pos) as f64;
        Some(format!(
            "{} {pos}/{}: {msg} | {elapsed:.0} s, ETA {eta:.0} s{eta_is}",
            self.unit, self.len
        ))
    }

    /// A change of phase (`refining`): the bar's message, or a line.
    pub(crate) fn note(&self, msg: &str) {
        match &self.bar {
            Some(bar) => bar.set_message(msg.to_string()),
            None => {
                let mut last = self.last_note.lock().unwrap_or_else(|p| p.into_inner());
                if *last != msg {
                    *last = msg.to_string();
                    let _ = writeln!(std::io::stderr(), "{msg}");
                }
            }
        }
    }
}

/// The whole job's time left as the progress shows it: `| ETA 12 s to 3 min
/// 05 s (whole job)`, or nothing before there is a pace.
pub(crate) fn eta_text(eta: Option<ftw_report::Eta>) -> String {
    eta.map_or(String::new(), |e| {
        format!(" | ETA {} (whole job)", e.text())
    })
}

/// A phase after the search as one line: `re-ranking: 8 designs at
/// grid 0.025, about 2 s`; the time is the phase's evaluations (in search
/// evaluations' worth) at the search's measured rate, `at most` when the
/// count is a bound.
pub(crate) fn phase_note(
    phase: &str,
    what: &str,
    search_evaluations: f64,
    bound: bool,
    seconds_per_evaluation: Option<f64>,
) -> String {
    let time = seconds_per_evaluation
        .filter(|t| t.is_finite() && *t > 0.0)
        .map_or(String::new(), |t| {
            let s = (search_evaluations * t).max(0.0);
            let s = if s < 10.0 {
                format!("{s:.1}")
            } else {
                format!("{s:.0}")
            };
            format!(", {} {s} s", if bound { "at most" } else { "about" })
        });
    format!("{phase}: {what}{time}")
}

impl Progress {
    /// Runs `f` (a log line) with the bar out of the way.
    pub(crate) fn suspend<R>(&self, f: impl FnOnce() -> R) -> R {
        match &self.bar {
            Some(bar) => bar.suspend(f),
            None => f(),
        }
    }

    /// Removes the bar (plain lines stay).
    pub(crate) fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// Runs `work`, handing it a counter of the task points it has done. With
/// `len` (the task points it will do), `work` runs on a thread of its own
/// and, once it has run [`SHOW_AFTER`], this thread shows its progress over
/// `len` points until it returns. A panic in `work` is passed on.
pub(crate) fn point_progress<T: Send>(
    len: Option<u64>,
    work: impl FnOnce(&AtomicUsize) -> T + Send,
) -> T {
    let done = AtomicUsize::new(0);
    let Some(len) = len else {
        return work(&done);
    };
    std::thread::scope(|s| {
        let start = Instant::now();
        // Dropped when `work` returns (or panics): the wait below ends at
        // once, not at its next tick.
        let (finished, wait) = std::sync::mpsc::channel::<()>();
        let done = &done;
        let handle = s.spawn(move || {
            let _finished = finished;
            work(done)
        });
        let mut shown: Option<Progress> = None;
        while let Err(RecvTimeoutError::Timeout) = wait.recv_timeout(TICK) {
            if start.elapsed() < SHOW_AFTER {
                continue;
            }
            let progress = shown
                .get_or_insert_with(|| Progress::new(len, TASK_POINTS, "task points").since(start));
            let pos = (done.load(Ordering::Relaxed) as u64).min(len);
            progress.update(
                pos,
                &format!("{:.0}%", 100.0 * pos as f64 / len.max(1) as f64),
            );
        }
        if let Some(progress) = &shown {
            progress.finish();
        }
        handle
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_lines_come_at_most_every_two_seconds_with_first_and_last_always() {
        let p = Progress::to(false, 10, GENERATIONS, "generation");
        let t0 = p.start;
        let first = p.line(1, "best 0.1", t0 + Duration::from_secs(1)).unwrap();
        assert_eq!(first, "generation 1/10: best 0.1 | 1 s");
        assert!(p.line(2, "x", t0 + Duration::from_millis(1500)).is_none());
        assert!(p.line(3, "x", t0 + Duration::from_secs(3)).is_some());
        assert!(p.line(4, "x", t0 + Duration::from_millis(3100)).is_none());
        let last = p.line(10, "best 0.2", t0 + Duration::from_millis(3200));
        assert_eq!(last.as_deref(), Some("generation 10/10: best 0.2 | 3 s"));
    }

    #[test]
    fn an_evaluation_line_counts_from_its_start_and_calls_its_eta_an_estimate() {
        let t0 = Instant::now();
        let p = Progress::to(false, 1000, TASK_POINTS, "task points").since(t0);
        let line = p.line(250, "25%", t0 + Duration::from_secs(4)).unwrap();
        assert_eq!(line, "task points 250/1000: 25% | 4 s, ETA 12 s (about)");
    }

    #[test]
    fn point_progress_returns_what_the_work_returns_and_its_count() {
        let n = point_progress(Some(10), |done| {
            for _ in 0..10 {
                done.fetch_add(1, Ordering::Relaxed);
            }
            done.load(Ordering::Relaxed)
        });
        assert_eq!(n, 10);
        assert_eq!(point_progress(None, |_| 7), 7);
    }
}

//! `ftw store check DIR` and `ftw store recover DIR`: the coordinator's job
//! store, checked to the last byte or rebuilt from what is intact (ftw-farm's
//! `store_repair`); `ftw store migrate --from A --to B`: every record of one
//! store copied into an empty one (SQLite to PostgreSQL or back) and checked
//! by digest. Run them with the coordinator stopped.

use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `ftw store`.
#[derive(Debug, clap::Args)]
pub struct StoreArgs {
    #[command(subcommand)]
    action: StoreAction,
}

#[derive(Debug, clap::Subcommand)]
enum StoreAction {
    /// Run SQLite's integrity check and verify the SHA-256 of every stored
    /// record; exit 0 when sound, 1 when damaged (each problem printed).
    Check {
        /// The coordinator's data directory (--data).
        #[arg(value_name = "DIR")]
        dir: PathBuf,
    },
    /// Build a new store from every record that reads back and verifies,
    /// keep the damaged file beside it (ftw.sqlite3.damaged-UNIX) and put
    /// the new one in its place. Jobs that lost a result file become failed.
    /// Prints what was kept of what was found and each loss; exit 0 when
    /// nothing was lost, 1 when it kept less than it found.
    Recover {
        /// The coordinator's data directory (--data).
        #[arg(value_name = "DIR")]
        dir: PathBuf,
    },
    /// Copy every record of a store (jobs with their ids and times, every
    /// generation, evaluation and result file, the id counter) into an
    /// empty store, then read the copy back and check every record's
    /// SHA-256 against the source's. A damaged source or a target that
    /// holds jobs is refused, and nothing copied.
    Migrate {
        /// The store to copy: a data directory (--data) or a PostgreSQL URL
        /// (--store, postgres://...).
        #[arg(long, value_name = "DIR|URL")]
        from: String,
        /// The empty store to copy into (made where there is none): a data
        /// directory or a PostgreSQL URL.
        #[arg(long, value_name = "DIR|URL")]
        to: String,
    },
}

/// The store a `--from` or `--to` names: a PostgreSQL URL, else a directory.
fn storage(flag: &str, text: &str) -> anyhow::Result<ftw_farm::Storage> {
    if text.starts_with("postgres://") || text.starts_with("postgresql://") {
        ftw_farm::Storage::postgres(text).map_err(|e| anyhow::anyhow!("{flag}: {e}"))
    } else {
        Ok(ftw_farm::Storage::Sqlite(PathBuf::from(text)))
    }
}

/// Runs `ftw store`.
pub fn run(args: &StoreArgs) -> anyhow::Result<ExitCode> {
    match &args.action {
        StoreAction::Check { dir } => {
            let report = ftw_farm::check_store(dir)?;
            println!(
                "{}: {} jobs, {} records verified",
                report.file.display(),
                report.jobs,
                report.verified
            );
            if report.is_sound() {
                println!("sound");
                Ok(ExitCode::SUCCESS)
            } else {
                for p in &report.problems {
                    println!("damaged: {p}");
                }
                println!(
                    "{} problems; `ftw store recover {}` rebuilds the store from what is intact",
                    report.problems.len(),
                    dir.display()
                );
                Ok(ExitCode::from(1))
            }
        }
        StoreAction::Recover { dir } => {
            let r = ftw_farm::recover_store(dir)?;
            let names = ["jobs", "generations", "evaluations", "result files"];
            let kept: Vec<String> = (0..4)
                .map(|t| format!("{} of {} {}", r.copied[t], r.found[t], names[t]))
                .collect();
            println!("{}: rebuilt, kept {}", r.file.display(), kept.join(", "));
            for l in &r.repaired {
                println!("repaired: {l}");
            }
            for l in &r.lost {
                println!("lost: {l}");
            }
            println!("the damaged file is kept as {}", r.damaged.display());
            if r.is_complete() {
                Ok(ExitCode::SUCCESS)
            } else {
                println!(
                    "recover kept less than it found: exit 1 (the damaged file holds the rest)"
                );
                Ok(ExitCode::from(1))
            }
        }
        StoreAction::Migrate { from, to } => {
            let report = ftw_farm::migrate_store(&storage("--from", from)?, &storage("--to", to)?)?;
            let [jobs, generations, evaluations, files] = report.copied;
            println!(
                "copied {jobs} jobs, {generations} generations, {evaluations} evaluations and \
                 {files} result files, each verified by SHA-256 in the target; the next job \
                 id is job-{}",
                report.last_job + 1
            );
            Ok(ExitCode::SUCCESS)
        }
    }
}

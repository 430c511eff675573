//! `ftw`: the command line of FTW.
//!
//! This crate is thin on purpose: it parses arguments, calls `ftw-spec` (robot
//! and job files), `ftw-workspace` (the estimator), `ftw-designer` (the GA and
//! the seed study), `ftw-report` (files, figures, tables) and `ftw-farm`, and
//! prints. It does no numerics and draws nothing of its own. The contract it
//! keeps (DESIGN.md section 7):
//!
//! - `ftw evaluate ROBOT.toml [--grid G] [--orientations N] [--json] [--plot FILE.svg] [--threads N]`
//!   (or `ftw evaluate ARM.urdf --task KIND ...` for a URDF serial chain)
//!   prints `S_F`, `S_0max` and their ratio; `--json` prints one JSON object
//!   with at least `s_f`, `s_0max`, `ratio`, `units`, `grid`, `orientations`,
//!   `cells`, `seconds`. More than `--max-points N` task points (default
//!   4,000,000) are refused before anything runs, with the estimated memory
//!   and time.
//! - `ftw urdf ROBOT.toml [-o OUT.urdf]` writes the robot as a URDF.
//! - `ftw convergence ROBOT.toml [--grids 0.04,0.02,...] [--orientations N] [--reference S]`
//!   prints a Markdown table of the estimate over a sequence of grids.
//! - `ftw design JOB.toml --out DIR [--threads N] [--force]` runs the GA
//!   designer and writes `DIR/result.json` (deterministic), `DIR/best.toml`,
//!   `DIR/best.urdf`, `DIR/convergence.svg`, `DIR/workspace.svg` and
//!   `DIR/run.json` (timings); a DIR holding another job's result is refused
//!   without `--force`.
//! - `ftw coordinator --listen ADDR (--data DIR | --store postgres://...) [--metrics ADDR]
//!   [--http ADDR]`, `ftw worker
//!   --coordinator URL [--capacity N]`, `ftw health`, and the clients `ftw
//!   submit JOB.toml` (prints the job id), `ftw watch ID`, `ftw result ID --out
//!   DIR` (the files of `ftw design`), `ftw cancel ID`, `ftw delete ID`, `ftw jobs`; the farm
//!   reads FTW_COORDINATOR, FTW_TOKEN
//!   (clients), FTW_WORKER_TOKEN (workers), FTW_TLS_CERT/FTW_TLS_KEY
//!   (coordinator) and FTW_TLS_CA (clients, workers).
//! - `ftw seed-study JOB.toml [--samples 1000] --out DIR [--generations N]`
//!   compares random and manifold-seeded initial populations and writes
//!   `DIR/histogram.svg`, `DIR/convergence.svg` and `DIR/summary.json`.
//! - Exit status 0 on success, 2 on any error, with exactly one line
//!   `error: ...` on stderr. Logs go to stderr, filtered by `RUST_LOG`
//!   (default `warn`, with the farm's start lines, target
//!   [`ftw_farm::SERVICE_LOG`], at `info`).

mod convergence;
mod design;
mod evaluate;
mod farm;
mod help;
mod progress;
mod seed_list;
mod seed_study;
mod seeds;
mod shared;
mod store;
mod urdf;

use clap::{Parser, Subcommand};
use std::io::{IsTerminal, Write};
use std::process::ExitCode;

/// Failure-tolerant workspaces of redundant robot arms.
#[derive(Debug, Parser)]
#[command(name = "ftw", version, about, propagate_version = true)]
#[command(
    after_help = "Exit status: 0 on success, 2 on any error (one line `error: ...` on stderr).\nLogs: RUST_LOG=info (default warn, and where a coordinator listens and that a worker connected), on stderr."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Estimate S_F, S_0max and their ratio for a robot file or a URDF.
    #[command(after_help = help::EVALUATE)]
    Evaluate(evaluate::EvaluateArgs),
    /// Write a robot file as a URDF serial chain of revolute joints.
    #[command(after_help = help::URDF)]
    Urdf(urdf::UrdfArgs),
    /// Tabulate the estimate over a sequence of grids (Markdown).
    Convergence(convergence::ConvergenceArgs),
    /// Run the genetic-algorithm designer on a job file; writes DIR/result.json,
    /// DIR/best.toml, DIR/best.urdf, DIR/convergence.svg, DIR/workspace.svg
    /// and DIR/run.json.
    #[command(after_help = help::DESIGN)]
    Design(design::DesignArgs),
    /// Run the farm's coordinator: the GA loop of every submitted job, a
    /// durable job store, fitness tasks leased to workers over gRPC.
    #[command(after_help = help::COORDINATOR)]
    Coordinator(farm::CoordinatorArgs),
    /// Run a stateless farm worker that evaluates tasks for a coordinator.
    #[command(after_help = help::WORKER)]
    Worker(farm::WorkerArgs),
    /// Exit 0 when the coordinator's gRPC health reports SERVING, else 1.
    #[command(after_help = help::CLIENT)]
    Health(farm::HealthArgs),
    /// Submit a job file to the coordinator; prints the job id.
    #[command(after_help = help::CLIENT)]
    Submit(farm::SubmitArgs),
    /// Follow a job's generations until it ends (exit 0 when it succeeded).
    #[command(after_help = help::CLIENT)]
    Watch(farm::JobIdArgs),
    /// Fetch a succeeded job's files (result.json, best.toml, best.urdf, convergence.svg).
    #[command(after_help = help::CLIENT)]
    Result(farm::ResultArgs),
    /// Cancel a queued or running job.
    #[command(after_help = help::CLIENT)]
    Cancel(farm::JobIdArgs),
    /// Delete a job that ended (succeeded, failed or cancelled) and its
    /// stored generations, evaluations and result files.
    Delete(farm::JobIdArgs),
    /// List the coordinator's jobs, newest first.
    #[command(after_help = help::CLIENT)]
    Jobs(farm::JobsArgs),
    /// Check the coordinator's job store to the last byte, or rebuild a
    /// damaged one from what is intact (coordinator stopped).
    Store(store::StoreArgs),
    /// Compare the initial fitness of random and manifold-seeded chromosomes
    /// and a GA run from each; writes DIR/histogram.svg, DIR/convergence.svg
    /// and DIR/summary.json.
    SeedStudy(seed_study::SeedStudyArgs),
}

fn main() -> ExitCode {
    init_logging();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return clap_error(e),
    };
    let result = match cli.command {
        Command::Evaluate(args) => evaluate::run(&args),
        Command::Urdf(args) => urdf::run(&args),
        Command::Convergence(args) => convergence::run(&args),
        Command::Design(args) => seeds::run(&args),
        Command::Coordinator(args) => farm::coordinator(&args),
        Command::Worker(args) => farm::worker(&args),
        Command::Health(args) => match farm::health(&args) {
            Ok(code) => return code,
            Err(e) => Err(e),
        },
        Command::Submit(args) => farm::submit(&args),
        Command::Watch(args) => farm::watch(&args),
        Command::Result(args) => farm::result(&args),
        Command::Cancel(args) => farm::cancel(&args),
        Command::Delete(args) => farm::delete(&args),
        Command::Jobs(args) => farm::jobs(&args),
        Command::Store(args) => match store::run(&args) {
            Ok(code) => return code,
            Err(e) => Err(e),
        },
        Command::SeedStudy(args) => seed_study::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => fail(&format!("{e:#}")),
    }
}

/// Prints `error: <message>` as one line and returns exit status 2.
fn fail(message: &str) -> ExitCode {
    let line = message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ");
    let _ = writeln!(std::io::stderr(), "error: {line}");
    ExitCode::from(2)
}

/// Help and version go to stdout as clap formats them; a usage error becomes
/// one `error:` line (clap's message without the usage block), status 2.
fn clap_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        let _ = e.print();
        return if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
            ExitCode::from(2)
        } else {
            ExitCode::SUCCESS
        };
    }
    let text = e.render().to_string();
    let message: Vec<&str> = text
        .lines()
        .map(str::trim)
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
        .filter(|l| !l.is_empty())
        .collect();
    let message = message.join(" ");
    let message = message.strip_prefix("error: ").unwrap_or(&message);
    fail(&format!("{message} (see `ftw --help`)"))
}

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain()
        .filter_map(|c| c.downcast_ref::<std::io::Error>())
        .any(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
}

/// Logs on stderr, filtered by `RUST_LOG` (default `warn`, with the one
/// line a coordinator writes about where it listens and the one a worker
/// writes when it connects at `info`; an unparsable value falls back to the
/// default rather than failing).
fn init_logging() {
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| EnvFilter::new(format!("warn,{}=info", ftw_farm::SERVICE_LOG)));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .init();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cli_definition_is_consistent() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}

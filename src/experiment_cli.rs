//! `sonarflow experiment run | report | list`: the command line of [`sonarflow::experiment`].

use clap::Subcommand;
use sonarflow::experiment::{self, Failure, RunArgs};
use sonarflow::runtime::Registry;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Subcommand)]
pub enum Experiment {
    /// Run every run that is not done (each in its own process, `--jobs` at once), then write
    /// the report. Exit 0 when every run succeeded, 3 when some failed (the report lists them),
    /// 2 for an invalid file, 130 when interrupted (run again to resume).
    Run {
        file: PathBuf,
        /// The experiment's `[quick]` variant: fewer seeds, shorter runs.
        #[arg(long)]
        quick: bool,
        /// Runs at once. Default: the machine's cores.
        #[arg(long)]
        jobs: Option<usize>,
        /// Run only the K-th of N shares of the runs (K = 1..N), e.g. one per machine; the
        /// report merges the shards' folders.
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
        /// Redo runs that are done.
        #[arg(long)]
        force: bool,
        /// Redo runs that failed.
        #[arg(long)]
        retry_failed: bool,
        /// The results folder. Default: the file's `out` (or `out/experiments/NAME`).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Stop a run after this many seconds and record it as failed. Default: the file's
        /// `time_limit_s` (or 3600).
        #[arg(long, value_name = "SECONDS")]
        time_limit: Option<f64>,
    },
    /// Write the report (runs.csv, runs.json, report.md and the figures) from the results
    /// there are; several `--results` folders (shards) are merged.
    Report {
        file: PathBuf,
        #[arg(long)]
        quick: bool,
        /// A folder of results (repeatable). Default: the experiment's.
        #[arg(long = "results", value_name = "DIR")]
        results: Vec<PathBuf>,
        /// Where the report goes. Default: the experiment's folder.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// List the runs with their ids, settings and whether they are done.
    List {
        file: PathBuf,
        #[arg(long)]
        quick: bool,
    },
}

pub fn command(registry: &Registry, what: Experiment) -> ExitCode {
    let result = match what {
        Experiment::Run {
            file,
            quick,
            jobs,
            shard,
            force,
            retry_failed,
            out,
            time_limit,
        } => {
            let jobs =
                jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
            experiment::run(
                registry,
                RunArgs {
                    file,
                    quick,
                    jobs,
                    shard,
                    force,
                    retry_failed,
                    out,
                    time_limit_s: time_limit,
                },
            )
        }
        Experiment::Report {
            file,
            quick,
            results,
            out,
        } => experiment::report(registry, &file, quick, results, out).map(|_| ()),
        Experiment::List { file, quick } => experiment::list(registry, &file, quick),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure { message, code }) => {
            if message.starts_with("error") {
                eprintln!("{message}");
            } else {
                eprintln!("error: {message}");
            }
            ExitCode::from(code)
        }
    }
}

//! `sonarflow experiment`: one graph over many settings, seeds and logs, each run in its own
//! process, resumable and shardable, with a reproducible report.
//!
//! - [`file`]: the experiment file and its validation;
//! - [`plan`]: the runs it expands to, their ids and shards;
//! - [`exec`]: running them (jobs, time limit, resume);
//! - [`report`] and `plot`: the CSV, JSON and Markdown report with its figures.

pub mod exec;
pub mod file;
pub mod plan;
mod plot;
pub mod report;
pub mod stats;

use sonarflow_runtime::Registry;
use std::path::PathBuf;

/// What `sonarflow experiment run` was asked.
pub struct RunArgs {
    pub file: PathBuf,
    pub quick: bool,
    pub jobs: usize,
    pub shard: Option<String>,
    pub force: bool,
    pub retry_failed: bool,
    pub out: Option<PathBuf>,
    pub time_limit_s: Option<f64>,
}

/// Why an experiment command stopped, with the exit code it gives.
pub struct Failure {
    pub message: String,
    pub code: u8,
}

fn fail(code: u8) -> impl Fn(String) -> Failure {
    move |message| Failure { message, code }
}

/// Loads the file with the command line's `--out` and `--time-limit`, and plans its runs.
fn prepare(
    registry: &Registry,
    file: &std::path::Path,
    quick: bool,
    out: Option<PathBuf>,
) -> Result<(file::Experiment, Vec<plan::Run>), Failure> {
    let mut e = file::load(file, quick).map_err(fail(2))?;
    if let Some(o) = out {
        e.report = o.clone();
        e.out = o;
    }
    let runs = plan::plan(&e, registry).map_err(fail(2))?;
    Ok((e, runs))
}

/// Runs what is not done (of this shard), then writes the report when every run has a result.
pub fn run(registry: &Registry, a: RunArgs) -> Result<(), Failure> {
    let (mut e, runs) = prepare(registry, &a.file, a.quick, a.out.clone())?;
    if let Some(t) = a.time_limit_s {
        e.time_limit_s = t;
    }
    let mine = match &a.shard {
        Some(s) => {
            let (k, n) = plan::parse_shard(s).map_err(fail(2))?;
            plan::shard(runs.clone(), k, n)
        }
        None => runs.clone(),
    };
    // On Linux the running executable itself, even when a rebuild has replaced the file
    // meanwhile: every run of one experiment runs the same program.
    let proc_exe = PathBuf::from("/proc/self/exe");
    let exe = if cfg!(target_os = "linux") && proc_exe.exists() {
        proc_exe
    } else {
        std::env::current_exe()
            .map_err(|err| format!("cannot find the sonarflow executable: {err}"))
            .map_err(fail(1))?
    };
    let options = exec::Options {
        jobs: a.jobs,
        force: a.force,
        retry_failed: a.retry_failed,
        exe,
    };
    let summary = exec::run_all(&e, &mine, &options).map_err(fail(130))?;
    let results = report::gather(&runs, std::slice::from_ref(&e.out));
    let missing = results.iter().filter(|r| r.1.is_none()).count();
    if missing == 0 {
        report::write(&e, &results, &e.report).map_err(fail(1))?;
        eprintln!("report: `{}`", e.report.join("report.md").display());
    } else {
        eprintln!(
            "{missing} runs of other shards have no result here; `sonarflow experiment report {}` merges the shards' folders (`--results`)",
            a.file.display()
        );
    }
    eprintln!(
        "{} runs: {} ran now ({} failed), {} done before",
        mine.len(),
        summary.ran,
        summary.failed,
        summary.skipped
    );
    let failed = results
        .iter()
        .filter(|r| r.1.as_ref().is_some_and(|x| !x.ok()))
        .count();
    if failed > 0 {
        return Err(Failure {
            message: format!("{failed} runs failed (the report lists them with their errors)"),
            code: 3,
        });
    }
    Ok(())
}

/// Writes the report from the results in `results` (default: the experiment's folder) into
/// `out` (default: the experiment's `report` folder).
pub fn report(
    registry: &Registry,
    file: &std::path::Path,
    quick: bool,
    results: Vec<PathBuf>,
    out: Option<PathBuf>,
) -> Result<String, Failure> {
    let (e, runs) = prepare(registry, file, quick, None)?;
    let dirs = if results.is_empty() {
        vec![e.out.clone()]
    } else {
        results
    };
    let gathered = report::gather(&runs, &dirs);
    let out = out.unwrap_or_else(|| e.report.clone());
    let md = report::write(&e, &gathered, &out).map_err(fail(1))?;
    eprintln!("report: `{}`", out.join("report.md").display());
    Ok(md)
}

/// Prints every run with its id, settings and state.
pub fn list(registry: &Registry, file: &std::path::Path, quick: bool) -> Result<(), Failure> {
    let (e, runs) = prepare(registry, file, quick, None)?;
    for r in &runs {
        let state = match exec::read_result(&e.out, r) {
            Some(x) if x.ok() => "done".to_string(),
            Some(x) => format!("failed: {}", x.error.unwrap_or_default()),
            None => "to run".into(),
        };
        println!("{:>4} {} {}  {state}", r.index + 1, r.id, r.label());
    }
    Ok(())
}

//! Running an experiment's runs: each in its own `sonarflow run` process, up to `jobs` at once,
//! with a time limit; a run's `result.json` is written last and atomically, so a run folder
//! without one is unfinished and an interrupted experiment resumes where it stopped.

use super::file::{Experiment, Metrics};
use super::plan::{set_arg, Run};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// How to run.
pub struct Options {
    /// Runs at once.
    pub jobs: usize,
    /// Redo runs that are done.
    pub force: bool,
    /// Redo runs that failed (done runs that succeeded stay).
    pub retry_failed: bool,
    /// The `sonarflow` executable the runs run.
    pub exe: PathBuf,
}

/// What a run came to, as its `result.json` holds it.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct RunResult {
    pub id: String,
    pub index: usize,
    pub settings: serde_json::Map<String, serde_json::Value>,
    /// "ok" or "failed".
    pub status: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Every number collected, by dotted name (`evaluation.precision`).
    pub values: serde_json::Map<String, serde_json::Value>,
    /// Wall time of the run, seconds (in the run's file, not in the report).
    pub seconds: f64,
}

impl RunResult {
    pub fn ok(&self) -> bool {
        self.status == "ok"
    }
}

/// How many runs were skipped as done, run, and failed.
#[derive(Debug, Default)]
pub struct Summary {
    pub skipped: usize,
    pub ran: usize,
    pub failed: usize,
}

/// The folder of a run's files (the graph's `${out}`).
pub fn run_dir(out: &Path, run: &Run) -> PathBuf {
    out.join("runs").join(&run.id)
}

/// A run's result, when it is done.
pub fn read_result(out: &Path, run: &Run) -> Option<RunResult> {
    let text = std::fs::read_to_string(run_dir(out, run).join("result.json")).ok()?;
    serde_json::from_str(&text).ok()
}

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// Ctrl-C and SIGTERM stop the experiment: the running runs are stopped and left unfinished
/// (their folders have no result), and the next `run` redoes them.
fn catch_signals() {
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
    }
}

enum Outcome {
    Done(Box<RunResult>),
    Interrupted,
}

/// Runs every run of `runs` that is not done, `jobs` at once. Err when interrupted or when the
/// results cannot be written.
pub fn run_all(e: &Experiment, runs: &[Run], o: &Options) -> Result<Summary, String> {
    let mut summary = Summary::default();
    let mut todo = Vec::new();
    for r in runs {
        match read_result(&e.out, r) {
            Some(res) if !o.force && (res.ok() || !o.retry_failed) => summary.skipped += 1,
            _ => todo.push(r),
        }
    }
    std::fs::create_dir_all(e.out.join("runs"))
        .map_err(|err| format!("cannot create `{}`: {err}", e.out.join("runs").display()))?;
    eprintln!(
        "experiment `{}`: {} runs, {} done before, {} to run with {} jobs; results in `{}`",
        e.name,
        runs.len(),
        summary.skipped,
        todo.len(),
        o.jobs,
        e.out.display()
    );
    catch_signals();
    let bar = bar(todo.len());
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel::<(usize, Outcome)>();
    let mut write_error = None;
    std::thread::scope(|s| {
        for _ in 0..o.jobs.max(1).min(todo.len().max(1)) {
            let tx = tx.clone();
            let (todo, next) = (&todo, &next);
            s.spawn(move || loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                if i >= todo.len() || INTERRUPTED.load(Ordering::SeqCst) {
                    break;
                }
                let outcome = run_one(e, todo[i], o);
                let stop = matches!(outcome, Outcome::Interrupted);
                if tx.send((i, outcome)).is_err() || stop {
                    break;
                }
            });
        }
        drop(tx);
        for (i, outcome) in rx {
            let Outcome::Done(res) = outcome else {
                continue;
            };
            summary.ran += 1;
            let r = todo[i];
            let line = match &res.error {
                None => format!("ok ({:.1} s)", res.seconds),
                Some(m) => {
                    summary.failed += 1;
                    format!("FAILED ({:.1} s): {m}", res.seconds)
                }
            };
            let line = format!("run {} [{}] {}: {line}", r.index + 1, r.id, r.label());
            if let Err(err) = write_result(&e.out, r, &res) {
                write_error.get_or_insert(err);
            }
            if bar.is_hidden() {
                eprintln!("{line}");
            } else {
                bar.println(line);
            }
            bar.inc(1);
        }
    });
    bar.finish_and_clear();
    if let Some(err) = write_error {
        return Err(err);
    }
    if INTERRUPTED.load(Ordering::SeqCst) {
        return Err(format!(
            "interrupted: {} of {} runs done; `sonarflow experiment run {}` again resumes",
            summary.skipped + summary.ran,
            runs.len(),
            e.file.display()
        ));
    }
    Ok(summary)
}

fn bar(len: usize) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len as u64);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "[{bar:30}] {pos}/{len} runs, {elapsed} elapsed, eta {eta}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

/// Written to a temporary file and renamed, so a result is there whole or not at all.
fn write_result(out: &Path, run: &Run, res: &RunResult) -> Result<(), String> {
    let dir = run_dir(out, run);
    let tmp = dir.join("result.json.tmp");
    let text = serde_json::to_string_pretty(res).unwrap_or_default();
    std::fs::write(&tmp, text + "\n")
        .and_then(|_| std::fs::rename(&tmp, dir.join("result.json")))
        .map_err(|err| {
            format!(
                "cannot write `{}`: {err}",
                dir.join("result.json").display()
            )
        })
}

fn run_one(e: &Experiment, run: &Run, o: &Options) -> Outcome {
    let started = Instant::now();
    let dir = run_dir(&e.out, run);
    let dir = std::path::absolute(&dir).unwrap_or(dir);
    let result = |error: Option<String>, values| {
        Outcome::Done(Box::new(RunResult {
            id: run.id.clone(),
            index: run.index,
            settings: (run.settings.iter())
                .map(|(k, v)| (k.clone(), toml_to_json(v)))
                .collect(),
            status: if error.is_none() { "ok" } else { "failed" }.into(),
            // The run's folder differs between machines and result folders; the message must
            // not, or merged shards would not give the same report.
            error: error.map(|m| m.replace(&dir.display().to_string(), "${out}")),
            values,
            seconds: started.elapsed().as_secs_f64(),
        }))
    };
    // What an earlier, unfinished attempt left goes first.
    let _ = std::fs::remove_dir_all(&dir);
    let log = match std::fs::create_dir_all(&dir)
        .and_then(|_| std::fs::File::create(dir.join("log.txt")))
    {
        Ok(f) => f,
        Err(err) => {
            return result(
                Some(format!("cannot create `{}`: {err}", dir.display())),
                Default::default(),
            )
        }
    };
    let mut cmd = Command::new(&o.exe);
    cmd.arg("run").arg(&e.graph).arg("--quiet");
    for a in &run.set_args {
        cmd.arg("--set").arg(a);
    }
    cmd.arg("--set").arg(set_arg(
        "out",
        &toml::Value::String(dir.display().to_string()),
    ));
    if e.metrics != Metrics::None {
        cmd.arg("--metrics-json").arg(dir.join("metrics.json"));
    }
    cmd.stdin(Stdio::null());
    match log.try_clone() {
        Ok(l) => cmd.stdout(l),
        Err(_) => cmd.stdout(Stdio::null()),
    };
    cmd.stderr(log);
    isolate(&mut cmd);
    let mut child = match cmd.spawn() {
        Ok(c) => c,
        Err(err) => {
            return result(
                Some(format!("cannot start `{}`: {err}", o.exe.display())),
                Default::default(),
            )
        }
    };
    let limit = Duration::from_secs_f64(e.time_limit_s);
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break Ok(status),
            Ok(None) => {}
            Err(err) => break Err(format!("cannot wait for the run: {err}")),
        }
        if INTERRUPTED.load(Ordering::SeqCst) {
            let _ = child.kill();
            let _ = child.wait();
            return Outcome::Interrupted;
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            break Err(format!(
                "stopped at the time limit of {} s (`time_limit_s`)",
                e.time_limit_s
            ));
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    match status {
        Err(m) => result(Some(m), Default::default()),
        Ok(s) if !s.success() => {
            let code = s
                .code()
                .map(|c| format!("exit code {c}"))
                .unwrap_or_else(|| "killed by a signal".into());
            result(
                Some(format!("{code}: {}", log_tail(&dir.join("log.txt")))),
                Default::default(),
            )
        }
        Ok(_) => match collect(e, run, &dir) {
            Ok(values) => result(None, values),
            Err(m) => result(Some(m), Default::default()),
        },
    }
}

/// The run's own process group (a Ctrl-C at the terminal reaches the experiment, which stops
/// the runs itself) and, on Linux, death with the experiment (a killed experiment leaves no
/// run behind writing into its folder).
fn isolate(cmd: &mut Command) {
    use std::os::unix::process::CommandExt;
    cmd.process_group(0);
    #[cfg(target_os = "linux")]
    // SAFETY: prctl is async-signal-safe and touches only the child.
    unsafe {
        cmd.pre_exec(|| {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
            Ok(())
        });
    }
}

/// The last lines of a failed run's output that say why.
fn log_tail(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let lines: Vec<&str> = text
        .lines()
        .map(str::trim_end)
        .filter(|l| !l.is_empty())
        .collect();
    let errors: Vec<&str> = lines
        .iter()
        .copied()
        .filter(|l| l.starts_with("error"))
        .collect();
    let pick = if errors.is_empty() { &lines } else { &errors };
    let tail = pick[pick.len().saturating_sub(3)..].join(" | ");
    if tail.is_empty() {
        "the run printed nothing".into()
    } else if tail.chars().count() > 600 {
        tail.chars().take(600).collect::<String>() + "…"
    } else {
        tail
    }
}

/// Every number of the run's collected files and metrics, by dotted name.
fn collect(
    e: &Experiment,
    run: &Run,
    dir: &Path,
) -> Result<serde_json::Map<String, serde_json::Value>, String> {
    let mut values = serde_json::Map::new();
    for (name, template) in &e.collect {
        let path = fill(e, run, template, dir);
        let text = std::fs::read_to_string(&path)
            .map_err(|err| format!("the run wrote no `{template}` ({err})"))?;
        let json: serde_json::Value = serde_json::from_str(&text).map_err(|err| {
            format!(
                "`{template}` is not JSON: {err} (line {}, column {})",
                err.line(),
                err.column()
            )
        })?;
        flatten(name, &json, &mut values, 0);
    }
    if e.metrics != Metrics::None {
        let path = dir.join("metrics.json");
        let text = std::fs::read_to_string(&path)
            .map_err(|err| format!("the run wrote no metrics ({err})"))?;
        let json: serde_json::Value = serde_json::from_str(&text)
            .map_err(|err| format!("the run's metrics are not JSON: {err}"))?;
        metrics(&json, e.metrics == Metrics::All, &mut values);
    }
    Ok(values)
}

/// A collect path with `${out}` (the run's folder) and `${NAME}` (the run's variables: the
/// settings without a dot) filled in, as the graph fills its own.
fn fill(e: &Experiment, run: &Run, template: &str, dir: &Path) -> String {
    let mut path = template.replace("${out}", &dir.display().to_string());
    for (k, v) in e.fixed.iter().chain(&run.settings) {
        if !k.contains('.') {
            path = path.replace(&format!("${{{k}}}"), &super::plan::show(v));
        }
    }
    path
}

/// Numbers of nested objects under `prefix.key.key`, and of short arrays (a confusion matrix)
/// under `prefix.0.1`; longer arrays (series, lists of detections) are left out.
pub fn flatten(
    prefix: &str,
    v: &serde_json::Value,
    out: &mut serde_json::Map<String, serde_json::Value>,
    depth: usize,
) {
    match v {
        serde_json::Value::Number(n) => {
            out.insert(prefix.to_string(), serde_json::Value::Number(n.clone()));
        }
        serde_json::Value::Object(o) if depth < 6 => {
            for (k, v) in o {
                flatten(&format!("{prefix}.{k}"), v, out, depth + 1);
            }
        }
        serde_json::Value::Array(a) if depth < 6 && a.len() <= SHORT_ARRAY => {
            for (i, v) in a.iter().enumerate() {
                flatten(&format!("{prefix}.{i}"), v, out, depth + 1);
            }
        }
        _ => {}
    }
}

/// Arrays up to this long are collected element by element.
pub const SHORT_ARRAY: usize = 16;

const COUNTS: &[&str] = &[
    "messages_in",
    "messages_out",
    "unconnected_out",
    "discarded",
    "out_of_order",
    "link_lost",
];
const TIMINGS: &[&str] = &["busy_s", "blocked_s"];

/// `metrics.NODE.FIELD` for the counters (and with `all`, the timings and `metrics.wall_s`,
/// `metrics.peak_rss_mib`).
fn metrics(
    json: &serde_json::Value,
    all: bool,
    out: &mut serde_json::Map<String, serde_json::Value>,
) {
    if all {
        for k in ["wall_s", "peak_rss_mib"] {
            if let Some(v) = json.get(k).filter(|v| v.is_number()) {
                out.insert(format!("metrics.{k}"), v.clone());
            }
        }
    }
    for node in json
        .get("nodes")
        .and_then(|n| n.as_array())
        .into_iter()
        .flatten()
    {
        let Some(name) = node.get("node").and_then(|n| n.as_str()) else {
            continue;
        };
        let fields = COUNTS.iter().chain(if all { TIMINGS } else { &[] });
        for f in fields {
            if let Some(v) = node.get(*f).filter(|v| v.is_number()) {
                out.insert(format!("metrics.{name}.{f}"), v.clone());
            }
        }
    }
}

pub fn toml_to_json(v: &toml::Value) -> serde_json::Value {
    match v {
        toml::Value::String(s) => s.clone().into(),
        toml::Value::Integer(i) => (*i).into(),
        toml::Value::Float(f) => serde_json::Number::from_f64(*f)
            .map(serde_json::Value::Number)
            .unwrap_or_else(|| f.to_string().into()),
        toml::Value::Boolean(b) => (*b).into(),
        other => other.to_string().into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nested_numbers_are_flattened_and_arrays_left_out() {
        let v: serde_json::Value = serde_json::from_str(
            r#"{"precision": 0.5, "per_class": {"rock": {"n": 3}}, "c": [[1, 2]], "series": [[0, 1], [1, 1], [2, 1], [3, 1], [4, 1], [5, 1], [6, 1], [7, 1], [8, 1], [9, 1], [10, 1], [11, 1], [12, 1], [13, 1], [14, 1], [15, 1], [16, 1]], "name": "x"}"#,
        )
        .unwrap();
        let mut out = serde_json::Map::new();
        flatten("evaluation", &v, &mut out, 0);
        let keys: Vec<&str> = out.keys().map(String::as_str).collect();
        assert_eq!(
            keys,
            [
                "evaluation.c.0.0",
                "evaluation.c.0.1",
                "evaluation.per_class.rock.n",
                "evaluation.precision"
            ]
        );
    }

    #[test]
    fn metrics_counts_leave_the_timings_out() {
        let v: serde_json::Value = serde_json::from_str(
            r#"{"wall_s": 1.5, "nodes": [{"node": "sim", "messages_out": 7, "busy_s": 0.1}]}"#,
        )
        .unwrap();
        let mut counts = serde_json::Map::new();
        metrics(&v, false, &mut counts);
        assert_eq!(counts.len(), 1);
        assert_eq!(counts["metrics.sim.messages_out"], 7);
        let mut all = serde_json::Map::new();
        metrics(&v, true, &mut all);
        assert_eq!(all.len(), 3);
        assert_eq!(all["metrics.wall_s"], 1.5);
    }
}

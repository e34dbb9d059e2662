//! `sonarflow experiment`: an experiment killed half way resumes without redoing its finished
//! runs and reports the same bytes as one never interrupted; two shards merged report the same
//! as one run; a failing and a hanging run are in the report with their reasons; and the
//! shipped experiments' quick variants run.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_sonarflow");
const TICK: &str = "tests/experiments/tick.toml";

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sonarflow-exp-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Runs `sonarflow ARGS`; (exit code, stderr).
fn sonarflow(args: &[&str]) -> (i32, String) {
    let out = Command::new(BIN)
        .args(args)
        .output()
        .expect("sonarflow runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn done(out: &Path) -> usize {
    std::fs::read_dir(out.join("runs"))
        .map(|d| {
            d.flatten()
                .filter(|e| e.path().join("result.json").exists())
                .count()
        })
        .unwrap_or(0)
}

fn report_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    ["report.md", "runs.csv", "runs.json", "plot_1.png"]
        .iter()
        .map(|f| {
            (
                f.to_string(),
                std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{}/{f}: {e}", dir.display())),
            )
        })
        .collect()
}

fn same_report(a: &Path, b: &Path) {
    for ((name, x), (_, y)) in report_files(a).iter().zip(report_files(b)) {
        assert!(
            *x == y,
            "{name} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

#[test]
fn killed_half_way_it_resumes_and_reports_the_same_bytes() {
    let whole = scratch("whole");
    let (code, log) = sonarflow(&[
        "experiment",
        "run",
        TICK,
        "--jobs",
        "2",
        "--out",
        whole.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{log}");
    assert_eq!(done(&whole), 30);
    assert!(
        log.contains("30 runs: 30 ran now (0 failed), 0 done before"),
        "{log}"
    );

    // Killed (SIGKILL: no chance to tidy up) once a third of the runs are done.
    let cut = scratch("cut");
    let mut child = Command::new(BIN)
        .args([
            "experiment",
            "run",
            TICK,
            "--jobs",
            "2",
            "--out",
            cut.to_str().unwrap(),
        ])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while done(&cut) < 10 && t0.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = done(&cut);
    assert!((10..30).contains(&before), "{before} runs done when killed");
    let stamps: Vec<_> = (std::fs::read_dir(cut.join("runs")).unwrap().flatten())
        .filter_map(|e| std::fs::metadata(e.path().join("result.json")).ok())
        .map(|m| m.modified().unwrap())
        .collect();

    let (code, log) = sonarflow(&[
        "experiment",
        "run",
        TICK,
        "--jobs",
        "2",
        "--out",
        cut.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{log}");
    let ran = log.lines().filter(|l| l.starts_with("run ")).count();
    assert_eq!(ran + before, 30, "{log}");
    assert!(log.contains(&format!("{before} done before")), "{log}");
    let after: Vec<_> = (std::fs::read_dir(cut.join("runs")).unwrap().flatten())
        .filter_map(|e| std::fs::metadata(e.path().join("result.json")).ok())
        .map(|m| m.modified().unwrap())
        .collect();
    assert!(
        stamps.iter().all(|s| after.contains(s)),
        "a finished run was redone"
    );
    same_report(&whole, &cut);

    // Two shards in their own folders, merged by `report`.
    let (a, b, merged) = (scratch("shard1"), scratch("shard2"), scratch("merged"));
    for (k, dir) in [("1/2", &a), ("2/2", &b)] {
        let (code, log) = sonarflow(&[
            "experiment",
            "run",
            TICK,
            "--shard",
            k,
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{log}");
        assert!(log.contains("15 runs: 15 ran now"), "{log}");
        assert!(
            log.contains("runs of other shards have no result here"),
            "{log}"
        );
    }
    let (code, log) = sonarflow(&[
        "experiment",
        "report",
        TICK,
        "--results",
        a.to_str().unwrap(),
        "--results",
        b.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{log}");
    same_report(&whole, &merged);
    let md = std::fs::read_to_string(merged.join("report.md")).unwrap();
    // Period 0.2 s: each seed's ticks span seed × 0.2 s, one window each; mean of 1..10.
    assert!(md.contains("| 0.2 | 5.500 ± 3.028 |"), "{md}");
    assert!(md.contains("30 ok, 0 failed, 0 not run"), "{md}");
    for d in [whole, cut, a, b, merged] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn failed_and_hung_runs_are_reported_with_their_reasons() {
    let out = scratch("faults");
    let (code, log) = sonarflow(&[
        "experiment",
        "run",
        "tests/experiments/faults.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 3, "{log}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("1 ok, 2 failed, 0 not run"), "{md}");
    assert!(md.contains("| ok | 1 |"), "{md}");
    assert!(
        md.contains("node `record` (sink.mcap) failed: cannot create `/proc/sonarflow-nowhere`"),
        "{md}"
    );
    assert!(md.contains("stopped at the time limit of 3 s"), "{md}");
    let csv = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    assert_eq!(
        csv.lines().filter(|l| l.contains(",failed,")).count(),
        2,
        "{csv}"
    );
    // Failed runs stay failed on a rerun unless asked.
    let (code, log) = sonarflow(&[
        "experiment",
        "run",
        "tests/experiments/faults.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 3);
    assert!(log.contains("3 done before"), "{log}");
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn a_bad_experiment_file_is_pointed_at() {
    let dir = scratch("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.toml");
    let graph = std::fs::canonicalize("tests/experiments/tick_graph.toml").unwrap();
    std::fs::write(
        &file,
        format!(
            "[experiment]\nname = \"bad\"\ngraph = {:?}\n[grid]\n\"tick.cuont\" = [1, 2]\n",
            graph.display().to_string()
        ),
    )
    .unwrap();
    let (code, log) = sonarflow(&["experiment", "run", file.to_str().unwrap()]);
    assert_eq!(code, 2, "{log}");
    assert!(
        log.contains("tick.cuont=1") && log.contains("did you mean `count`"),
        "{log}"
    );
    assert!(
        log.contains("bad.toml:5:1"),
        "the key's place in the experiment file: {log}"
    );
    std::fs::write(
        &file,
        "[experiment]\nname = \"bad\"\ngraph = \"g.toml\"\nrepeat = { seed = \"1..x\" }\n",
    )
    .unwrap();
    let (code, log) = sonarflow(&["experiment", "list", file.to_str().unwrap()]);
    assert_eq!(code, 2, "{log}");
    assert!(log.contains("bad.toml:4:") && log.contains("`x`"), "{log}");
    let _ = std::fs::remove_dir_all(dir);
}

fn shipped() -> Vec<(PathBuf, toml::Table)> {
    let mut files: Vec<PathBuf> = std::fs::read_dir("experiments")
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 7, "{files:?}");
    files
        .into_iter()
        .map(|f| {
            let t: toml::Table = toml::from_str(&std::fs::read_to_string(&f).unwrap()).unwrap();
            (f, t)
        })
        .collect()
}

#[test]
fn the_shipped_experiments_run_quick() {
    for (file, _) in shipped() {
        let out = scratch(&format!(
            "quick-{}",
            file.file_stem().unwrap().to_string_lossy()
        ));
        let (code, log) = sonarflow(&[
            "experiment",
            "run",
            file.to_str().unwrap(),
            "--quick",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{}: {log}", file.display());
        let md = std::fs::read_to_string(out.join("report.md")).unwrap();
        assert!(
            md.contains(" 0 failed, 0 not run"),
            "{}: {md}",
            file.display()
        );
        let _ = std::fs::remove_dir_all(out);
    }
}

/// The reports in docs/results are what `experiment report` makes of their own runs.json: not
/// typed by hand, and not stale (a changed graph file or setting gives new run ids, whose
/// results the published runs.json does not have).
#[test]
fn the_published_reports_are_the_experiments_reports() {
    for (file, t) in shipped() {
        let report = t["experiment"]["report"]
            .as_str()
            .expect("a published report folder");
        let published = file.parent().unwrap().join(report);
        let out = scratch(&format!(
            "published-{}",
            file.file_stem().unwrap().to_string_lossy()
        ));
        let (code, log) = sonarflow(&[
            "experiment",
            "report",
            file.to_str().unwrap(),
            "--results",
            published.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{}: {log}", file.display());
        for f in std::fs::read_dir(&out).unwrap().flatten() {
            let name = f.file_name();
            let want = std::fs::read(published.join(&name)).unwrap_or_default();
            assert!(
                std::fs::read(f.path()).unwrap() == want,
                "{}: {} differs from the published one; `sonarflow experiment run {}` regenerates it",
                file.display(),
                name.to_string_lossy(),
                file.display()
            );
        }
        let md = std::fs::read_to_string(out.join("report.md")).unwrap();
        assert!(md.contains(" 0 not run"), "{}: stale: {md}", file.display());
        let _ = std::fs::remove_dir_all(out);
    }
}

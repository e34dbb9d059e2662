//! Helpers shared by integration tests.
#![allow(dead_code)]

pub mod msis_chain;

use std::path::{Path, PathBuf};

/// A test's scratch folder, `sonarflow-{name}-{pid}` in the system's temp folder, emptied when
/// made and removed when dropped, also when the test fails: a machine that runs the suite
/// every day keeps no old runs (some write hundreds of MB). `SONARFLOW_KEEP_SCRATCH=1` keeps
/// it to look at.
pub struct Scratch(PathBuf);

impl Scratch {
    pub fn new(name: &str) -> Self {
        let d = std::env::temp_dir().join(format!("sonarflow-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d)
            .unwrap_or_else(|e| panic!("cannot make the scratch folder {}: {e}", d.display()));
        Scratch(d)
    }
}

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::env::var_os("SONARFLOW_KEEP_SCRATCH").is_some() {
            println!("kept {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// A file of `../shared/data`, or None (with the reason printed) when the data is absent.
pub fn shared_data(rel: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data")
        .join(rel);
    if p.exists() {
        Some(p)
    } else {
        println!(
            "skipping: {} is absent (the shared real-data folder is not beside the project)",
            p.display()
        );
        None
    }
}

pub fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// Plans a graph given as text with the full registry and runs it to the end; panics with the
/// rendered diagnostics if the text is not a valid graph.
pub fn run_graph_text(text: &str) -> sonarflow::runtime::RunReport {
    use sonarflow::runtime::graph::{self, SourceMap};
    let mut sources = SourceMap::new();
    let plan = graph::plan_text(
        std::path::Path::new("test.toml"),
        text,
        &[],
        &sonarflow::registry(),
        &mut sources,
    )
    .unwrap_or_else(|d| {
        panic!(
            "{}",
            d.iter().map(|d| d.render(&sources)).collect::<String>()
        )
    });
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap()
        .block_on(sonarflow::runtime::run(plan, Default::default()))
}

/// Runs the `sonarflow` command with `args` and returns its output; panics with its error
/// output when it fails.
pub fn sonarflow_ok<I, S>(args: I) -> std::process::Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<std::ffi::OsStr>,
{
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .args(args)
        .output()
        .expect("the sonarflow binary runs");
    assert!(
        out.status.success(),
        "sonarflow failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A number of node `node` in the metrics a run wrote with `--metrics-json`.
pub fn node_metric(metrics: &serde_json::Value, node: &str, field: &str) -> u64 {
    let n = metrics["nodes"]
        .as_array()
        .expect("a `nodes` list")
        .iter()
        .find(|n| n["node"] == node)
        .unwrap_or_else(|| panic!("no node `{node}` in {metrics}"));
    n[field]
        .as_u64()
        .unwrap_or_else(|| panic!("no number `{field}` for node `{node}`"))
}

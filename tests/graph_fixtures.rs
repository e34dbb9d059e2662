//! Fixture tests of the graph loader: every graph in `graphs/` and `tests/graphs/valid/` is
//! accepted; every one in `tests/graphs/invalid/` is rejected with the diagnostic in its snapshot.

mod common;

use sonarflow::runtime::graph::{self, SourceMap};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Graphs that read `../shared/data` are checked only where that data is present.
fn needs_absent_data(path: &Path) -> bool {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let absent = !Path::new("../shared/data").exists();
    if absent && text.contains("shared/data") {
        println!("skipping {}: ../shared/data is absent", path.display());
        return true;
    }
    false
}

fn toml_files(dir: &str) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot list {dir}: {e}"))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

fn render(path: &Path) -> Result<usize, String> {
    let registry = sonarflow::registry();
    let mut sources = SourceMap::new();
    match sonarflow::check_deployment(path, &[], &registry, &mut sources) {
        Ok((summary, _)) => Ok(summary.len()),
        Err(diags) => Err(diags
            .iter()
            .map(|d| d.render(&sources))
            .collect::<Vec<_>>()
            .join("\n")),
    }
}

#[test]
fn valid_fixtures_and_shipped_graphs_are_accepted() {
    let mut files = toml_files("tests/graphs/valid");
    files.extend(toml_files("graphs"));
    assert!(files.len() >= 4, "expected fixtures, found {files:?}");
    files.retain(|f| !needs_absent_data(f));
    for f in files {
        if let Err(text) = render(&f) {
            panic!("{} was rejected:\n{text}", f.display());
        }
    }
}

#[test]
fn invalid_fixtures_match_their_snapshots() {
    let files = toml_files("tests/graphs/invalid");
    assert!(
        files.len() >= 13,
        "one fixture per error kind, found {}",
        files.len()
    );
    for f in files {
        let name = f.file_stem().unwrap().to_string_lossy().into_owned();
        let text = match render(&f) {
            Ok(_) => panic!("{} was accepted but is in invalid/", f.display()),
            Err(text) => text,
        };
        let location = format!("{}:", f.display());
        assert!(
            text.contains(&location),
            "{name}: diagnostic does not name the file:\n{text}"
        );
        insta::assert_snapshot!(name, text);
    }
}

#[test]
fn check_command_exit_codes() {
    let bin = env!("CARGO_BIN_EXE_sonarflow");
    let mut valid = toml_files("tests/graphs/valid");
    valid.extend(toml_files("graphs"));
    valid.retain(|f| !needs_absent_data(f));
    let out = Command::new(bin)
        .arg("check")
        .args(&valid)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    for f in toml_files("tests/graphs/invalid") {
        let out = Command::new(bin).arg("check").arg(&f).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{} should exit 2", f.display());
        let stderr = String::from_utf8_lossy(&out.stderr);
        // file:line:col of the main label, like a compiler.
        let prefix = format!("--> {}:", f.display());
        let line = stderr
            .lines()
            .find(|l| l.trim_start().starts_with(&prefix))
            .unwrap_or_else(|| panic!("{}: no location in\n{stderr}", f.display()));
        let loc = line.trim_start().trim_start_matches(&prefix);
        let parts: Vec<&str> = loc.split(':').collect();
        assert_eq!(parts.len(), 2, "{line}");
        assert!(parts.iter().all(|p| p.parse::<usize>().is_ok()), "{line}");
    }
}

/// Every shipped graph checks in a copy of `graphs/` where nothing has run: no recording, no
/// output folder, no logs (`graphs/mcap_replay.toml` declares the channels it will replay; the
/// log sources read their files when the graph starts, not when it is checked).
#[test]
fn shipped_graphs_check_with_nothing_run_before() {
    let dir = common::Scratch::new("fresh");
    let graphs = dir.join("graphs");
    std::fs::create_dir_all(graphs.join("models")).unwrap();
    for e in std::fs::read_dir("graphs/models").unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, graphs.join("models").join(p.file_name().unwrap())).unwrap();
    }
    let mut copied = Vec::new();
    for f in toml_files("graphs") {
        let text = std::fs::read_to_string(&f).unwrap();
        let to = graphs.join(f.file_name().unwrap());
        std::fs::write(&to, text).unwrap();
        copied.push(to);
    }
    assert!(copied.iter().any(|p| p.ends_with("mcap_replay.toml")));
    let out = Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .arg("check")
        .args(&copied)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!dir.join("out").exists(), "check wrote outputs");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn set_overrides_parameters_and_variables() {
    let registry = sonarflow::registry();
    let path = Path::new("tests/graphs/valid/include_and_vars.toml");
    let mut sources = SourceMap::new();
    let overrides = vec![
        "meter.window_s=0.5".to_string(),
        "vars.period_s=0.2".to_string(),
    ];
    let plan = graph::load_and_plan(path, &overrides, &registry, &mut sources).unwrap();
    assert_eq!(plan.nodes.len(), 3);

    // A bad override is reported against the command line argument.
    let mut sources = SourceMap::new();
    let bad = vec!["meter.window_s=fast".to_string()];
    let diags = graph::load_and_plan(path, &bad, &registry, &mut sources)
        .err()
        .unwrap();
    let text = diags[0].render(&sources);
    assert!(text.contains("<--set 1>:1:16"), "{text}");
    assert!(text.contains("invalid type"), "{text}");

    let mut sources = SourceMap::new();
    let bad = vec!["metre.window_s=1".to_string()];
    let diags = graph::load_and_plan(path, &bad, &registry, &mut sources)
        .err()
        .unwrap();
    let text = diags[0].render(&sources);
    assert!(text.contains("did you mean `meter`?"), "{text}");
}

#[test]
fn graph_command_draws_dot_and_mermaid() {
    let bin = env!("CARGO_BIN_EXE_sonarflow");
    let g = "tests/graphs/valid/policies.toml";
    let dot = Command::new(bin)
        .args(["graph", g, "--format", "dot"])
        .output()
        .unwrap();
    let dot = String::from_utf8(dot.stdout).unwrap();
    assert!(dot.starts_with("digraph"));
    assert!(
        dot.contains("\"fast\" -> \"b\" [label=\"out → in: Tick [drop_oldest 8]\"]"),
        "{dot}"
    );
    let mm = Command::new(bin)
        .args(["graph", g, "--format", "mermaid"])
        .output()
        .unwrap();
    let mm = String::from_utf8(mm.stdout).unwrap();
    assert!(mm.starts_with("flowchart LR"));
    assert!(mm.contains("c -->|\"out → in: Tick\"| sink"), "{mm}");
}

#[test]
fn operators_command_documents_parameters() {
    let bin = env!("CARGO_BIN_EXE_sonarflow");
    let out = Command::new(bin)
        .args(["operators", "util.tick", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let params = v[0]["parameters"].as_array().unwrap();
    let period = params.iter().find(|p| p["name"] == "period_s").unwrap();
    assert_eq!(period["default"], 0.1);
    assert!(period["doc"].as_str().unwrap().contains("seconds"));
    assert_eq!(v[0]["outputs"][0]["type"], "Tick");
    let out = Command::new(bin)
        .args(["operators", "util.tik"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("did you mean `util.tick`?"));
}

/// A chain of includes deeper than the loader allows is refused with a diagnostic, not a stack
/// overflow (3000 levels aborted the process with exit 134).
#[test]
fn a_chain_of_includes_too_deep_is_refused() {
    let dir = common::Scratch::new("deep");
    std::fs::create_dir_all(&dir).unwrap();
    let depth = 3000;
    for k in 0..depth {
        let text = if k + 1 < depth {
            format!("include = [\"g{}.toml\"]\n", k + 1)
        } else {
            "[nodes.t]\noperator = \"util.tick\"\ncount = 1\n".to_string()
        };
        std::fs::write(dir.join(format!("g{k}.toml")), text).unwrap();
    }
    let out = Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .arg("check")
        .arg(dir.join("g0.toml"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("include-depth"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A chain of 20 000 nodes checks (node ids were looked up one by one against every earlier
/// node: 32 000 took more than 30 s), and a duplicate id among them is still found, named at
/// both places.
#[test]
fn a_long_chain_checks_and_a_duplicate_in_it_is_found() {
    let dir = common::Scratch::new("chain");
    std::fs::create_dir_all(&dir).unwrap();
    let n = 20_000;
    let mut text = String::from("[nodes.n0]\noperator = \"util.tick\"\ncount = 3\n");
    for i in 1..n {
        text += &format!(
            "[nodes.n{i}]\noperator = \"util.passthrough\"\ninputs.in = \"n{}.out\"\n",
            i - 1
        );
    }
    text += &format!(
        "[nodes.end]\noperator = \"util.null\"\ninputs.in = \"n{}.out\"\n",
        n - 1
    );
    std::fs::write(dir.join("chain.toml"), &text).unwrap();
    let check = |file: &str| {
        Command::new(env!("CARGO_BIN_EXE_sonarflow"))
            .arg("check")
            .arg(dir.join(file))
            .output()
            .unwrap()
    };
    let out = check("chain.toml");
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(said.contains(&format!("{} nodes", n + 1)), "{said}");
    // An included file that declares n12345 again.
    std::fs::write(
        dir.join("again.toml"),
        "[nodes.n12345]\noperator = \"util.tick\"\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("both.toml"),
        format!("include = [\"again.toml\"]\n{text}"),
    )
    .unwrap();
    let out = check("both.toml");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("duplicate-id") && err.contains("n12345"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A time-ordered merge of two paths from one source, one through a node that holds
/// messages back, is valid but warned about, at the merging node's line and column; the same
/// graph with `merge = "arrival"` on that node is not.
#[test]
fn a_merge_waiting_for_a_held_back_path_is_warned_about() {
    let path = Path::new("tests/graphs/valid/held_back_merge.toml");
    let registry = sonarflow::registry();
    let mut sources = SourceMap::new();
    let (_, warnings) = sonarflow::check_deployment(path, &[], &registry, &mut sources).unwrap();
    assert_eq!(warnings.len(), 1);
    let text = warnings[0].render(&sources);
    assert!(
        text.starts_with(
            "warning[held-back-merge]: `both` merges in time order `map.maps` and `sim.nav`"
        ),
        "{text}"
    );
    assert!(text.contains("held_back_merge.toml:13:8"), "{text}");
    assert!(
        text.contains("`map` (sss.map) holds back a batch of swaths"),
        "{text}"
    );
    let arrival = ["both.merge=\"arrival\"".to_string()];
    let mut sources = SourceMap::new();
    let (_, warnings) =
        sonarflow::check_deployment(path, &arrival, &registry, &mut sources).unwrap();
    assert!(warnings.is_empty(), "{}", warnings[0].render(&sources));
}

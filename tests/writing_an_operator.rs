//! `docs/writing-an-operator.md` is checked against the tree: its operator file is
//! `operators/src/sss/tvg.rs` byte for byte, its graph checks and runs, and the diagnostic it
//! shows is the one `sonarflow check` prints.

mod common;

use std::path::Path;
use std::process::Command;

const DOC: &str = "docs/writing-an-operator.md";

/// The fenced blocks of `lang` in a Markdown text, in order.
fn blocks<'a>(text: &'a str, lang: &str) -> Vec<&'a str> {
    let open = format!("```{lang}\n");
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find(&open) {
        let body = &rest[i + open.len()..];
        let end = body.find("\n```").expect("an unclosed code block");
        out.push(&body[..end + 1]);
        rest = &body[end + 4..];
    }
    out
}

fn sonarflow(dir: &Path, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run sonarflow")
}

#[test]
fn the_operator_in_the_docs_is_the_file_in_the_tree() {
    let doc = std::fs::read_to_string(DOC).unwrap();
    let code = blocks(&doc, "rust");
    let file = std::fs::read_to_string("operators/src/sss/tvg.rs").unwrap();
    assert_eq!(
        code.first().copied(),
        Some(file.as_str()),
        "the first rust block of {DOC} must be operators/src/sss/tvg.rs"
    );
}

#[test]
fn the_graph_in_the_docs_checks_runs_and_reports_a_bad_value_where_it_is_written() {
    let doc = std::fs::read_to_string(DOC).unwrap();
    let graph = blocks(&doc, "toml")[0];
    let dir = common::Scratch::new("doc");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("tvg.toml"), graph).unwrap();

    let check = sonarflow(&dir, &["check", "tvg.toml"]);
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    let run = sonarflow(&dir, &["run", "tvg.toml", "--quiet"]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let png = image::open(dir.join("tvg_waterfall.png")).expect("the waterfall was written");
    // 5 s of pings at the simulator's rate, both sides of 1000 bins.
    assert!(png.height() > 10 && png.width() >= 1000, "{png:?}");

    let bad = graph.replace("absorption_db_per_m = 0.1", "absorption_db_per_m = 5.0");
    std::fs::write(dir.join("tvg.toml"), bad).unwrap();
    let check = sonarflow(&dir, &["check", "tvg.toml"]);
    assert_eq!(check.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&check.stderr);
    let shown = blocks(&doc, "text")[0];
    assert!(
        stderr.contains(shown.trim_end()),
        "the docs show\n{shown}\nsonarflow check printed\n{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

//! The documentation check: in README.md, benches/README.md and every page under docs/, every
//! relative link and image must resolve, and every command of a fenced `sh` block that starts
//! with `sonarflow` or `cargo run` must at least be valid: the graphs it names pass `sonarflow
//! check` (with its `--set` overrides), and every flag it gives is one its subcommand's
//! `--help` lists.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

/// The pages checked, relative to the repository root.
fn pages(root: &Path) -> Vec<PathBuf> {
    let mut out = vec![root.join("README.md"), root.join("benches/README.md")];
    let mut dirs = vec![root.join("docs")];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "md") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The relative link and image targets of a page, with their line numbers (outside code).
fn links(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut fence = false;
    for (n, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            fence = !fence;
            continue;
        }
        if fence {
            continue;
        }
        let mut rest = line;
        while let Some(i) = rest.find("](") {
            let after = &rest[i + 2..];
            let Some(end) = after.find(')') else { break };
            let target = &after[..end];
            let target = target.split_whitespace().next().unwrap_or("");
            let external = target.contains("://") || target.starts_with("mailto:");
            if !external && !target.starts_with('#') && !target.is_empty() {
                out.push((n + 1, target.to_string()));
            }
            rest = &after[end..];
        }
    }
    out
}

/// Splits a shell command line into words: quotes, backslash escapes, a `#` comment.
fn words(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut has = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\'' => {
                has = true;
                for c in chars.by_ref() {
                    if c == '\'' {
                        break;
                    }
                    cur.push(c);
                }
            }
            '"' => {
                has = true;
                while let Some(c) = chars.next() {
                    match c {
                        '"' => break,
                        '\\' => cur.extend(chars.next()),
                        c => cur.push(c),
                    }
                }
            }
            '\\' => {
                has = true;
                cur.extend(chars.next());
            }
            '#' if !has => break,
            c if c.is_whitespace() => {
                if has {
                    out.push(std::mem::take(&mut cur));
                    has = false;
                }
            }
            c => {
                has = true;
                cur.push(c);
            }
        }
    }
    if has {
        out.push(cur);
    }
    out
}

/// The `sonarflow` commands of a page's `sh` blocks: (line, arguments after the program).
fn commands(text: &str) -> Vec<(usize, Vec<String>)> {
    let mut out = Vec::new();
    let mut in_sh = false;
    let mut pending: Option<(usize, String)> = None;
    for (n, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.starts_with("```") {
            in_sh = !in_sh && (t == "```sh" || t == "```bash" || t == "```shell");
            continue;
        }
        if !in_sh {
            continue;
        }
        let (start, mut joined) = pending.take().unwrap_or((n + 1, String::new()));
        let t = t.strip_prefix("$ ").unwrap_or(t);
        if let Some(head) = t.strip_suffix('\\') {
            joined.push_str(head);
            joined.push(' ');
            pending = Some((start, joined));
            continue;
        }
        joined.push_str(t);
        let w = words(&joined);
        let args = match w.iter().map(String::as_str).collect::<Vec<_>>().as_slice() {
            ["sonarflow", ..] => w[1..].to_vec(),
            ["cargo", "run", rest @ ..] => match rest.iter().position(|a| *a == "--") {
                Some(i) => w[2 + i + 1..].to_vec(),
                None => continue,
            },
            _ => continue,
        };
        out.push((start, args));
    }
    out
}

/// Graphs a page gives in full and tells the reader to save ("Save it as `NAME`" after a
/// `toml` block): its commands may name them.
fn saved_graphs(text: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut block: Option<String> = None;
    let mut last: Option<String> = None;
    for line in text.lines() {
        let t = line.trim();
        match &mut block {
            Some(b) if t.starts_with("```") => {
                last = Some(std::mem::take(b));
                block = None;
            }
            Some(b) => {
                b.push_str(line);
                b.push('\n');
            }
            None if t == "```toml" => block = Some(String::new()),
            None => {
                if let (Some(i), Some(g)) = (t.find("Save it as `"), last.as_ref()) {
                    let name = &t[i + 12..];
                    if let Some(end) = name.find('`') {
                        out.push((name[..end].to_string(), g.clone()));
                    }
                }
            }
        }
    }
    out
}

/// What is wrong with one page: each problem as `file:line: what`.
fn check_page(root: &Path, page: &Path, text: &str, bin: &Path) -> Vec<String> {
    let mut problems = Vec::new();
    let rel = page
        .strip_prefix(root)
        .unwrap_or(page)
        .display()
        .to_string();
    let dir = page.parent().unwrap();
    for (n, target) in links(text) {
        let file = target.split('#').next().unwrap();
        if !dir.join(file).exists() {
            problems.push(format!("{rel}:{n}: the link `{target}` leads nowhere"));
        }
    }
    // A page's saved graphs are written to a folder of their own, where its commands run.
    let saved = saved_graphs(text);
    // (A scratch folder, removed when the page is checked.)
    let scratch = (!saved.is_empty()).then(|| common::Scratch::new("docs"));
    if let Some(d) = &scratch {
        for (name, graph) in &saved {
            std::fs::write(d.join(name), graph).unwrap();
        }
    }
    let here: &Path = scratch.as_deref().unwrap_or(root);
    for (n, args) in commands(text) {
        let graphs_here = args.iter().any(|a| saved.iter().any(|(s, _)| s == a));
        let at = if graphs_here { here } else { root };
        if let Some(p) = check_command(at, &args, bin) {
            problems.push(format!("{rel}:{n}: `sonarflow {}`: {p}", args.join(" ")));
        }
    }
    problems
}

/// Subcommands that take a second word (`train svm`, `emulate oculus`).
fn subcommand(args: &[String]) -> Vec<String> {
    let mut sub: Vec<String> = args.iter().take(1).cloned().collect();
    if sub
        .first()
        .is_some_and(|s| s == "train" || s == "emulate" || s == "experiment")
    {
        sub.extend(args.get(1).cloned());
    }
    sub
}

/// Why a command of the docs would fail, or None. Runs from the repository root.
fn check_command(root: &Path, args: &[String], bin: &Path) -> Option<String> {
    let sub = subcommand(args);
    if sub.is_empty() {
        return Some("no subcommand".into());
    }
    let help = Command::new(bin)
        .args(&sub)
        .arg("--help")
        .current_dir(root)
        .output()
        .unwrap();
    if !help.status.success() {
        return Some(format!("`{}` is not a subcommand", sub.join(" ")));
    }
    let help = String::from_utf8_lossy(&help.stdout);
    for a in &args[sub.len()..] {
        if a.starts_with("--") {
            let flag = a.split('=').next().unwrap();
            if !help.contains(flag) {
                return Some(format!("`{}` has no flag `{flag}`", sub.join(" ")));
            }
        }
    }
    if !matches!(sub[0].as_str(), "run" | "check" | "sweep" | "graph") {
        return None;
    }
    // The graphs it names (the words ending in .toml that are not option values), with its
    // `--set` overrides, must pass `check`.
    let mut check = vec!["check".to_string()];
    let mut sets = Vec::new();
    let mut i = sub.len();
    while i < args.len() {
        let a = &args[i];
        if a == "--set" {
            sets.push(a.clone());
            sets.extend(args.get(i + 1).cloned());
            i += 2;
            continue;
        }
        if a.starts_with("--") && !a.contains('=') {
            i += 2; // an option and its value (none here take no value but --quiet and --json)
            if matches!(a.as_str(), "--quiet" | "--json" | "--force") {
                i -= 1;
            }
            continue;
        }
        if a.ends_with(".toml") {
            check.push(a.clone());
        }
        i += 1;
    }
    if check.len() == 1 {
        return Some("names no graph".into());
    }
    check.extend(sets);
    let out = Command::new(bin)
        .args(&check)
        .current_dir(root)
        .output()
        .unwrap();
    (!out.status.success()).then(|| {
        format!(
            "`sonarflow {}` fails: {}",
            check.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        )
    })
}

#[test]
fn every_link_resolves_and_every_documented_command_is_valid() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let bin = Path::new(env!("CARGO_BIN_EXE_sonarflow"));
    let mut problems = Vec::new();
    let mut checked = (0, 0);
    for page in pages(root) {
        let text = std::fs::read_to_string(&page).unwrap();
        checked.0 += links(&text).len();
        checked.1 += commands(&text).len();
        problems.extend(check_page(root, &page, &text, bin));
    }
    println!(
        "docs: {} links and {} commands checked",
        checked.0, checked.1
    );
    assert!(
        checked.0 > 20 && checked.1 > 20,
        "{checked:?}: the pages were not read"
    );
    assert!(problems.is_empty(), "\n{}", problems.join("\n"));
}

/// The check fails on what it is for: a broken link, a missing image, a graph that does not
/// exist, a flag a subcommand does not have, and a `--set` the graph refuses.
#[test]
fn the_docs_check_fails_on_a_broken_link_image_or_command() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let bin = Path::new(env!("CARGO_BIN_EXE_sonarflow"));
    let page = root.join("docs/broken.md");
    let text = "See [the format](graph-format.md) and [nothing](no-such-page.md#top).\n\
                ![a map](images/no-such.png)\n\n```sh\n\
                cargo run --release -- run graphs/sss_landmarks.toml   # fine\n\
                sonarflow run graphs/no_such_graph.toml\n\
                sonarflow inspect FILE --no-such-flag\n\
                cargo run --release -- run graphs/sss_landmarks.toml \\\n    --set landmarks.no_such_param=1\n```\n";
    let problems = check_page(root, &page, text, bin);
    let all = problems.join("\n");
    assert_eq!(problems.len(), 5, "{all}");
    assert!(all.contains("docs/broken.md:1: the link `no-such-page.md#top` leads nowhere"));
    assert!(all.contains("docs/broken.md:2: the link `images/no-such.png` leads nowhere"));
    assert!(all.contains("graphs/no_such_graph.toml"), "{all}");
    assert!(
        all.contains("`inspect` has no flag `--no-such-flag`"),
        "{all}"
    );
    assert!(
        all.contains("docs/broken.md:8:") && all.contains("no_such_param"),
        "{all}"
    );
}

#[test]
fn shell_words_split_like_a_shell() {
    assert_eq!(
        words(
            r#"sonarflow sweep g.toml --set 'e.json=${out}/e_${seed}.json' --collect "a b"  # c"#
        ),
        [
            "sonarflow",
            "sweep",
            "g.toml",
            "--set",
            "e.json=${out}/e_${seed}.json",
            "--collect",
            "a b"
        ]
    );
    assert_eq!(words(r"a\ b c"), ["a b", "c"]);
}

/// Every parameter of every operator has a description, and no description shows Rust's
/// names (`super::x`, `Type::field`, doc links) to a user reading `sonarflow operators`.
#[test]
fn every_parameter_is_described_in_words() {
    let out = Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .args(["operators", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let ops: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mut bad = Vec::new();
    let mut n = 0;
    for op in ops.as_array().unwrap() {
        for p in op["parameters"].as_array().unwrap() {
            n += 1;
            let doc = p["doc"].as_str().unwrap_or("");
            let rusty = doc.contains("::") || doc.contains("[`");
            if doc.trim().is_empty() || rusty {
                bad.push(format!("{} {}: {doc:?}", op["name"], p["name"]));
            }
        }
    }
    assert!(n > 150, "{n} parameters: the listing was not read");
    assert!(bad.is_empty(), "\n{}", bad.join("\n"));
}

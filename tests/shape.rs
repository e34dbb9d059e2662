//! The shape of the code, checked: no operator addresses a port by number, no function is
//! longer than 120 lines outside tests, the modules of each crate import each other one way
//! (no circles), and the model 1-in/1-out operators stay small. The source is read as text;
//! `#[cfg(test)]` modules are left out.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const CRATES: [&str; 4] = ["runtime/src", "operators/src", "connectors/src", "src"];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

fn all_files() -> Vec<PathBuf> {
    let mut files = Vec::new();
    for d in CRATES.iter().chain(&["benches"]) {
        rust_files(Path::new(d), &mut files);
    }
    files.sort();
    files
}

/// The lines of a file without its `#[cfg(test)]` items and with `//` comments removed.
fn code_lines(text: &str) -> Vec<String> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        if lines[i].trim_start().starts_with("#[cfg(test)]") {
            // Skip the item that follows, to its closing brace.
            let (mut depth, mut started) = (0i64, false);
            i += 1;
            while i < lines.len() {
                let l = strip_comment(lines[i]);
                depth += braces(&l);
                started |= l.contains('{');
                i += 1;
                if started && depth <= 0 {
                    break;
                }
                if !started && l.trim_end().ends_with(';') {
                    break;
                }
            }
            continue;
        }
        out.push(strip_comment(lines[i]));
        i += 1;
    }
    out
}

fn strip_comment(line: &str) -> String {
    // Drop string and char literals first, so a `//` or a brace inside them does not count.
    let mut s = String::with_capacity(line.len());
    let mut chars = line.chars().peekable();
    let mut in_str = false;
    while let Some(c) = chars.next() {
        if in_str {
            if c == '\\' {
                chars.next();
            } else if c == '"' {
                in_str = false;
                s.push('"');
            }
            continue;
        }
        match c {
            '"' => {
                in_str = true;
                s.push('"');
            }
            '\'' if chars.peek().is_some_and(|&n| n == '{' || n == '}') => {
                chars.next();
            }
            '/' if chars.peek() == Some(&'/') => break,
            _ => s.push(c),
        }
    }
    s
}

fn braces(l: &str) -> i64 {
    l.matches('{').count() as i64 - l.matches('}').count() as i64
}

/// `(name, first line, length)` of every function with a body.
fn functions(lines: &[String]) -> Vec<(String, usize, usize)> {
    let mut out = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        let t = l.trim_start();
        let Some(after) = [
            "fn ",
            "pub fn ",
            "pub(crate) fn ",
            "pub(super) fn ",
            "async fn ",
        ]
        .iter()
        .chain(&["pub async fn ", "const fn ", "pub const fn ", "unsafe fn "])
        .find_map(|p| t.strip_prefix(p)) else {
            continue;
        };
        let name: String = after
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        let (mut depth, mut started) = (0i64, false);
        for (j, l) in lines.iter().enumerate().skip(i) {
            if !started && l.contains(';') && !l.contains('{') {
                break; // a declaration without a body
            }
            depth += braces(l);
            started |= l.contains('{');
            if started && depth <= 0 {
                out.push((name.clone(), i + 1, j - i + 1));
                break;
            }
        }
    }
    out
}

#[test]
fn no_function_is_longer_than_120_lines_outside_tests() {
    let mut long = Vec::new();
    for f in all_files() {
        let text = std::fs::read_to_string(&f).unwrap();
        for (name, line, len) in functions(&code_lines(&text)) {
            if len > 120 {
                long.push(format!("{}:{line} `{name}` is {len} lines", f.display()));
            }
        }
    }
    assert!(long.is_empty(), "split these:\n{}", long.join("\n"));
}

#[test]
fn no_operator_addresses_a_port_by_number() {
    let patterns = [
        ("send_msg(", "a port index"),
        ("input == ", "an input index"),
        (": usize, p: Packet", "`on_message` by input index"),
        (".send(0,", "output 0"),
        (".send(1,", "output 1"),
    ];
    let mut found = Vec::new();
    for f in all_files() {
        let text = std::fs::read_to_string(&f).unwrap();
        for (k, l) in code_lines(&text).iter().enumerate() {
            for (pat, what) in patterns {
                if l.contains(pat) {
                    found.push(format!("{}:{}: {what}: {}", f.display(), k + 1, l.trim()));
                }
            }
            let t = l.trim_start();
            if (t.starts_with("pub const ") || t.starts_with("const ")) && t.contains(": usize =") {
                let name = t.split(':').next().unwrap_or("");
                if [
                    "PINGS", "NAV", "BEAMS", "POSE", "ECHO", "SIDESCAN", "TRUTH", "IN",
                ]
                .iter()
                .any(|p| name.ends_with(p))
                {
                    found.push(format!("{}:{}: a port number: {t}", f.display(), k + 1));
                }
            }
        }
    }
    assert!(found.is_empty(), "ports by number:\n{}", found.join("\n"));
}

/// A module's path in its crate (`graph::load`) from its file.
fn module_of(root: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(root).unwrap().with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if matches!(
        parts.last().map(String::as_str),
        Some("mod" | "lib" | "main")
    ) {
        parts.pop();
    }
    parts
}

/// The modules `file` refers to through `crate::`, `super::` or `self::` paths.
fn references(
    module: &[String],
    text: &str,
    modules: &BTreeSet<Vec<String>>,
) -> BTreeSet<Vec<String>> {
    let mut out = BTreeSet::new();
    let code = code_lines(text).join("\n");
    let words = code.split(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'));
    for path in words.filter(|w| w.contains("::")) {
        let parts: Vec<&str> = path.split("::").filter(|p| !p.is_empty()).collect();
        let (mut base, rest): (Vec<String>, &[&str]) = match parts.first() {
            Some(&"crate") => (Vec::new(), &parts[1..]),
            Some(&"super") => {
                let mut b = module.to_vec();
                b.pop();
                let mut r = &parts[1..];
                while r.first() == Some(&"super") {
                    b.pop();
                    r = &r[1..];
                }
                (b, r)
            }
            Some(&"self") => (module.to_vec(), &parts[1..]),
            _ => continue,
        };
        let full: Vec<String> = base
            .drain(..)
            .chain(rest.iter().map(|s| s.to_string()))
            .collect();
        // The longest module prefix of the path.
        if let Some(target) = (0..=full.len())
            .rev()
            .map(|k| full[..k].to_vec())
            .find(|m| modules.contains(m))
        {
            // Ancestors (a parent's re-exports) and the module itself do not count.
            if !module.starts_with(&target) {
                out.insert(target);
            }
        }
    }
    out
}

#[test]
fn the_modules_of_each_crate_import_each_other_one_way() {
    let mut circles = Vec::new();
    for root in CRATES {
        let root = Path::new(root);
        let mut files = Vec::new();
        rust_files(root, &mut files);
        let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(root, f)).collect();
        let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
        for f in &files {
            let m = module_of(root, f);
            let text = std::fs::read_to_string(f).unwrap();
            edges.insert(m.clone(), references(&m, &text, &modules));
        }
        // A circle: a module that reaches itself.
        for start in edges.keys() {
            let mut seen = BTreeSet::new();
            let mut stack: Vec<Vec<String>> = edges[start].iter().cloned().collect();
            while let Some(m) = stack.pop() {
                if &m == start {
                    circles.push(format!("{}: `{}`", root.display(), start.join("::")));
                    break;
                }
                if seen.insert(m.clone()) {
                    stack.extend(edges.get(&m).into_iter().flatten().cloned());
                }
            }
        }
    }
    assert!(
        circles.is_empty(),
        "modules in an import circle:\n{}",
        circles.join("\n")
    );
}

#[test]
fn the_model_maps_stay_small() {
    for f in [
        "operators/src/sss/normalize.rs",
        "operators/src/sss/blind_zone.rs",
        "operators/src/msis/snr.rs",
    ] {
        let text = std::fs::read_to_string(f).unwrap();
        let n = text
            .lines()
            .take_while(|l| !l.starts_with("#[cfg(test)]"))
            .count();
        assert!(
            n < 50,
            "{f} is {n} lines with its Config and docs (tests aside)"
        );
    }
}

#[test]
fn the_checks_see_what_they_look_for() {
    // Each check finds what it is for in a made-up file, so a check that cannot fail is not
    // mistaken for a pass.
    let long = format!("fn big() {{\n{}}}\n", "    let x = 1;\n".repeat(130));
    let fns = functions(&code_lines(&long));
    assert_eq!(fns, vec![("big".to_string(), 1, 132)]);
    let tested = "fn a() {}\n#[cfg(test)]\nmod tests {\n    fn b() {\n    }\n}\n";
    assert_eq!(functions(&code_lines(tested)).len(), 1);
    let modules: BTreeSet<Vec<String>> = [vec!["a".to_string()], vec!["b".to_string()]].into();
    let refs = references(&["a".to_string()], "use crate::b::Thing;\n", &modules);
    assert!(refs.contains(&vec!["b".to_string()]));
    let refs = references(&["a".to_string()], "// crate::b::Thing\n", &modules);
    assert!(refs.is_empty());
}

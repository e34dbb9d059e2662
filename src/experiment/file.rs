//! The experiment file: a graph, the settings to vary (a grid or a list of cases, times a
//! repeat such as seeds), what to collect from each run and the report to make. Validated like
//! a graph file: an error names the file, line and column.

use serde::Deserialize;
use sonarflow_runtime::graph::SourceMap;
use sonarflow_runtime::Diagnostic;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// One setting of a run: a graph variable (`seed`) or a node parameter (`sim.sonar.looks`),
/// with the TOML value it takes.
pub type Setting = (String, toml::Value);

/// A validated experiment file.
#[derive(Debug, Clone)]
pub struct Experiment {
    pub name: String,
    pub description: String,
    /// The experiment file, as given.
    pub file: PathBuf,
    /// The graph every run runs, resolved against the experiment file's folder.
    pub graph: PathBuf,
    /// The graph as the file writes it (what the report shows, the same from any folder).
    pub graph_written: String,
    /// Where the runs and the report go.
    pub out: PathBuf,
    /// Where the full experiment's report goes (`report`: the published one in `docs/`);
    /// `out` when absent, and always `out` with `--quick`.
    pub report: PathBuf,
    /// A run still going after this long is stopped and recorded as failed, seconds.
    pub time_limit_s: f64,
    /// Settings every run takes.
    pub fixed: Vec<Setting>,
    /// The cases: each a list of settings (the grid's product, or `[[cases]]`).
    pub cases: Vec<Vec<Setting>>,
    /// The keys the cases set, in the file's order (the grid's axes).
    pub case_keys: Vec<String>,
    /// The repeat axes (`seed = "1..10"`): every case runs once per combination.
    pub repeat: Vec<(String, Vec<toml::Value>)>,
    /// (name, path template) of each JSON result file; `${out}` is the run's folder.
    pub collect: Vec<(String, String)>,
    pub metrics: Metrics,
    pub tables: Vec<Table>,
    pub plots: Vec<Plot>,
    /// Where each setting's key is written (`file:line:column`), for errors about it.
    pub key_places: Vec<(String, String)>,
}

/// Which of the runtime's metrics a run contributes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metrics {
    None,
    /// The counters (messages, discarded, out of order, link losses): the same for the same
    /// inputs, so the report stays byte-identical.
    Counts,
    /// The counters and the timings (wall time, busy and blocked time, peak memory): these
    /// differ from run to run, and so does a report that shows them.
    All,
}

/// How a table cell summarises its runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stat {
    Mean,
    MeanSd,
    Median,
    Min,
    Max,
    Sd,
    N,
    Ci95,
}

impl Stat {
    pub const NAMES: &'static [&'static str] =
        &["mean", "mean±sd", "median", "min", "max", "sd", "n", "ci95"];

    fn parse(s: &str) -> Option<Stat> {
        Some(match s {
            "mean" => Stat::Mean,
            "mean±sd" | "mean+-sd" => Stat::MeanSd,
            "median" => Stat::Median,
            "min" => Stat::Min,
            "max" => Stat::Max,
            "sd" => Stat::Sd,
            "n" => Stat::N,
            "ci95" => Stat::Ci95,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        match self {
            Stat::Mean => "mean",
            Stat::MeanSd => "mean ± sd",
            Stat::Median => "median",
            Stat::Min => "min",
            Stat::Max => "max",
            Stat::Sd => "sd",
            Stat::N => "n",
            Stat::Ci95 => "mean [95 % interval]",
        }
    }
}

/// A table of the report: one row per value of `rows` (one row of all runs when empty), one
/// column per value of `columns` (or one column per value name when `columns` is absent).
#[derive(Debug, Clone)]
pub struct Table {
    pub title: Option<String>,
    pub rows: String,
    pub columns: Option<String>,
    pub values: Vec<String>,
    pub stat: Stat,
}

/// A figure of the report: each `y` value's mean over the runs at each `x`, with a band.
#[derive(Debug, Clone)]
pub struct Plot {
    pub title: Option<String>,
    pub x: String,
    pub y: Vec<String>,
    /// One line per value of this setting (and per `y`).
    pub series: Option<String>,
    pub band: Band,
    pub x_label: Option<String>,
    pub y_label: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Band {
    None,
    Sd,
    Ci95,
    MinMax,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    experiment: RawHeader,
    #[serde(default)]
    set: toml::Table,
    grid: Option<toml::Table>,
    #[serde(default)]
    cases: Vec<toml::Table>,
    #[serde(default)]
    collect: toml::Table,
    #[serde(default)]
    report: RawReport,
    quick: Option<RawQuick>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawHeader {
    name: String,
    #[serde(default)]
    description: String,
    graph: String,
    #[serde(default)]
    repeat: toml::Table,
    out: Option<String>,
    report: Option<String>,
    time_limit_s: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawReport {
    table: Option<RawTable>,
    #[serde(default)]
    tables: Vec<RawTable>,
    #[serde(default)]
    plots: Vec<RawPlot>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTable {
    title: Option<String>,
    rows: Option<String>,
    columns: Option<String>,
    value: Option<OneOrMany>,
    values: Option<Vec<String>>,
    #[serde(default = "default_stat")]
    stat: Spanned<String>,
}

fn default_stat() -> Spanned<String> {
    Spanned::new(0..0, "mean±sd".into())
}

#[derive(Deserialize)]
#[serde(untagged)]
enum OneOrMany {
    One(String),
    Many(Vec<String>),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlot {
    #[serde(default = "default_kind")]
    kind: Spanned<String>,
    title: Option<String>,
    x: String,
    y: OneOrMany,
    series: Option<String>,
    #[serde(default = "default_band")]
    band: Spanned<String>,
    x_label: Option<String>,
    y_label: Option<String>,
}

fn default_kind() -> Spanned<String> {
    Spanned::new(0..0, "line".into())
}

fn default_band() -> Spanned<String> {
    Spanned::new(0..0, "sd".into())
}

/// `[quick]`: a smaller version of the experiment (fewer seeds, shorter runs) for CI and a
/// first look; what it gives replaces the experiment's own.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawQuick {
    repeat: Option<toml::Table>,
    grid: Option<toml::Table>,
    cases: Option<Vec<toml::Table>>,
    /// Added to (and replacing keys of) the experiment's `[set]`.
    #[serde(default)]
    set: toml::Table,
}

/// Reads and validates `path`; `quick` applies its `[quick]` table. Errors are rendered
/// diagnostics (file:line:column with the line shown).
pub fn load(path: &Path, quick: bool) -> Result<Experiment, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("error: cannot read `{}`: {e}", path.display()))?;
    parse(path, text, quick)
}

/// Like [`load`] for a text in memory named `path`.
pub fn parse(path: &Path, text: String, quick: bool) -> Result<Experiment, String> {
    let mut sources = SourceMap::new();
    let base = sources.add(path.display().to_string(), Some(path.into()), text);
    let text = sources.text_at(base);
    let fail = |d: Diagnostic| Err(d.render(&sources));
    let raw: RawFile = match toml::from_str(text) {
        Ok(r) => r,
        Err(e) => {
            let span = e.span().unwrap_or(0..0);
            return fail(
                Diagnostic::error("bad-experiment", e.message().to_string())
                    .label(base + span.start..base + span.end, "here"),
            );
        }
    };
    let at = |keys: &[&str]| span_of(text, keys).map(|s| base + s.start..base + s.end);
    let err = |code: &'static str, msg: String, keys: &[&str], label: &str| {
        let d = Diagnostic::error(code, msg);
        match at(keys) {
            Some(s) => d.label(s, label.to_string()),
            None => d,
        }
        .render(&sources)
    };
    let mut e = build(raw, path, quick, &err)?;
    let keys: Vec<String> = (e.fixed.iter().map(|f| f.0.clone()))
        .chain(e.case_keys.iter().cloned())
        .chain(e.repeat.iter().map(|r| r.0.clone()))
        .collect();
    for k in keys {
        let sections: &[&[&str]] = &[
            &["quick", "set"],
            &["set"],
            &["quick", "grid"],
            &["grid"],
            &["quick", "repeat"],
            &["experiment", "repeat"],
        ];
        let found = sections.iter().find_map(|sec| {
            let mut path = sec.to_vec();
            path.push(&k);
            at(&path)
        });
        let found = found.or_else(|| {
            text.find(&format!("\"{k}\""))
                .or_else(|| text.find(&format!("{k} =")))
                .map(|i| base + i..base + i)
        });
        if let Some((file, line, col, _)) = found.and_then(|s| sources.locate(s.start)) {
            e.key_places.push((k, format!("{file}:{line}:{col}")));
        }
    }
    Ok(e)
}

type ErrFn<'a> = dyn Fn(&'static str, String, &[&str], &str) -> String + 'a;

fn build(raw: RawFile, path: &Path, quick: bool, err: &ErrFn) -> Result<Experiment, String> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let h = &raw.experiment;
    if h.name.is_empty() || h.name.contains(['/', '\\']) || h.name.starts_with('.') {
        return Err(err(
            "bad-value",
            format!("the experiment's name `{}` cannot name a folder", h.name),
            &["experiment", "name"],
            "letters, digits, `-` and `_`",
        ));
    }
    let time_limit_s = h.time_limit_s.unwrap_or(3600.0);
    if !(time_limit_s > 0.0 && time_limit_s.is_finite()) {
        return Err(err(
            "bad-value",
            format!("`time_limit_s` must be a positive number of seconds, not {time_limit_s}"),
            &["experiment", "time_limit_s"],
            "seconds",
        ));
    }
    let q = if quick { raw.quick.as_ref() } else { None };
    if quick && raw.quick.is_none() {
        return Err(err(
            "no-quick",
            format!("`--quick`, but `{}` has no `[quick]` table", path.display()),
            &["experiment"],
            "add `[quick]` with fewer seeds or shorter runs",
        ));
    }
    let section = if q.is_some() { "quick" } else { "experiment" };
    let repeat_table = q.and_then(|q| q.repeat.as_ref()).unwrap_or(&h.repeat);
    let mut repeat = Vec::new();
    for (k, v) in repeat_table {
        let values = axis_values(v).map_err(|m| {
            err(
                "bad-value",
                format!("repeat `{k}`: {m}"),
                &[section, "repeat", k],
                "a list or \"A..B\"",
            )
        })?;
        repeat.push((k.clone(), values));
    }
    let mut fixed: Vec<Setting> = raw
        .set
        .iter()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    for (k, v) in q.map(|q| &q.set).into_iter().flatten() {
        fixed.retain(|(f, _)| f != k);
        fixed.push((k.clone(), v.clone()));
    }
    let (cases, case_keys) = cases(&raw, q, err)?;
    let (collect, metrics) = collect(&raw.collect, err)?;
    let (tables, plots) = report(&raw.report, err)?;
    let known: Vec<&str> = (case_keys.iter().map(String::as_str))
        .chain(repeat.iter().map(|r| r.0.as_str()))
        .collect();
    let named = (tables.iter().flat_map(|t| {
        std::iter::once(&t.rows)
            .filter(|r| !r.is_empty())
            .chain(&t.columns)
    }))
    .chain(
        plots
            .iter()
            .flat_map(|p| std::iter::once(&p.x).chain(&p.series)),
    );
    for key in named {
        if !known.contains(&key.as_str()) {
            return Err(err(
                "unknown-setting",
                format!(
                    "the report groups by `{key}`, which no grid, case or repeat sets (they set: {})",
                    known.join(", ")
                ),
                &["report"],
                "in this report",
            ));
        }
    }
    let out = match &h.out {
        Some(o) => tidy(&dir.join(o)),
        None => PathBuf::from("out/experiments").join(&h.name),
    };
    Ok(Experiment {
        name: h.name.clone(),
        description: h.description.clone(),
        file: path.to_path_buf(),
        graph: tidy(&dir.join(&h.graph)),
        graph_written: h.graph.clone(),
        report: match (&h.report, quick) {
            (Some(r), false) => tidy(&dir.join(r)),
            _ if quick => out.join("quick"),
            _ => out.clone(),
        },
        out: if quick { out.join("quick") } else { out },
        time_limit_s,
        fixed,
        cases,
        case_keys,
        repeat,
        collect,
        metrics,
        tables,
        plots,
        key_places: Vec::new(),
    })
}

/// The cases: the grid's full product (the last key varying fastest), or `[[cases]]`, or one
/// empty case when there is neither.
fn cases(
    raw: &RawFile,
    q: Option<&RawQuick>,
    err: &ErrFn,
) -> Result<(Vec<Vec<Setting>>, Vec<String>), String> {
    let grid = q.and_then(|q| q.grid.as_ref()).or(raw.grid.as_ref());
    let list = q.and_then(|q| q.cases.as_ref()).unwrap_or(&raw.cases);
    let section = if q.is_some_and(|q| q.grid.is_some()) {
        "quick"
    } else {
        "grid"
    };
    if grid.is_some() && !list.is_empty() {
        return Err(err(
            "bad-experiment",
            "give `[grid]` or `[[cases]]`, not both".into(),
            &["cases"],
            "a list of cases beside a grid",
        ));
    }
    let mut keys: Vec<String> = Vec::new();
    let mut cases: Vec<Vec<Setting>> = vec![Vec::new()];
    if let Some(grid) = grid {
        for (k, v) in grid {
            let keys_at: Vec<&str> = if section == "quick" {
                vec!["quick", "grid", k]
            } else {
                vec!["grid", k]
            };
            let values = axis_values(v).map_err(|m| {
                err(
                    "bad-value",
                    format!("grid `{k}`: {m}"),
                    &keys_at,
                    "a list or \"A..B\"",
                )
            })?;
            keys.push(k.clone());
            cases = times(cases, k, &values);
        }
    } else if !list.is_empty() {
        cases = list
            .iter()
            .map(|c| c.iter().map(|(k, v)| (k.clone(), v.clone())).collect())
            .collect();
        for c in list {
            for k in c.keys() {
                if !keys.contains(k) {
                    keys.push(k.clone());
                }
            }
        }
    }
    Ok((cases, keys))
}

/// Every combination of `combos` with every value of `key` (the last axis varying fastest).
pub fn times(combos: Vec<Vec<Setting>>, key: &str, values: &[toml::Value]) -> Vec<Vec<Setting>> {
    combos
        .into_iter()
        .flat_map(|c| {
            values.iter().map(move |v| {
                let mut c = c.clone();
                c.push((key.to_string(), v.clone()));
                c
            })
        })
        .collect()
}

/// A grid or repeat axis: a list of values, or `"A..B"` (integers, both ends included).
pub fn axis_values(v: &toml::Value) -> Result<Vec<toml::Value>, String> {
    let values = match v {
        toml::Value::Array(a) => a.clone(),
        toml::Value::String(s) if s.contains("..") => {
            let (a, b) = s.split_once("..").unwrap_or_default();
            let parse = |x: &str| {
                x.trim()
                    .parse::<i64>()
                    .map_err(|_| format!("`{x}` in \"{s}\" is not an integer"))
            };
            let (a, b) = (parse(a)?, parse(b)?);
            if b < a || b - a >= 100_000 {
                return Err(format!("the range \"{s}\" is empty or too long"));
            }
            (a..=b).map(toml::Value::Integer).collect()
        }
        other => vec![other.clone()],
    };
    if values.is_empty() {
        return Err("no values".into());
    }
    Ok(values)
}

fn collect(table: &toml::Table, err: &ErrFn) -> Result<(Vec<(String, String)>, Metrics), String> {
    let mut files = Vec::new();
    let mut metrics = Metrics::None;
    for (k, v) in table {
        match (k.as_str(), v) {
            ("metrics", toml::Value::Boolean(b)) => {
                metrics = if *b { Metrics::Counts } else { Metrics::None }
            }
            ("metrics", toml::Value::String(s)) if s == "all" => metrics = Metrics::All,
            ("metrics", _) => {
                return Err(err(
                    "bad-value",
                    "`metrics` is true, false or \"all\" (with the timings)".into(),
                    &["collect", "metrics"],
                    "expected true, false or \"all\"",
                ))
            }
            (name, toml::Value::String(p)) if !name.contains('.') => {
                files.push((name.to_string(), p.clone()))
            }
            (name, _) => {
                return Err(err(
                    "bad-value",
                    format!("`collect.{name}`: expected a JSON file's path (\"${{out}}/x.json\") under a name without dots"),
                    &["collect", name],
                    "a path",
                ))
            }
        }
    }
    Ok((files, metrics))
}

fn report(r: &RawReport, err: &ErrFn) -> Result<(Vec<Table>, Vec<Plot>), String> {
    let mut tables = Vec::new();
    for (i, t) in r.table.iter().chain(&r.tables).enumerate() {
        let stat = Stat::parse(t.stat.get_ref()).ok_or_else(|| {
            err(
                "bad-value",
                format!(
                    "table {}: unknown stat `{}`; one of {}",
                    i + 1,
                    t.stat.get_ref(),
                    Stat::NAMES.join(", ")
                ),
                &["report"],
                "in this report",
            )
        })?;
        let mut values = match &t.value {
            Some(OneOrMany::One(v)) => vec![v.clone()],
            Some(OneOrMany::Many(v)) => v.clone(),
            None => Vec::new(),
        };
        values.extend(t.values.iter().flatten().cloned());
        if values.is_empty() || (t.columns.is_some() && values.len() > 1) {
            return Err(err(
                "bad-value",
                format!(
                    "table {}: give one `value` with `columns`, or one or more `values` without",
                    i + 1
                ),
                &["report"],
                "in this report",
            ));
        }
        tables.push(Table {
            title: t.title.clone(),
            rows: t.rows.clone().unwrap_or_default(),
            columns: t.columns.clone(),
            values,
            stat,
        });
    }
    let mut plots = Vec::new();
    for (i, p) in r.plots.iter().enumerate() {
        let band = match p.band.get_ref().as_str() {
            "none" => Band::None,
            "sd" => Band::Sd,
            "ci95" => Band::Ci95,
            "minmax" => Band::MinMax,
            other => {
                return Err(err(
                    "bad-value",
                    format!(
                        "plot {}: unknown band `{other}`; one of none, sd, ci95, minmax",
                        i + 1
                    ),
                    &["report", "plots"],
                    "in these plots",
                ))
            }
        };
        if p.kind.get_ref() != "line" {
            return Err(err(
                "bad-value",
                format!(
                    "plot {}: unknown kind `{}`; `line` is the one there is",
                    i + 1,
                    p.kind.get_ref()
                ),
                &["report", "plots"],
                "in these plots",
            ));
        }
        let y = match &p.y {
            OneOrMany::One(v) => vec![v.clone()],
            OneOrMany::Many(v) => v.clone(),
        };
        plots.push(Plot {
            title: p.title.clone(),
            x: p.x.clone(),
            y,
            series: p.series.clone(),
            band,
            x_label: p.x_label.clone(),
            y_label: p.y_label.clone(),
        });
    }
    Ok((tables, plots))
}

/// `a/b/../c` as `a/c`: the paths the experiment prints and passes on, without the detours of
/// joining relative paths (lexical: a `..` after a symbolic link is kept as it is).
pub fn tidy(p: &Path) -> PathBuf {
    use std::path::Component;
    let mut out: Vec<Component> = Vec::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir if matches!(out.last(), Some(Component::Normal(_))) => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    if out.is_empty() {
        return PathBuf::from(".");
    }
    out.iter().collect()
}

/// The byte span of the key at `keys` (a path of table keys) in the file, for diagnostics.
fn span_of(text: &str, keys: &[&str]) -> Option<std::ops::Range<usize>> {
    let doc = toml::de::DeTable::parse(text).ok()?;
    let mut table = doc.get_ref();
    let mut span = None;
    for (i, k) in keys.iter().enumerate() {
        let (key, value) = table.get_key_value(*k)?;
        span = Some(key.span());
        if i + 1 < keys.len() {
            match value.get_ref() {
                toml::de::DeValue::Table(t) => table = t,
                _ => return span,
            }
        }
    }
    span
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_str(text: &str) -> Result<Experiment, String> {
        parse(Path::new("exp/x.toml"), text.to_string(), false)
    }

    const BASE: &str =
        "[experiment]\nname = \"x\"\ngraph = \"../graphs/g.toml\"\nrepeat = { seed = \"1..3\" }\n";

    #[test]
    fn a_grid_is_the_full_product_in_the_file_order() {
        let e = parse_str(&format!(
            "{BASE}[grid]\na = [1, 2]\n\"n.p\" = [\"u\", \"v\", \"w\"]\n"
        ))
        .unwrap();
        assert_eq!(e.cases.len(), 6);
        assert_eq!(e.case_keys, ["a", "n.p"]);
        assert_eq!(
            e.cases[1],
            [("a".into(), 1.into()), ("n.p".into(), "v".into())]
        );
        assert_eq!(e.repeat[0].1.len(), 3);
        assert_eq!(e.graph, Path::new("graphs/g.toml"));
        assert_eq!(e.out, Path::new("out/experiments/x"));
    }

    #[test]
    fn errors_name_the_line_and_column() {
        let err = parse_str(&format!("{BASE}[grid]\na = [1]\n[colect]\nm = 1\n")).unwrap_err();
        assert!(err.contains("exp/x.toml:7:"), "{err}");
        assert!(err.contains("unknown field `colect`"), "{err}");
        let err = parse_str(&format!("{BASE}[grid]\na = \"3..1\"\n")).unwrap_err();
        assert!(
            err.contains("exp/x.toml:6:1") && err.contains("empty"),
            "{err}"
        );
        let err = parse_str(&format!(
            "{BASE}[report]\ntable = {{ rows = \"b\", value = \"v\" }}\n"
        ))
        .unwrap_err();
        assert!(
            err.contains("no grid, case or repeat sets") && err.contains("seed"),
            "{err}"
        );
        let err = parse_str(&format!("{BASE}[collect]\nmetrics = 3\n")).unwrap_err();
        assert!(err.contains("exp/x.toml:6:1"), "{err}");
    }

    #[test]
    fn quick_replaces_the_repeat_and_adds_settings() {
        let text = format!("{BASE}[set]\n\"sim.duration_s\" = 600\n[quick]\nrepeat = {{ seed = [7] }}\nset = {{ \"sim.duration_s\" = 60 }}\n");
        let e = parse(Path::new("x.toml"), text.clone(), true).unwrap();
        assert_eq!(e.repeat[0].1, [toml::Value::Integer(7)]);
        assert_eq!(e.fixed, [("sim.duration_s".into(), 60.into())]);
        assert_eq!(e.out, Path::new("out/experiments/x/quick"));
        let full = parse(Path::new("x.toml"), text, false).unwrap();
        assert_eq!(full.fixed, [("sim.duration_s".into(), 600.into())]);
        assert!(parse_str(BASE).is_ok() && parse(Path::new("x.toml"), BASE.into(), true).is_err());
    }
}

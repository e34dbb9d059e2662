//! The experiment's report from its runs' results: every run as CSV and JSON, and a Markdown
//! page with the tables (mean, sd, min, max and a 95 % interval per cell) and the plots. The
//! same results give the same bytes: nothing in it depends on the clock, the machine or the
//! result folders' paths.

use super::exec::{read_result, toml_to_json, RunResult};
use super::file::{Experiment, Table};
use super::plan::{show, Run};
use super::stats::{cell, levels, num, Stats};
use sonarflow_runtime::graph::diagnostic::did_you_mean;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Results of the planned runs, read from the first of `dirs` that has each.
/// A folder is a run folder (`runs/ID/result.json`) or a report's (`runs.json`, as in
/// `docs/results/`), so a published report can be rebuilt from its own results.
pub fn gather(runs: &[Run], dirs: &[PathBuf]) -> Vec<(Run, Option<RunResult>)> {
    let published: Vec<Vec<RunResult>> = dirs.iter().map(|d| published(d)).collect();
    runs.iter()
        .map(|r| {
            let res = dirs.iter().zip(&published).find_map(|(d, p)| {
                read_result(d, r).or_else(|| p.iter().find(|x| x.id == r.id).cloned())
            });
            (r.clone(), res)
        })
        .collect()
}

/// The results of a report's `runs.json` (none when there is none).
fn published(dir: &Path) -> Vec<RunResult> {
    let Ok(text) = std::fs::read_to_string(dir.join("runs.json")) else {
        return Vec::new();
    };
    let Ok(doc) = serde_json::from_str::<serde_json::Value>(&text) else {
        return Vec::new();
    };
    let runs = doc
        .get("runs")
        .and_then(|r| r.as_array())
        .cloned()
        .unwrap_or_default();
    runs.iter()
        .filter(|r| r.get("status").and_then(|s| s.as_str()) != Some("not run"))
        .filter_map(|r| {
            Some(RunResult {
                id: r.get("id")?.as_str()?.to_string(),
                index: r.get("run")?.as_u64()?.checked_sub(1)? as usize,
                settings: r.get("settings")?.as_object()?.clone(),
                status: r.get("status")?.as_str()?.to_string(),
                error: r.get("error").and_then(|e| e.as_str()).map(String::from),
                values: r.get("values")?.as_object()?.clone(),
                seconds: 0.0,
            })
        })
        .collect()
}

/// Writes `runs.csv`, `runs.json`, `report.md` and the plots into `out`; returns the Markdown.
pub fn write(
    e: &Experiment,
    results: &[(Run, Option<RunResult>)],
    out: &Path,
) -> Result<String, String> {
    std::fs::create_dir_all(out)
        .map_err(|err| format!("cannot create `{}`: {err}", out.display()))?;
    let ok: Vec<&RunResult> = results
        .iter()
        .filter_map(|r| r.1.as_ref())
        .filter(|r| r.ok())
        .collect();
    let names = value_names(&ok);
    check_names(e, &ok, &names)?;
    let save = |file: &str, text: String| {
        std::fs::write(out.join(file), text)
            .map_err(|err| format!("cannot write `{}`: {err}", out.join(file).display()))
    };
    save("runs.csv", csv(e, results, &names))?;
    let tables: Vec<serde_json::Value> = e.tables.iter().map(|t| table_json(t, results)).collect();
    let runs: Vec<serde_json::Value> = results
        .iter()
        .map(|(r, res)| run_json(r, res.as_ref()))
        .collect();
    let doc = serde_json::json!({
        "experiment": e.name,
        "graph": e.graph_written,
        "runs": runs,
        "tables": tables,
    });
    save(
        "runs.json",
        serde_json::to_string_pretty(&doc).unwrap_or_default() + "\n",
    )?;
    let mut md = markdown(e, results);
    for (i, p) in e.plots.iter().enumerate() {
        let file = format!("plot_{}.png", i + 1);
        let img = super::plot::render(p, results);
        sonarflow_operators::sinks::save_png(img.into(), &out.join(&file))
            .map_err(|err| format!("cannot write `{}`: {err}", out.join(&file).display()))?;
        let title = p.title.clone().unwrap_or_else(|| p.y.join(", "));
        let _ = writeln!(md, "## Figure {}: {title}\n\n![{title}]({file})\n", i + 1);
    }
    md.push_str(&failures(results));
    save("report.md", md.clone())?;
    Ok(md)
}

/// Every collected name, sorted.
fn value_names(ok: &[&RunResult]) -> Vec<String> {
    let mut names: Vec<String> = ok.iter().flat_map(|r| r.values.keys().cloned()).collect();
    names.sort();
    names.dedup();
    names
}

/// A table or plot asking for a value no run has is a typo, said with the nearest name.
fn check_names(e: &Experiment, ok: &[&RunResult], names: &[String]) -> Result<(), String> {
    if ok.is_empty() {
        return Ok(());
    }
    let wanted = (e.tables.iter().flat_map(|t| &t.values)).chain(e.plots.iter().flat_map(|p| &p.y));
    for w in wanted {
        if !names.contains(w) {
            return Err(format!(
                "{}: the report asks for `{w}`, which no run collected{}",
                e.file.display(),
                did_you_mean(w, names.iter().map(String::as_str))
                    .map(|h| format!("; {h}"))
                    .unwrap_or_default()
            ));
        }
    }
    Ok(())
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn csv(e: &Experiment, results: &[(Run, Option<RunResult>)], names: &[String]) -> String {
    let keys = setting_keys(e);
    let mut head = vec!["run".to_string(), "id".into(), "status".into()];
    head.extend(keys.iter().cloned());
    head.extend(names.iter().cloned());
    head.push("error".into());
    let mut out = head
        .iter()
        .map(|h| csv_field(h))
        .collect::<Vec<_>>()
        .join(",")
        + "\n";
    for (r, res) in results {
        let mut row = vec![(r.index + 1).to_string(), r.id.clone()];
        row.push(res.as_ref().map_or("not run".into(), |x| x.status.clone()));
        for k in &keys {
            row.push(
                r.settings
                    .iter()
                    .find(|s| &s.0 == k)
                    .map(|s| show(&s.1))
                    .unwrap_or_default(),
            );
        }
        for n in names {
            row.push(
                res.as_ref()
                    .and_then(|x| x.values.get(n))
                    .map(|v| v.to_string())
                    .unwrap_or_default(),
            );
        }
        row.push(
            res.as_ref()
                .and_then(|x| x.error.clone())
                .unwrap_or_default(),
        );
        out += &(row
            .iter()
            .map(|f| csv_field(f))
            .collect::<Vec<_>>()
            .join(",")
            + "\n");
    }
    out
}

/// The keys the runs differ in: the cases' then the repeat's.
fn setting_keys(e: &Experiment) -> Vec<String> {
    (e.case_keys.iter().cloned())
        .chain(e.repeat.iter().map(|r| r.0.clone()))
        .collect()
}

fn run_json(r: &Run, res: Option<&RunResult>) -> serde_json::Value {
    let settings: serde_json::Map<String, serde_json::Value> = r
        .settings
        .iter()
        .map(|(k, v)| (k.clone(), toml_to_json(v)))
        .collect();
    serde_json::json!({
        "run": r.index + 1,
        "id": r.id,
        "settings": settings,
        "status": res.map_or("not run", |x| x.status.as_str()),
        "error": res.and_then(|x| x.error.clone()),
        "values": res.map(|x| x.values.clone()).unwrap_or_default(),
    })
}

/// (row label, column label, stats) of every cell of a table.
fn cells(t: &Table, results: &[(Run, Option<RunResult>)]) -> Vec<(String, String, Option<Stats>)> {
    // No `rows`: one row of every run.
    let rows: Vec<Option<toml::Value>> = if t.rows.is_empty() {
        vec![None]
    } else {
        levels(&t.rows, results).into_iter().map(Some).collect()
    };
    let mut out = Vec::new();
    for r in &rows {
        let mut at: Vec<(&str, &toml::Value)> = Vec::new();
        if let Some(r) = r {
            at.push((&t.rows, r));
        }
        let label = r.as_ref().map_or("all runs".into(), show);
        match &t.columns {
            Some(ck) => {
                for c in &levels(ck, results) {
                    let mut at = at.clone();
                    at.push((ck, c));
                    let x = cell(results, &at, &t.values[0]);
                    out.push((label.clone(), show(c), Stats::of(&x)));
                }
            }
            None => {
                for v in &t.values {
                    out.push((label.clone(), v.clone(), Stats::of(&cell(results, &at, v))));
                }
            }
        }
    }
    out
}

fn table_json(t: &Table, results: &[(Run, Option<RunResult>)]) -> serde_json::Value {
    let cells: Vec<serde_json::Value> = cells(t, results)
        .into_iter()
        .map(|(r, c, s)| match s {
            Some(s) => serde_json::json!({
                "row": r, "column": c, "n": s.n, "mean": s.mean, "sd": s.sd, "min": s.min,
                "max": s.max, "median": s.median, "ci95": [s.mean - s.ci95, s.mean + s.ci95],
            }),
            None => serde_json::json!({ "row": r, "column": c, "n": 0 }),
        })
        .collect();
    serde_json::json!({
        "title": t.title, "rows": t.rows, "columns": t.columns, "values": t.values,
        "stat": t.stat.name(), "cells": cells,
    })
}

fn markdown(e: &Experiment, results: &[(Run, Option<RunResult>)]) -> String {
    let mut md = String::new();
    let (ok, failed, missing) = counts(results);
    let _ = writeln!(md, "# Experiment `{}`\n", e.name);
    if !e.description.is_empty() {
        let _ = writeln!(md, "{}\n", e.description.trim());
    }
    let plural =
        |n: usize, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
    let _ = writeln!(
        md,
        "Graph `{}` (from the experiment file `{}`), {} ({} × {} each): {ok} ok, {failed} failed, {missing} not run.\n",
        e.graph_written,
        e.file.file_name().map(|f| f.to_string_lossy()).unwrap_or_default(),
        plural(results.len(), "run", "runs"),
        plural(e.cases.len(), "case", "cases"),
        plural(results.len() / e.cases.len().max(1), "repeat", "repeats"),
    );
    if missing > 0 {
        let _ = writeln!(
            md,
            "**Incomplete:** {missing} runs have no result yet (still to run, or another shard's); the tables use the runs there are.\n"
        );
    }
    if !e.fixed.is_empty() {
        let fixed: Vec<String> = e
            .fixed
            .iter()
            .map(|(k, v)| format!("`{k} = {v}`"))
            .collect();
        let _ = writeln!(md, "Every run: {}.\n", fixed.join(", "));
    }
    for (i, t) in e.tables.iter().enumerate() {
        md.push_str(&table_md(i, t, results));
    }
    md
}

fn counts(results: &[(Run, Option<RunResult>)]) -> (usize, usize, usize) {
    let ok = results
        .iter()
        .filter(|r| r.1.as_ref().is_some_and(|x| x.ok()))
        .count();
    let missing = results.iter().filter(|r| r.1.is_none()).count();
    (ok, results.len() - ok - missing, missing)
}

fn table_md(i: usize, t: &Table, results: &[(Run, Option<RunResult>)]) -> String {
    let mut md = String::new();
    let by = if t.rows.is_empty() {
        "over all runs".to_string()
    } else {
        format!("by `{}`", t.rows)
    };
    let what = match &t.columns {
        Some(c) => format!("`{}` {by} (rows) and `{c}` (columns)", t.values[0]),
        None => {
            let values: Vec<String> = t.values.iter().map(|v| format!("`{v}`")).collect();
            format!("{} {by}", values.join(", "))
        }
    };
    let title = t.title.clone().unwrap_or_else(|| what.clone());
    let _ = writeln!(
        md,
        "## Table {}: {title}\n\n{} of {what}.\n",
        i + 1,
        t.stat.name()
    );
    let cells = cells(t, results);
    let columns: Vec<String> = {
        let mut c: Vec<String> = Vec::new();
        for (_, col, _) in &cells {
            if !c.contains(col) {
                c.push(col.clone());
            }
        }
        c
    };
    let rows = if t.rows.is_empty() { "runs" } else { &t.rows };
    let head = match &t.columns {
        Some(ck) => format!("{rows} \\ {ck}"),
        None => rows.to_string(),
    };
    let _ = writeln!(md, "| {head} | {} |", columns.join(" | "));
    let _ = writeln!(md, "|---|{}", "---:|".repeat(columns.len()));
    for chunk in cells.chunks(columns.len().max(1)) {
        let values: Vec<String> = chunk
            .iter()
            .map(|(_, _, s)| s.map_or("–".into(), |s| s.show(t.stat)))
            .collect();
        let _ = writeln!(md, "| {} | {} |", chunk[0].0, values.join(" | "));
    }
    let _ = writeln!(md, "\nEach cell over its runs:\n");
    let _ = writeln!(
        md,
        "| {rows} | {} | n | mean | sd | min | max | 95 % interval of the mean |",
        t.columns.as_deref().unwrap_or("value")
    );
    let _ = writeln!(md, "|---|---|---:|---:|---:|---:|---:|---:|");
    for (r, c, s) in &cells {
        match s {
            Some(s) => {
                let _ = writeln!(
                    md,
                    "| {r} | {c} | {} | {} | {} | {} | {} | [{}, {}] |",
                    s.n,
                    num(s.mean),
                    num(s.sd),
                    num(s.min),
                    num(s.max),
                    num(s.mean - s.ci95),
                    num(s.mean + s.ci95)
                );
            }
            None => {
                let _ = writeln!(md, "| {r} | {c} | 0 | – | – | – | – | – |");
            }
        }
    }
    md.push('\n');
    md
}

fn failures(results: &[(Run, Option<RunResult>)]) -> String {
    let failed: Vec<_> = results
        .iter()
        .filter_map(|(r, res)| res.as_ref().filter(|x| !x.ok()).map(|x| (r, x)))
        .collect();
    if failed.is_empty() {
        return String::new();
    }
    let mut md = format!(
        "## Failed runs ({})\n\n| run | id | settings | error |\n|---:|---|---|---|\n",
        failed.len()
    );
    for (r, x) in failed {
        let error = x
            .error
            .as_deref()
            .unwrap_or("")
            .replace('|', "\\|")
            .replace('\n', " ");
        let _ = writeln!(
            md,
            "| {} | `{}` | {} | {error} |",
            r.index + 1,
            r.id,
            r.label()
        );
    }
    md.push('\n');
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_fields_are_quoted_when_needed() {
        assert_eq!(csv_field("a,b"), "\"a,b\"");
    }
}

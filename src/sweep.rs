//! `sonarflow sweep`: one graph run per value of a variable (a multi-seed experiment), each
//! run's result file collected, and the numeric fields summarised over the runs.

use sonarflow::runtime::graph::SourceMap;
use sonarflow::runtime::{self as rt, Registry};
use std::path::{Path, PathBuf};

/// The values of `--var NAME=...`: `A..B` (integers, inclusive) or `a,b,c`.
pub fn parse_var(spec: &str) -> Result<(String, Vec<String>), String> {
    let (name, values) = spec
        .split_once('=')
        .ok_or_else(|| format!("`--var {spec}`: expected NAME=A..B or NAME=a,b,c"))?;
    if name.is_empty() {
        return Err(format!("`--var {spec}`: the variable has no name"));
    }
    let list = if let Some((a, b)) = values.split_once("..") {
        let parse = |s: &str| {
            s.trim()
                .parse::<i64>()
                .map_err(|_| format!("`--var {spec}`: `{s}` is not an integer"))
        };
        let (a, b) = (parse(a)?, parse(b)?);
        if b < a || b - a > 100_000 {
            return Err(format!(
                "`--var {spec}`: the range {a}..{b} is empty or too long"
            ));
        }
        (a..=b).map(|v| v.to_string()).collect()
    } else {
        values
            .split(',')
            .map(str::trim)
            .filter(|v| !v.is_empty())
            .map(String::from)
            .collect::<Vec<_>>()
    };
    if list.is_empty() {
        return Err(format!("`--var {spec}`: no values"));
    }
    Ok((name.to_string(), list))
}

/// The top-level numeric fields of a JSON object, by name.
pub fn numeric_fields(v: &serde_json::Value) -> Vec<(String, f64)> {
    v.as_object()
        .map(|o| {
            o.iter()
                .filter_map(|(k, v)| v.as_f64().map(|x| (k.clone(), x)))
                .collect()
        })
        .unwrap_or_default()
}

/// Mean, standard deviation (n − 1), smallest and largest.
pub fn stats(x: &[f64]) -> [f64; 4] {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = if x.len() > 1 {
        x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    let min = x.iter().copied().fold(f64::INFINITY, f64::min);
    let max = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    [mean, var.sqrt(), min, max]
}

pub struct Sweep<'a> {
    pub graph: &'a Path,
    pub var: &'a str,
    pub set: &'a [String],
    pub collect: &'a str,
    pub summary: Option<&'a Path>,
    pub series_png: Option<&'a Path>,
}

/// Runs the sweep; the error names the run and the file.
pub fn sweep(registry: &Registry, s: &Sweep) -> Result<(), String> {
    let (name, values) = parse_var(s.var)?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| format!("cannot start the async runtime: {e}"))?;
    let mut rows: Vec<(String, Vec<(String, f64)>)> = Vec::new();
    let mut series: Vec<Vec<[f64; 2]>> = Vec::new();
    for v in &values {
        let started = std::time::Instant::now();
        let json = run_one(registry, &runtime, s, &name, v)?;
        if let Some(arr) = json.get("series").and_then(|x| x.as_array()) {
            series.push(
                arr.iter()
                    .filter_map(|p| Some([p.get(0)?.as_f64()?, p.get(1)?.as_f64()?]))
                    .collect(),
            );
        }
        let fields = numeric_fields(&json);
        eprintln!(
            "{name} = {v}: {} ({:.1} s)",
            fields
                .iter()
                .map(|(k, x)| format!("{k} {x:.4}"))
                .collect::<Vec<_>>()
                .join(", "),
            started.elapsed().as_secs_f64()
        );
        rows.push((v.clone(), fields));
    }
    let summary = summarise(&rows, &name);
    if let Some(path) = s.summary {
        let runs: Vec<serde_json::Value> = rows
            .iter()
            .map(|(v, f)| {
                let fields: serde_json::Map<String, serde_json::Value> =
                    f.iter().map(|(k, x)| (k.clone(), (*x).into())).collect();
                serde_json::json!({ "value": v, "fields": fields })
            })
            .collect();
        let doc = serde_json::json!({
            "graph": s.graph.display().to_string(),
            "var": name,
            "runs": runs,
            "summary": summary,
        });
        write(path, serde_json::to_string_pretty(&doc).unwrap_or_default())?;
    }
    if let Some(path) = s.series_png {
        if series.is_empty() {
            return Err(format!(
                "`--series-png`: the collected files have no `series` ({})",
                s.collect
            ));
        }
        let title = format!(
            "{}: position error over time, {} runs over {}",
            s.graph.display(),
            series.len(),
            s.var
        );
        let img = sonarflow_operators::eval::trajectory_plot::render_errors(&series, &title);
        sonarflow_operators::sinks::save_png(img.into(), path).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Runs the graph once with `vars.NAME = v` and reads its JSON result.
fn run_one(
    registry: &Registry,
    runtime: &tokio::runtime::Runtime,
    s: &Sweep,
    name: &str,
    v: &str,
) -> Result<serde_json::Value, String> {
    let mut set = s.set.to_vec();
    set.push(format!("vars.{name}={v}"));
    let mut sources = SourceMap::new();
    let plan =
        sonarflow::load_plan(s.graph, &set, None, registry, &mut sources).map_err(|diags| {
            diags
                .iter()
                .map(|d| d.render(&sources))
                .collect::<Vec<_>>()
                .join("\n")
        })?;
    let report = runtime.block_on(rt::run(plan, rt::RunOptions::default()));
    if !report.ok() {
        let why: Vec<String> = report
            .failures
            .iter()
            .map(|f| format!("node `{}` ({}): {}", f.node, f.operator, f.error))
            .collect();
        return Err(format!("run {name} = {v} failed: {}", why.join("; ")));
    }
    let path = PathBuf::from(s.collect.replace(&format!("{{{name}}}"), v));
    let text = std::fs::read_to_string(&path).map_err(|e| {
        format!(
            "run {name} = {v}: cannot read the result `{}`: {e}",
            path.display()
        )
    })?;
    serde_json::from_str(&text).map_err(|e| {
        format!(
            "run {name} = {v}: `{}` is not JSON: {e} (line {}, column {})",
            path.display(),
            e.line(),
            e.column()
        )
    })
}

/// Prints mean, sd, min and max of the fields every run has (in the first run's order) and
/// returns them as JSON.
fn summarise(
    rows: &[(String, Vec<(String, f64)>)],
    name: &str,
) -> serde_json::Map<String, serde_json::Value> {
    let names: Vec<String> = rows[0]
        .1
        .iter()
        .map(|f| f.0.clone())
        .filter(|k| rows.iter().all(|r| r.1.iter().any(|f| &f.0 == k)))
        .collect();
    let column = |k: &str| -> Vec<f64> {
        rows.iter()
            .filter_map(|r| r.1.iter().find(|f| f.0 == k).map(|f| f.1))
            .collect()
    };
    println!(
        "{:<14} {:>10} {:>10} {:>10} {:>10}   over {} runs of {name}",
        "field",
        "mean",
        "sd",
        "min",
        "max",
        rows.len()
    );
    let mut summary = serde_json::Map::new();
    for k in &names {
        let [mean, sd, min, max] = stats(&column(k));
        println!("{k:<14} {mean:>10.4} {sd:>10.4} {min:>10.4} {max:>10.4}");
        summary.insert(
            k.clone(),
            serde_json::json!({"mean": mean, "sd": sd, "min": min, "max": max}),
        );
    }
    summary
}

fn write(path: &Path, text: String) -> Result<(), String> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create `{}`: {e}", dir.display()))?;
    }
    std::fs::write(path, text).map_err(|e| format!("cannot write `{}`: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variables_take_ranges_and_lists() {
        assert_eq!(
            parse_var("seed=1..3").unwrap(),
            ("seed".into(), vec!["1".into(), "2".into(), "3".into()])
        );
        assert_eq!(parse_var("p=a, b").unwrap().1, ["a", "b"]);
        assert!(parse_var("seed").unwrap_err().contains("NAME=A..B"));
        assert!(parse_var("seed=3..1").unwrap_err().contains("empty"));
        assert!(parse_var("seed=1..x").unwrap_err().contains("`x`"));
        assert!(parse_var("=1").is_err());
    }

    #[test]
    fn statistics_over_runs() {
        let [mean, sd, min, max] = stats(&[1.0, 2.0, 3.0]);
        assert_eq!((mean, sd, min, max), (2.0, 1.0, 1.0, 3.0));
        let v: serde_json::Value =
            serde_json::from_str(r#"{"a": 1, "s": "x", "b": 2.5, "series": [[0, 1]]}"#).unwrap();
        assert_eq!(
            numeric_fields(&v),
            [("a".to_string(), 1.0), ("b".to_string(), 2.5)]
        );
    }
}

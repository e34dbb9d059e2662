//! The runs of an experiment: every case times every repeat combination, each with the
//! `--set` arguments it runs with and an id that keys its result folder.

use super::file::{Experiment, Metrics, Setting};
use sonarflow_runtime::graph::SourceMap;
use sonarflow_runtime::Registry;

/// One run of the graph.
#[derive(Debug, Clone)]
pub struct Run {
    /// Its place in the experiment (cases in order, the repeat varying fastest).
    pub index: usize,
    /// 16 hex digits: a hash of the graph files, the run's settings and what it collects, so a
    /// changed graph or setting is a new run and an unchanged one is found done.
    pub id: String,
    /// The case's and the repeat's settings (what the report groups by).
    pub settings: Vec<Setting>,
    /// Every `--set` argument: the fixed settings, then the case's, then the repeat's.
    pub set_args: Vec<String>,
}

impl Run {
    /// A short description: `looks=4 seed=3`.
    pub fn label(&self) -> String {
        self.settings
            .iter()
            .map(|(k, v)| format!("{k}={}", show(v)))
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// A setting's value as written in tables and file names: strings bare, the rest as TOML.
pub fn show(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// `key=value` for `sonarflow run --set`: a key without a dot is a graph variable.
pub fn set_arg(key: &str, value: &toml::Value) -> String {
    let key = if key.contains('.') {
        key.to_string()
    } else {
        format!("vars.{key}")
    };
    format!("{key}={value}")
}

/// Expands the experiment into its runs and checks each case against the graph (the graph's
/// own diagnostics, with the case named, when a setting names no node or a bad value).
pub fn plan(e: &Experiment, registry: &Registry) -> Result<Vec<Run>, String> {
    let mut combos: Vec<Vec<Setting>> = vec![Vec::new()];
    for (k, values) in &e.repeat {
        combos = super::file::times(combos, k, values);
    }
    let mut graph_hash = None;
    let mut runs = Vec::new();
    for case in &e.cases {
        for (i, combo) in combos.iter().enumerate() {
            let settings: Vec<Setting> = case.iter().chain(combo).cloned().collect();
            let set_args: Vec<String> = (e.fixed.iter().chain(&settings))
                .map(|(k, v)| set_arg(k, v))
                .collect();
            // One check per case: the repeat (seeds) does not change what the graph is.
            if i == 0 {
                let files = check(e, &set_args, registry)?;
                graph_hash.get_or_insert(files);
            }
            let mut h = Fnv::new();
            h.write(b"sonarflow experiment run 1\0");
            h.write(&graph_hash.unwrap_or_default().to_le_bytes());
            for a in &set_args {
                h.write(a.as_bytes());
                h.write(b"\0");
            }
            for (name, path) in &e.collect {
                h.write(format!("collect {name}={path}\0").as_bytes());
            }
            let metrics = match e.metrics {
                Metrics::None => "none",
                Metrics::Counts => "counts",
                Metrics::All => "all",
            };
            h.write(format!("metrics {metrics}").as_bytes());
            runs.push(Run {
                index: runs.len(),
                id: format!("{:016x}", h.finish()),
                settings,
                set_args,
            });
        }
    }
    Ok(runs)
}

/// Loads and validates the graph with a run's settings; returns the hash of the graph files
/// read (the graph and its includes).
fn check(e: &Experiment, set_args: &[String], registry: &Registry) -> Result<u64, String> {
    let mut sources = SourceMap::new();
    let mut args = set_args.to_vec();
    // Not written to: building a plan opens no output file.
    let out = std::env::temp_dir().join("sonarflow-experiment-check");
    args.push(set_arg(
        "out",
        &toml::Value::String(out.display().to_string()),
    ));
    match crate::load_plan(&e.graph, &args, None, registry, &mut sources) {
        Ok(_) => {
            let mut h = Fnv::new();
            for f in sources.files().iter().filter(|f| f.path.is_some()) {
                h.write(f.name.as_bytes());
                h.write(b"\0");
                h.write(f.text.as_bytes());
                h.write(b"\0");
            }
            Ok(h.finish())
        }
        Err(diags) => Err(format!(
            "{}: the graph `{}` does not take the settings {} (written at {}):\n{}",
            e.file.display(),
            e.graph.display(),
            set_args.join(" "),
            e.key_places
                .iter()
                .map(|(k, at)| format!("`{k}` {at}"))
                .collect::<Vec<_>>()
                .join(", "),
            diags
                .iter()
                .map(|d| d.render(&sources))
                .collect::<Vec<_>>()
                .join("\n")
        )),
    }
}

/// The runs of shard `k` of `n` (1-based): every n-th run, so each shard gets a share of every
/// case.
pub fn shard(runs: Vec<Run>, k: usize, n: usize) -> Vec<Run> {
    runs.into_iter().filter(|r| r.index % n == k - 1).collect()
}

/// `K/N` with 1 ≤ K ≤ N.
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("`--shard {s}`: expected K/N with 1 ≤ K ≤ N, e.g. 2/4");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n) = (
        k.trim().parse::<usize>().map_err(|_| bad())?,
        n.trim().parse::<usize>().map_err(|_| bad())?,
    );
    if k == 0 || k > n {
        return Err(bad());
    }
    Ok((k, n))
}

/// FNV-1a, 64 bits: stable across machines and versions (unlike std's hasher), which run ids
/// must be.
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 ^= u64::from(*b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn finish(&self) -> u64 {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_arguments_and_shards() {
        assert_eq!(set_arg("seed", &toml::Value::Integer(3)), "vars.seed=3");
        assert_eq!(
            set_arg("sim.scenario", &toml::Value::String("pier_b".into())),
            "sim.scenario=\"pier_b\""
        );
        assert_eq!(parse_shard("2/3"), Ok((2, 3)));
        assert!(parse_shard("0/3").is_err() && parse_shard("4/3").is_err());
        assert!(parse_shard("x").is_err());
        let runs: Vec<Run> = (0..7)
            .map(|i| Run {
                index: i,
                id: i.to_string(),
                settings: vec![],
                set_args: vec![],
            })
            .collect();
        let a = shard(runs.clone(), 1, 2);
        let b = shard(runs, 2, 2);
        assert_eq!((a.len(), b.len()), (4, 3));
        assert!(a.iter().all(|r| b.iter().all(|s| s.id != r.id)));
    }

    #[test]
    fn fnv_matches_the_published_test_vector() {
        let mut h = Fnv::new();
        h.write(b"a");
        assert_eq!(h.finish(), 0xaf63dc4c8601ec8c);
    }
}

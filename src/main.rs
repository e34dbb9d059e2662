//! The `sonarflow` command line.

use clap::{Parser, Subcommand, ValueEnum};
use sonarflow::runtime::graph::{self, draw, SourceMap};
use sonarflow::runtime::{self as rt, Diagnostic, Registry};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

mod cascade_cli;
mod cascade_eval;
mod emulate;
mod experiment_cli;
mod progress;
mod sweep;
mod train;

#[derive(Parser)]
#[command(
    name = "sonarflow",
    version,
    about = "Streaming dataflow for sonar perception and navigation"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a graph until its sources end (Ctrl-C stops the sources and drains the rest).
    Run {
        graph: PathBuf,
        /// Override a parameter or variable: `node.param=value`, `vars.name=value`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Write the run's metrics as JSON.
        #[arg(long, value_name = "FILE")]
        metrics_json: Option<PathBuf>,
        /// Do not print the metrics table.
        #[arg(long)]
        quiet: bool,
        /// Record every edge into this MCAP file.
        #[arg(long, value_name = "FILE")]
        record: Option<PathBuf>,
        /// Run only this host's part of a deployment (edges to other hosts go over zenoh).
        #[arg(long, value_name = "NAME")]
        host: Option<String>,
    },
    /// Validate graph files without running them: exit 0 when all are valid, 2 when not.
    Check {
        #[arg(required = true)]
        graphs: Vec<PathBuf>,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// List operators with their ports, types and parameters.
    Operators {
        /// Show only this operator.
        name: Option<String>,
        #[arg(long)]
        json: bool,
    },
    /// Describe a recorded log: format, counts, channels, time span, navigation, warnings.
    Inspect {
        /// The log (for Humminbird, the DAT file or its folder).
        file: PathBuf,
        /// One JSON object with stable snake_case fields.
        #[arg(long)]
        json: bool,
    },
    /// Run a trained side-scan object cascade over image folders; labelled folders are
    /// evaluated (precision, recall, PR curve, per-layer window rates).
    Detect(cascade_cli::DetectArgs),
    /// Train a model.
    Train {
        #[command(subcommand)]
        what: Train,
    },
    /// Run a graph once per value of a variable (e.g. seeds) and summarise a result file's
    /// numeric fields over the runs.
    Sweep {
        graph: PathBuf,
        /// The variable and its values: `seed=1..10` (inclusive) or `name=a,b,c`.
        #[arg(long, value_name = "NAME=VALUES")]
        var: String,
        /// Each run's result (JSON), `{NAME}` standing for the value:
        /// `out/msis/trajectory_seed{seed}.json`.
        #[arg(long, value_name = "PATH")]
        collect: String,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Write every run's fields and their mean, sd, min and max as JSON.
        #[arg(long, value_name = "FILE")]
        summary: Option<PathBuf>,
        /// Draw the `series` ([time, error] pairs) of every result in one PNG.
        #[arg(long, value_name = "FILE")]
        series_png: Option<PathBuf>,
    },
    /// Scripted experiments: one graph over a grid of settings times seeds or logs, each run in
    /// its own process, resumable and shardable, with a report of tables and figures.
    Experiment {
        #[command(subcommand)]
        what: experiment_cli::Experiment,
    },
    /// Emulate a sonar on the network (serving recorded frames), for live sources without
    /// the device. Runs until Ctrl-C.
    Emulate {
        #[command(subcommand)]
        what: Emulate,
    },
    /// Draw a graph.
    Graph {
        graph: PathBuf,
        #[arg(long, value_enum, default_value_t = Format::Dot)]
        format: Format,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
}

#[derive(Subcommand)]
enum Emulate {
    /// An Oculus M-series sonar: status messages on UDP, SimplePingResults on TCP once a host
    /// sends a simple fire message, at the demanded ping rate and message version; the images
    /// are the frames of the captures given, in turn.
    Oculus {
        /// Oculus captures (raw network messages) to serve.
        #[arg(required_unless_present = "sim")]
        captures: Vec<PathBuf>,
        /// Serve frames of the FLS tank simulator (source.sim.fls_ps) instead of captures.
        #[arg(long, conflicts_with = "captures")]
        sim: bool,
        /// With --sim: the simulator's experiment (1-3, Table 3 of the fusion paper).
        #[arg(long, default_value_t = 2)]
        experiment: u32,
        /// With --sim: the simulator's seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// With --sim: how many frames, spread over the simulated run, are served in turn.
        #[arg(long, default_value_t = 200)]
        frames: usize,
        /// The TCP data port's address.
        #[arg(long, default_value = "127.0.0.1:52100")]
        data: std::net::SocketAddr,
        /// Where to send the status messages (a broadcast address works too).
        #[arg(long, default_value = "127.0.0.1:52102")]
        status_to: std::net::SocketAddr,
        /// The sonar address the status messages announce.
        #[arg(long, default_value = "127.0.0.1")]
        announce: std::net::Ipv4Addr,
        /// Fault: 37 bytes of garbage before every N-th ping.
        #[arg(long, default_value_t = 0, value_name = "N")]
        garbage_every: u64,
        /// Fault: every N-th ping with an impossible data size.
        #[arg(long, default_value_t = 0, value_name = "N")]
        corrupt_every: u64,
        /// Fault: close each connection after N pings.
        #[arg(long, default_value_t = 0, value_name = "N")]
        drop_after: u64,
        /// Fault: stop sending after N pings in all (the connection stays open).
        #[arg(long, default_value_t = 0, value_name = "N")]
        stall_after: u64,
    },
    /// A Ping360 on UDP behind the scanning-sonar simulator: `transducer` commands are
    /// answered with the simulator's next beam at the commanded angle and samples.
    Ping360 {
        /// The UDP address to answer on.
        #[arg(long, default_value = "127.0.0.1:9092")]
        addr: std::net::SocketAddr,
        /// Answer on a pseudo-terminal instead (a serial line): its path is printed, for the
        /// source's `serial` parameter.
        #[arg(long)]
        pty: bool,
        /// The simulator's scenario ("harbour" or "one_wall").
        #[arg(long, default_value = "harbour")]
        scenario: String,
        /// The simulator's seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Fault: 23 bytes of garbage before every N-th reply.
        #[arg(long, default_value_t = 0, value_name = "N")]
        garbage_every: u64,
        /// Fault: every N-th reply sent first with a wrong checksum.
        #[arg(long, default_value_t = 0, value_name = "N")]
        bad_checksum_every: u64,
        /// Fault: answer nothing after N beams.
        #[arg(long, default_value_t = 0, value_name = "N")]
        silent_after: u64,
        /// Answer each beam at once, not after its listening time (faster than the device).
        #[arg(long)]
        instant: bool,
    },
}

#[derive(Subcommand)]
enum Train {
    /// C-SVC after libsvm: grid search over C (and gamma) with stratified k-fold
    /// cross-validation (libsvm grid.py's ranges by default), then a JSON model trained on all
    /// samples with the best setting.
    Svm(train::SvmArgs),
    /// The side-scan object cascade of the cascade paper (001): Discrete AdaBoost layers with
    /// Table I's targets, bootstrapped negatives, augmented positives; deterministic for a seed.
    Cascade(cascade_cli::CascadeArgs),
}

#[derive(Clone, Copy, ValueEnum)]
enum Format {
    Dot,
    Mermaid,
}

fn main() -> ExitCode {
    // Output piped into `head` and the like: end quietly when the reader goes away, as
    // command-line tools do, instead of panicking on the broken pipe.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn,sonarflow=info"));
    // Colour only for a person at a terminal, and never with NO_COLOR set (no-color.org): a
    // log file or a pipe gets plain text.
    let colour = std::io::IsTerminal::is_terminal(&std::io::stderr())
        && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty());
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(colour)
        .init();
    let cli = Cli::parse();
    let registry = sonarflow::registry();
    match cli.command {
        Command::Run {
            graph,
            set,
            metrics_json,
            quiet,
            record,
            host,
        } => run(
            &registry,
            graph,
            &set,
            metrics_json,
            quiet,
            record.as_deref(),
            host.as_deref(),
        ),
        Command::Check { graphs, set } => check(&registry, &graphs, &set),
        Command::Sweep {
            graph,
            var,
            collect,
            set,
            summary,
            series_png,
        } => {
            let s = sweep::Sweep {
                graph: &graph,
                var: &var,
                set: &set,
                collect: &collect,
                summary: summary.as_deref(),
                series_png: series_png.as_deref(),
            };
            match sweep::sweep(&registry, &s) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(1)
                }
            }
        }
        Command::Operators { name, json } => operators(&registry, name.as_deref(), json),
        Command::Graph { graph, format, set } => draw_graph(&registry, graph, format, &set),
        Command::Inspect { file, json } => inspect(&file, json),
        Command::Emulate { what } => emulate_command(what),
        Command::Experiment { what } => experiment_cli::command(&registry, what),
        Command::Train {
            what: Train::Svm(args),
        } => train::svm(&args),
        Command::Detect(args) => cascade_cli::detect(&args),
        Command::Train {
            what: Train::Cascade(args),
        } => cascade_cli::train_cascade(&args),
    }
}

/// `sonarflow emulate ...`.
fn emulate_command(what: Emulate) -> ExitCode {
    match what {
        Emulate::Oculus {
            captures,
            sim,
            experiment,
            seed,
            frames,
            data,
            status_to,
            announce,
            garbage_every,
            corrupt_every,
            drop_after,
            stall_after,
        } => {
            let faults = sonarflow_operators::emulate::oculus::Faults {
                garbage_every,
                corrupt_every,
                drop_after,
                stall_after,
            };
            let source = if sim {
                emulate::Frames::Sim {
                    experiment,
                    seed,
                    count: frames,
                }
            } else {
                emulate::Frames::Captures(captures)
            };
            emulate::oculus(source, data, status_to, announce, faults)
        }
        Emulate::Ping360 {
            addr,
            pty,
            scenario,
            seed,
            garbage_every,
            bad_checksum_every,
            silent_after,
            instant,
        } => {
            let faults = sonarflow_operators::emulate::ping360::Faults {
                garbage_every,
                bad_checksum_every,
                silent_after,
                instant,
            };
            emulate::ping360(addr, pty, &scenario, seed, faults)
        }
    }
}

fn print_diagnostics(diags: &[Diagnostic], sources: &SourceMap) {
    for d in diags {
        eprintln!("{}", d.render(sources));
    }
    eprintln!("{} error(s)", diags.len());
}

fn load(
    registry: &Registry,
    path: &std::path::Path,
    set: &[String],
    record: Option<&std::path::Path>,
    host: Option<&str>,
) -> Result<rt::Plan, ExitCode> {
    let mut sources = SourceMap::new();
    let plan = sonarflow::load_plan_on(path, set, record, host, registry, &mut sources).map_err(
        |diags| {
            print_diagnostics(&diags, &sources);
            ExitCode::from(2)
        },
    )?;
    for w in &plan.warnings {
        eprintln!("{}", w.render(&sources));
    }
    Ok(plan)
}

fn run(
    registry: &Registry,
    path: PathBuf,
    set: &[String],
    metrics_json: Option<PathBuf>,
    quiet: bool,
    record: Option<&std::path::Path>,
    host: Option<&str>,
) -> ExitCode {
    let plan = match load(registry, &path, set, record, host) {
        Ok(p) => p,
        Err(code) => return code,
    };
    let rt = match tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("error: cannot start the async runtime: {e}");
            return ExitCode::from(1);
        }
    };
    let stop = rt::StopSignal::new();
    let report = rt.block_on(async {
        let s = stop.clone();
        tokio::spawn(async move {
            // First Ctrl-C: the sources stop and the graph drains. Second: the run ends at
            // once, with the metrics counted so far. Third: the process exits.
            let mut presses = 0;
            while tokio::signal::ctrl_c().await.is_ok() {
                presses += 1;
                match presses {
                    1 => {
                        eprintln!("stopping sources (Ctrl-C); draining the graph (Ctrl-C again ends it at once)");
                        s.stop();
                    }
                    2 => {
                        eprintln!("ending the run without draining (Ctrl-C again exits at once)");
                        s.abort();
                    }
                    _ => {
                        eprintln!("exiting");
                        std::process::exit(130);
                    }
                }
            }
        });
        rt::run(
            plan,
            rt::RunOptions {
                progress: std::io::stderr()
                    .is_terminal()
                    .then(|| Arc::new(progress::Bars::new()) as Arc<dyn rt::Progress>),
                stop: Some(stop),
            },
        )
        .await
    });
    // A node stuck in a long computation after an abort must not hold the process.
    rt.shutdown_timeout(std::time::Duration::from_millis(500));
    if !quiet {
        eprint!("{}", report.table());
    }
    if let Some(file) = metrics_json {
        let json = serde_json::to_string_pretty(&report).unwrap_or_default();
        if let Err(e) = std::fs::write(&file, json) {
            eprintln!("error: cannot write metrics to `{}`: {e}", file.display());
            return ExitCode::from(1);
        }
    }
    if report.ok() {
        ExitCode::SUCCESS
    } else {
        for f in &report.failures {
            eprintln!(
                "error: node `{}` ({}) failed: {}",
                f.node, f.operator, f.error
            );
        }
        ExitCode::from(1)
    }
}

fn check(registry: &Registry, graphs: &[PathBuf], set: &[String]) -> ExitCode {
    let mut bad = 0;
    for path in graphs {
        let mut sources = SourceMap::new();
        match sonarflow::check_deployment(path, set, registry, &mut sources) {
            Ok((summary, warnings)) => {
                for w in &warnings {
                    eprintln!("{}", w.render(&sources));
                }
                println!("ok: {} ({summary})", path.display());
            }
            Err(diags) => {
                bad += 1;
                print_diagnostics(&diags, &sources);
            }
        }
    }
    if bad == 0 {
        ExitCode::SUCCESS
    } else {
        eprintln!("{bad} of {} graph file(s) invalid", graphs.len());
        ExitCode::from(2)
    }
}

fn operators(registry: &Registry, name: Option<&str>, json: bool) -> ExitCode {
    let specs: Vec<_> = match name {
        Some(n) => match registry.get(n) {
            Some(s) => vec![s.clone()],
            None => {
                eprintln!("error: unknown operator `{n}`");
                if let Some(m) = graph::diagnostic::did_you_mean(n, registry.names()) {
                    eprintln!("help: {m}");
                }
                return ExitCode::from(2);
            }
        },
        None => registry.specs().cloned().collect(),
    };
    if json {
        let list: Vec<serde_json::Value> = specs
            .iter()
            .map(|s| {
                let ports = |ps: &[rt::PortSpec]| -> Vec<serde_json::Value> {
                    ps.iter()
                        .map(|p| {
                            serde_json::json!({
                                "name": p.name, "type": p.ty.describe(), "many": p.many, "doc": p.doc
                            })
                        })
                        .collect()
                };
                serde_json::json!({
                    "name": s.name,
                    "kind": s.kind.as_str(),
                    "summary": s.summary,
                    "inputs": ports(&s.inputs),
                    "outputs": ports(&s.outputs),
                    "parameters": s.params(),
                })
            })
            .collect();
        println!(
            "{}",
            serde_json::to_string_pretty(&list).unwrap_or_default()
        );
        return ExitCode::SUCCESS;
    }
    for s in specs {
        println!("{} ({})\n  {}", s.name, s.kind.as_str(), s.summary);
        for (title, ports) in [("inputs", &s.inputs), ("outputs", &s.outputs)] {
            if ports.is_empty() {
                continue;
            }
            println!("  {title}:");
            for p in ports.iter() {
                let many = if p.many { " (many)" } else { "" };
                println!("    {}: {}{many}  {}", p.name, p.ty.describe(), p.doc);
            }
        }
        let params = s.params();
        if !params.is_empty() {
            println!("  parameters:");
            for p in params {
                let default = match (&p.default, p.required) {
                    (_, true) => " (required)".to_string(),
                    (Some(d), _) if !d.is_null() => format!(" = {d}"),
                    (Some(_), _) => " (optional)".to_string(),
                    (None, false) => " (optional)".to_string(),
                };
                println!("    {}: {}{default}\n        {}", p.name, p.ty, p.doc);
            }
        }
        if s.kind == rt::Kind::Source {
            println!("  node keys: rate = \"recorded\" (default) | \"max\" | speed factor");
        }
        println!();
    }
    ExitCode::SUCCESS
}

fn draw_graph(registry: &Registry, path: PathBuf, format: Format, set: &[String]) -> ExitCode {
    let plan = match load(registry, &path, set, None, None) {
        Ok(p) => p,
        Err(code) => return code,
    };
    match format {
        Format::Dot => print!("{}", draw::to_dot(&plan)),
        Format::Mermaid => print!("{}", draw::to_mermaid(&plan)),
    }
    ExitCode::SUCCESS
}

fn inspect(file: &std::path::Path, json: bool) -> ExitCode {
    use sonarflow_operators::formats::detect::{detect_path, Format};
    if let Ok(Some(Format::Mcap)) = detect_path(file) {
        return match sonarflow_connectors::mcap::inspect::inspect(file) {
            Ok(r) => {
                if json {
                    println!("{}", serde_json::to_string_pretty(&r).unwrap_or_default());
                } else {
                    print!("{}", r.text());
                }
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        };
    }
    match sonarflow_operators::formats::inspect::inspect(file) {
        Ok(report) => {
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&report).unwrap_or_default()
                );
            } else {
                print!("{}", report.text());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

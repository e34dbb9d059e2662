//! `sonarflow emulate`: device emulators on the network (`sonarflow_operators::emulate`).

use sonarflow_operators::emulate::oculus::{simulated_frames, Config, Emulator, Faults};
use sonarflow_operators::formats::oculus::{Reader, SimplePing};
use sonarflow_operators::formats::read_file;
use std::net::{Ipv4Addr, SocketAddr};
use std::path::PathBuf;
use std::process::ExitCode;

/// What an Oculus emulator serves.
pub enum Frames {
    /// The pings of Oculus captures.
    Captures(Vec<PathBuf>),
    /// Frames of the FLS tank simulator.
    Sim {
        experiment: u32,
        seed: u64,
        count: usize,
    },
}

/// The pings of `captures`, with the readers' warnings printed.
fn captured(captures: &[PathBuf]) -> Result<Vec<SimplePing>, String> {
    let mut frames = Vec::new();
    for path in captures {
        let bytes = read_file(path).map_err(|e| e.to_string())?;
        let name = path.display().to_string();
        let mut reader = Reader::new(&name, &bytes);
        frames.extend(reader.by_ref().map(|(_, p)| p));
        for w in &reader.warnings {
            eprintln!("warning: {w}");
        }
    }
    if frames.is_empty() {
        return Err("no SimplePingResult in the captures given".into());
    }
    Ok(frames)
}

/// Serves `source`'s pings as an Oculus until Ctrl-C.
pub fn oculus(
    source: Frames,
    data: SocketAddr,
    status_to: SocketAddr,
    announce: Ipv4Addr,
    faults: Faults,
) -> ExitCode {
    let frames = match source {
        Frames::Captures(c) => captured(&c),
        Frames::Sim {
            experiment,
            seed,
            count,
        } => simulated_frames(experiment, seed, count)
            .ok_or_else(|| format!("experiment {experiment} is not 1, 2 or 3 (Table 3)")),
    };
    let frames = match frames {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    on_runtime(async move {
        let n = frames.len();
        let cfg = Config {
            frames,
            data,
            status_to: Some(status_to),
            announce,
            src_id: 7892,
            faults,
        };
        let emulator = match Emulator::start(cfg).await {
            Ok(e) => e,
            Err(e) => {
                eprintln!("error: cannot listen on {data}: {e}");
                return ExitCode::from(1);
            }
        };
        eprintln!(
            "Oculus emulator: {n} frame(s); data on tcp://{}, status messages to udp://{status_to} announcing {announce}; Ctrl-C stops",
            emulator.data_addr
        );
        until_ctrl_c(emulator.wait()).await
    })
}

/// Runs `f` on a new tokio runtime.
fn on_runtime(f: impl std::future::Future<Output = ExitCode>) -> ExitCode {
    match tokio::runtime::Runtime::new() {
        Ok(r) => r.block_on(f),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

/// Waits for Ctrl-C (or for `serving` to end).
async fn until_ctrl_c(serving: impl std::future::Future<Output = ()>) -> ExitCode {
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {}
        _ = serving => {}
    }
    ExitCode::SUCCESS
}

/// Answers as a Ping360 behind the scanning-sonar simulator until Ctrl-C.
pub fn ping360(
    addr: SocketAddr,
    pty: bool,
    scenario: &str,
    seed: u64,
    faults: sonarflow_operators::emulate::ping360::Faults,
) -> ExitCode {
    use sonarflow_operators::emulate::ping360::Emulator;
    let Some(sim) = sonarflow_operators::emulate::ping360::simulator(scenario, seed) else {
        eprintln!("error: unknown scenario `{scenario}`: \"harbour\" or \"one_wall\"");
        return ExitCode::from(2);
    };
    on_runtime(async move {
        if pty {
            let emulator =
                match sonarflow_operators::emulate::ping360::SerialEmulator::start(sim, faults) {
                    Ok(e) => e,
                    Err(e) => {
                        eprintln!("error: cannot open a pseudo-terminal: {e}");
                        return ExitCode::from(1);
                    }
                };
            eprintln!(
                "Ping360 emulator: the {scenario} scenario, seed {seed}, on the serial line {} (set the source's `serial` to it); Ctrl-C stops",
                emulator.path
            );
            return until_ctrl_c(emulator.wait()).await;
        }
        let emulator = match Emulator::start(sim, addr, faults).await {
            Ok(e) => e,
            Err(e) => {
                eprintln!("error: cannot listen on {addr}: {e}");
                return ExitCode::from(1);
            }
        };
        eprintln!(
            "Ping360 emulator: the {scenario} scenario, seed {seed}, on udp://{}; Ctrl-C stops",
            emulator.addr
        );
        until_ctrl_c(emulator.wait()).await
    })
}

//! Live device sources against the device emulators on loopback: discovery, the images,
//! reconnection, injected faults, and a device that stops answering. The emulator runs in
//! this process (its own tokio runtime); the graph runs as `sonarflow run`, so its log can be
//! read. The Oculus emulator serves the capture in ../shared/data, or simulated frames where
//! it is absent (said so).

mod common;

use common::shared_data;
use sonarflow_operators::emulate::oculus::{simulated_frames, Config, Emulator, Faults};
use sonarflow_operators::formats::oculus::{self, Fire, SimplePing, Splitter};
use std::net::{Ipv4Addr, SocketAddr};
use std::process::Command;
use std::time::{Duration, Instant};

/// The real capture's three pings; where ../shared/data is absent, three frames of the FLS
/// tank simulator (the emulator's `--sim`), so the protocol is tested either way.
fn frames() -> Option<Vec<SimplePing>> {
    let Some(path) = shared_data("oculus/three_pings_8bit.raw") else {
        println!("the Oculus capture is absent: serving simulated frames");
        return simulated_frames(2, 1, 3);
    };
    let data = std::fs::read(path).unwrap();
    Some(
        oculus::Reader::new("three", &data)
            .map(|(_, p)| p)
            .collect(),
    )
}

/// A UDP port nothing listens on now (bound and released).
fn free_udp_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// An emulator on an ephemeral data port, sending status messages to `status_port`.
fn emulator(
    rt: &tokio::runtime::Runtime,
    frames: Vec<SimplePing>,
    status_port: u16,
    faults: Faults,
) -> Emulator {
    rt.block_on(Emulator::start(Config {
        frames,
        data: "127.0.0.1:0".parse().unwrap(),
        status_to: Some(SocketAddr::from((Ipv4Addr::LOCALHOST, status_port))),
        announce: Ipv4Addr::LOCALHOST,
        src_id: 7892,
        faults,
    }))
    .unwrap()
}

/// Runs `graph` (text) as `sonarflow run --quiet`, recording to `record` if given; (exit code,
/// stderr, metrics).
fn run_graph(
    graph: &str,
    record: Option<&std::path::Path>,
) -> (Option<i32>, String, serde_json::Value) {
    let dir = std::env::temp_dir().join(format!(
        "sonarflow-live-{}-{}",
        std::process::id(),
        free_udp_port()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let g = dir.join("g.toml");
    std::fs::write(&g, graph).unwrap();
    let m = dir.join("m.json");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_sonarflow"));
    cmd.arg("run")
        .arg(&g)
        .args(["--quiet", "--metrics-json"])
        .arg(&m);
    if let Some(r) = record {
        cmd.arg("--record").arg(r);
    }
    let out = cmd
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let metrics = std::fs::read_to_string(&m)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(serde_json::Value::Null);
    let _ = std::fs::remove_dir_all(&dir);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        metrics,
    )
}

/// Runs a graph of `source.oculus_live` with `params` into a null sink; (exit code, stderr,
/// images delivered, seconds).
fn run_live(params: &str) -> (Option<i32>, String, u64, f64) {
    let t0 = Instant::now();
    let (code, err, m) = run_graph(
        &format!(
            "[graph]\nclock = \"live\"\n[nodes.sonar]\noperator = \"source.oculus_live\"\n{params}\n\
             [nodes.n]\noperator = \"util.null\"\ninputs.in = \"sonar.images\"\n"
        ),
        None,
    );
    let delivered = if m.is_null() {
        0
    } else {
        common::node_metric(&m, "n", "messages_in")
    };
    (code, err, delivered, t0.elapsed().as_secs_f64())
}

/// Runs `live` (a graph text) recording its edges, then `replay(recording)`; panics if either
/// fails.
fn record_then_replay(
    live: &str,
    replay: impl Fn(&std::path::Path) -> String,
    dir: &std::path::Path,
) {
    let rec = dir.join("session.mcap");
    let (code, err, _) = run_graph(live, Some(&rec));
    assert_eq!(code, Some(0), "the live run: {err}");
    let (code, err, _) = run_graph(&replay(&rec), None);
    assert_eq!(code, Some(0), "the replay: {err}");
}

/// The emulator speaks the protocol: a fire message asking for version 2 at 40 Hz gets
/// version 2 pings whose images are the capture's, in turn, with increasing ping ids.
#[test]
fn the_emulator_answers_a_fire_message_with_the_captures_pings() {
    let Some(frames) = frames() else { return };
    let rt = tokio::runtime::Runtime::new().unwrap();
    let emu = emulator(&rt, frames.clone(), free_udp_port(), Faults::default());
    let addr = emu.data_addr;
    let got = rt.block_on(async move {
        use tokio::io::{AsyncReadExt, AsyncWriteExt};
        let mut s = tokio::net::TcpStream::connect(addr).await.unwrap();
        let fire = Fire {
            version: 2,
            master_mode: 2,
            ping_rate: 2,
            gamma: 127,
            flags: 0x09,
            range: 2.0,
            gain_percent: 50.0,
            speed_of_sound_m_s: 0.0,
            salinity_ppt: 35.0,
        };
        s.write_all(&fire.encode()).await.unwrap();
        let mut split = Splitter::new(1 << 20);
        let mut buf = vec![0u8; 1 << 16];
        let mut got = Vec::new();
        while got.len() < 5 {
            let n = tokio::time::timeout(Duration::from_secs(10), s.read(&mut buf))
                .await
                .expect("pings within 10 s")
                .unwrap();
            assert!(n > 0, "the emulator closed the connection");
            split.push(&buf[..n]);
            while let Some(m) = split.pop() {
                got.push(oculus::parse_simple_ping(&m).unwrap());
            }
        }
        got
    });
    for (k, p) in got.iter().enumerate() {
        assert_eq!(p.version, 2);
        assert_eq!(p.image, frames[k % 3].image, "ping {k}");
        // The protocol carries bearings as int16 hundredths of a degree: simulated frames'
        // bearings arrive rounded to that (a capture's already are).
        let hundredths = |b: &[f64]| {
            b.iter()
                .map(|v| (v * 100.0).round() as i64)
                .collect::<Vec<_>>()
        };
        assert_eq!(
            hundredths(&p.bearings_deg),
            hundredths(&frames[k % 3].bearings_deg)
        );
        assert_eq!(p.range_resolution_m, frames[k % 3].range_resolution_m);
        if k > 0 {
            assert!(p.ping_id > got[k - 1].ping_id);
            assert!(p.ping_start_time > got[k - 1].ping_start_time);
        }
    }
}

/// Simulated frames go over the protocol whole: 96 beams, the rows before the simulator's
/// 0.42 m window sent empty, 8-bit samples as the simulator made them.
#[test]
fn simulated_frames_survive_the_protocol() {
    let frames = simulated_frames(2, 1, 4).unwrap();
    assert_eq!(frames.len(), 4);
    for f in &frames {
        assert_eq!((f.n_beams, f.n_ranges, f.sample_bytes), (96, 43 + 512, 1));
        let bytes = oculus::encode_simple_ping(f);
        let back: Vec<SimplePing> = oculus::Reader::new("sim", &bytes).map(|(_, p)| p).collect();
        assert_eq!(back.len(), 1);
        assert_eq!(back[0].image, f.image);
        assert_eq!(back[0].bearings_deg.len(), 96);
        assert!(f.image[..43 * 96].iter().all(|&v| v == 0.0));
        assert!(
            f.image[43 * 96..].iter().any(|&v| v > 30.0),
            "the seabed is in the frame"
        );
    }
    assert!(simulated_frames(4, 1, 4).is_none());
}

/// Discovery by the status broadcast, then a run of 12 images.
#[test]
fn a_live_graph_finds_the_sonar_and_receives_its_images() {
    let Some(frames) = frames() else { return };
    let rt = tokio::runtime::Runtime::new().unwrap();
    let status = free_udp_port();
    let emu = emulator(&rt, frames, status, Faults::default());
    let (code, err, n, _) = run_live(&format!(
        "data_port = {}\nstatus_port = {status}\nping_rate = \"highest\"\nmax_pings = 12\nrange_m = 2.0",
        emu.data_addr.port()
    ));
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(n, 12, "{err}");
    assert!(err.contains("from its status message"), "{err}");
}

/// A connection closed every 4 pings is reconnected each time; the run gets all 10 images
/// and says how many connections it took and how many pings the sonar counted meanwhile.
#[test]
fn a_dropped_connection_is_reconnected_and_the_gap_counted() {
    let Some(frames) = frames() else { return };
    let rt = tokio::runtime::Runtime::new().unwrap();
    let faults = Faults {
        drop_after: 4,
        ..Faults::default()
    };
    let emu = emulator(&rt, frames, free_udp_port(), faults);
    let (code, err, n, _) = run_live(&format!(
        "address = \"127.0.0.1\"\ndata_port = {}\nping_rate = \"highest\"\nmax_pings = 10",
        emu.data_addr.port()
    ));
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(n, 10, "{err}");
    assert!(err.contains("reconnected"), "{err}");
    assert!(
        err.contains("10 image(s) over 3 connection(s), 2 lost"),
        "{err}"
    );
    let missed: u64 = err
        .split(" ping(s) missed")
        .next()
        .and_then(|s| s.rsplit(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no missed count: {err}"));
    assert!(missed >= 2, "the reconnections cost pings: {err}");
}

/// Garbage between messages and bad pings are skipped and counted; the run still gets its
/// images.
#[test]
fn garbage_and_bad_pings_are_skipped_and_counted() {
    let Some(frames) = frames() else { return };
    let rt = tokio::runtime::Runtime::new().unwrap();
    let faults = Faults {
        garbage_every: 3,
        corrupt_every: 5,
        ..Faults::default()
    };
    let emu = emulator(&rt, frames, free_udp_port(), faults);
    let (code, err, n, _) = run_live(&format!(
        "address = \"127.0.0.1\"\ndata_port = {}\nping_rate = \"highest\"\nmax_pings = 12\nmessage_version = 1",
        emu.data_addr.port()
    ));
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(n, 12, "{err}");
    // 15 pings sent for 12 good ones: 3 bad (the 5th, 10th, 15th), garbage before the 3rd,
    // 6th, 9th, 12th and 15th (37 bytes each; the last may be cut off by the end).
    assert!(err.contains("bad SimplePingResult skipped"), "{err}");
    assert!(
        err.contains(" 2 bad ping(s)") || err.contains(" 3 bad ping(s)"),
        "{err}"
    );
    assert!(
        err.contains("148 byte(s) of garbage") || err.contains("185 byte(s) of garbage"),
        "{err}"
    );
}

/// A sonar that stops sending (connection open) ends the run with an error that says so,
/// after `timeout_s`, not a hang.
#[test]
fn a_device_that_stops_answering_is_an_error_after_the_timeout() {
    let Some(frames) = frames() else { return };
    let rt = tokio::runtime::Runtime::new().unwrap();
    let faults = Faults {
        stall_after: 3,
        ..Faults::default()
    };
    let emu = emulator(&rt, frames, free_udp_port(), faults);
    let (code, err, n, secs) = run_live(&format!(
        "address = \"127.0.0.1\"\ndata_port = {}\nping_rate = \"highest\"\ntimeout_s = 1.5",
        emu.data_addr.port()
    ));
    assert_eq!(code, Some(1), "{err}");
    assert_eq!(n, 3, "{err}");
    assert!(err.contains("stopped answering"), "{err}");
    assert!(secs < 20.0, "{secs} s");
}

/// A live session recorded to MCAP and replayed through the same sink gives the same files:
/// the replay-determinism promise, extended to a device.
#[test]
fn a_recorded_live_session_replays_to_the_same_outputs() {
    let Some(frames) = frames() else { return };
    let rt = tokio::runtime::Runtime::new().unwrap();
    let emu = emulator(&rt, frames, free_udp_port(), Faults::default());
    let dir = common::Scratch::new("live-replay");
    std::fs::create_dir_all(&dir).unwrap();
    let fan = |name: &str, input: &str| {
        format!(
            "[nodes.fan]\noperator = \"sink.fls_png\"\npath = \"{}/{name}_{{n}}.png\"\ntitle = \"t\"\nwidth_px = 300\ninputs.images = \"{input}\"\n",
            dir.display()
        )
    };
    let live = format!(
        "[graph]\nclock = \"live\"\n[nodes.sonar]\noperator = \"source.oculus_live\"\naddress = \"127.0.0.1\"\ndata_port = {}\nping_rate = \"highest\"\nmax_pings = 6\n{}",
        emu.data_addr.port(),
        fan("live", "sonar.images")
    );
    record_then_replay(
        &live,
        |rec| {
            format!(
                "[nodes.replay]\noperator = \"source.mcap\"\npath = \"{}\"\nchannels = [{{ name = \"sonar.images\", type = \"FlsImage\" }}]\nrate = \"max\"\n{}",
                rec.display(),
                fan("replay", "replay.sonar.images")
            )
        },
        &dir,
    );
    for n in 0..6 {
        let a = std::fs::read(dir.join(format!("live_{n:04}.png"))).unwrap();
        let b = std::fs::read(dir.join(format!("replay_{n:04}.png"))).unwrap();
        assert!(
            a == b,
            "image {n} differs between the live run and its replay"
        );
    }
    assert!(!dir.join("replay_0006.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// No sonar at all: discovery gives up after the timeout, naming the port.
#[test]
fn no_status_message_is_an_error_naming_the_port() {
    let port = free_udp_port();
    let (code, err, _, secs) = run_live(&format!("status_port = {port}\ntimeout_s = 1.0"));
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains(&format!("no Oculus status message on UDP port {port}")),
        "{err}"
    );
    assert!(secs < 20.0, "{secs} s");
}

mod ping360 {
    use super::*;
    use sonarflow_operators::emulate::ping360::{simulator, Emulator, Faults};

    fn start(rt: &tokio::runtime::Runtime, addr: &str, faults: Faults) -> Emulator {
        let sim = simulator("harbour", 1).unwrap();
        rt.block_on(Emulator::start(sim, addr.parse().unwrap(), faults))
            .unwrap()
    }

    /// Beams as fast as they are asked for: for the tests where the pace does not matter.
    const INSTANT: Faults = Faults {
        garbage_every: 0,
        bad_checksum_every: 0,
        silent_after: 0,
        instant: true,
    };

    /// `sonarflow run` of a shipped graph with `sets`; its stderr, after checking it succeeded.
    fn run_shipped(graph: &str, sets: &[String]) -> String {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_sonarflow"));
        cmd.arg("run").arg(graph).arg("--quiet");
        for s in sets {
            cmd.arg("--set").arg(s);
        }
        let out = cmd
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "{graph}: {err}");
        err
    }

    /// A TUM trajectory's poses (x y z qx qy qz qw, as written) with their times since the
    /// first, in microseconds.
    fn poses(path: &std::path::Path) -> Vec<(i64, String)> {
        let text = std::fs::read_to_string(path).unwrap();
        let lines: Vec<(f64, String)> = text
            .lines()
            .map(|l| {
                let (t, pose) = l.split_once(' ').unwrap();
                (t.parse().unwrap(), pose.to_string())
            })
            .collect();
        let t0 = lines.first().map_or(0.0, |l| l.0);
        lines
            .into_iter()
            .map(|(t, pose)| (((t - t0) * 1e6).round() as i64, pose))
            .collect()
    }

    /// The acceptance of the live sources: the FastSLAM suite on a Ping360 (the emulator: the
    /// simulated harbour behind the protocol, the head's clock stamping the beams) gives the
    /// trajectory the simulator graph gives for the same seed, pose for pose, to the TUM
    /// file's last digit.
    #[test]
    fn a_live_ping360_gives_the_simulator_graphs_trajectory() {
        let rt = tokio::runtime::Runtime::new().unwrap();
        let emu = start(&rt, "127.0.0.1:0", INSTANT);
        let dir = common::Scratch::new("p360-slam");
        let beams = simulator("harbour", 1).unwrap().beams();
        let out = |name: &str| format!("vars.out={}", dir.join(name).display());
        let err = run_shipped(
            "graphs/ping360_fastslam.toml",
            &[
                format!("sonar.address={}", emu.addr),
                "sonar.time=head".into(),
                format!("sonar.max_beams={beams}"),
                "vars.particles=300".into(),
                out("live"),
            ],
        );
        assert!(
            err.contains(&format!("{beams} beam(s); 0 request(s) repeated")),
            "{err}"
        );
        run_shipped(
            "graphs/msis_fastslam.toml",
            &[
                "sim.head=ping360".into(),
                "slam.step_deg=5.4".into(),
                "vars.particles=300".into(),
                out("sim"),
            ],
        );
        let live = poses(&dir.join("live/estimate.tum"));
        let sim = poses(&dir.join("sim/estimate_seed1.tum"));
        assert!(sim.len() > 100, "{} poses", sim.len());
        assert_eq!(live.len(), sim.len());
        for (i, (a, b)) in live.iter().zip(&sim).enumerate() {
            assert_eq!(a, b, "pose {i} of {}", sim.len());
        }
        // No truth in the live graph: the trajectory alone, said so.
        let json = std::fs::read_to_string(dir.join("live/trajectory.json")).unwrap();
        let json: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(json["poses"], live.len());
        assert_eq!(json["truth"], false);
        let _ = std::fs::remove_dir_all(&dir);
    }

    fn run(graph: &str) -> (Option<i32>, String, serde_json::Value) {
        run_graph(graph, None)
    }

    fn source(addr: SocketAddr, extra: &str) -> String {
        format!(
            "[graph]\nclock = \"live\"\n[nodes.sonar]\noperator = \"source.ping360\"\naddress = \"{addr}\"\n{extra}\n"
        )
    }

    /// The seed-002 chain unchanged on the Ping360's beams: SNR, wall candidates, the SVM.
    /// One revolution of the emulated harbour gives walls.
    #[test]
    fn the_wall_chain_runs_on_a_ping360() {
        let rt = tokio::runtime::Runtime::new().unwrap();
        let emu = start(&rt, "127.0.0.1:0", INSTANT);
        let graph = source(emu.addr, "max_beams = 67")
            + "[nodes.snr]\noperator = \"msis.snr\"\ninputs.beams = \"sonar.beams\"\n\
               [nodes.candidates]\noperator = \"msis.wall_candidates\"\ninputs.beams = \"snr.beams\"\n\
               [nodes.svm]\noperator = \"classify.svm\"\nmodel = \"{}/graphs/models/msis_walls.json\"\ninputs.candidates = \"candidates.candidates\"\n\
               [nodes.walls]\noperator = \"util.null\"\ninputs.in = \"svm.walls\"\n";
        let graph = graph.replace("{}", env!("CARGO_MANIFEST_DIR"));
        let (code, err, m) = run(&graph);
        assert_eq!(code, Some(0), "{err}");
        assert_eq!(common::node_metric(&m, "snr", "messages_in"), 67, "{err}");
        let walls = common::node_metric(&m, "walls", "messages_in");
        assert!(
            walls > 10,
            "{walls} walls from a revolution of the harbour: {err}"
        );
    }

    /// The same over a serial line: the emulator on a pseudo-terminal, the source opening
    /// its other side as the device.
    #[test]
    fn a_ping360_on_a_serial_line() {
        let rt = tokio::runtime::Runtime::new().unwrap();
        let sim = simulator("harbour", 1).unwrap();
        let emu = rt
            .block_on(async {
                sonarflow_operators::emulate::ping360::SerialEmulator::start(sim, Faults::default())
            })
            .unwrap();
        let graph = format!(
            "[graph]\nclock = \"live\"\n[nodes.sonar]\noperator = \"source.ping360\"\nserial = \"{}\"\nbaud = 115200\nmax_beams = 12\nrange_m = 10\n\
             [nodes.n]\noperator = \"util.null\"\ninputs.in = \"sonar.beams\"\n",
            emu.path
        );
        let (code, err, m) = run(&graph);
        assert_eq!(code, Some(0), "{err}");
        assert_eq!(common::node_metric(&m, "n", "messages_in"), 12, "{err}");
        assert!(
            err.contains(&format!(
                "Ping360 at {} (115200 baud): 12 beam(s)",
                emu.path
            )),
            "{err}"
        );
    }

    /// A Ping360 session recorded to MCAP and replayed through the same wall chain writes the
    /// same wall candidates' features, byte for byte.
    #[test]
    fn a_recorded_ping360_session_replays_to_the_same_features() {
        let rt = tokio::runtime::Runtime::new().unwrap();
        let emu = start(&rt, "127.0.0.1:0", INSTANT);
        let dir = common::Scratch::new("p360-replay");
        std::fs::create_dir_all(&dir).unwrap();
        let chain = |name: &str, input: &str| {
            format!(
                "[nodes.snr]\noperator = \"msis.snr\"\ninputs.beams = \"{input}\"\n\
                 [nodes.candidates]\noperator = \"msis.wall_candidates\"\ninputs.beams = \"snr.beams\"\n\
                 [nodes.features]\noperator = \"sink.features_csv\"\nlabelled_only = false\npath = \"{}/{name}.csv\"\ninputs.candidates = \"candidates.candidates\"\n",
                dir.display()
            )
        };
        record_then_replay(
            &(source(emu.addr, "max_beams = 30") + &chain("live", "sonar.beams")),
            |rec| {
                format!(
                    "[nodes.replay]\noperator = \"source.mcap\"\npath = \"{}\"\nchannels = [{{ name = \"sonar.beams\", type = \"SonarBeam\" }}]\nrate = \"max\"\n",
                    rec.display()
                ) + &chain("replay", "replay.sonar.beams")
            },
            &dir,
        );
        let a = std::fs::read_to_string(dir.join("live.csv")).unwrap();
        let b = std::fs::read_to_string(dir.join("replay.csv")).unwrap();
        assert!(a.lines().count() > 10, "{a}");
        assert_eq!(a, b);
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// The device sweeping by itself (`auto_transmit`): the beams come as `auto_device_data`
    /// through the chain's first stage, no request repeated, and the run ends at its limit.
    #[test]
    fn an_automatic_sweep_gives_the_beams_in_turn() {
        let rt = tokio::runtime::Runtime::new().unwrap();
        let emu = start(&rt, "127.0.0.1:0", Faults::default());
        let graph = source(
            emu.addr,
            "auto = true\nmax_beams = 20\nrange_m = 10\nstep_grad = 4",
        ) + "[nodes.snr]\noperator = \"msis.snr\"\ninputs.beams = \"sonar.beams\"\n\
               [nodes.n]\noperator = \"util.null\"\ninputs.in = \"snr.beams\"\n";
        let (code, err, m) = run(&graph);
        assert_eq!(code, Some(0), "{err}");
        assert_eq!(common::node_metric(&m, "n", "messages_in"), 20, "{err}");
        assert!(err.contains("20 beam(s); 0 request(s) repeated"), "{err}");
    }

    /// Garbage and bad checksums are skipped and counted; every beam still arrives.
    #[test]
    fn garbage_and_bad_checksums_are_counted() {
        let rt = tokio::runtime::Runtime::new().unwrap();
        let faults = Faults {
            garbage_every: 3,
            bad_checksum_every: 4,
            ..INSTANT
        };
        let emu = start(&rt, "127.0.0.1:0", faults);
        let graph = source(emu.addr, "max_beams = 12\nrange_m = 10")
            + "[nodes.n]\noperator = \"util.null\"\ninputs.in = \"sonar.beams\"\n";
        let (code, err, m) = run(&graph);
        assert_eq!(code, Some(0), "{err}");
        assert_eq!(common::node_metric(&m, "n", "messages_in"), 12, "{err}");
        // Replies 3, 6, 9, 12 with 23 bytes of garbage before them; 4, 8, 12 first with a
        // bad checksum (the bad frame's bytes after its first two are counted as garbage
        // too, as the splitter looks for the next frame inside it).
        assert!(err.contains(" 3 bad checksum(s)"), "{err}");
        let garbage: u64 = err
            .split(" byte(s) of garbage")
            .next()
            .and_then(|s| s.rsplit(' ').next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("no garbage count: {err}"));
        assert!(garbage >= 4 * 23, "{err}");
    }

    /// A device that stops answering: the request is repeated every `reply_timeout_s`, and
    /// after `timeout_s` without a beam the run ends with an error saying so.
    #[test]
    fn a_silent_device_is_an_error_after_the_timeout() {
        let rt = tokio::runtime::Runtime::new().unwrap();
        let faults = Faults {
            silent_after: 5,
            ..Faults::default()
        };
        let emu = start(&rt, "127.0.0.1:0", faults);
        let graph = source(
            emu.addr,
            "range_m = 10\nreply_timeout_s = 0.3\ntimeout_s = 1.5",
        ) + "[nodes.n]\noperator = \"util.null\"\ninputs.in = \"sonar.beams\"\n";
        let t0 = Instant::now();
        let (code, err, m) = run(&graph);
        assert_eq!(code, Some(1), "{err}");
        assert_eq!(common::node_metric(&m, "n", "messages_in"), 5, "{err}");
        assert!(err.contains("stopped answering"), "{err}");
        assert!(t0.elapsed() < Duration::from_secs(20));
    }

    /// The emulator killed and started again on the same port part way: the source asks
    /// again until it answers, counts the repeats, and gets all its beams.
    #[test]
    fn a_restarted_device_is_asked_again_and_the_gap_counted() {
        let rt = tokio::runtime::Runtime::new().unwrap();
        let emu = start(&rt, "127.0.0.1:0", Faults::default());
        let addr = emu.addr;
        let dir = common::Scratch::new("p360-restart");
        std::fs::create_dir_all(&dir).unwrap();
        let g = dir.join("g.toml");
        // 0.12 s a beam (the simulated head's period): 40 beams take about 4.8 s.
        std::fs::write(
            &g,
            source(addr, "max_beams = 40\nreply_timeout_s = 0.2")
                + "[nodes.n]\noperator = \"util.null\"\ninputs.in = \"sonar.beams\"\n",
        )
        .unwrap();
        let m = dir.join("m.json");
        let child = Command::new(env!("CARGO_BIN_EXE_sonarflow"))
            .arg("run")
            .arg(&g)
            .args(["--quiet", "--metrics-json"])
            .arg(&m)
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(700));
        drop(emu);
        std::thread::sleep(Duration::from_millis(800));
        let _again = start(&rt, &addr.to_string(), Faults::default());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{err}");
        let metrics: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&m).unwrap()).unwrap();
        assert_eq!(
            common::node_metric(&metrics, "n", "messages_in"),
            40,
            "{err}"
        );
        let repeated: u64 = err
            .split(" request(s) repeated")
            .next()
            .and_then(|s| s.rsplit(' ').next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("no repeat count: {err}"));
        assert!(repeated >= 2, "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

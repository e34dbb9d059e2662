//! MCAP recordings: byte-identical for a seed, replayed exactly, readable by the Python `mcap`
//! package, and readable to the last complete chunk after a SIGKILL.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_sonarflow")
}

mod common;

/// The test's scratch folder (removed when the test ends).
fn scratch(name: &str) -> common::Scratch {
    common::Scratch::new(&format!("mcap-{name}"))
}

fn record(seed: u64, file: &Path, duration_s: f64) {
    let out = Command::new(bin())
        .args(["run", "graphs/sim_sidescan_record.toml", "--quiet"])
        .arg("--set")
        .arg(format!("vars.seed={seed}"))
        .arg("--set")
        .arg(format!("sim.duration_s={duration_s}"))
        .arg("--set")
        .arg(format!("record.path=\"{}\"", file.display()))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let dir = scratch("seed");
    let (a, b, c) = (dir.join("a.mcap"), dir.join("b.mcap"), dir.join("c.mcap"));
    record(5, &a, 8.0);
    record(5, &b, 8.0);
    record(6, &c, 8.0);
    let (a, b, c) = (
        std::fs::read(a).unwrap(),
        std::fs::read(b).unwrap(),
        std::fs::read(c).unwrap(),
    );
    assert!(a.len() > 100_000);
    assert!(a == b, "two runs with seed 5 differ");
    assert!(a != c, "seeds 5 and 6 give the same recording");
}

fn messages(path: &Path) -> Vec<(String, u64, Vec<u8>)> {
    let data = std::fs::read(path).unwrap();
    sonarflow_connectors::mcap::source::messages(&data[..])
        .map(|m| m.unwrap())
        .map(|m| (m.channel.topic.clone(), m.log_time, m.data.into_owned()))
        .collect()
}

#[test]
fn replay_gives_exactly_the_recorded_messages() {
    let dir = scratch("replay");
    let original = dir.join("orig.mcap");
    record(3, &original, 6.0);
    let copy = dir.join("copy.mcap");
    // Replay everything and record the replayed outputs again.
    let graph = dir.join("replay.toml");
    std::fs::write(
        &graph,
        format!(
            "[nodes.replay]\noperator = \"source.mcap\"\npath = \"{}\"\nrate = \"max\"\n[record]\npath = \"{}\"\n\
             edges = [\"replay.sim.pings\", \"replay.sim.nav\", \"replay.sim.nav_dr\", \"replay.sim.truth\"]\n",
            original.display(),
            copy.display()
        ),
    )
    .unwrap();
    let out = Command::new(bin())
        .args(["run", "--quiet"])
        .arg(&graph)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let a = messages(&original);
    let b = messages(&copy);
    assert_eq!(
        a.len(),
        3 * 73 + 1,
        "6 s at 12 Hz: 73 pings, 73 true and 73 dead-reckoned navs, 1 truth"
    );
    assert_eq!(a.len(), b.len());
    for ((ta, tia, da), (tb, tib, db)) in a.iter().zip(&b) {
        assert_eq!(format!("replay.{ta}"), *tb);
        assert_eq!(tia, tib);
        assert!(da == db, "message on {ta} at {tia} changed in replay");
    }
}

#[test]
fn python_mcap_reads_our_recordings() {
    let dir = scratch("python");
    let Ok(python) = std::env::var("SONARFLOW_PYTHON") else {
        println!(
            "skipping: SONARFLOW_PYTHON is not set (.ci/run sets it to a venv with mcap and cbor2)"
        );
        return;
    };
    let file = dir.join("py.mcap");
    record(2, &file, 4.0);
    let out = Command::new(python)
        .arg("tests/python/read_mcap.py")
        .arg(&file)
        .arg("sim.nav")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["counts"]["sim.pings"], 49);
    assert_eq!(v["counts"]["sim.nav"], 49);
    assert_eq!(v["counts"]["sim.truth"], 1);
    assert_eq!(
        v["types"]["sim.pings"],
        serde_json::json!(["SidescanPing", "cbor"])
    );
    assert_eq!(
        v["types"]["sim.truth"],
        serde_json::json!(["Landmarks", "cbor"])
    );
    let first = &v["first"];
    assert_eq!(first["log_time"], 1_717_243_200_000_000_000u64);
    assert_eq!(first["value"]["time"], 1_717_243_200_000_000_000u64);
    assert_eq!(first["value"]["north_m"], 0.0);
    assert_eq!(first["value"]["altitude_m"], 10.0);
}

#[test]
fn a_recording_cut_by_sigkill_is_readable_to_its_last_chunk() {
    let dir = scratch("killed");
    let file = dir.join("killed.mcap");
    let mut child = Command::new(bin())
        .args(["run", "graphs/sim_sidescan_record.toml", "--quiet"])
        .args([
            "--set",
            "sim.rate=4.0",
            "--set",
            "sim.duration_s=600",
            "--set",
            "record.chunk_size_bytes=65536",
        ])
        .arg("--set")
        .arg(format!("record.path=\"{}\"", file.display()))
        .spawn()
        .unwrap();
    // Wait until several chunks are on disk, then kill without warning.
    let t0 = std::time::Instant::now();
    while std::fs::metadata(&file).map(|m| m.len()).unwrap_or(0) < 400_000 {
        assert!(
            t0.elapsed() < std::time::Duration::from_secs(60),
            "recording did not grow"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let data = std::fs::read(&file).unwrap();
    assert!(
        !data.ends_with(b"\x89MCAP0\r\n"),
        "the recording was not closed"
    );
    let mut good = 0;
    let mut last_time = 0;
    for m in sonarflow_connectors::mcap::source::messages(&data[..]) {
        match m {
            Ok(m) => {
                good += 1;
                assert!(m.log_time >= last_time);
                last_time = m.log_time;
            }
            Err(_) => break,
        }
    }
    assert!(good >= 30, "only {good} messages survived");
    // inspect says so, and the replay source accepts it.
    let out = Command::new(bin())
        .args(["inspect", "--json"])
        .arg(&file)
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["complete"], false);
    assert_eq!(v["messages"], good);
}

/// For a graph with a live source, an emulator of its device (on this process's runtime)
/// and the `--set`s that point the source at it and bound the run.
fn live_device(
    text: &str,
    cmd: &mut Command,
) -> Option<(tokio::runtime::Runtime, Box<dyn std::any::Any>)> {
    use sonarflow_operators::emulate::{oculus, ping360};
    let rt = tokio::runtime::Runtime::new().unwrap();
    let free = || {
        std::net::UdpSocket::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port()
    };
    if text.contains("operator = \"source.oculus_live\"") {
        let data = std::fs::read("../shared/data/oculus/three_pings_8bit.raw").ok()?;
        let frames = sonarflow_operators::formats::oculus::Reader::new("capture", &data)
            .map(|(_, p)| p)
            .collect();
        let status = free();
        let emu = rt
            .block_on(oculus::Emulator::start(oculus::Config {
                frames,
                data: "127.0.0.1:0".parse().unwrap(),
                status_to: Some(([127, 0, 0, 1], status).into()),
                announce: std::net::Ipv4Addr::LOCALHOST,
                src_id: 7892,
                faults: oculus::Faults::default(),
            }))
            .unwrap();
        cmd.args(["--set", &format!("sonar.status_port={status}")]);
        cmd.args([
            "--set",
            &format!("sonar.data_port={}", emu.data_addr.port()),
        ]);
        cmd.args([
            "--set",
            "sonar.max_pings=10",
            "--set",
            "sonar.ping_rate=\"highest\"",
        ]);
        return Some((rt, Box::new(emu)));
    }
    if text.contains("operator = \"source.ping360\"") {
        let sim = ping360::simulator("harbour", 1).unwrap();
        let faults = ping360::Faults {
            instant: true,
            ..ping360::Faults::default()
        };
        let emu = rt
            .block_on(ping360::Emulator::start(
                sim,
                "127.0.0.1:0".parse().unwrap(),
                faults,
            ))
            .unwrap();
        cmd.args(["--set", &format!("sonar.address=\"{}\"", emu.addr)]);
        cmd.args(["--set", "sonar.max_beams=20"]);
        return Some((rt, Box::new(emu)));
    }
    None
}

/// A run's stderr without its graph warnings (blocks from `warning[` to a blank line), which
/// come first and would hide the error in a cut log.
fn without_warnings(err: &str) -> String {
    let mut kept = Vec::new();
    let mut in_warning = false;
    for line in err.lines() {
        if line.starts_with("warning[") {
            in_warning = true;
        } else if in_warning && line.trim().is_empty() {
            in_warning = false;
            continue;
        }
        if !in_warning {
            kept.push(line);
        }
    }
    kept.join("\n")
}

/// `--record FILE` on every shipped graph finishes (the recorder merges its inputs in time
/// order, and the queues of the sparse outputs' neighbours spill while it waits instead of
/// stopping the graph) and writes a readable recording. A graph with a `[record]` table
/// records once, the table's edges, to the `--record` file.
#[test]
fn record_flag_records_every_shipped_graph() {
    let dir = scratch("every");
    std::fs::create_dir_all(&dir).unwrap();
    let base = dir.join("base.mcap");
    record(1, &base, 5.0);
    let absent = !Path::new("../shared/data").exists();
    let mut graphs: Vec<PathBuf> = std::fs::read_dir("graphs")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    graphs.sort();
    for g in graphs {
        let text = std::fs::read_to_string(&g).unwrap();
        if absent && text.contains("shared/data") {
            println!("skipping {}: ../shared/data is absent", g.display());
            continue;
        }
        let name = g.file_stem().unwrap().to_string_lossy().into_owned();
        let file = dir.join(format!("{name}.mcap"));
        let mut cmd = Command::new(bin());
        cmd.args(["run", "--quiet"])
            .arg(&g)
            .arg("--record")
            .arg(&file);
        cmd.arg("--set")
            .arg(format!("vars.out=\"{}\"", dir.join(&name).display()));
        if text.contains("operator = \"source.sim.sidescan\"") {
            cmd.args(["--set", "sim.duration_s=20"]);
        }
        // A Foxglove server on a free port (8765 may be taken).
        if text.contains("foxglove_port") {
            cmd.args(["--set", "vars.foxglove_port=0"]);
        }
        // A second of the FLS tank: its images are 200 kB each, three copies a ping.
        if text.contains("operator = \"source.sim.fls_ps\"") {
            cmd.args(["--set", "sim.x_start_m=5", "--set", "sim.x_end_m=6.5"]);
        }
        // The live graphs talk to a device: each gets its emulator, on free ports, and a
        // limit on what it takes.
        let _device = live_device(&text, &mut cmd);
        if name == "mcap_replay" {
            cmd.arg("--set")
                .arg(format!("replay.path=\"{}\"", base.display()));
            let png = dir.join("replay.png");
            cmd.arg("--set")
                .arg(format!("waterfall.path=\"{}\"", png.display()));
        }
        if name == "sim_sidescan_record" {
            let other = dir.join("table.mcap");
            cmd.arg("--set")
                .arg(format!("record.path=\"{}\"", other.display()));
        }
        for (k, v) in [
            ("sim_waterfall", "waterfall.path"),
            ("xtf_waterfall", "waterfall.path"),
        ] {
            if name == k {
                cmd.arg("--set")
                    .arg(format!("{v}=\"{}\"", dir.join("w.png").display()));
            }
        }
        let mut child = cmd
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let t0 = std::time::Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if t0.elapsed() > std::time::Duration::from_secs(180) {
                child.kill().unwrap();
                panic!("`{}` --record did not finish in 180 s", g.display());
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
        };
        let mut err = String::new();
        use std::io::Read;
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        assert!(
            status.success(),
            "{}: {status}\n{}",
            g.display(),
            without_warnings(&err)
        );
        let n = messages(&file).len();
        assert!(n > 0, "{}: the recording holds no message", g.display());
        if name == "sim_sidescan_record" {
            assert!(
                err.contains("replaces the path of the graph's [record] table"),
                "{err}"
            );
            assert!(
                !dir.join("table.mcap").exists(),
                "the [record] table recorded too"
            );
        }
        println!("{name}: {n} messages recorded");
        // Up to 65 MB each: the disk holds one at a time.
        let _ = std::fs::remove_file(&file);
        let _ = std::fs::remove_dir_all(dir.join(&name));
    }
}

/// A flipped bit inside a chunk is caught by the chunk's CRC: the recording reads to the chunk
/// before it, and replay warns and stops there, instead of replaying corrupt bytes as if
/// nothing had happened.
#[test]
fn a_flipped_bit_in_a_chunk_stops_the_replay_at_that_chunk() {
    let dir = scratch("crc");
    let good = dir.join("crc-good.mcap");
    let out = Command::new(bin())
        .args(["run", "graphs/sim_sidescan_record.toml", "--quiet"])
        .args([
            "--set",
            "sim.duration_s=10",
            "--set",
            "record.chunk_size_bytes=65536",
        ])
        .arg("--set")
        .arg(format!("record.path=\"{}\"", good.display()))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut data = std::fs::read(&good).unwrap();
    let all = messages(&good).len();
    // The middle of the file lies in ping samples (most of its bytes): a payload bit, which
    // the record structure does not notice.
    let at = data.len() / 2;
    data[at] ^= 1;
    let bad = dir.join("crc-bad.mcap");
    std::fs::write(&bad, &data).unwrap();
    let mut read = 0;
    let mut fault = None;
    for m in sonarflow_connectors::mcap::source::messages(&data[..]) {
        match m {
            Ok(_) => read += 1,
            Err(e) => {
                fault = Some(e.to_string());
                break;
            }
        }
    }
    let fault = fault.expect("the corrupt chunk was read as if intact");
    assert!(fault.to_lowercase().contains("crc"), "{fault}");
    assert!(read < all, "{read} of {all}");
    let png = dir.join("crc.png");
    let out = Command::new(bin())
        .args(["run", "graphs/mcap_replay.toml", "--quiet"])
        .arg("--set")
        .arg(format!("replay.path=\"{}\"", bad.display()))
        .arg("--set")
        .arg(format!("waterfall.path=\"{}\"", png.display()))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("recording ends early") && err.to_lowercase().contains("crc"),
        "{err}"
    );
}

/// Recording the pier graph (a time-ordered merge of 14 edges, one path held back a
/// revolution, its neighbours spilling) from four processes at once on two cores: the load
/// makes the producers clear and the recorder set the spill flag in every order. A wake-up
/// lost between them left a producer asleep with spilling allowed (most such runs hung).
#[test]
fn recording_the_pier_graph_from_four_processes_at_once_finishes() {
    let dir = scratch("parallel");
    std::fs::create_dir_all(&dir).unwrap();
    for round in 0..3 {
        let mut children: Vec<_> = (0..4)
            .map(|k| {
                Command::new(bin())
                    .args(["run", "--quiet", "graphs/msis_pier_dr.toml", "--record"])
                    .arg(dir.join(format!("{k}.mcap")))
                    .arg("--set")
                    .arg(format!(
                        "vars.out=\"{}\"",
                        dir.join(k.to_string()).display()
                    ))
                    .stdout(std::process::Stdio::null())
                    .stderr(std::process::Stdio::null())
                    .spawn()
                    .unwrap()
            })
            .collect();
        let t0 = std::time::Instant::now();
        while children.iter_mut().any(|c| c.try_wait().unwrap().is_none()) {
            if t0.elapsed() > std::time::Duration::from_secs(120) {
                for c in &mut children {
                    let _ = c.kill();
                }
                panic!("round {round}: a recording did not finish in 120 s (alone: 1 s)");
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        for (k, c) in children.iter_mut().enumerate() {
            let status = c.wait().unwrap();
            assert!(status.success(), "round {round}, run {k}: {status}");
        }
    }
}

/// A recording that cannot be written (a full disk: `/dev/full` refuses every write) fails the
/// run, and the error names the node, the file and the system's reason.
#[test]
fn a_full_disk_fails_the_run_with_the_reason() {
    if !Path::new("/dev/full").exists() {
        println!("skipping: this system has no /dev/full");
        return;
    }
    let out = Command::new(bin())
        .args(["run", "graphs/sim_sidescan_record.toml", "--quiet"])
        .args([
            "--set",
            "sim.duration_s=5",
            "--set",
            "record.path=\"/dev/full\"",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "the run succeeded: {err}");
    assert!(
        err.contains("node `record` (sink.mcap) failed: /dev/full:")
            && err.contains("No space left on device"),
        "{err}"
    );
}

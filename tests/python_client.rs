//! `examples/topside_client.py` (the `eclipse-zenoh` Python package) against a running vehicle.

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn the_python_topside_client_prints_the_vehicles_landmarks_and_poses() {
    let Ok(python) = std::env::var("SONARFLOW_PYTHON") else {
        println!(
            "skipping: SONARFLOW_PYTHON is not set (.ci/run sets it to a venv with eclipse-zenoh and cbor2)"
        );
        return;
    };
    let port = "17480";
    let scratch = common::Scratch::new("pyclient");
    let log = scratch.join("vehicle.log");
    let mut vehicle = Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .args([
            "run",
            "graphs/sss_vehicle_topside.toml",
            "--host",
            "vehicle",
        ])
        .args(["--set", &format!("vars.port={port}"), "--quiet"])
        // Every pose, on a link that may wait: the poses that queue up go in batches.
        .args(["--set", "poses.link.decimate=1"])
        .args(["--set", "poses.link.congestion=\"block\""])
        // The other links wait too, so the count below is exact: under "drop" (the graph's
        // default) a slow client on a loaded machine may lose a sample, counted, not seen.
        .args(["--set", "vars.congestion=\"block\""])
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    let client = Command::new(python)
        .arg("examples/topside_client.py")
        .args(["--connect", &format!("tcp/127.0.0.1:{port}")])
        .args(["--timeout", "240"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&client.stdout);
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = vehicle.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > Duration::from_secs(60) {
            let _ = vehicle.kill();
            panic!("the vehicle did not finish after its client left");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(
        client.status.success(),
        "client failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&client.stderr)
    );
    assert!(
        status.success(),
        "the vehicle failed:\n{}",
        std::fs::read_to_string(&log).unwrap_or_default()
    );
    // The vehicle waits for its subscribers before it starts, so the client sees the whole
    // run: one landmark list per map batch, and the poses (2549, some of them in batches).
    let summary: serde_json::Value =
        serde_json::from_str(stdout.lines().last().unwrap_or("{}")).unwrap();
    assert_eq!(summary["landmark_lists"], 50, "{stdout}");
    assert!(summary["poses"].as_u64().unwrap() > 2000, "{stdout}");
    assert!(summary["landmarks"].as_u64().unwrap() > 0, "{stdout}");
    assert!(
        stdout.contains("pose ") && stdout.contains("elevated"),
        "{stdout}"
    );
}

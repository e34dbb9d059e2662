//! Graphs across hosts: two `sonarflow` processes on loopback, linked by zenoh.
//!
//! Each test has its own ports. The waits below guard against hangs (a test fails instead of
//! blocking CI); nothing asserts how fast anything ran.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_sonarflow");
const TICKS: &str = "tests/graphs/valid/deploy_ticks.toml";

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sonarflow-zenoh-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A `sonarflow run` in the background, its stderr kept in a file.
struct Run {
    child: Child,
    log: PathBuf,
    metrics: PathBuf,
}

fn start(dir: &Path, name: &str, graph: &str, args: &[&str]) -> Run {
    let log = dir.join(format!("{name}.log"));
    let metrics = dir.join(format!("{name}.json"));
    let child = Command::new(BIN)
        .arg("run")
        .arg(graph)
        .args(args)
        .arg("--metrics-json")
        .arg(&metrics)
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .expect("start sonarflow");
    Run {
        child,
        log,
        metrics,
    }
}

/// `sonarflow run` of the ticks deployment on one host.
fn on_host(dir: &Path, name: &str, args: &[&str], host: &str) -> Run {
    start(dir, name, TICKS, &[args, &["--host", host]].concat())
}

impl Run {
    /// Waits for the process to end (at most `limit`, then it is killed and the test fails).
    fn wait(&mut self, limit: Duration) -> ExitStatus {
        let t0 = Instant::now();
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                return s;
            }
            if t0.elapsed() > limit {
                let _ = self.child.kill();
                panic!("still running after {limit:?}:\n{}", self.stderr());
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn running(&mut self) -> bool {
        self.child.try_wait().unwrap().is_none()
    }

    fn interrupt(&self) {
        let ok = Command::new("kill")
            .args(["-INT", &self.child.id().to_string()])
            .status()
            .unwrap()
            .success();
        assert!(ok, "kill -INT failed");
    }

    fn stderr(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    fn metrics(&self) -> serde_json::Value {
        let text = std::fs::read_to_string(&self.metrics)
            .unwrap_or_else(|e| panic!("no metrics ({e}):\n{}", self.stderr()));
        serde_json::from_str(&text).unwrap()
    }

    /// A number of node `node` in the metrics.
    fn node(&self, node: &str, field: &str) -> u64 {
        common::node_metric(&self.metrics(), node, field)
    }
}

impl Drop for Run {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Waits until `f` holds (at most `limit`).
fn until(limit: Duration, what: &str, mut f: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !f() {
        assert!(t0.elapsed() < limit, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn two_hosts_reproduce_the_single_process_outputs() {
    let dir = scratch("equal");
    let graph = "graphs/sss_vehicle_topside.toml";
    let single = dir.join("single");
    let two = dir.join("two");
    let set = |out: &Path| vec!["--set".to_string(), format!("vars.out={}", out.display())];

    let s = set(&single);
    let s: Vec<&str> = s.iter().map(String::as_str).collect();
    let mut one = start(&dir, "single", graph, &s);
    assert!(
        one.wait(Duration::from_secs(300)).success(),
        "{}",
        one.stderr()
    );

    let mut args = set(&two);
    args.extend(["--set".into(), "vars.port=17471".into()]);
    let mut v: Vec<&str> = args.iter().map(String::as_str).collect();
    v.extend(["--host", "vehicle"]);
    let mut vehicle = start(&dir, "vehicle", graph, &v);
    let mut t: Vec<&str> = args.iter().map(String::as_str).collect();
    t.extend(["--host", "topside"]);
    let mut topside = start(&dir, "topside", graph, &t);
    assert!(
        topside.wait(Duration::from_secs(300)).success(),
        "{}",
        topside.stderr()
    );
    assert!(
        vehicle.wait(Duration::from_secs(60)).success(),
        "{}",
        vehicle.stderr()
    );

    let mut files: Vec<PathBuf> = std::fs::read_dir(&single)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(
        files.len() > 10,
        "expected maps, landmarks and the evaluation, found {files:?}"
    );
    for f in &files {
        let name = f.file_name().unwrap();
        let a = std::fs::read(f).unwrap();
        let b = std::fs::read(two.join(name))
            .unwrap_or_else(|e| panic!("topside did not write {name:?}: {e}"));
        assert!(a == b, "{name:?} differs between one process and two");
    }
    // Nothing was lost on the links (the poses publisher has no subscriber by design).
    for node in [
        "link>map.maps",
        "link>landmarks.landmarks",
        "link>sim.truth",
    ] {
        assert_eq!(topside.node(node, "link_lost"), 0, "{node}");
    }
    assert_eq!(topside.node("link>map.maps", "messages_out"), 50);
}

#[test]
fn killing_the_topside_does_not_stall_the_vehicle_and_a_new_topside_resumes() {
    let dir = scratch("kill-topside");
    let args = ["--set", "vars.port=17472", "--set", "vars.count=600"];
    let mut first = on_host(&dir, "topside1", &args, "topside");
    let mut vehicle = on_host(&dir, "vehicle", &args, "vehicle");
    until(
        Duration::from_secs(30),
        "the first topside to receive",
        || first.stderr().contains("link up"),
    );
    std::thread::sleep(Duration::from_millis(1500));
    first.child.kill().unwrap();
    let _ = first.child.wait();
    std::thread::sleep(Duration::from_millis(1000));
    assert!(vehicle.running(), "the vehicle stopped with its topside");
    let mut second = on_host(&dir, "topside2", &args, "topside");

    assert!(
        vehicle.wait(Duration::from_secs(60)).success(),
        "{}",
        vehicle.stderr()
    );
    assert!(
        second.wait(Duration::from_secs(30)).success(),
        "{}",
        second.stderr()
    );
    // Every tick was made and handed to the link; those sent while no topside listened are
    // counted as lost on the vehicle.
    assert_eq!(vehicle.node("ticks", "messages_out"), 600);
    assert_eq!(vehicle.node("ticks.out>link", "messages_in"), 600);
    let lost = vehicle.node("ticks.out>link", "link_lost");
    assert!(lost > 0, "nothing counted while no topside listened");
    let resumed = second.node("link>ticks.out", "messages_out");
    assert!(
        resumed > 0 && resumed < 600,
        "the second topside received {resumed}"
    );
    assert!(second.stderr().contains("joined at message"));
}

#[test]
fn killing_the_vehicle_is_reported_as_a_lost_link() {
    let dir = scratch("kill-vehicle");
    let args = ["--set", "vars.port=17473", "--set", "vars.count=100000"];
    let mut topside = on_host(&dir, "topside", &args, "topside");
    let mut vehicle = on_host(&dir, "vehicle", &args, "vehicle");
    until(Duration::from_secs(30), "the topside to receive", || {
        topside.stderr().contains("link up")
    });
    std::thread::sleep(Duration::from_millis(500));
    vehicle.child.kill().unwrap();
    let status = topside.wait(Duration::from_secs(30));
    assert_eq!(status.code(), Some(1), "{}", topside.stderr());
    let err = topside.stderr();
    assert!(err.contains("link lost"), "{err}");
    assert!(err.contains("sonarflow/deploy-ticks/ticks/out"), "{err}");
}

#[test]
fn a_topside_told_to_wait_keeps_waiting_for_a_lost_vehicle() {
    let dir = scratch("wait");
    let args = [
        "--set",
        "vars.port=17474",
        "--set",
        "vars.count=100000",
        "--set",
        "vars.on_lost=wait",
    ];
    let mut topside = on_host(&dir, "topside", &args, "topside");
    let mut vehicle = on_host(&dir, "vehicle", &args, "vehicle");
    until(Duration::from_secs(30), "the topside to receive", || {
        topside.stderr().contains("link up")
    });
    // "link up" is the publisher seen; give the first samples time to arrive before the
    // vehicle dies (on a loaded machine they may lag the liveliness token).
    std::thread::sleep(Duration::from_millis(500));
    vehicle.child.kill().unwrap();
    until(Duration::from_secs(30), "the loss to be noticed", || {
        topside.stderr().contains("waiting for it to come back")
    });
    std::thread::sleep(Duration::from_millis(500));
    assert!(topside.running(), "{}", topside.stderr());
    topside.interrupt();
    assert!(
        topside.wait(Duration::from_secs(30)).success(),
        "{}",
        topside.stderr()
    );
    assert!(topside.node("link>ticks.out", "messages_out") > 0);
}

#[test]
fn wrong_credentials_receive_nothing() {
    let dir = scratch("auth");
    let common = [
        "--set",
        "vars.port=17475",
        "--set",
        "vars.count=50",
        "--set",
        "vars.vehicle_config=../../zenoh/vehicle_auth.json5",
        // The publisher that may wait (it puts from the node, without a send queue).
        "--set",
        "vars.congestion=block",
    ];
    // Wrong password: the vehicle refuses the session, so the topside sees no data at all.
    let wrong = "vars.topside_config=../../zenoh/topside_wrong_password.json5";
    let mut vehicle = on_host(&dir, "vehicle", &common, "vehicle");
    let mut intruder = start(
        &dir,
        "intruder",
        TICKS,
        &[&common[..], &["--set", wrong, "--host", "topside"]].concat(),
    );
    std::thread::sleep(Duration::from_secs(3));
    assert!(intruder.running(), "{}", intruder.stderr());
    intruder.interrupt();
    assert!(intruder.wait(Duration::from_secs(30)).success());
    assert_eq!(intruder.node("link>ticks.out", "messages_out"), 0);
    assert!(!intruder.stderr().contains("link up"));
    // The vehicle is still waiting for a subscriber it accepts.
    assert!(vehicle.running(), "{}", vehicle.stderr());

    // The right password: everything arrives.
    let right = "vars.topside_config=../../zenoh/topside_auth.json5";
    let mut topside = start(
        &dir,
        "topside",
        TICKS,
        &[&common[..], &["--set", right, "--host", "topside"]].concat(),
    );
    assert!(
        topside.wait(Duration::from_secs(60)).success(),
        "{}",
        topside.stderr()
    );
    assert!(vehicle.wait(Duration::from_secs(30)).success());
    assert_eq!(topside.node("link>ticks.out", "messages_out"), 50);
}

/// A fast stream over a link that may wait: the publisher packs what is queued into batch
/// samples, and the topside still gets every message, in order, none lost.
#[test]
fn a_fast_stream_goes_in_batches_and_arrives_whole() {
    let dir = scratch("batches");
    let common = [
        "--set",
        "vars.port=17477",
        "--set",
        "vars.count=20000",
        "--set",
        "vars.rate=max",
        "--set",
        "vars.congestion=block",
    ];
    let mut topside = on_host(&dir, "topside", &common, "topside");
    let mut vehicle = on_host(&dir, "vehicle", &common, "vehicle");
    assert!(
        topside.wait(Duration::from_secs(120)).success(),
        "{}",
        topside.stderr()
    );
    assert!(vehicle.wait(Duration::from_secs(30)).success());
    assert_eq!(topside.node("link>ticks.out", "messages_out"), 20000);
    assert_eq!(topside.node("link>ticks.out", "link_lost"), 0);
    assert!(
        !topside.stderr().contains("restarted"),
        "{}",
        topside.stderr()
    );
    // "published 20000 message(s) in N sample(s)", N well under 20000.
    let log = vehicle.stderr();
    let samples: u64 = log
        .split("published 20000 message(s) in ")
        .nth(1)
        .and_then(|rest| rest.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count of samples in the vehicle's log:\n{log}"));
    assert!(samples < 10_000, "{samples} samples for 20000 messages");
}

#[test]
fn a_subscriber_of_another_type_skips_and_counts_naming_both_types() {
    let dir = scratch("mismatch");
    let mut publisher = start(
        &dir,
        "publisher",
        "tests/graphs/valid/zenoh_publish_ticks.toml",
        &["--set", "vars.port=17476"],
    );
    let mut subscriber = start(
        &dir,
        "subscriber",
        "tests/graphs/valid/zenoh_subscribe_nav.toml",
        &["--set", "vars.port=17476"],
    );
    let status = subscriber.wait(Duration::from_secs(30));
    assert_eq!(status.code(), Some(1), "{}", subscriber.stderr());
    let err = subscriber.stderr();
    assert!(
        err.contains("received `Tick`") && err.contains("carries `NavState`"),
        "{err}"
    );
    // A sample it cannot take does not end the subscriber (a peer could send one): each is
    // skipped and counted, and the run ends when the producer goes away.
    assert!(err.contains("skipped a sample"), "{err}");
    assert!(err.contains("link lost"), "{err}");
    assert!(subscriber.node("nav", "discarded") > 0, "{err}");
    assert!(publisher.wait(Duration::from_secs(30)).success());
}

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

/// The test's scratch folder (removed when the test ends).
fn scratch(name: &str) -> common::Scratch {
    common::Scratch::new(&format!("zenoh-{name}"))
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
    // The topside's Foxglove server on a free port: other tests may hold 8765.
    let set = |out: &Path| {
        vec![
            "--set".to_string(),
            format!("vars.out={}", out.display()),
            "--set".to_string(),
            "vars.foxglove_port=0".to_string(),
        ]
    };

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
    // Lossless links, so the outputs can be equal: under the graph's default "drop" a loaded
    // machine may drop a map on the link (counted as `link_lost`, and then not drawn).
    args.extend(["--set".into(), "vars.congestion=\"block\"".into()]);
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

/// One run of the two-link deployment (tests/graphs/valid/deploy_two_links.toml: two sources
/// of 100 padded ticks per second for 15 s), the topside frozen with SIGSTOP for `freeze`
/// from 2 s after the link is up. Returns the vehicle and the topside.
fn two_links(dir: &Path, port: u16, freeze: Option<Duration>) -> (Run, Run) {
    let graph = "tests/graphs/valid/deploy_two_links.toml";
    let port = format!("vars.port={port}");
    // A lease of 30 s: a 10 s freeze is a slow peer, not a lost one.
    let lease = "vars.config=../../zenoh/long_lease.json5";
    let args = ["--set", &port, "--set", lease];
    let name = |host: &str| format!("{host}-{}", freeze.map_or(0, |d| d.as_secs()));
    let mut topside = start(
        dir,
        &name("topside"),
        graph,
        &[&args[..], &["--host", "topside"]].concat(),
    );
    let mut vehicle = start(
        dir,
        &name("vehicle"),
        graph,
        &[&args[..], &["--host", "vehicle"]].concat(),
    );
    until(Duration::from_secs(30), "the link to come up", || {
        topside.stderr().matches("link up").count() == 2
    });
    if let Some(d) = freeze {
        std::thread::sleep(Duration::from_secs(2));
        let pid = topside.child.id().to_string();
        assert!(Command::new("kill")
            .args(["-STOP", &pid])
            .status()
            .unwrap()
            .success());
        std::thread::sleep(d);
        assert!(Command::new("kill")
            .args(["-CONT", &pid])
            .status()
            .unwrap()
            .success());
    }
    assert!(
        vehicle.wait(Duration::from_secs(90)).success(),
        "{}",
        vehicle.stderr()
    );
    assert!(
        topside.wait(Duration::from_secs(60)).success(),
        "{}",
        topside.stderr()
    );
    (vehicle, topside)
}

/// A topside frozen for 10 s under links that may drop: the vehicle goes on at its own pace
/// (its puts run on link threads, not on the runtime's workers, and drop when the transport
/// is full), the transport stays up, and every message is received or counted as lost by the
/// topside.
#[test]
fn a_frozen_topside_does_not_stall_a_vehicle_whose_links_may_drop() {
    let dir = scratch("freeze");
    let (free_vehicle, _) = two_links(&dir, 17478, None);
    let (vehicle, topside) = two_links(&dir, 17479, Some(Duration::from_secs(10)));
    let wall = |r: &Run| r.metrics()["wall_s"].as_f64().unwrap();
    let blocked = |r: &Run, node: &str| {
        let m = r.metrics();
        let n = m["nodes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|n| n["node"] == node)
            .unwrap()
            .clone();
        n["blocked_s"].as_f64().unwrap()
    };
    println!(
        "vehicle wall {:.2} s frozen, {:.2} s free; source a blocked {:.2} s frozen, {:.2} s free",
        wall(&vehicle),
        wall(&free_vehicle),
        blocked(&vehicle, "a"),
        blocked(&free_vehicle, "a")
    );
    // The same pace as without the freeze: a stalled vehicle would take 10 s longer, and its
    // sources would be held back for them.
    assert!(
        wall(&vehicle) < wall(&free_vehicle) + 3.0,
        "{} s frozen against {} s free",
        wall(&vehicle),
        wall(&free_vehicle)
    );
    for source in ["a", "b"] {
        assert!(
            blocked(&vehicle, source) < blocked(&free_vehicle, source) + 2.0,
            "{source}"
        );
        assert_eq!(vehicle.node(source, "messages_out"), 1500);
        // Every message is received or counted lost; the freeze did cost messages (else the
        // test did not load the link).
        let link = format!("link>{source}.out");
        let received = topside.node(&link, "messages_out");
        let lost = topside.node(&link, "link_lost");
        assert_eq!(
            received + lost,
            1500,
            "{source}: {received} received, {lost} lost"
        );
        assert!(
            lost > 0,
            "{source}: nothing was lost while the topside was frozen"
        );
    }
    assert!(
        !topside.stderr().contains("link lost"),
        "{}",
        topside.stderr()
    );
}

/// A peer on the subscriber's key that is not its producer: it sends, every 20 ms until
/// dropped, a forged end marker, a tick numbered 2⁶⁴−1 and a watermark far in the future,
/// each with a source info of its own and once more without one.
struct Injector {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<u64>>,
}

impl Injector {
    fn start(port: u16, config: Option<&str>) -> Injector {
        use sonarflow_connectors::zenoh::{Header, SampleKind};
        use zenoh::Wait;
        let mut cfg = match config {
            Some(p) => zenoh::Config::from_file(p).unwrap(),
            None => zenoh::Config::default(),
        };
        let endpoint = format!("[\"tcp/127.0.0.1:{port}\"]");
        cfg.insert_json5("connect/endpoints", &endpoint).unwrap();
        cfg.insert_json5("listen/endpoints", "[]").unwrap();
        cfg.insert_json5("scouting/multicast/enabled", "false")
            .unwrap();
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let stopped = stop.clone();
        let thread = std::thread::spawn(move || {
            let session = zenoh::open(cfg).wait().unwrap();
            let publisher = session
                .declare_publisher("sonarflow-test/ticks")
                .wait()
                .unwrap();
            let ty = sonarflow::runtime::MsgType::of::<sonarflow::runtime::ops::Tick>();
            let header = |kind, time_ns, seq| {
                Header {
                    kind,
                    type_name: ty.name.to_string(),
                    fingerprint: ty.fingerprint(),
                    time_ns,
                    seq,
                }
                .encode()
            };
            let mut tick = Vec::new();
            ciborium::into_writer(
                &sonarflow::runtime::ops::Tick {
                    seq: 7,
                    pad: Vec::new(),
                },
                &mut tick,
            )
            .unwrap();
            let forged = [
                (Vec::new(), header(SampleKind::End, 0, 0)),
                (tick, header(SampleKind::Data, 0, u64::MAX)),
                (Vec::new(), header(SampleKind::Watermark, i64::MAX, 0)),
            ];
            let mut sent = 0;
            let mut sn = 0;
            while !stopped.load(std::sync::atomic::Ordering::Relaxed) {
                for (payload, att) in &forged {
                    let info = zenoh::sample::SourceInfo::new(publisher.id(), sn);
                    sn += 1;
                    let with = publisher.put(payload.clone()).attachment(att.clone());
                    with.source_info(info).wait().unwrap();
                    publisher
                        .put(payload.clone())
                        .attachment(att.clone())
                        .wait()
                        .unwrap();
                    sent += 2;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            sent
        });
        Injector {
            stop,
            thread: Some(thread),
        }
    }

    /// Stops; the number of forged samples put.
    fn finish(mut self) -> u64 {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        self.thread.take().unwrap().join().unwrap()
    }
}

/// One run of 300 ticks from a publisher to a listening subscriber with an injector beside
/// the publisher; returns the subscriber and how many samples the injector put.
fn with_injector(dir: &Path, port: u16, configs: [&str; 3]) -> (Run, u64) {
    let [subscriber_cfg, publisher_cfg, injector_cfg] = configs;
    let set_port = format!("vars.port={port}");
    let args = |cfg: &str| {
        vec![
            "--set".to_string(),
            set_port.clone(),
            "--set".into(),
            format!("vars.config=../../zenoh/{cfg}"),
        ]
    };
    let name = format!("subscriber-{port}");
    let sub_args = args(subscriber_cfg);
    let sub_args: Vec<&str> = sub_args.iter().map(String::as_str).collect();
    let mut subscriber = start(
        dir,
        &name,
        "tests/graphs/valid/zenoh_subscribe_ticks_listening.toml",
        &sub_args,
    );
    let pub_args = args(publisher_cfg);
    let pub_args: Vec<&str> = pub_args.iter().map(String::as_str).collect();
    let mut publisher = start(
        dir,
        &format!("publisher-{port}"),
        "tests/graphs/valid/zenoh_publish_ticks_connecting.toml",
        &pub_args,
    );
    // The stream's producer is the first source it takes samples from: the publisher's.
    until(Duration::from_secs(30), "the link to come up", || {
        subscriber.stderr().contains("link up")
    });
    std::thread::sleep(Duration::from_millis(300));
    let injector = Injector::start(port, Some(&format!("tests/zenoh/{injector_cfg}")));
    assert!(
        publisher.wait(Duration::from_secs(60)).success(),
        "{}",
        publisher.stderr()
    );
    let status = subscriber.wait(Duration::from_secs(30));
    let sent = injector.finish();
    assert!(status.success(), "{}", subscriber.stderr());
    (subscriber, sent)
}

/// Another peer on the key cannot end the stream, corrupt its counts or move its time: on an
/// open network its samples are skipped and counted; with authentication it is not let in.
#[test]
fn a_peer_that_is_not_the_producer_cannot_end_or_corrupt_the_stream() {
    let dir = scratch("injector");
    let (open, sent) = with_injector(&dir, 17481, ["open.json5", "open.json5", "open.json5"]);
    assert!(sent > 0);
    assert_eq!(open.node("ticks", "messages_out"), 300, "{}", open.stderr());
    assert_eq!(open.node("ticks", "link_lost"), 0);
    let discarded = open.node("ticks", "discarded");
    assert!(
        discarded > 0,
        "the forged samples were not seen:\n{}",
        open.stderr()
    );
    assert!(
        open.stderr()
            .contains("not from the producer of this stream"),
        "{}",
        open.stderr()
    );
    assert!(
        open.stderr().contains("without zenoh source info"),
        "{}",
        open.stderr()
    );

    // With user/password authentication the injector (a wrong password) is refused: nothing
    // of it arrives at all.
    let (auth, sent) = with_injector(
        &dir,
        17482,
        [
            "topside_auth.json5",
            "vehicle_auth.json5",
            "topside_wrong_password.json5",
        ],
    );
    assert!(sent > 0);
    assert_eq!(auth.node("ticks", "messages_out"), 300, "{}", auth.stderr());
    assert_eq!(auth.node("ticks", "discarded"), 0, "{}", auth.stderr());
    assert!(
        !auth.stderr().contains("skipped a sample"),
        "{}",
        auth.stderr()
    );
}

/// A topside that joins late still gets a message sent before it came, from the publisher's
/// latch (`link.latch`), in order with the rest of that stream; without the latch it misses
/// it.
#[test]
fn a_late_topside_gets_the_latched_message_sent_before_it_joined() {
    let dir = scratch("latch");
    let graph = "tests/graphs/valid/deploy_latch.toml";
    for (latch, port) in [(1, 17483), (0, 17484)] {
        let args = [
            "--set".to_string(),
            format!("vars.port={port}"),
            "--set".into(),
            format!("vars.latch={latch}"),
        ];
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let mut vehicle = start(
            &dir,
            &format!("vehicle-{latch}"),
            graph,
            &[&args[..], &["--host", "vehicle"]].concat(),
        );
        // The vehicle has sent its single message and part of the stream.
        std::thread::sleep(Duration::from_millis(1500));
        let mut topside = start(
            &dir,
            &format!("topside-{latch}"),
            graph,
            &[&args[..], &["--host", "topside"]].concat(),
        );
        let vehicle_ok = vehicle.wait(Duration::from_secs(60)).success();
        assert!(vehicle_ok, "{}", vehicle.stderr());
        let status = topside.wait(Duration::from_secs(60));
        assert!(status.success(), "{}", topside.stderr());
        let log = topside.stderr();
        let once = topside.node("link>once.out", "messages_out");
        if latch == 1 {
            // The first from the latch, the second live, in order.
            assert_eq!(once, 2, "{log}");
            assert!(
                log.contains("1 message(s) from the publisher's latch"),
                "{log}"
            );
            assert_eq!(topside.node("link>once.out", "out_of_order"), 0, "{log}");
        } else {
            assert_eq!(once, 1, "{log}");
            assert!(log.contains("joined at message 1"), "{log}");
        }
        // The ticks stream is not latched: the topside joined it part way.
        let ticks = topside.node("link>stream.out", "messages_out");
        assert!(ticks > 0 && ticks < 400, "{ticks}");
    }
}

//! What Foxglove gets from `sink.foxglove` (live, a Python WebSocket client) and from
//! `sink.mcap_view` (the Python `mcap` reader), decoded with `foxglove-schemas-protobuf`:
//! the waterfall's size and encoding, one scene entity per landmark with its class, the fixes
//! at the navigation's positions; a client that stops reading does not stop the graph; the
//! view file replays with `source.mcap`.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_sonarflow")
}

/// The test's scratch folder (removed when the test ends).
fn scratch(name: &str) -> common::Scratch {
    common::Scratch::new(&format!("foxglove-{name}"))
}

fn python() -> Option<String> {
    match std::env::var("SONARFLOW_PYTHON") {
        Ok(p) => Some(p),
        Err(_) => {
            println!(
                "skipping: SONARFLOW_PYTHON is not set (.ci/run sets it to a venv with websockets, mcap, cbor2 and foxglove-schemas-protobuf)"
            );
            None
        }
    }
}

const EDGES: &str = r#"["normalize.pings", "sim.nav", "map.maps", "landmarks.landmarks"]"#;

/// The side-scan pipeline on the simulator, its outputs to a Foxglove server on a free port
/// (waiting for a client) and to a view recording.
fn graph(dir: &Path, duration_s: f64, wait_s: f64) -> PathBuf {
    let text = format!(
        r#"
[graph]
name = "foxglove-check"

[nodes.sim]
operator = "source.sim.sidescan"
seed = 3
rate = "max"
duration_s = {duration_s}

[nodes.blind_zone]
operator = "sss.blind_zone"
inputs.pings = "sim.pings"

[nodes.normalize]
operator = "sss.normalize"
inputs.pings = "blind_zone.pings"

[nodes.map]
operator = "sss.map"
inputs.pings = "normalize.pings"

[nodes.landmarks]
operator = "sss.landmarks"
inputs.maps = "map.maps"

[nodes.rest]
operator = "util.null"
inputs.in = ["sim.nav_dr", "sim.truth"]

[nodes.live]
operator = "sink.foxglove"
# A viewer shows what comes as it comes: no waiting for time order across inputs.
merge = "arrival"
port = 0
port_file = "port.txt"
wait_for_client_s = {wait_s}
linger_s = 2
inputs.in = {EDGES}

[nodes.csv]
operator = "sink.csv"
path = "original.csv"
inputs.landmarks = "landmarks.landmarks"

[nodes.view]
operator = "sink.mcap_view"
path = "view.mcap"
inputs.in = {EDGES}
"#
    );
    let path = dir.join("graph.toml");
    std::fs::write(&path, text).unwrap();
    path
}

struct Run {
    child: Child,
    log: PathBuf,
}

impl Run {
    fn start(dir: &Path, graph: &Path) -> Run {
        let log = dir.join("run.log");
        let child = Command::new(bin())
            .args(["run", "--metrics-json"])
            .arg(dir.join("metrics.json"))
            .arg(graph)
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap();
        Run { child, log }
    }

    fn port(&mut self, dir: &Path) -> String {
        let t0 = Instant::now();
        loop {
            if let Ok(p) = std::fs::read_to_string(dir.join("port.txt")) {
                if p.ends_with('\n') {
                    return p.trim().to_string();
                }
            }
            if let Some(s) = self.child.try_wait().unwrap() {
                panic!("the graph ended ({s}) before it listened:\n{}", self.log());
            }
            assert!(
                t0.elapsed() < Duration::from_secs(120),
                "no port file after 120 s"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn finish(&mut self, limit: Duration) {
        let t0 = Instant::now();
        let status = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s;
            }
            if t0.elapsed() > limit {
                let _ = self.child.kill();
                panic!("the graph did not finish in {limit:?}:\n{}", self.log());
            }
            std::thread::sleep(Duration::from_millis(50));
        };
        assert!(status.success(), "the graph failed:\n{}", self.log());
    }

    fn log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }
}

impl Drop for Run {
    fn drop(&mut self) {
        let _ = self.child.kill();
    }
}

fn python_json(py: &str, args: &[&str], out: &Path) -> serde_json::Value {
    let o = Command::new(py)
        .arg("tests/python/foxglove_check.py")
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "foxglove_check.py {args:?} failed:\n{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap()
}

/// A live client of the run's server, until the server closes: its summary.
fn live_client(py: &str, run: &mut Run, dir: &Path) -> serde_json::Value {
    let port = run.port(dir);
    let out = dir.join("live.json");
    let url = format!("ws://127.0.0.1:{port}");
    let args = ["live", &url, out.to_str().unwrap(), "--timeout", "300"];
    let live = python_json(py, &args, &out);
    run.finish(Duration::from_secs(120));
    live
}

/// The checks both a live client and the view file must pass; `native` is the view file's
/// native channels (what the pipeline sent), the reference.
fn check_view(what: &str, s: &serde_json::Value, native: &serde_json::Value) {
    let topics = &s["topics"];
    for (topic, schema) in [
        ("/normalize.pings/waterfall", "foxglove.RawImage"),
        ("/sim.nav/fix", "foxglove.LocationFix"),
        ("/sim.nav/pose", "foxglove.PoseInFrame"),
        ("/sim.nav/tf", "foxglove.FrameTransform"),
        ("/map.maps/grid", "foxglove.Grid"),
        ("/landmarks.landmarks/scene", "foxglove.SceneUpdate"),
        ("/landmarks.landmarks/geojson", "foxglove.GeoJSON"),
    ] {
        assert_eq!(topics[topic]["schema"], schema, "{what}: {topic}: {topics}");
        assert_eq!(topics[topic]["encoding"], "protobuf", "{what}: {topic}");
    }
    // The waterfall: mono8, both sides of the first ping side by side (at most 1024 px wide,
    // bins averaged down by a whole factor), as many rows as pings so far, at most 400.
    let pings = native["normalize.pings"].as_array().unwrap();
    let (np, ns) = (pings[0][1].as_u64().unwrap(), pings[0][2].as_u64().unwrap());
    let factor = (np + ns).div_ceil(1024).max(1);
    let width = np.div_ceil(factor) + ns.div_ceil(factor);
    let images = s["images"]["/normalize.pings/waterfall"]
        .as_array()
        .unwrap();
    assert!(
        images.len() > 10,
        "{what}: {} waterfall images",
        images.len()
    );
    for im in images {
        let t = im["t"].as_u64().unwrap();
        let so_far = pings.iter().filter(|p| p[0].as_u64().unwrap() <= t).count() as u64;
        assert_eq!(im["encoding"], "mono8", "{what}");
        assert_eq!(im["width"].as_u64().unwrap(), width, "{what}: {im}");
        assert_eq!(im["step"].as_u64().unwrap(), width, "{what}");
        assert_eq!(
            im["height"].as_u64().unwrap(),
            so_far.min(400),
            "{what}: {im}"
        );
        assert_eq!(
            im["bytes"].as_u64().unwrap(),
            width * so_far.min(400),
            "{what}"
        );
    }
    // One entity per landmark, with its id, class and position (x east, y north).
    let lists = native["landmarks.landmarks"].as_array().unwrap();
    let scenes = s["scenes"]["/landmarks.landmarks/scene"]
        .as_array()
        .unwrap();
    assert_eq!(
        scenes.len(),
        lists.len(),
        "{what}: a scene per landmark list"
    );
    let mut entities = 0;
    for (scene, list) in scenes.iter().zip(lists) {
        assert_eq!(scene["t"], list[0], "{what}");
        let (got, want) = (
            scene["entities"].as_array().unwrap(),
            list[1].as_array().unwrap(),
        );
        assert_eq!(got.len(), want.len(), "{what}: {scene} against {list}");
        for (e, l) in got.iter().zip(want) {
            assert_eq!(e["id"], l[0].as_u64().unwrap().to_string(), "{what}");
            assert_eq!(e["class"], l[1], "{what}");
            assert_eq!(e["x"], l[2], "{what}: x is east");
            assert_eq!(e["y"], l[3], "{what}: y is north");
        }
        entities += got.len();
    }
    assert!(entities > 10, "{what}: {entities} landmarks in all");
    // A fix for every navigation state, at its latitude and longitude exactly.
    let fixes = s["fixes"]["/sim.nav/fix"].as_array().unwrap();
    let nav = native["sim.nav"].as_array().unwrap();
    assert_eq!(fixes.len(), nav.len(), "{what}: a fix per navigation state");
    for (f, n) in fixes.iter().zip(nav) {
        assert_eq!(f, n, "{what}: (time, lat, lon)");
    }
    let grids = s["grids"]["/map.maps/grid"].as_array().unwrap();
    assert!(!grids.is_empty(), "{what}: no map grid");
    for g in grids {
        assert_eq!(
            g["fields"],
            serde_json::json!(["red", "green", "blue", "alpha", "intensity"])
        );
    }
}

#[test]
fn a_live_client_and_the_view_recording_decode_as_the_pipeline_sent() {
    let Some(py) = python() else { return };
    let dir = scratch("live");
    let g = graph(&dir, 60.0, 120.0);
    let mut run = Run::start(&dir, &g);
    let live = live_client(&py, &mut run, &dir);
    let mcap_json = dir.join("mcap.json");
    let view = python_json(
        &py,
        &[
            "mcap",
            dir.join("view.mcap").to_str().unwrap(),
            mcap_json.to_str().unwrap(),
        ],
        &mcap_json,
    );
    let native = &view["native"];
    for edge in [
        "normalize.pings",
        "sim.nav",
        "map.maps",
        "landmarks.landmarks",
    ] {
        assert_eq!(view["topics"][edge]["encoding"], "cbor", "{edge} native");
    }
    check_view("live", &live, native);
    check_view("mcap", &view, native);
    // The counters reach the Plot panel.
    let metrics = live["json"]["/sonarflow/metrics"].as_array().unwrap();
    assert!(!metrics.is_empty());
    let last = metrics.last().unwrap();
    assert!(last["edges"].as_array().unwrap().len() >= 10, "{last}");
    assert_eq!(last["link_lost"], 0);
}

#[test]
fn a_client_that_stops_reading_does_not_stop_the_graph() {
    let Some(py) = python() else { return };
    let dir = scratch("stall");
    let g = graph(&dir, 120.0, 120.0);
    let mut run = Run::start(&dir, &g);
    let port = run.port(&dir);
    let mut client = Command::new(&py)
        .arg("tests/python/foxglove_check.py")
        .args([
            "stall",
            &format!("ws://127.0.0.1:{port}"),
            "--timeout",
            "600",
        ])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    // The graph runs to its end with the client subscribed and never reading (the client
    // stays connected until it is killed below).
    run.finish(Duration::from_secs(300));
    assert!(
        client.try_wait().unwrap().is_none(),
        "the stalled client left early"
    );
    let _ = client.kill();
    let metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).unwrap()).unwrap();
    // Every message on the viewer's edges was delivered to it (the SDK drops for the stalled
    // client, not the graph), and the pipeline ran to its end.
    let edges: Vec<&serde_json::Value> = (metrics["edges"].as_array().unwrap().iter())
        .filter(|e| e["to"] == "live.in")
        .collect();
    assert_eq!(edges.len(), 4, "{metrics}");
    for e in edges {
        assert_eq!(e["delivered"], e["sent"], "{e}");
        assert_eq!(e["dropped"], 0, "{e}");
    }
    let pings = common::node_metric(&metrics, "normalize", "messages_out");
    // The simulator's pings, navigation and dead reckoning (one each a ping) and its truth.
    let sim = common::node_metric(&metrics, "sim", "messages_out");
    assert_eq!(3 * pings + 1, sim, "every ping through the pipeline");
}

#[test]
fn the_view_recording_replays_with_source_mcap() {
    let dir = scratch("replay");
    let g = graph(&dir, 20.0, 0.0);
    let mut run = Run::start(&dir, &g);
    run.finish(Duration::from_secs(120));
    let replay = dir.join("replay.toml");
    std::fs::write(
        &replay,
        r#"
[graph]
name = "view-replay"

[nodes.replay]
operator = "source.mcap"
path = "view.mcap"
channels = [{ name = "landmarks.landmarks", type = "Landmarks" }]
rate = "max"

[nodes.csv]
operator = "sink.csv"
path = "replayed.csv"
inputs.landmarks = "replay.landmarks.landmarks"
"#,
    )
    .unwrap();
    let out = Command::new(bin())
        .arg("run")
        .arg(&replay)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The same landmarks, byte for byte, as the pipeline wrote when it ran.
    let csv = std::fs::read_to_string(dir.join("replayed.csv")).unwrap();
    assert!(csv.lines().count() > 2, "{csv}");
    assert_eq!(
        csv,
        std::fs::read_to_string(dir.join("original.csv")).unwrap()
    );
}

mod common;

/// The topic of a message path as Foxglove and Lichtblick parse it: a quoted name, or the
/// leading `/name/name` of letters, digits, `_` and `-` (a dot starts the field path).
fn path_topic(path: &str) -> String {
    if let Some(rest) = path.strip_prefix('"') {
        return rest.split('"').next().unwrap_or_default().to_string();
    }
    path.chars()
        .take_while(|c| c.is_ascii_alphanumeric() || matches!(c, '/' | '_' | '-'))
        .collect()
}

/// The topics `docs/foxglove/sss_layout.json`'s panels show.
fn layout_topics() -> Vec<String> {
    let text = std::fs::read_to_string("docs/foxglove/sss_layout.json").unwrap();
    let layout: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut topics = Vec::new();
    for (_, panel) in layout["configById"].as_object().unwrap() {
        if let Some(t) = panel["imageMode"]["imageTopic"].as_str() {
            topics.push(t.to_string());
        }
        for key in ["topics", "topicColors"] {
            if let Some(m) = panel[key].as_object() {
                topics.extend(m.keys().cloned());
            }
        }
        if let Some(t) = panel["followTopic"].as_str() {
            topics.push(t.to_string());
        }
        for p in panel["paths"].as_array().into_iter().flatten() {
            topics.push(path_topic(p["value"].as_str().unwrap()));
        }
    }
    topics.sort();
    topics.dedup();
    topics
}

#[test]
fn message_path_topics_are_read_as_the_viewers_read_them() {
    assert_eq!(
        path_topic("\"/evaluation.scores\".precision"),
        "/evaluation.scores"
    );
    assert_eq!(path_topic("/evaluation.scores.precision"), "/evaluation");
    assert_eq!(
        path_topic("/sonarflow/metrics.dropped"),
        "/sonarflow/metrics"
    );
    let topics = layout_topics();
    assert!(
        topics.contains(&"/evaluation.scores".to_string()),
        "{topics:?}"
    );
    assert!(topics.len() >= 8, "{topics:?}");
}

/// The README's live demo: the shipped vehicle/topside graph (in one process) serves a viewer
/// the waterfall, the scenes, the fix, and precision and recall so far, whose last value is
/// the evaluation's own.
#[test]
fn the_shipped_topside_graph_serves_the_live_view() {
    let Some(py) = python() else { return };
    let dir = scratch("demo");
    let log = dir.join("run.log");
    let port_file = dir.join("port.txt");
    let mut run = Run {
        child: Command::new(bin())
            .args(["run", "graphs/sss_vehicle_topside.toml"])
            .args([
                "--set",
                &format!("vars.out=\"{}\"", dir.join("out").display()),
            ])
            .args([
                "--set",
                "vars.foxglove_port=0",
                "--set",
                "vars.wait_for_viewer_s=120",
            ])
            .args([
                "--set",
                &format!("foxglove.port_file=\"{}\"", port_file.display()),
            ])
            .args(["--set", "sim.duration_s=90"])
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap(),
        log,
    };
    let live = live_client(&py, &mut run, &dir);
    let topics = &live["topics"];
    for topic in [
        "/normalize.pings/waterfall",
        "/sim.nav/fix",
        "/map.maps/grid",
        "/landmarks.landmarks/scene",
        "/sim.truth/scene",
        "/sonarflow/metrics",
    ] {
        assert!(
            topics[topic]["count"].as_u64().unwrap_or(0) > 0,
            "{topic}: {topics}"
        );
    }
    // Every topic the shipped layout shows, read as the viewers read its message paths, is
    // one the graph serves.
    for topic in layout_topics() {
        assert!(
            topics[&topic]["count"].as_u64().unwrap_or(0) > 0,
            "docs/foxglove/sss_layout.json shows `{topic}`, which has no messages: {topics}"
        );
    }
    let truth = &live["scenes"]["/sim.truth/scene"][0]["entities"];
    assert!(truth.as_array().unwrap().len() > 10, "{truth}");
    let scores = live["json"]["/evaluation.scores"].as_array().unwrap();
    let last = scores.last().unwrap();
    let eval: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/evaluation.json")).unwrap())
            .unwrap();
    assert_eq!(last["true_positives"], eval["true_positives"], "{last}");
    assert_eq!(last["false_positives"], eval["false_positives"]);
    assert!((last["recall"].as_f64().unwrap() - eval["recall"].as_f64().unwrap()).abs() < 1e-12);
}

/// Every message type's JSON channel (what `sink.foxglove` sends for a type it has no Foxglove
/// schema for, such as `RunningScore`) has a schema in the subset Foxglove's and Lichtblick's
/// reader takes: no `$ref`, no list of types, no `anyOf`. (Lichtblick failed the
/// `/evaluation.scores` channel on the derived schema: "Unsupported type undefined for time".)
#[test]
fn every_message_type_has_a_json_schema_the_viewers_read() {
    use sonarflow_operators::sinks::foxglove::json_schema::{check_viewer_subset, for_viewer};
    let types = sonarflow::registry().message_types();
    assert!(types.len() > 20, "only {} message types", types.len());
    let mut derived_outside = 0;
    for (name, ty) in types {
        let derived = ty.schema().as_value().clone();
        if check_viewer_subset(&derived).is_err() {
            derived_outside += 1;
        }
        let v = for_viewer(&derived);
        check_viewer_subset(&v).unwrap_or_else(|e| panic!("{name}: {e}\n{v}"));
    }
    println!("{derived_outside} derived schemas were outside the viewers' subset");
    assert!(derived_outside > 0, "the check found nothing to fix");
}

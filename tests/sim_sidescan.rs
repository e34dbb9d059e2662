//! The side-scan simulator: determinism, blind zone geometry, echo and shadow on objects.

mod common;

use sonarflow_operators::msg::LandmarkClass;
use sonarflow_operators::sim::path::PathConfig;
use sonarflow_operators::sim::seabed::SeabedObject;
use sonarflow_operators::sim::sidescan::{SideScanSim, SimConfig};

fn calm(objects: Vec<SeabedObject>) -> SimConfig {
    let mut c = SimConfig::default();
    c.objects.count = 0;
    c.objects.list = objects;
    c.vehicle.roll_amplitude_deg = 0.0;
    c.vehicle.pitch_amplitude_deg = 0.0;
    c.vehicle.yaw_amplitude_deg = 0.0;
    c.vehicle.attitude_noise_deg = 0.0;
    c.seabed.slope_east = 0.0;
    c.seabed.patch_contrast = 0.0;
    c.path = PathConfig::Waypoints {
        points: vec![[0.0, 0.0], [60.0, 0.0]],
    };
    c
}

fn mean(v: &[f32]) -> f64 {
    v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64
}

#[test]
fn same_seed_gives_identical_pings() {
    let mut a = SideScanSim::new(SimConfig::default()).unwrap();
    let mut b = SideScanSim::new(SimConfig::default()).unwrap();
    for k in 0..30 {
        let (pa, pb) = (a.ping(k), b.ping(k));
        assert!(pa.ping == pb.ping, "ping {k} differs");
        assert!(pa.dead_reckoning == pb.dead_reckoning);
    }
    assert_eq!(a.truth(), b.truth());
    let mut c = SideScanSim::new(SimConfig {
        seed: 2,
        ..SimConfig::default()
    })
    .unwrap();
    assert!(c.ping(5).ping.starboard != a.ping(5).ping.starboard);
}

#[test]
fn blind_zone_ends_at_the_first_bottom_return_of_eq_1() {
    let cfg = calm(Vec::new());
    let (alt, beta, alpha_v) = (
        cfg.vehicle.altitude_m,
        cfg.sonar.mounting_angle_deg,
        cfg.sonar.vertical_opening_deg,
    );
    let bin = cfg.sonar.range_m / cfg.sonar.bins as f64;
    let mut sim = SideScanSim::new(cfg).unwrap();
    // eq. (1) with zero roll: r_fbr = h / sin(β + α_v / 2).
    let r_fbr = alt / (beta + alpha_v / 2.0).to_radians().sin();
    let k_fbr = (r_fbr / bin) as usize;
    let water = (alt / bin) as usize;
    let mut before = 0.0;
    let mut after = 0.0;
    let n = 20;
    for k in 0..n {
        let p = sim.ping(k).ping;
        for side in [&p.port, &p.starboard] {
            // Between the altitude and the first bottom return: only the side lobes see ground.
            before += mean(&side[water + 5..water + 20]);
            after += mean(&side[k_fbr + 20..k_fbr + 60]);
        }
    }
    // Bins nearer than the altitude see only water: noise.
    let p = sim.ping(0).ping;
    assert!(
        mean(&p.starboard[..water - 5]) < 200.0,
        "water column {}",
        mean(&p.starboard[..water - 5])
    );
    assert!(
        after > 4.0 * before,
        "seabed {after} vs blind zone {before}"
    );
}

#[test]
fn an_elevated_object_echoes_then_shadows_and_a_hole_the_reverse() {
    // An object 16 m to starboard of the track at north 30 m (the track runs north on east 0).
    for class in [LandmarkClass::Elevated, LandmarkClass::Lowered] {
        let obj = SeabedObject {
            north_m: 30.0,
            east_m: 16.0,
            class,
            height_m: 1.0,
            radius_m: 1.2,
        };
        let cfg = calm(vec![obj.clone()]);
        let bin = cfg.sonar.range_m / cfg.sonar.bins as f64;
        let alt = cfg.vehicle.altitude_m;
        let rate = cfg.sonar.ping_rate_hz;
        let speed = cfg.vehicle.speed_m_s;
        let mut with = SideScanSim::new(cfg).unwrap();
        let mut without = SideScanSim::new(calm(Vec::new())).unwrap();
        let k = (30.0 / speed * rate) as u64;
        // Average a few pings over the object, in slant-range bins.
        let (mut a, mut b) = (vec![0.0f64; 1000], vec![0.0f64; 1000]);
        for dk in 0..5 {
            let pa = with.ping(k + dk).ping;
            let pb = without.ping(k + dk).ping;
            for i in 0..1000 {
                a[i] += pa.starboard[i] as f64;
                b[i] += pb.starboard[i] as f64;
            }
        }
        let slant = |g: f64| ((g * g + alt * alt).sqrt() / bin) as usize;
        // Slant-range bin of a point at ground range g, `below` metres below the seabed.
        let slant_at = |g: f64, below: f64| ((g * g + (alt + below).powi(2)).sqrt() / bin) as usize;
        let top = ((16.0f64.powi(2) + (alt - 1.0).powi(2)).sqrt() / bin) as usize;
        let near = match class {
            // The face towards the sonar: from its foot to its top.
            LandmarkClass::Elevated => slant(16.0 - 1.2)..top,
            // The near slope of a hole faces away from the sonar.
            LandmarkClass::Lowered => slant_at(14.9, 0.1)..slant_at(15.9, 0.95),
        };
        // Shadow of a 1 m object at 16 m seen from 10 m up: to 16 · 10 / 9 = 17.8 m.
        let behind = slant(16.4)..slant(17.6);
        let ratio = |r: std::ops::Range<usize>| {
            let s: f64 = r.clone().map(|i| a[i]).sum();
            let t: f64 = r.map(|i| b[i]).sum();
            s / t
        };
        let (front, back) = (ratio(near), ratio(behind));
        match class {
            LandmarkClass::Elevated => {
                assert!(
                    front > 1.3,
                    "elevated: echo on the near face, ratio {front}"
                );
                assert!(back < 0.4, "elevated: shadow behind, ratio {back}");
            }
            LandmarkClass::Lowered => {
                assert!(
                    front < 0.6,
                    "lowered: shadow on the near slope, ratio {front}"
                );
                let far_wall = slant_at(16.4, 0.89)..slant_at(17.1, 0.13);
                let wall = ratio(far_wall);
                assert!(wall > 1.2, "lowered: echo on the far wall, ratio {wall}");
            }
        }
        assert_eq!(with.truth().landmarks.len(), 1);
        assert_eq!(with.truth().landmarks[0].class, class);
    }
}

#[test]
fn random_objects_lie_inside_the_swaths() {
    let sim = SideScanSim::new(SimConfig::default()).unwrap();
    let truth = sim.truth();
    assert_eq!(truth.landmarks.len(), 24);
    assert!(truth
        .landmarks
        .iter()
        .any(|l| l.class == LandmarkClass::Lowered));
    for l in &truth.landmarks {
        // Lines run north along east = 0 and east = 50, 0..120 m.
        let d = l.east_m.abs().min((l.east_m - 50.0).abs());
        assert!(
            d > 7.0 && d < 27.0,
            "landmark {} at {} m from the track",
            l.id,
            d
        );
        assert!(
            l.north_m > 0.0 && l.north_m < 120.0,
            "landmark {} beyond the lines",
            l.id
        );
    }
}

#[test]
fn object_density_scales_the_count() {
    let mut c = SimConfig::default();
    c.objects.density_per_1000_m2 = Some(1.0);
    let sim = SideScanSim::new(c).unwrap();
    // Path 2 × 120 m + turn ≈ 319 m; usable swath 2 × (26.1 − 7.0 − 7) m: about 7.7 objects/1000 m².
    let n = sim.truth().landmarks.len();
    assert!((6..=9).contains(&n), "{n} objects");
}

#[test]
fn nav_smoothing_passes_every_ping_on() {
    let text = r#"
        [nodes.sim]
        operator = "source.sim.sidescan"
        duration_s = 20.0
        rate = "max"
        [nodes.smooth]
        operator = "sss.nav_smooth"
        inputs.pings = "sim.pings"
        [nodes.out]
        operator = "util.null"
        inputs.in = "smooth.pings"
        [nodes.rest]
        operator = "util.null"
        inputs.in = ["sim.nav", "sim.nav_dr", "sim.truth"]
    "#;
    let report = common::run_graph_text(text);
    assert!(report.ok(), "{:?}", report.failures);
    let node = report.nodes.iter().find(|n| n.node == "smooth").unwrap();
    assert!(node.messages_in > 200, "{} pings", node.messages_in);
    assert_eq!(node.messages_in, node.messages_out);
    assert_eq!(node.out_of_order, 0);
}

/// Parameters that made the simulator spin at 100 % forever (a NaN or infinite path) or abort
/// on allocation (4e9 bins, 1e8 objects, 1e9 lines) are refused by `check`, at once, naming
/// the key.
#[test]
fn impossible_simulator_parameters_are_refused_by_name() {
    let bin = env!("CARGO_BIN_EXE_sonarflow");
    let graph = |sim: &str| {
        format!(
            "[nodes.sim]\noperator = \"source.sim.sidescan\"\n{sim}\n[nodes.rest]\noperator = \"util.null\"\ninputs.in = [\"sim.pings\", \"sim.nav\", \"sim.nav_dr\", \"sim.truth\"]\n"
        )
    };
    let cases = [
        (
            "path = { kind = \"lawnmower\", line_length_m = nan }",
            "line_length_m",
        ),
        (
            "path = { kind = \"lawnmower\", line_length_m = inf }",
            "line_length_m",
        ),
        (
            "path = { kind = \"lawnmower\", lines = 1000000000 }",
            "lines",
        ),
        (
            "path = { kind = \"waypoints\", points = [[0.0, 0.0], [nan, 1.0]] }",
            "waypoints",
        ),
        ("sonar = { bins = 4000000000 }", "sonar.bins"),
        ("objects = { count = 100000000 }", "objects.count"),
        ("vehicle = { roll_period_s = 0.0 }", "vehicle.roll_period_s"),
    ];
    let dir = common::Scratch::new("simparams");
    std::fs::create_dir_all(&dir).unwrap();
    for (k, (sim, key)) in cases.iter().enumerate() {
        let file = dir.join(format!("case{k}.toml"));
        std::fs::write(&file, graph(sim)).unwrap();
        let out = std::process::Command::new(bin)
            .arg("check")
            .arg(&file)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{sim}: {err}");
        assert!(
            err.contains(key),
            "{sim}: the diagnostic names `{key}`:\n{err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A sink whose output cannot be written fails the run at its start: the survey is not run
/// first (a full run of this graph simulates thousands of pings), the run exits 1 and names
/// the path.
#[test]
fn a_bad_output_path_fails_the_run_before_the_survey() {
    let dir = common::Scratch::new("badout");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("a-file");
    std::fs::write(&file, "not a folder").unwrap();
    let metrics = dir.join("metrics.json");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["run", "graphs/sss_landmarks.toml", "--quiet", "--set"])
        .arg(format!("vars.out={}", file.join("out").display()))
        .arg("--metrics-json")
        .arg(&metrics)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("cannot create") && err.contains("a-file"),
        "{err}"
    );
    assert!(err.contains("sink.png"), "{err}");
    let m: serde_json::Value = serde_json::from_slice(&std::fs::read(&metrics).unwrap()).unwrap();
    let sim = m["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|n| n["node"] == "sim")
        .unwrap();
    let sent = sim["messages_out"].as_u64().unwrap();
    assert!(
        sent < 500,
        "the simulator sent {sent} messages before the run failed"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// An evaluation without ground truth (as a topside that joined after the simulator's
/// once-only truth gets) says so instead of printing P 0 and NaN silently.
#[test]
fn an_evaluation_without_ground_truth_warns() {
    let dir = common::Scratch::new("notruth");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["run", "graphs/sss_landmarks.toml", "--quiet"])
        .args(["--set", "sim.objects.count=0", "--set", "sim.duration_s=30"])
        .arg("--set")
        .arg(format!("vars.out={}", dir.display()))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("no ground-truth landmark arrived"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The landmark files and the per-batch map images are written as results arrive: a run
/// killed part way (SIGKILL, as a crash or a pulled power lead would end it) leaves a CSV with
/// the rows found so far, a GeoJSON that is a whole FeatureCollection and the first batches'
/// images. Before, all were written at the end only.
#[test]
fn landmark_files_written_as_landmarks_arrive_survive_a_killed_run() {
    use std::os::unix::process::ExitStatusExt;
    let out = common::Scratch::new("killed");
    let _ = std::fs::remove_dir_all(&out);
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .args(["run", "graphs/sss_landmarks.toml", "--quiet", "--set"])
        .arg(format!("vars.out=\"{}\"", out.display()))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let csv = out.join("landmarks.csv");
    let t0 = std::time::Instant::now();
    // Two landmark rows (and the header) and the first map's image are enough; the survey
    // has about 24 landmarks and 50 maps.
    let first_map = out.join("map_000.png");
    while std::fs::read_to_string(&csv).map_or(0, |s| s.lines().count()) < 3 || !first_map.exists()
    {
        assert!(
            t0.elapsed().as_secs() < 120,
            "no landmark rows in {}",
            csv.display()
        );
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the run ended ({status}) before its landmarks were seen");
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert_eq!(
        status.signal(),
        Some(9),
        "the run was not killed part way: {status}"
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("id,time_utc,class,"), "{text}");
    // The GeoJSON is rewritten whole (a temporary file renamed over it): it always parses.
    let geojson = std::fs::read_to_string(out.join("landmarks.geojson")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&geojson).unwrap();
    assert_eq!(v["type"], "FeatureCollection");
    assert!(v["features"].as_array().is_some());
    // The first batch's map image was written when its map came, not at the end.
    let first = image::open(&first_map).expect("map_000.png written part way");
    assert!(first.width() > 100 && first.height() > 100);
}

/// A waterfall holds at most `max_samples` samples: a 100 s survey (1 200 pings of 2 × 1 000
/// bins, 2.4 M samples) into a 500 000-sample waterfall keeps every fourth or eighth ping, and
/// its image still spans the whole survey (before, every ping was held to the end).
#[test]
fn a_waterfall_of_a_long_log_is_bounded_and_spans_the_run() {
    let dir = common::Scratch::new("wf");
    let png = dir.join("waterfall.png");
    let report = common::run_graph_text(&format!(
        r#"
        [nodes.sim]
        operator = "source.sim.sidescan"
        duration_s = 100.0
        rate = "max"
        [nodes.w]
        operator = "sink.waterfall"
        path = "{}"
        max_samples = 500000
        save_every_s = 0
        figure = false
        inputs.pings = "sim.pings"
        [nodes.rest]
        operator = "util.null"
        inputs.in = ["sim.nav", "sim.nav_dr", "sim.truth"]
        "#,
        png.display()
    ));
    assert!(report.ok(), "{}", report.table());
    let pings = report.edge("w.pings").unwrap().delivered;
    assert!(pings >= 1190, "{pings} pings");
    let img = image::open(&png).unwrap();
    assert_eq!(img.width(), 2000);
    let rows = img.height() as u64;
    assert!(rows * 2000 <= 500_000, "{rows} rows held");
    // One row per `every` pings, every a power of two: the rows cover all pings.
    let every = pings.div_ceil(rows);
    assert!(every.is_power_of_two() && every >= 4, "one ping in {every}");
    assert!(rows * every >= pings && (rows - 1) * every < pings);
    assert!(!dir.join("waterfall.png.part").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The waterfall is rewritten while pings arrive: a run killed part way leaves a whole PNG
/// (written to a temporary file and renamed), not nothing.
#[test]
fn a_waterfall_survives_a_killed_run() {
    use std::os::unix::process::ExitStatusExt;
    let dir = common::Scratch::new("wf-kill");
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("waterfall.png");
    let graph = dir.join("g.toml");
    std::fs::write(
        &graph,
        "[nodes.sim]\noperator = \"source.sim.sidescan\"\nduration_s = 36000.0\nrate = \"max\"\n\
         [nodes.w]\noperator = \"sink.waterfall\"\npath = \"waterfall.png\"\nsave_every_s = 0.2\n\
         inputs.pings = \"sim.pings\"\n\
         [nodes.rest]\noperator = \"util.null\"\ninputs.in = [\"sim.nav\", \"sim.nav_dr\", \"sim.truth\"]\n",
    )
    .unwrap();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .args(["run", "--quiet"])
        .arg(&graph)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while !png.exists() {
        assert!(
            t0.elapsed().as_secs() < 120,
            "no waterfall written part way"
        );
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the run ended ({status}) before its waterfall was seen");
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.signal(), Some(9), "not killed part way: {status}");
    let img = image::open(&png).expect("a whole PNG");
    // The figure: a 1 600-pixel raster (both sides) and its axes.
    assert!(img.width() > 1600, "{}", img.width());
    assert!(img.height() > 100);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `sink.geojson` writes each landmark once, however many overlapping batches saw it: the
/// sightings merged as `eval.landmarks` merges them (within 1.5 m), each listed in the
/// feature's `sightings`, while the CSV keeps a row per sighting. Before, the GeoJSON had a
/// feature per sighting (10 features for 5 landmarks on the Iver2 log).
#[test]
fn the_geojson_has_one_feature_per_landmark_with_its_sightings() {
    let out = common::Scratch::new("geojson");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .args(["run", "graphs/sss_landmarks.toml", "--quiet", "--set"])
        .arg(format!("vars.out=\"{}\"", out.display()))
        .args(["--set", "sim.duration_s=80"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let csv = std::fs::read_to_string(out.join("landmarks.csv")).unwrap();
    let rows = csv.lines().count() - 1;
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("landmarks.geojson")).unwrap())
            .unwrap();
    let features = v["features"].as_array().unwrap();
    let at = |f: &serde_json::Value| {
        let p = &f["properties"];
        (
            p["north_m"].as_f64().unwrap(),
            p["east_m"].as_f64().unwrap(),
        )
    };
    let sightings: usize = (features.iter())
        .map(|f| f["properties"]["sightings"].as_array().unwrap().len())
        .sum();
    assert_eq!(sightings, rows, "every CSV row is one feature's sighting");
    assert!(
        features.len() < rows,
        "{} features for {rows} sightings",
        features.len()
    );
    for (i, a) in features.iter().enumerate() {
        for b in &features[i + 1..] {
            let ((n1, e1), (n2, e2)) = (at(a), at(b));
            assert!((n1 - n2).hypot(e1 - e2) >= 1.5, "two features within 1.5 m");
        }
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// The mosaic opens in GIS where the survey was: GDAL (through rasterio, as QGIS reads it)
/// finds the projection (the local tangent plane: orthographic, centred on the simulator's
/// origin, 63.44 N 10.40 E), the pixel size, and bounds that hold every landmark; each
/// landmark's WGS84 position from the GeoJSON, which GDAL projects, lands within one cell of
/// its north/east and on the pixel it is drawn around.
#[test]
fn the_mosaic_is_placed_on_the_earth_for_gdal() {
    let Ok(python) = std::env::var("SONARFLOW_PYTHON") else {
        println!("skipping: SONARFLOW_PYTHON is not set (.ci/run sets it to a venv with rasterio)");
        return;
    };
    let out = common::Scratch::new("georef");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .args(["run", "graphs/sss_landmarks.toml", "--quiet", "--set"])
        .arg(format!("vars.out=\"{}\"", out.display()))
        .args(["--set", "sim.duration_s=80"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    for ext in ["pgw", "prj", "png.aux.xml"] {
        assert!(
            out.join(format!("mosaic.{ext}")).exists(),
            "no mosaic.{ext}"
        );
    }
    let py = std::process::Command::new(python)
        .arg("tests/python/read_georef.py")
        .arg(out.join("mosaic.png"))
        .arg(out.join("landmarks.geojson"))
        .output()
        .unwrap();
    assert!(
        py.status.success(),
        "{}",
        String::from_utf8_lossy(&py.stderr)
    );
    let g: serde_json::Value = serde_json::from_slice(&py.stdout).unwrap();
    assert_eq!(g["proj"], "ortho");
    assert!(
        (g["lat_0"].as_f64().unwrap() - 63.44).abs() < 1e-7,
        "{}",
        g["lat_0"]
    );
    assert!(
        (g["lon_0"].as_f64().unwrap() - 10.40).abs() < 1e-7,
        "{}",
        g["lon_0"]
    );
    let res = g["res"][0].as_f64().unwrap();
    assert!((res - 0.1).abs() < 1e-9 && (g["res"][1].as_f64().unwrap() - 0.1).abs() < 1e-9);
    let b: Vec<f64> = (0..4).map(|i| g["bounds"][i].as_f64().unwrap()).collect();
    let (w, h) = (g["width"].as_f64().unwrap(), g["height"].as_f64().unwrap());
    assert!(((b[2] - b[0]) - w * res).abs() < 1e-6 && ((b[3] - b[1]) - h * res).abs() < 1e-6);
    let landmarks = g["landmarks"].as_array().unwrap();
    assert!(landmarks.len() >= 3, "{} landmarks", landmarks.len());
    let image = image::open(out.join("mosaic.png")).unwrap().into_rgb8();
    for l in landmarks {
        let f = |k: &str| l[k].as_f64().unwrap();
        let err = (f("x") - f("east_m")).hypot(f("y") - f("north_m"));
        assert!(
            err < res,
            "GDAL puts a landmark {err} m from its position: {l}"
        );
        assert!(b[0] <= f("x") && f("x") <= b[2] && b[1] <= f("y") && f("y") <= b[3]);
        // Its circle (red or cyan) is drawn around the pixel GDAL finds for it.
        let (r, c) = (f("row") as i64, f("col") as i64);
        let ringed = (-40..=40).any(|dr: i64| {
            (-40..=40).any(|dc: i64| {
                let (y, x) = (r + dr, c + dc);
                let ok =
                    y >= 0 && x >= 0 && (y as u32) < image.height() && (x as u32) < image.width();
                ok && {
                    let p = image.get_pixel(x as u32, y as u32).0;
                    p == [230, 40, 40] || p == [40, 210, 230]
                }
            })
        });
        assert!(ringed, "no landmark circle near row {r}, col {c}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

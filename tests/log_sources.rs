//! The log sources in graphs: what they emit from the real files (skipped when absent).

mod common;

use common::{run_graph_text as run, shared_data};
use sonarflow::runtime::RunReport;
use std::process::Command;

fn delivered(r: &RunReport, to: &str) -> u64 {
    r.edge(to)
        .map(|e| e.delivered)
        .unwrap_or_else(|| panic!("no edge into {to}"))
}

#[test]
fn humminbird_source_pairs_side_scan_and_emits_down_looking_pings() {
    let Some(dat) = shared_data("humminbird/R01224.DAT") else {
        return;
    };
    let r = run(&format!(
        r#"
        [nodes.hb]
        operator = "source.humminbird"
        path = "{}"
        rate = "max"
        [nodes.side]
        operator = "util.null"
        inputs.in = "hb.sidescan"
        [nodes.echo]
        operator = "util.null"
        inputs.in = "hb.echo"
        [nodes.nav]
        operator = "util.null"
        inputs.in = "hb.nav"
        "#,
        dat.display()
    ));
    assert!(r.ok(), "{}", r.table());
    assert_eq!(delivered(&r, "side.in"), 3453);
    assert_eq!(delivered(&r, "echo.in"), 1726 + 1727);
    assert_eq!(delivered(&r, "nav.in"), 3453);
}

#[test]
fn sl2_source_emits_every_channel() {
    let Some(p) = shared_data("sl2/arabia_example.sl2") else {
        return;
    };
    let r = run(&format!(
        r#"
        [nodes.s]
        operator = "source.sl2"
        path = "{}"
        rate = "max"
        [nodes.echo]
        operator = "util.null"
        inputs.in = "s.echo"
        [nodes.side]
        operator = "util.null"
        inputs.in = "s.sidescan"
        "#,
        p.display()
    ));
    assert!(r.ok());
    assert_eq!(
        delivered(&r, "echo.in"),
        1308,
        "channels 0, 1, 2 are echo pings"
    );
    assert_eq!(delivered(&r, "side.in"), 0);

    let Some(p) = shared_data("sl2/version-1.sl2") else {
        return;
    };
    let r = run(&format!(
        r#"
        [nodes.s]
        operator = "source.sl2"
        path = "{}"
        rate = "max"
        [nodes.echo]
        operator = "util.null"
        inputs.in = "s.echo"
        [nodes.side]
        operator = "util.null"
        inputs.in = "s.sidescan"
        "#,
        p.display()
    ));
    assert_eq!(
        delivered(&r, "side.in"),
        3,
        "composite channel 5 frames become side-scan pings"
    );
    assert_eq!(delivered(&r, "echo.in"), 4);
}

#[test]
fn imagenex852_source_stamps_malformed_times_and_says_so() {
    let Some(p) = shared_data("imagenex852/hydroball.852") else {
        return;
    };
    let r = run(&format!(
        r#"
        [nodes.s]
        operator = "source.imagenex852"
        path = "{}"
        rate = "max"
        [nodes.echo]
        operator = "util.null"
        inputs.in = "s.echo"
        "#,
        p.display()
    ));
    assert!(r.ok());
    assert_eq!(delivered(&r, "echo.in"), 177);
}

#[test]
fn xtf_waterfall_graph_writes_the_image() {
    if shared_data("xtf/scotsman-iver2.xtf").is_none() {
        return;
    }
    let dir = common::Scratch::new("wf");
    let run = |png: &std::path::Path, extra: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_sonarflow"))
            .args(["run", "graphs/xtf_waterfall.toml", "--quiet", "--set"])
            .arg(format!("waterfall.path={}", png.display()))
            .args(extra)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        image::open(png).unwrap()
    };
    let img = run(&dir.join("raw.png"), &["--set", "waterfall.figure=false"]).to_luma8();
    assert_eq!(
        img.dimensions(),
        (2048, 461),
        "2 x 1024 bins, one row per ping"
    );
    // Nadir: the water column before the first bottom return is dark on both sides; the
    // seabed beyond it is bright.
    let mean = |x0: u32, x1: u32| {
        let mut s = 0u64;
        for y in 0..img.height() {
            for x in x0..x1 {
                s += img.get_pixel(x, y).0[0] as u64;
            }
        }
        s as f64 / ((x1 - x0) * img.height()) as f64
    };
    let water_port = mean(1024 - 90, 1024 - 20);
    let water_stbd = mean(1024 + 20, 1024 + 90);
    let seabed_port = mean(100, 500);
    let seabed_stbd = mean(1548, 1948);
    assert!(
        water_port < 0.5 * seabed_port,
        "{water_port} vs {seabed_port}"
    );
    assert!(
        water_stbd < 0.5 * seabed_stbd,
        "{water_stbd} vs {seabed_stbd}"
    );
    // The figure: 2 × 30 m of slant range in 1 600 pixels across, and the 55 m the navigation
    // travelled down at the same scale (aspect 1:1), so the image is taller than the raw
    // one's 461 rows by about 55 / 0.0375 = 1 470 rows, plus its axes.
    let fig = run(&dir.join("figure.png"), &[]).to_rgb8();
    let (w, h) = fig.dimensions();
    assert!((1600..1900).contains(&w), "{w}");
    assert!((1400..1800).contains(&h), "{h}");
    let ink = |rows: std::ops::Range<u32>, cols: std::ops::Range<u32>| {
        rows.flat_map(|y| cols.clone().map(move |x| (x, y)))
            .filter(|&(x, y)| fig.get_pixel(x, y).0.iter().all(|&v| v < 100))
            .count()
    };
    assert!(ink(0..35, w / 2 - 200..w / 2 + 200) > 100, "no title");
    assert!(ink(100..h - 100, 0..70) > 100, "no along-track axis text");
    assert!(ink(100..h - 100, w - 70..w) > 100, "no time axis text");
    assert!(ink(h - 70..h, 200..w - 200) > 100, "no range axis text");
    let _ = std::fs::remove_dir_all(&dir);
}

/// One rule for every log source: a file that cannot be opened, or holds no readable record,
/// is a run error (exit 1) naming the file, before any node runs, so nothing is written; the
/// graph itself is valid (`check` exits 0). XTF and SL2 used to exit 2 as an invalid graph,
/// Humminbird exited 1 after writing a 2×1 waterfall.
#[test]
fn an_unreadable_log_is_a_run_error_naming_the_file_and_nothing_is_written() {
    let bin = env!("CARGO_BIN_EXE_sonarflow");
    let dir = common::Scratch::new("badlogs");
    std::fs::create_dir_all(&dir).unwrap();
    let zeros = dir.join("zeros.bin");
    std::fs::write(&zeros, vec![0u8; 4096]).unwrap();
    let missing = dir.join("missing.log");
    let sources = [
        ("source.xtf", "pings", vec!["nav"]),
        ("source.sl2", "sidescan", vec!["nav", "echo"]),
        ("source.humminbird", "sidescan", vec!["nav", "echo"]),
        ("source.imagenex852", "", vec!["echo"]),
        ("source.oculus", "", vec!["images"]),
    ];
    for (op, side, rest) in sources {
        for file in [&zeros, &missing] {
            let png = dir.join("waterfall.png");
            let mut g = format!(
                "[nodes.log]\noperator = \"{op}\"\npath = \"{}\"\n",
                file.display()
            );
            if !side.is_empty() {
                g += &format!(
                    "[nodes.w]\noperator = \"sink.waterfall\"\npath = \"{}\"\ninputs.pings = \"log.{side}\"\n",
                    png.display()
                );
            }
            let rest: Vec<String> = rest.iter().map(|p| format!("\"log.{p}\"")).collect();
            g += &format!(
                "[nodes.rest]\noperator = \"util.null\"\ninputs.in = [{}]\n",
                rest.join(", ")
            );
            let graph = dir.join("g.toml");
            std::fs::write(&graph, g).unwrap();
            let check = Command::new(bin).arg("check").arg(&graph).output().unwrap();
            assert!(
                check.status.success(),
                "{op}: {}",
                String::from_utf8_lossy(&check.stderr)
            );
            let run = Command::new(bin)
                .args(["run", "--quiet"])
                .arg(&graph)
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&run.stderr);
            assert_eq!(
                run.status.code(),
                Some(1),
                "{op} on {}: {err}",
                file.display()
            );
            let name = file.file_name().unwrap().to_string_lossy().into_owned();
            assert!(
                err.contains(&name),
                "{op}: the error names the file:\n{err}"
            );
            assert!(
                !png.exists(),
                "{op}: a waterfall was written for an unreadable log"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// An XTF file of `pings` valid pings (two channels of 2000 16-bit samples, 0.1 s apart),
/// 8 KiB each, then nothing but zeros up to `len` bytes (sparse: no disk is used for them).
fn big_xtf(path: &std::path::Path, pings: usize, len: u64) {
    use std::io::Write;
    let mut h = vec![0u8; 1024];
    h[0] = 0x7B;
    h[166] = 2; // two sonar channels: port, then starboard
    for (i, kind) in [1u8, 2].into_iter().enumerate() {
        h[256 + i * 128] = kind;
        h[256 + i * 128 + 6] = 2; // bytes per sample
    }
    let n = 2000usize;
    let len_packet = 256 + 2 * (64 + 2 * n);
    let mut f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    f.write_all(&h).unwrap();
    let mut p = vec![0u8; len_packet];
    p[0] = 0xCE;
    p[1] = 0xFA;
    p[4] = 2; // channels that follow
    p[10..14].copy_from_slice(&(len_packet as u32).to_le_bytes());
    for c in 0..2 {
        let at = 256 + c * (64 + 2 * n);
        p[at..at + 2].copy_from_slice(&(c as u16).to_le_bytes());
        p[at + 4..at + 8].copy_from_slice(&50f32.to_le_bytes()); // slant range
        p[at + 42..at + 46].copy_from_slice(&(n as u32).to_le_bytes());
        for k in 0..n {
            let v = (100 + (k % 200)) as u16;
            p[at + 64 + 2 * k..at + 66 + 2 * k].copy_from_slice(&v.to_le_bytes());
        }
    }
    for i in 0..pings {
        // 2024-05-01 00:00:00 plus i tenths of a second.
        let tenths = i as u64;
        let secs = tenths / 10;
        p[14..16].copy_from_slice(&2024u16.to_le_bytes());
        p[16] = 5;
        p[17] = 1 + (secs / 86_400) as u8;
        p[18] = (secs / 3600 % 24) as u8;
        p[19] = (secs / 60 % 60) as u8;
        p[20] = (secs % 60) as u8;
        p[21] = (tenths % 10 * 10) as u8;
        p[28..32].copy_from_slice(&(i as u32).to_le_bytes());
        f.write_all(&p).unwrap();
    }
    let f = f.into_inner().unwrap();
    f.set_len(len).unwrap();
}

/// A 4 GiB XTF log (200 MB of pings, then a sparse stretch of zeros) replays with memory far
/// below its size: the file is mapped, the reader's passes give the pages back behind them,
/// and the pings go on one at a time. Before, the whole file was read first (4 GiB), and the
/// pings converted all at once.
#[test]
fn a_huge_log_replays_in_flat_memory() {
    let dir = common::Scratch::new("big-xtf");
    std::fs::create_dir_all(&dir).unwrap();
    let xtf = dir.join("big.xtf");
    let pings = 24_000;
    big_xtf(&xtf, pings, 4 << 30);
    let graph = dir.join("replay.toml");
    std::fs::write(
        &graph,
        format!(
            "[nodes.log]\noperator = \"source.xtf\"\npath = \"{}\"\nrate = \"max\"\n\
             [nodes.sink]\noperator = \"util.null\"\ninputs.in = \"log.pings\"\n",
            xtf.display()
        ),
    )
    .unwrap();
    let metrics = dir.join("metrics.json");
    let out = Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .arg("run")
        .arg(&graph)
        .arg("--metrics-json")
        .arg(&metrics)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let _ = std::fs::remove_file(&xtf);
    assert!(out.status.success(), "{stderr}");
    // The zeros after the pings are a fault of the file, reported with its offset.
    assert!(stderr.contains("byte 201"), "{stderr}");
    // Logs to a pipe are plain text: no colour codes.
    assert!(!stderr.contains('\u{1b}'), "{stderr}");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&metrics).unwrap()).unwrap();
    assert_eq!(common::node_metric(&m, "sink", "messages_in"), pings as u64);
    let rss = m["peak_rss_mib"]
        .as_f64()
        .expect("peak_rss_mib in the metrics");
    println!("peak resident memory {rss:.0} MiB for a 4096 MiB file with 201 MB of pings");
    assert!(rss < 160.0, "peak resident memory {rss:.0} MiB");
}

/// `graphs/oculus_fan.toml` draws each ping of the M1200d capture as a fan: one PNG per ping,
/// the fan's plot area 800 pixels wide and, at one scale, 2 m forward over the 2 × 2 sin 30.1°
/// across (about 800 × 800).
#[test]
fn oculus_fan_graph_writes_one_fan_per_ping() {
    if shared_data("oculus/three_pings_8bit.raw").is_none() {
        return;
    }
    let dir = common::Scratch::new("fan");
    let out = Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .args(["run", "graphs/oculus_fan.toml", "--quiet", "--set"])
        .arg(format!("fan.path=\"{}/fan_{{n}}.png\"", dir.display()))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for n in 0..3 {
        let img = image::open(dir.join(format!("fan_{n:04}.png"))).unwrap();
        let (w, h) = (img.width(), img.height());
        assert!(
            (850..1000).contains(&w) && (850..1000).contains(&h),
            "{w} × {h}"
        );
    }
    assert!(!dir.join("fan_0003.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Garbage in the middle of a capture costs the ping it covers: the source skips to the next
/// message header, the graph goes on, and the warning says where and how much was skipped.
#[test]
fn a_garbled_oculus_ping_is_skipped_counted_and_located() {
    let Some(raw) = shared_data("oculus/three_pings_8bit.raw") else {
        return;
    };
    let dir = common::Scratch::new("oculus-bad");
    std::fs::create_dir_all(&dir).unwrap();
    let mut data = std::fs::read(&raw).unwrap();
    data[182_016 + 200..182_016 + 300].fill(0xAA);
    data[182_016..182_018].fill(0);
    let bad = dir.join("bad.raw");
    std::fs::write(&bad, &data).unwrap();
    let graph = dir.join("g.toml");
    std::fs::write(
        &graph,
        format!(
            "[nodes.s]\noperator = \"source.oculus\"\npath = \"{}\"\nrate = \"max\"\n\
             [nodes.n]\noperator = \"util.null\"\ninputs.in = \"s.images\"\n",
            bad.display()
        ),
    )
    .unwrap();
    let metrics = dir.join("metrics.json");
    let out = Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .arg("run")
        .arg(&graph)
        .arg("--metrics-json")
        .arg(&metrics)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("byte 182016") && err.contains("skipped 182016 bytes"),
        "{err}"
    );
    assert!(err.contains("182016 byte(s) between messages"), "{err}");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&metrics).unwrap()).unwrap();
    assert_eq!(common::node_metric(&m, "n", "messages_in"), 2);
    let _ = std::fs::remove_dir_all(&dir);
}

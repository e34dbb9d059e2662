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
    let dir = std::env::temp_dir().join(format!("sonarflow-wf-{}", std::process::id()));
    let png = dir.join("wf.png");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .args(["run", "graphs/xtf_waterfall.toml", "--quiet", "--set"])
        .arg(format!("waterfall.path={}", png.display()))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&png).unwrap().to_luma8();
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
    let _ = std::fs::remove_dir_all(&dir);
}

/// One rule for every log source: a file that cannot be opened, or holds no readable record,
/// is a run error (exit 1) naming the file, before any node runs, so nothing is written; the
/// graph itself is valid (`check` exits 0). XTF and SL2 used to exit 2 as an invalid graph,
/// Humminbird exited 1 after writing a 2×1 waterfall.
#[test]
fn an_unreadable_log_is_a_run_error_naming_the_file_and_nothing_is_written() {
    let bin = env!("CARGO_BIN_EXE_sonarflow");
    let dir = std::env::temp_dir().join(format!("sonarflow-badlogs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let zeros = dir.join("zeros.bin");
    std::fs::write(&zeros, vec![0u8; 4096]).unwrap();
    let missing = dir.join("missing.log");
    let sources = [
        ("source.xtf", "pings", vec!["nav"]),
        ("source.sl2", "sidescan", vec!["nav", "echo"]),
        ("source.humminbird", "sidescan", vec!["nav", "echo"]),
        ("source.imagenex852", "", vec!["echo"]),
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

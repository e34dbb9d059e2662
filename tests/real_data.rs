//! Every reference fact of `../shared/data/README.md` for the XTF, Humminbird, SL2, Imagenex
//! 852 and Oculus files, reproduced by our readers (and by `sonarflow inspect --json`). Each test skips
//! with a printed reason when the data is absent.

mod common;

use common::{close, shared_data};
use sonarflow_operators::formats::humminbird::{Recording, SonReader};
use sonarflow_operators::formats::imagenex852::Reader852;
use sonarflow_operators::formats::inspect::{inspect, Stats};
use sonarflow_operators::formats::oculus;
use sonarflow_operators::formats::sl2::Sl2Reader;
use sonarflow_operators::formats::time::iso8601;
use sonarflow_operators::formats::xtf::{ChannelRole, XtfReader, XtfRecord};
use sonarflow_operators::sources::{common::Origin, xtf::convert};
use std::collections::BTreeMap;

fn stats(v: &[f32]) -> Stats {
    Stats::of(v.iter().map(|&x| x as f64)).unwrap()
}

#[test]
fn xtf_iver2_reference_facts() {
    let Some(path) = shared_data("xtf/scotsman-iver2.xtf") else {
        return;
    };
    let data = std::fs::read(&path).unwrap();
    assert_eq!(data.len(), 2_066_304);
    let mut r = XtfReader::new("iver2", &data).unwrap();
    let h = r.header.clone();
    assert_eq!((h.sonar_channels, h.bathy_channels), (2, 0));
    assert_eq!(h.channels[0].role, ChannelRole::Port);
    assert_eq!(h.channels[1].role, ChannelRole::Starboard);
    assert!(h.channels.iter().all(|c| c.bytes_per_sample == 2));
    assert_eq!((h.system_type, h.nav_units), (1, 3));
    assert_eq!(h.recording_program, "SEASCAN");
    assert_eq!(h.sonar_name, "HDS");

    let mut pings = Vec::new();
    let mut offsets = Vec::new();
    for rec in r.by_ref() {
        match rec {
            XtfRecord::Sonar(p) => {
                offsets.push(p.offset);
                pings.push(p)
            }
            other => panic!("unexpected packet {other:?}"),
        }
    }
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    assert_eq!(pings.len(), 461);
    // Every record 4480 bytes: 1024 + 461 × 4480 = file size.
    assert!(offsets
        .iter()
        .enumerate()
        .all(|(i, &o)| o == 1024 + i as u64 * 4480));
    assert_eq!(r.offset(), 1024 + 461 * 4480);
    assert!(pings
        .iter()
        .enumerate()
        .all(|(i, p)| p.ping_number == i as u32));
    assert_eq!(iso8601(pings[0].time.unwrap()), "2013-09-10T21:13:08.000Z");
    assert_eq!(
        iso8601(pings[460].time.unwrap()),
        "2013-09-10T21:14:00.230Z"
    );
    for p in &pings {
        assert_eq!(p.channels.len(), 2);
        assert!(p.channels.iter().all(|c| c.samples.len() == 1024));
        assert!(p
            .channels
            .iter()
            .all(|c| close(c.slant_range_m, 29.983501, 1e-5)));
        assert!(p.channels.iter().all(|c| c.frequency_hz == 600e3));
        assert_eq!(p.sound_velocity_half_m_s, 750.0);
    }
    // Quirk: ping 0 has all navigation zero.
    let p0 = &pings[0];
    assert!(!p0.has_position());
    assert_eq!(
        (p0.heading_deg, p0.altitude_m, p0.sensor_depth_m),
        (0.0, 0.0, 0.0)
    );
    let p1 = &pings[1];
    assert!(close(p1.sensor_lat_deg, 48.44545, 1e-9));
    assert!(close(p1.sensor_lon_deg, -68.827935, 1e-9));
    assert!(close(p1.heading_deg, 354.18, 1e-4));
    assert!(close(p1.altitude_m, 11.45, 1e-5));
    assert!(close(p1.sensor_depth_m, 14.03, 1e-5));
    assert!(close(p1.speed_knots, 1.7101, 1e-4));
    assert!(close(p1.pitch_deg, -20.7, 1e-5));
    assert!(close(p1.roll_deg, 3.9, 1e-5));
    let last = &pings[460];
    assert!(close(last.sensor_lat_deg, 48.445863333, 1e-8));
    assert!(close(last.sensor_lon_deg, -68.828336667, 1e-8));
    assert!(close(last.heading_deg, 336.7, 1e-4));

    let port0 = stats(&p0.channels[0].samples);
    assert_eq!(
        (port0.min, port0.max, port0.sum),
        (91.0, 32767.0, 8_581_967.0)
    );
    assert!(close(port0.mean, 8380.827148, 1e-6));
    let stbd0 = stats(&p0.channels[1].samples);
    assert_eq!(
        (stbd0.min, stbd0.max, stbd0.sum),
        (113.0, 32767.0, 8_287_208.0)
    );
    assert!(close(stbd0.mean, 8092.976562, 1e-6));
    let port_last = stats(&last.channels[0].samples);
    assert_eq!((port_last.min, port_last.max), (20.0, 32767.0));
    assert!(close(port_last.mean, 8361.1416, 1e-4));

    // As pings: ping 0 is flagged (no navigation), not placed at 0,0.
    let conv = convert("iver2", &data, Origin::default(), Default::default()).unwrap();
    assert_eq!(conv.pings.len(), 461);
    assert_eq!(conv.without_nav, 1);
    assert!(conv.pings[0].nav.is_none());
    let nav1 = conv.pings[1].nav.as_ref().unwrap();
    assert!(close(nav1.north_m, 0.0, 1e-6) && close(nav1.east_m, 0.0, 1e-6));
    assert_eq!(conv.pings[1].sound_speed_m_s, 1500.0);
    assert!(close(conv.pings[1].bin_size_m, 29.983501 / 1024.0, 1e-7));
    // Port is turned so that bin 0 is nearest: the stored channel ends at nadir.
    assert_eq!(
        conv.pings[0].port[0],
        *p0.channels[0].samples.last().unwrap()
    );
}

#[test]
fn xtf_multibeam_reference_facts() {
    let Some(path) = shared_data("xtf/0009_150708_R2Testing_0001.xtf") else {
        return;
    };
    let data = std::fs::read(&path).unwrap();
    let mut r = XtfReader::new("r2", &data).unwrap();
    assert_eq!((r.header.sonar_channels, r.header.bathy_channels), (0, 1));
    let mut attitudes = Vec::new();
    let mut skipped: BTreeMap<u8, u64> = BTreeMap::new();
    for rec in r.by_ref() {
        match rec {
            XtfRecord::Attitude(a) => attitudes.push(a),
            XtfRecord::Skipped { header_type, .. } => *skipped.entry(header_type).or_default() += 1,
            XtfRecord::Position(_) => {}
            XtfRecord::Sonar(_) => panic!("no sonar pings in this file"),
        }
    }
    assert!(r.warnings.is_empty());
    assert_eq!(r.counts.get(&107), Some(&1204));
    assert_eq!(r.counts.get(&3), Some(&1203));
    assert_eq!(r.counts.get(&65), Some(&923));
    assert_eq!(
        skipped,
        BTreeMap::from([(65, 923)]),
        "type 65 skipped by its length"
    );
    assert_eq!(r.offset(), data.len());
    let a = &attitudes[0];
    assert_eq!(iso8601(a.time.unwrap()), "2015-07-08T23:52:15.908Z");
    assert!(close(a.pitch_deg, -0.70489, 1e-5));
    assert!(close(a.roll_deg, 0.21709, 1e-5));
    assert!(close(a.heave_m, -0.02779, 1e-5));
    assert!(close(a.heading_deg, 250.88026, 1e-5));
    assert_eq!(
        iso8601(attitudes.last().unwrap().time.unwrap()),
        "2015-07-08T23:53:03.988Z"
    );
}

struct Sl2Facts {
    file: &'static str,
    header: (u16, u16, u16),
    frames: usize,
    per_channel: &'static [(u16, usize)],
    samples: &'static [(u16, usize)],
    first: (u16, f64, f64, f64),
    first_stats: &'static [(u16, usize, f64, f64, f64)],
    warning: Option<&'static str>,
}

const SL2: &[Sl2Facts] = &[
    Sl2Facts {
        file: "sl2/version-1.sl2",
        header: (2, 1, 3200),
        frames: 7,
        per_channel: &[(0, 1), (2, 3), (5, 3)],
        samples: &[(0, 3072), (2, 1400), (5, 2800)],
        first: (2, 59.12407337, 12.37020544, 4.009),
        first_stats: &[
            (2, 1400, 0.0, 171.0, 80.16),
            (5, 2800, 0.0, 171.0, 0.122143),
            (0, 3072, 1.0, 234.0, 144.727214),
        ],
        warning: Some("2 trailing byte(s)"),
    },
    Sl2Facts {
        file: "sl2/arabia_example.sl2",
        header: (2, 0, 1970),
        frames: 1308,
        per_channel: &[(0, 325), (1, 330), (2, 653)],
        samples: &[(0, 1920), (1, 1920), (2, 1920)],
        first: (1, 53.23514781, 39.95904950, 2.62),
        first_stats: &[
            (1, 1920, 63.0, 232.0, 139.100521),
            (2, 1920, 0.0, 171.0, 78.426042),
            (0, 1920, 69.0, 209.0, 133.450521),
        ],
        warning: None,
    },
    Sl2Facts {
        file: "sl2/SonarLogApi_input.sl2",
        header: (2, 1, 1970),
        frames: 223,
        per_channel: &[(0, 112), (2, 111)],
        samples: &[(0, 1920), (2, 1920)],
        first: (0, 60.14903201, 32.31953089, 13.611),
        first_stats: &[
            (0, 1920, 70.0, 214.0, 117.463021),
            (2, 1920, 0.0, 171.0, 18.979167),
        ],
        warning: Some("last frame cut short: 392 of 1920"),
    },
];

#[test]
fn sl2_reference_facts() {
    for f in SL2 {
        let Some(path) = shared_data(f.file) else {
            return;
        };
        let data = std::fs::read(&path).unwrap();
        let mut r = Sl2Reader::new(f.file, &data).unwrap();
        assert_eq!(
            (r.header.format, r.header.version, r.header.block_size),
            f.header,
            "{}",
            f.file
        );
        let frames: Vec<_> = r.by_ref().collect();
        assert_eq!(frames.len(), f.frames, "{}", f.file);
        let mut per: BTreeMap<u16, usize> = BTreeMap::new();
        for fr in &frames {
            *per.entry(fr.channel).or_default() += 1;
        }
        assert_eq!(per, f.per_channel.iter().copied().collect(), "{}", f.file);
        for &(ch, n) in f.samples {
            assert!(
                frames
                    .iter()
                    .filter(|x| x.channel == ch && !x.truncated)
                    .all(|x| x.samples.len() == n),
                "{} ch{ch}",
                f.file
            );
        }
        let first = &frames[0];
        assert_eq!(first.channel, f.first.0);
        assert!(
            close(first.lat_deg, f.first.1, 1e-8),
            "{} lat {}",
            f.file,
            first.lat_deg
        );
        assert!(
            close(first.lon_deg, f.first.2, 1e-8),
            "{} lon {}",
            f.file,
            first.lon_deg
        );
        assert!(close(first.depth_ft as f64, f.first.3, 1e-3));
        for &(ch, n, min, max, mean) in f.first_stats {
            let fr = frames.iter().find(|x| x.channel == ch).unwrap();
            let s = Stats::of(fr.samples.iter().map(|&v| v as f64)).unwrap();
            assert_eq!((s.n, s.min, s.max), (n, min, max), "{} ch{ch}", f.file);
            assert!(
                close(s.mean, mean, 1e-6),
                "{} ch{ch} mean {}",
                f.file,
                s.mean
            );
        }
        match f.warning {
            Some(w) => {
                assert_eq!(r.warnings.len(), 1, "{}", f.file);
                assert!(
                    r.warnings[0].message.contains(w),
                    "{}: {:?}",
                    f.file,
                    r.warnings
                );
            }
            None => assert!(r.warnings.is_empty(), "{}: {:?}", f.file, r.warnings),
        }
    }
}

#[test]
fn humminbird_reference_facts() {
    let Some(dat) = shared_data("humminbird/R01224.DAT") else {
        return;
    };
    let rec = Recording::open(&dat).unwrap();
    assert_eq!(rec.dat.unix_time_s, 1_382_657_324);
    assert_eq!(rec.dat.file_name, "R01224.SON");
    assert_eq!(rec.dat.len, 64);
    // The folder works as well as the DAT file.
    assert_eq!(
        Recording::open(&dat.with_extension(""))
            .unwrap()
            .beams
            .len(),
        4
    );
    let expected = [
        (0, 1726, 83_000),
        (1, 1727, 200_000),
        (2, 3453, 455_000),
        (3, 3453, 455_000),
    ];
    let first_stats = [
        (1479, 22.0, 255.0, 101.204868),
        (1479, 41.0, 250.0, 104.605815),
        (1479, 55.0, 255.0, 139.775524),
        (1479, 25.0, 255.0, 111.414469),
    ];
    for ((beam, count, freq), (n, min, max, mean)) in expected.into_iter().zip(first_stats) {
        let data = std::fs::read(rec.beam_path(beam).unwrap()).unwrap();
        let mut r = SonReader::new("son", &data).unwrap();
        let pings: Vec<_> = r.by_ref().collect();
        assert!(r.warnings.is_empty(), "{:?}", r.warnings);
        assert_eq!(pings.len(), count, "B{beam:03}");
        assert_eq!(r.offset(), data.len(), "each SON file is consumed exactly");
        assert!(pings.iter().all(|p| p.frequency_hz == freq));
        let sizes: std::collections::BTreeSet<usize> =
            pings.iter().map(|p| p.samples.len()).collect();
        assert!(
            sizes.iter().all(|s| [1479, 1495, 1550].contains(s)),
            "{sizes:?}"
        );
        let s = Stats::of(pings[0].samples.iter().map(|&v| v as f64)).unwrap();
        assert_eq!((s.n, s.min, s.max), (n, min, max));
        assert!(close(s.mean, mean, 1e-6), "B{beam:03} mean {}", s.mean);
        if beam == 2 {
            let (lat, lon) = pings[0].lat_lon();
            assert!(close(lat, 36.87880830182454, 1e-9), "{lat}");
            assert!(close(lon, -111.51425857685778, 1e-9), "{lon}");
            assert!(close(pings[0].heading_deg, 197.7, 1e-9));
            assert!(close(pings[0].speed_m_s, 2.7, 1e-9));
            let (lat, lon) = pings.last().unwrap().lat_lon();
            assert!(close(lat, 36.87734333037765, 1e-9));
            assert!(close(lon, -111.51700731345565, 1e-9));
        }
    }
}

#[test]
fn imagenex852_reference_facts() {
    let Some(path) = shared_data("imagenex852/19_26_51-2016_11_18-sonar.852") else {
        return;
    };
    let data = std::fs::read(&path).unwrap();
    let mut r = Reader852::new("852", &data).unwrap();
    let shots: Vec<_> = r.by_ref().collect();
    assert!(r.warnings.is_empty());
    assert_eq!(shots.len(), 917);
    assert!(shots
        .iter()
        .all(|s| s.record_len == 640 && s.echo.len() == 500));
    assert_eq!(iso8601(shots[0].time.unwrap()), "2016-11-18T19:29:10.170Z");
    assert_eq!(
        iso8601(shots[916].time.unwrap()),
        "2016-11-18T19:44:26.020Z"
    );
    assert!(shots.iter().all(|s| s.range_m == 10.0));
    let total: u64 = shots
        .iter()
        .flat_map(|s| s.echo.iter())
        .map(|&v| v as u64)
        .sum();
    assert_eq!(total, 3_650_271);
    let s = Stats::of(shots[0].echo.iter().map(|&v| v as f64)).unwrap();
    assert_eq!((s.min, s.max), (0.0, 127.0));
    assert!(close(s.mean, 15.31, 1e-9));
    // Sound speed: bytes 46-47 are B9 08. Read big-endian as the manufacturer's sheet says, the
    // flag bit is set and the speed is 0x3908 / 10 = 1460.0 m/s. The reference tool reads the
    // field little-endian (0x08B9), sees the flag clear and reports the 1500 m/s default.
    assert_eq!(&data[46..48], &[0xB9, 0x08]);
    assert_eq!(
        u16::from_le_bytes([data[46], data[47]]) & 0x8000,
        0,
        "the reference's reading"
    );
    assert!(shots[0].sound_speed_given);
    assert_eq!(shots[0].sound_speed_m_s, 1460.0);

    let Some(path) = shared_data("imagenex852/hydroball.852") else {
        return;
    };
    let data = std::fs::read(&path).unwrap();
    let mut r = Reader852::new("hydroball", &data).unwrap();
    let shots: Vec<_> = r.by_ref().collect();
    assert_eq!(shots.len(), 177);
    assert!(shots
        .iter()
        .all(|s| s.range_m == 50.0 && s.record_len == 640));
    let total: u64 = shots
        .iter()
        .flat_map(|s| s.echo.iter())
        .map(|&v| v as u64)
        .sum();
    assert_eq!(total, 1_188_108);
    let s = Stats::of(shots[0].echo.iter().map(|&v| v as f64)).unwrap();
    assert!(close(s.mean, 13.334, 1e-9));
    // Quirk: malformed time fields are reported as missing, not guessed.
    assert!(shots.iter().all(|s| s.time.is_none()));
}

#[test]
fn oculus_reference_facts() {
    let Some(path) = shared_data("oculus/three_pings_8bit.raw") else {
        return;
    };
    let data = std::fs::read(&path).unwrap();
    let mut r = oculus::Reader::new("three", &data);
    let pings: Vec<_> = r.by_ref().collect();
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    assert_eq!(r.skipped, oculus::Skipped::default());
    let offsets: Vec<usize> = pings.iter().map(|(at, _)| *at).collect();
    assert_eq!(offsets, vec![0, 182_016, 364_032]);
    let means = [55.857286, 56.129495, 55.612159];
    for (k, (_, p)) in pings.iter().enumerate() {
        assert_eq!(p.header.msg_id, 35);
        assert_eq!(p.header.msg_version, 0);
        assert_eq!(p.header.payload_size, 182_000);
        assert_eq!(p.version, 1);
        assert_eq!(p.ping_id, 415_323 + k as u32);
        assert_eq!((p.n_ranges, p.n_beams, p.sample_bytes), (703, 256, 1));
        assert_eq!(p.range_resolution_m, 0.0028421889710794315);
        assert!(p.range_in_metres() && p.range_demand == 2.0 && p.gain_percent == 50.0);
        assert!(close(p.speed_of_sound_m_s, 1490.658551, 1e-6));
        assert!(close(p.frequency_hz, 2_098_880.597, 1e-3));
        assert_eq!((p.bearings_deg[0], p.bearings_deg[255]), (-30.0, 30.0));
        assert!(p.gains.is_none());
        let s = Stats::of(p.image.iter().map(|&v| v as f64)).unwrap();
        assert_eq!((s.min, s.max), (0.0, 254.0));
        assert!(close(s.mean, means[k], 1e-6), "ping {k}: mean {}", s.mean);
        // Quirk: the temperature and pressure fields hold garbage; passed on as sent.
        assert!(p.temperature_c.abs() < 1e-70 && p.pressure_bar < -1e190);
    }
    let Some(path) = shared_data("oculus/one_ping_8bit.raw") else {
        return;
    };
    let data = std::fs::read(&path).unwrap();
    let one: Vec<_> = oculus::Reader::new("one", &data).collect();
    assert_eq!(one.len(), 1);
    assert_eq!(data.len(), 182_016);
}

#[test]
fn inspect_json_reports_the_facts() {
    let bin = env!("CARGO_BIN_EXE_sonarflow");
    let run = |rel: &str| -> Option<serde_json::Value> {
        let p = shared_data(rel)?;
        let out = std::process::Command::new(bin)
            .arg("inspect")
            .arg(&p)
            .arg("--json")
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        Some(serde_json::from_slice(&out.stdout).unwrap())
    };
    let Some(v) = run("xtf/scotsman-iver2.xtf") else {
        return;
    };
    assert_eq!(v["format"], "xtf");
    assert_eq!(v["records"]["sonar"], 461);
    assert_eq!(v["channels"][0]["pings"], 461);
    assert_eq!(
        v["channels"][0]["samples_per_ping"],
        serde_json::json!([1024])
    );
    assert_eq!(v["channels"][0]["bytes_per_sample"], 2);
    assert_eq!(v["channels"][0]["frequency_hz"], 600000.0);
    assert_eq!(v["channels"][0]["first_ping"]["sum"], 8581967.0);
    assert_eq!(v["time"]["first_utc"], "2013-09-10T21:13:08.000Z");
    assert_eq!(v["navigation"]["missing"], 1);
    assert_eq!(v["details"]["sonar_name"], "HDS");

    let v = run("xtf/0009_150708_R2Testing_0001.xtf").unwrap();
    assert_eq!(v["unknown_packets"]["65"], 923);
    assert_eq!(v["records"]["attitude"], 1203);
    assert_eq!(
        v["details"]["first_attitude"]["time_utc"],
        "2015-07-08T23:52:15.908Z"
    );

    let v = run("humminbird/R01224").unwrap();
    assert_eq!(v["format"], "humminbird");
    assert_eq!(v["records"]["pings_b002"], 3453);
    assert_eq!(v["details"]["dat"]["unix_time_s"], 1382657324);
    assert_eq!(
        v["channels"][1]["samples_per_ping"],
        serde_json::json!([1479, 1495, 1550])
    );

    let v = run("sl2/SonarLogApi_input.sl2").unwrap();
    assert_eq!(v["records"]["frames"], 223);
    assert_eq!(v["records"]["frames_ch0"], 112);
    assert_eq!(v["details"]["truncated_frames"], 1);
    assert_eq!(v["warnings"][0]["offset"], 458216);

    let v = run("oculus/three_pings_8bit.raw").unwrap();
    assert_eq!(v["format"], "oculus");
    assert_eq!(v["records"]["simple_ping_result"], 3);
    assert_eq!(
        v["channels"][0]["samples_per_ping"],
        serde_json::json!([703 * 256])
    );
    assert_eq!(
        v["details"]["images"],
        serde_json::json!(["703 x 256 x 8 bit"])
    );
    assert_eq!(
        v["details"]["ping_id_range"],
        serde_json::json!([415323, 415325])
    );
    assert_eq!(
        v["details"]["bearing_range_deg"],
        serde_json::json!([-30.0, 30.0])
    );
    assert!(v["time"].is_null(), "version 1 pings have no usable time");

    let v = run("imagenex852/hydroball.852").unwrap();
    assert_eq!(v["details"]["echo_byte_total"], 1188108);
    assert_eq!(v["details"]["records_with_malformed_time"], 177);
    assert!(inspect(&shared_data("gsf/GSF3_08_test_file.gsf").unwrap())
        .unwrap_err()
        .message
        .contains("does not read it yet"));
}

//! Readers on bad input: truncated (at many offsets, inside headers too), corrupted, spliced,
//! hand-made nasty and arbitrary bytes. None may panic; each keeps what precedes the fault and
//! says where the fault is.

mod common;

use common::shared_data;
use proptest::prelude::*;
use sonarflow_operators::formats::humminbird::{DatFile, SonReader};
use sonarflow_operators::formats::imagenex852::Reader852;
use sonarflow_operators::formats::oculus;
use sonarflow_operators::formats::sl2::Sl2Reader;
use sonarflow_operators::formats::xtf::XtfReader;
use sonarflow_operators::formats::{FormatError, ReadWarning};

/// What a reader made of some bytes: the end offset of every complete record, and warnings.
struct Parsed {
    ends: Vec<usize>,
    warnings: Vec<ReadWarning>,
}

type ParseFn = fn(&[u8]) -> Result<Parsed, FormatError>;

fn parse_xtf(d: &[u8]) -> Result<Parsed, FormatError> {
    let mut r = XtfReader::new("t.xtf", d)?;
    let mut ends = Vec::new();
    while r.next().is_some() {
        ends.push(r.offset());
    }
    Ok(Parsed {
        ends,
        warnings: r.warnings,
    })
}

fn parse_son(d: &[u8]) -> Result<Parsed, FormatError> {
    let mut r = SonReader::new("t.son", d)?;
    let mut ends = Vec::new();
    while r.next().is_some() {
        ends.push(r.offset());
    }
    Ok(Parsed {
        ends,
        warnings: r.warnings,
    })
}

fn parse_sl2(d: &[u8]) -> Result<Parsed, FormatError> {
    let mut r = Sl2Reader::new("t.sl2", d)?;
    let mut ends = Vec::new();
    while let Some(f) = r.next() {
        if !f.truncated {
            ends.push(r.offset());
        }
    }
    Ok(Parsed {
        ends,
        warnings: r.warnings,
    })
}

fn parse_852(d: &[u8]) -> Result<Parsed, FormatError> {
    let mut r = Reader852::new("t.852", d)?;
    let mut ends = Vec::new();
    while r.next().is_some() {
        ends.push(r.offset());
    }
    Ok(Parsed {
        ends,
        warnings: r.warnings,
    })
}

fn parse_oculus(d: &[u8]) -> Result<Parsed, FormatError> {
    let mut r = oculus::Reader::new("t.raw", d);
    let mut ends = Vec::new();
    while r.next().is_some() {
        ends.push(r.offset());
    }
    Ok(Parsed {
        ends,
        warnings: r.warnings,
    })
}

/// (shared data file, parser, header length below which the file is unreadable)
const FILES: &[(&str, ParseFn, usize)] = &[
    ("xtf/scotsman-iver2.xtf", parse_xtf, 1024),
    ("xtf/0009_150708_R2Testing_0001.xtf", parse_xtf, 1024),
    ("humminbird/R01224/B002.SON", parse_son, 4),
    ("humminbird/R01224/B000.SON", parse_son, 4),
    ("sl2/version-1.sl2", parse_sl2, 8),
    ("sl2/arabia_example.sl2", parse_sl2, 8),
    ("sl2/SonarLogApi_input.sl2", parse_sl2, 8),
    ("imagenex852/19_26_51-2016_11_18-sonar.852", parse_852, 3),
    ("imagenex852/hydroball.852", parse_852, 3),
    ("oculus/one_ping_8bit.raw", parse_oculus, 0),
    ("oculus/three_pings_8bit.raw", parse_oculus, 0),
];

fn cut_points(len: usize, first_end: usize, ends: &[usize]) -> Vec<usize> {
    let mut cuts = vec![
        0,
        1,
        2,
        3,
        7,
        10,
        100,
        1023,
        1024,
        1030,
        first_end.saturating_sub(1),
        first_end,
        first_end + 1,
    ];
    for k in [1, 2, 5, 10] {
        if let Some(&e) = ends.get(ends.len() * k / 11) {
            cuts.extend([e - 1, e, e + 3, e + 150]);
        }
    }
    cuts.extend([len / 2, len - 1]);
    cuts.retain(|&c| c < len);
    cuts.sort();
    cuts.dedup();
    cuts
}

#[test]
fn truncated_copies_keep_what_precedes_the_cut() {
    for &(rel, parse, header) in FILES {
        let Some(path) = shared_data(rel) else { return };
        let data = std::fs::read(&path).unwrap();
        let full = parse(&data).unwrap();
        assert!(!full.ends.is_empty(), "{rel}");
        for cut in cut_points(data.len(), full.ends[0], &full.ends) {
            let part = &data[..cut];
            match parse(part) {
                Err(e) => {
                    assert!(cut < header, "{rel} cut at {cut}: unexpected error {e}");
                    assert!(!e.message.is_empty());
                }
                Ok(p) => {
                    let expected: Vec<usize> =
                        full.ends.iter().copied().filter(|&e| e <= cut).collect();
                    assert_eq!(
                        p.ends, expected,
                        "{rel} cut at {cut}: records before the cut"
                    );
                    let at_boundary = cut == *expected.last().unwrap_or(&usize::MAX)
                        || (expected.is_empty() && cut == header.min(cut));
                    if !at_boundary {
                        let w = p
                            .warnings
                            .first()
                            .unwrap_or_else(|| panic!("{rel} cut at {cut}: no warning"));
                        assert!(
                            w.offset as usize <= cut,
                            "{rel} cut at {cut}: warning at {}",
                            w.offset
                        );
                        assert_eq!(p.warnings.len(), 1, "{rel}: reported once");
                    }
                }
            }
        }
    }
}

#[test]
fn corrupted_and_spliced_copies_keep_what_precedes_the_fault() {
    for &(rel, parse, _) in FILES {
        let Some(path) = shared_data(rel) else { return };
        let data = std::fs::read(&path).unwrap();
        let full = parse(&data).unwrap();
        if full.ends.len() < 4 {
            continue;
        }
        // Garble the first bytes of record k: everything before it survives, the fault is
        // reported at (or inside) it.
        let k = full.ends.len() / 2;
        let start = full.ends[k - 1];
        let mut bad = data.clone();
        for b in &mut bad[start..start + 3] {
            *b ^= 0x5A;
        }
        let p = parse(&bad).unwrap();
        // Humminbird SON resynchronises on the next ping marker: only the garbled ping is
        // lost. The other readers stop at the fault.
        let expected = if rel.ends_with(".SON") {
            [&full.ends[..k], &full.ends[k + 1..]].concat()
        } else {
            full.ends[..k].to_vec()
        };
        assert_eq!(p.ends, expected, "{rel}: records around the garbled one");
        let w = &p.warnings[0];
        assert!(
            w.offset as usize >= start && (w.offset as usize) < full.ends[k],
            "{rel}: {w}"
        );

        // Splice: the first half of this file with bytes from the middle of another.
        let other = std::fs::read(
            shared_data(
                FILES[(FILES.iter().position(|f| f.0 == rel).unwrap() + 3) % FILES.len()].0,
            )
            .unwrap(),
        )
        .unwrap();
        let mut spliced = data[..start].to_vec();
        spliced.extend_from_slice(&other[other.len() / 3..]);
        let p = parse(&spliced).unwrap();
        assert!(
            p.ends.len() >= k,
            "{rel}: spliced copy lost records before the splice"
        );
        assert_eq!(p.ends[..k], full.ends[..k]);
    }
}

fn xtf_header() -> Vec<u8> {
    let mut h = vec![0u8; 1024];
    h[0] = 0x7B;
    h[166] = 1; // one sonar channel
    h[256] = 1; // port
    h[256 + 6] = 2; // 2 bytes per sample
    h
}

fn xtf_packet(kind: u8, channels: u16, len: u32, body: &[u8]) -> Vec<u8> {
    let [c0, c1] = channels.to_le_bytes();
    let mut p = vec![0xCE, 0xFA, kind, 0, c0, c1, 0, 0, 0, 0];
    p.extend_from_slice(&len.to_le_bytes());
    p.extend_from_slice(body);
    p
}

/// Hand-made inputs that aim at the corners of each format.
fn nasty() -> Vec<(&'static str, ParseFn, Vec<u8>)> {
    let mut v: Vec<(&'static str, ParseFn, Vec<u8>)> = Vec::new();
    let h = xtf_header();
    v.push((
        "xtf huge length",
        parse_xtf,
        [h.clone(), xtf_packet(0, 1, u32::MAX, &[0; 50])].concat(),
    ));
    v.push((
        "xtf length below header",
        parse_xtf,
        [h.clone(), xtf_packet(3, 0, 5, &[])].concat(),
    ));
    let ping = vec![0u8; 256 + 64];
    v.push((
        "xtf too many channels",
        parse_xtf,
        [h.clone(), xtf_packet(0, u16::MAX, 256 + 64, &ping[14..])].concat(),
    ));
    let mut ping = vec![0u8; 256 + 64];
    ping[256] = 9; // channel number without CHANINFO
    v.push((
        "xtf channel without chaninfo",
        parse_xtf,
        [h.clone(), xtf_packet(0, 1, 320, &ping[14..])].concat(),
    ));
    let mut ping = vec![0u8; 256 + 64];
    ping[256 + 42..256 + 46].copy_from_slice(&u32::MAX.to_le_bytes()); // NumSamples
    v.push((
        "xtf samples past record",
        parse_xtf,
        [h.clone(), xtf_packet(0, 1, 320, &ping[14..])].concat(),
    ));
    let mut odd = h.clone();
    odd[256 + 6] = 3; // 3 bytes per sample
    let mut ping = vec![0u8; 256 + 64 + 6];
    ping[256 + 42] = 2;
    v.push((
        "xtf 3-byte samples",
        parse_xtf,
        [odd, xtf_packet(0, 1, 326, &ping[14..])].concat(),
    ));
    v.push((
        "xtf trailing bytes",
        parse_xtf,
        [h, vec![0xCE, 0xFA, 0]].concat(),
    ));

    let magic = vec![0xC0, 0xDE, 0xAB, 0x21];
    v.push((
        "son unknown tag",
        parse_son,
        [magic.clone(), vec![0x33, 1, 2]].concat(),
    ));
    v.push((
        "son huge count",
        parse_son,
        [
            magic.clone(),
            vec![0xA0, 0xFF, 0xFF, 0xFF, 0xFF, 0x21, 1, 2],
        ]
        .concat(),
    ));
    v.push((
        "son no end tag",
        parse_son,
        [magic.clone(), vec![0x50; 600]].concat(),
    ));
    v.push((
        "son no count",
        parse_son,
        [magic, vec![0x21, 1, 2, 3]].concat(),
    ));

    let sl2 = vec![2, 0, 1, 0, 0xB2, 7, 0, 0];
    let mut frame = vec![0u8; 144];
    frame[0] = 9; // wrong own offset
    v.push((
        "sl2 wrong own offset",
        parse_sl2,
        [sl2.clone(), frame].concat(),
    ));
    let mut frame = vec![0u8; 144];
    frame[0] = 8; // frame size 0
    v.push(("sl2 frame size 0", parse_sl2, [sl2.clone(), frame].concat()));
    let mut frame = vec![0u8; 144];
    frame[0] = 8;
    frame[28] = 144;
    frame[34] = 0xFF;
    frame[35] = 0xFF; // packet size past the end
    v.push(("sl2 packet past end", parse_sl2, [sl2, frame].concat()));

    let mut rec = vec![0u8; 640];
    rec[..3].copy_from_slice(b"852");
    rec[3] = 7;
    v.push(("852 bad index", parse_852, rec.clone()));
    rec[3] = 3;
    rec[4..6].copy_from_slice(&384u16.to_be_bytes());
    v.push(("852 size mismatch", parse_852, rec.clone()));
    rec[4..6].copy_from_slice(&640u16.to_be_bytes());
    rec[100..103].copy_from_slice(b"IGX");
    v.push(("852 no terminator", parse_852, rec.clone()));
    rec[612] = 0xFC;
    v.push((
        "852 truncated second",
        parse_852,
        [rec.clone(), rec[..300].to_vec()].concat(),
    ));
    v
}

#[test]
fn nasty_inputs_are_reported_not_panicked_on() {
    for (what, parse, bytes) in nasty() {
        match parse(&bytes) {
            Err(e) => assert!(!e.message.is_empty(), "{what}"),
            Ok(p) => {
                let w = p
                    .warnings
                    .first()
                    .unwrap_or_else(|| panic!("{what}: accepted silently"));
                assert!((w.offset as usize) <= bytes.len(), "{what}: {w}");
                assert!(!w.message.is_empty());
            }
        }
    }
    // The DAT parser refuses layouts it does not know.
    assert!(DatFile::parse("x.DAT", &[0xC1; 100]).is_err());
    assert!(DatFile::parse("x.DAT", &[0u8; 64]).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..3000)) {
        for parse in [parse_xtf as ParseFn, parse_son, parse_sl2, parse_852, parse_oculus] {
            let _ = parse(&bytes);
        }
        let _ = DatFile::parse("x", &bytes);
        let _ = sonarflow_operators::formats::detect::detect_bytes(&bytes);
    }

    #[test]
    fn arbitrary_bytes_behind_valid_headers_never_panic(tail in proptest::collection::vec(any::<u8>(), 0..2000)) {
        let mut x = xtf_header();
        x.extend_from_slice(&[0xCE, 0xFA]);
        x.extend_from_slice(&tail);
        let _ = parse_xtf(&x);
        let _ = parse_son(&[&[0xC0, 0xDE, 0xAB, 0x21][..], &tail].concat());
        let _ = parse_sl2(&[&[2, 0, 1, 0, 0xB2, 7, 0, 0, 8, 0, 0, 0][..], &tail].concat());
        let mut r = b"852\x03\x02\x80".to_vec();
        r.extend_from_slice(&tail);
        let _ = parse_852(&r);
        // An Oculus SimplePingResult header (version 1 and 2) followed by anything.
        for version in [0u8, 2] {
            let mut m = vec![0x53, 0x4F, 0, 0, 0, 0, 35, 0, version, 0];
            m.extend_from_slice(&(tail.len() as u32).to_le_bytes());
            m.extend_from_slice(&[0, 0]);
            m.extend_from_slice(&tail);
            let _ = parse_oculus(&m);
        }
    }
}

/// An Oculus capture with its middle ping's header garbled keeps the pings either side: the
/// reader skips to the next message header, and says how many bytes it skipped.
#[test]
fn an_oculus_capture_resynchronises_on_the_next_message() {
    let Some(path) = shared_data("oculus/three_pings_8bit.raw") else {
        return;
    };
    let data = std::fs::read(&path).unwrap();
    let full = parse_oculus(&data).unwrap();
    assert_eq!(full.ends, vec![182_016, 364_032, 546_048]);
    let mut bad = data.clone();
    bad[182_016..182_019].fill(0);
    let mut r = oculus::Reader::new("t.raw", &bad);
    let pings: Vec<usize> = r.by_ref().map(|(at, _)| at).collect();
    assert_eq!(pings, vec![0, 364_032]);
    assert_eq!(r.skipped.garbage_bytes, 182_016);
    assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
    assert_eq!(r.warnings[0].offset, 182_016);
    assert!(
        r.warnings[0].message.contains("skipped 182016 bytes"),
        "{}",
        r.warnings[0]
    );
}

/// A Humminbird SON file whose first ping header is zeroed keeps every other ping (it was
/// refused whole), and a stretch of garbage in the middle costs only the pings it covers.
#[test]
fn a_son_file_resynchronises_on_the_next_ping() {
    let Some(path) = shared_data("humminbird/R01224/B002.SON") else {
        return;
    };
    let data = std::fs::read(&path).unwrap();
    let full = parse_son(&data).unwrap();
    let n = full.ends.len();
    assert!(n > 100);
    let mut bad = data.clone();
    bad[..12].fill(0);
    let p = parse_son(&bad).unwrap();
    assert_eq!(p.ends, full.ends[1..].to_vec());
    assert_eq!(p.warnings.len(), 1, "{:?}", p.warnings);
    assert!(
        p.warnings[0].message.contains("skipped"),
        "{}",
        p.warnings[0]
    );
    // Garbage over pings 40..43 (from the middle of ping 40 to inside ping 43).
    let (from, to) = (full.ends[39] + 20, full.ends[42] + 5);
    let mut bad = data.clone();
    for (i, b) in bad[from..to].iter_mut().enumerate() {
        *b = (i * 7 + 3) as u8;
    }
    let p = parse_son(&bad).unwrap();
    assert_eq!(p.ends[..40], full.ends[..40]);
    assert_eq!(p.ends[40..], full.ends[44..]);
    assert!(!p.warnings.is_empty());
}

//! The decoder against ciborium, which wrote the bytes, and against bad input.

use super::*;
use proptest::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

#[derive(Serialize, Deserialize, PartialEq, Debug, Clone)]
enum Shape {
    Point,
    Circle(f64),
    Segment(i32, i32),
    Box { w: f32, h: f32 },
}

#[derive(Serialize, Deserialize, PartialEq, Debug, Clone)]
#[serde(tag = "kind", rename_all = "snake_case")]
enum Tagged {
    Fix { lat: f64, lon: f64 },
    Lost,
}

#[derive(Serialize, Deserialize, PartialEq, Debug, Clone)]
struct Unit;

#[derive(Serialize, Deserialize, PartialEq, Debug, Clone)]
struct Meters(f64);

#[derive(Serialize, Deserialize, PartialEq, Debug, Clone)]
struct All {
    u8_: u8,
    u16_: u16,
    u32_: u32,
    u64_: u64,
    i8_: i8,
    i16_: i16,
    i32_: i32,
    i64_: i64,
    f32_: f32,
    f64_: f64,
    yes: bool,
    letter: char,
    name: String,
    #[serde(with = "serde_bytes")]
    raw: Vec<u8>,
    small: Vec<u8>,
    maybe: Option<f64>,
    nothing: Option<i32>,
    nested: Vec<Vec<f32>>,
    table: BTreeMap<String, i64>,
    pair: (u8, String),
    shapes: Vec<Shape>,
    tagged: Vec<Tagged>,
    unit: Unit,
    meters: Meters,
    empty: (),
}

fn sample(x: i64, f: f64) -> All {
    All {
        u8_: x as u8,
        u16_: x as u16,
        u32_: x as u32,
        u64_: x as u64,
        i8_: x as i8,
        i16_: x as i16,
        i32_: x as i32,
        i64_: x,
        f32_: f as f32,
        f64_: f,
        yes: x % 2 == 0,
        letter: 'µ',
        name: format!("ping {x}"),
        raw: vec![x as u8; (x.unsigned_abs() % 40) as usize],
        small: vec![1, 24, 255],
        maybe: Some(f),
        nothing: None,
        nested: vec![vec![], vec![f as f32, 0.5, -0.0]],
        table: [("a".to_string(), x), ("b".to_string(), x.wrapping_neg())].into(),
        pair: (7, "seven".into()),
        shapes: vec![
            Shape::Point,
            Shape::Circle(f),
            Shape::Segment(-1, x as i32),
            Shape::Box {
                w: 1.5,
                h: f as f32,
            },
        ],
        tagged: vec![Tagged::Fix { lat: f, lon: 1.0 }, Tagged::Lost],
        unit: Unit,
        meters: Meters(f),
        empty: (),
    }
}

fn ciborium_bytes<T: Serialize>(v: &T) -> Vec<u8> {
    let mut buf = Vec::new();
    ciborium::into_writer(v, &mut buf).unwrap();
    buf
}

/// Equality with NaN equal to itself.
fn same(a: &All, b: &All) -> bool {
    let norm = |v: &All| {
        let mut v = v.clone();
        for f in [&mut v.f64_, &mut v.meters.0] {
            if f.is_nan() {
                *f = 0.125;
            }
        }
        if v.f32_.is_nan() {
            v.f32_ = 0.125;
        }
        format!("{v:?}")
    };
    norm(a) == norm(b)
}

#[test]
fn reads_what_ciborium_writes_at_every_width_boundary() {
    let ints = [
        0i64,
        1,
        23,
        24,
        255,
        256,
        65_535,
        65_536,
        4_294_967_295,
        4_294_967_296,
        i64::MAX,
        -1,
        -24,
        -25,
        -256,
        -257,
        -65_537,
        i64::MIN,
    ];
    // f16-exact, f32-exact and f64-only values, specials and a subnormal.
    let floats = [
        0.0,
        -0.0,
        0.5,
        1.0,
        65_504.0,
        1.0e-7,
        0.1,
        0.1f32 as f64,
        1e300,
        3.1234567,
        f64::MIN_POSITIVE,
        5e-324,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
    ];
    for &x in &ints {
        for &f in &floats {
            let v = sample(x, f);
            let back: All = from_slice(&ciborium_bytes(&v)).unwrap();
            assert!(same(&back, &v), "{x} {f}: {back:?}");
        }
    }
}

#[test]
fn every_half_float_decodes_as_ciborium_decodes_it() {
    for bits in 0..=u16::MAX {
        let b = bits.to_be_bytes();
        let bytes = [0xf9, b[0], b[1]];
        let want: f64 = ciborium::from_reader(&bytes[..]).unwrap();
        let got: f64 = from_slice(&bytes).unwrap();
        assert!(
            got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
            "{bits:#06x}: {got} against {want}"
        );
    }
}

#[test]
fn reads_indefinite_lengths_tags_and_undefined() {
    // RFC 8949 Appendix A: [_ 1, [2, 3], [_ 4, 5]]
    let v: (u8, Vec<u8>, Vec<u8>) =
        from_slice(&[0x9f, 0x01, 0x82, 0x02, 0x03, 0x9f, 0x04, 0x05, 0xff, 0xff]).unwrap();
    assert_eq!(v, (1, vec![2, 3], vec![4, 5]));
    // {_ "a": 1, "b": [_ 2, 3]}
    let m: BTreeMap<String, serde_json::Value> = from_slice(&[
        0xbf, 0x61, 0x61, 0x01, 0x61, 0x62, 0x9f, 0x02, 0x03, 0xff, 0xff,
    ])
    .unwrap();
    assert_eq!(m["b"], serde_json::json!([2, 3]));
    // (_ "strea", "ming") and (_ h'0102', h'030405')
    let s: String = from_slice(&[
        0x7f, 0x65, b's', b't', b'r', b'e', b'a', 0x64, b'm', b'i', b'n', b'g', 0xff,
    ])
    .unwrap();
    assert_eq!(s, "streaming");
    let b: serde_bytes::ByteBuf = from_slice(&[0x5f, 0x42, 1, 2, 0x43, 3, 4, 5, 0xff]).unwrap();
    assert_eq!(b.as_ref(), &[1, 2, 3, 4, 5]);
    // 1(1363896240): an epoch time tag around an integer; undefined as None.
    let t: u64 = from_slice(&[0xc1, 0x1a, 0x51, 0x4b, 0x67, 0xb0]).unwrap();
    assert_eq!(t, 1_363_896_240);
    let none: Option<u8> = from_slice(&[0xf7]).unwrap();
    assert_eq!(none, None);
    // A unit variant as {"Point": null}, and as an indefinite map.
    let p: Shape = from_slice(&[0xa1, 0x65, b'P', b'o', b'i', b'n', b't', 0xf6]).unwrap();
    assert_eq!(p, Shape::Point);
    let c: Shape = from_slice(&[
        0xbf, 0x66, b'C', b'i', b'r', b'c', b'l', b'e', 0xf9, 0x3c, 0x00, 0xff,
    ])
    .unwrap();
    assert_eq!(c, Shape::Circle(1.0));
}

#[test]
fn bad_input_is_an_error_with_its_offset_never_a_panic() {
    let good = ciborium_bytes(&sample(-300, 0.1));
    for cut in 0..good.len() {
        let e = from_slice::<All>(&good[..cut]).unwrap_err();
        assert!(e.offset <= cut, "cut {cut}: {e}");
    }
    let mut long = good.clone();
    long.push(0);
    let e = from_slice::<All>(&long).unwrap_err();
    assert_eq!(
        (e.offset, e.message.as_str()),
        (good.len(), "1 byte(s) after the value")
    );
    // A text string that is not UTF-8, at byte 1.
    let e = from_slice::<String>(&[0x62, 0xff, 0xfe]).unwrap_err();
    assert_eq!(e.offset, 1, "{e}");
    assert!(e.to_string().contains("UTF-8"));
    // A length far beyond the input allocates nothing and fails.
    let e =
        from_slice::<Vec<u8>>(&[0x9b, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff]).unwrap_err();
    assert!(e.message.contains("length"), "{e}");
    let e = from_slice::<serde_bytes::ByteBuf>(&[0x5a, 0xff, 0xff, 0xff, 0xff]).unwrap_err();
    assert!(e.message.contains("length"), "{e}");
    // Deep nesting is refused, not a stack overflow.
    let deep = vec![0x81u8; 100_000];
    let e = from_slice::<serde_json::Value>(&deep).unwrap_err();
    assert!(e.message.contains("nested deeper"), "{e}");
    let tags = vec![0xc1u8; 100_000];
    assert!(from_slice::<u8>(&tags).is_err());
    // Reserved heads, a stray break, a type mismatch.
    for bad in [&[0x1c][..], &[0xff], &[0x3f], &[0xf8, 0x10]] {
        assert!(from_slice::<serde_json::Value>(bad).is_err(), "{bad:?}");
    }
    let e = from_slice::<All>(&ciborium_bytes(&(1, 2))).unwrap_err();
    assert!(e.message.contains("struct All"), "{e}");
    // A tuple given more items than it has.
    assert!(from_slice::<(u8, u8)>(&[0x83, 1, 2, 3]).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn any_value_round_trips(x in any::<i64>(), f in any::<f64>()) {
        let v = sample(x, f);
        let back: All = from_slice(&ciborium_bytes(&v)).unwrap();
        prop_assert!(same(&back, &v));
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..64)) {
        let _ = from_slice::<All>(&bytes);
        let _ = from_slice::<serde_json::Value>(&bytes);
    }
}

/// `item_len` finds each item of a CBOR sequence, nested and indefinite ones included, and
/// refuses a truncated item.
#[test]
fn item_len_walks_a_sequence_of_items() {
    let items: Vec<Vec<u8>> = vec![
        ciborium_bytes(&sample(-70_000, 1.5)),
        ciborium_bytes(&vec![1u64, u64::MAX]),
        vec![0x9f, 0x01, 0x5f, 0x41, 0x00, 0xff, 0xff], // [_ 1, (_ h'00')]
        ciborium_bytes(&"text"),
    ];
    let seq: Vec<u8> = items.concat();
    let mut at = 0;
    for item in &items {
        let n = item_len(&seq[at..]).unwrap();
        assert_eq!(&seq[at..at + n], &item[..]);
        at += n;
    }
    assert_eq!(at, seq.len());
    for item in &items {
        for cut in 0..item.len() {
            assert!(item_len(&item[..cut]).is_err(), "cut at {cut} of {item:?}");
        }
    }
}

//! Blueprint Subsea Oculus M-series network messages: the layout the sonar sends over TCP, and
//! the raw captures of it (messages back to back, as `liboculus` records them). Little-endian,
//! packed. Layout from the Blueprint SDK header `Oculus.h`.
//!
//! - Message header, 16 bytes: magic 0x4f53 @0, source id @2, destination id @4, message id @6,
//!   version @8, payload size u32 @10, spare @14. The payload follows.
//! - Simple fire message (the demand echoed in every ping result): master mode @16, ping rate
//!   @17, network speed @18, gamma @19, flags @20 (bit 0 range in metres, bit 1 16-bit data,
//!   bit 2 gain words sent, bit 3 simple return), range @21, gain % @29, speed of sound @37,
//!   salinity @45 (f64 each); version 2 adds extFlags u32 @53 and 8 reserved u32, 89 bytes.
//! - SimplePingResult (message id 35), version 1 (any msgVersion but 2): ping id u32 @53,
//!   status @57, frequency Hz @61, temperature @69, pressure @77, speed of sound used @85 (f64),
//!   ping start time u32 @93, data size u8 @97 (0..3: 1..4 bytes a sample), range resolution
//!   f64 @98, ranges u16 @106, beams u16 @108, image offset u32 @110, image size @114, message
//!   size @118; the bearings (i16, 0.01°) from @122.
//! - Version 2: ping id @89, status @93, frequency @97, temperature @105, pressure @113,
//!   heading @121, pitch @129, roll @137, speed of sound used @145, ping start time f64 (s from
//!   power-up) @153, data size @161, range resolution @162, ranges @170, beams @172, four spare
//!   u32, image offset @190, image size @194, message size @198; bearings from @202.
//! - The image: `ranges` rows of `beams` samples from the image offset; with flag bit 2 each row
//!   starts with a 4-byte gain (an f32, as `liboculus` reads it).
//!
//! The messages only a live link carries (fire, status) and the stream splitter are in [`net`].
//!
//! Every size is checked against the others and the bytes present before anything is
//! allocated; a bad message is skipped (its payload size is known) and counted, garbage
//! between messages is skipped to the next header and counted. Nothing panics.

use super::bytes::Bytes;
use super::ReadWarning;

pub const MAGIC: u16 = 0x4f53;
pub const HEADER_LEN: usize = 16;
pub const SIMPLE_PING_RESULT: u16 = 35;
pub const SIMPLE_FIRE: u16 = 21;
pub const STATUS: u16 = 0x01;
/// Largest payload accepted (a 16-bit 512-beam image of 65 535 rows would be 64 MiB; real
/// ones are under 2 MiB).
pub const MAX_PAYLOAD: usize = 64 << 20;
/// Fixed part of a SimplePingResult before its bearings, by version.
pub const V1_LEN: usize = 122;
pub const V2_LEN: usize = 202;

pub mod net;
pub use net::{encode_status, parse_status, Fire, Splitter, FIRE_V1_LEN, FIRE_V2_LEN, STATUS_LEN};

/// The 16-byte header of every message.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Header {
    pub src_id: u16,
    pub dst_id: u16,
    pub msg_id: u16,
    pub msg_version: u16,
    pub payload_size: u32,
}

impl Header {
    /// The header at the start of `b`, if it has the magic number.
    pub fn parse(b: &[u8]) -> Option<Header> {
        let b = Bytes::new(b);
        (b.u16_le(0)? == MAGIC).then_some(())?;
        Some(Header {
            src_id: b.u16_le(2)?,
            dst_id: b.u16_le(4)?,
            msg_id: b.u16_le(6)?,
            msg_version: b.u16_le(8)?,
            payload_size: b.u32_le(10)?,
        })
    }

    pub fn message_len(&self) -> usize {
        HEADER_LEN + self.payload_size as usize
    }

    pub fn write(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&MAGIC.to_le_bytes());
        out.extend_from_slice(&self.src_id.to_le_bytes());
        out.extend_from_slice(&self.dst_id.to_le_bytes());
        out.extend_from_slice(&self.msg_id.to_le_bytes());
        out.extend_from_slice(&self.msg_version.to_le_bytes());
        out.extend_from_slice(&self.payload_size.to_le_bytes());
        out.extend_from_slice(&0u16.to_le_bytes());
    }
}

/// One decoded SimplePingResult.
#[derive(Clone, Debug, PartialEq)]
pub struct SimplePing {
    pub header: Header,
    /// 1 or 2 (the layout read).
    pub version: u8,
    pub master_mode: u8,
    pub ping_rate: u8,
    pub gamma: u8,
    pub flags: u8,
    /// The range demand: metres when flag bit 0 is set, else percent.
    pub range_demand: f64,
    pub gain_percent: f64,
    pub ping_id: u32,
    pub status: u32,
    pub frequency_hz: f64,
    /// As sent; some firmware sends garbage here (the M1200d captures: 2.6e-76 °C).
    pub temperature_c: f64,
    pub pressure_bar: f64,
    /// Version 2 only: the sonar's own attitude sensor, degrees.
    pub heading_deg: Option<f64>,
    pub pitch_deg: Option<f64>,
    pub roll_deg: Option<f64>,
    pub speed_of_sound_m_s: f64,
    /// Version 1: a u32 counter of no published unit; version 2: seconds from power-up.
    pub ping_start_time: f64,
    /// Bytes a sample: 1, 2, 3 or 4.
    pub sample_bytes: usize,
    pub range_resolution_m: f64,
    pub n_ranges: usize,
    pub n_beams: usize,
    /// Beam bearings, degrees (0.01° steps as sent), one per beam.
    pub bearings_deg: Vec<f64>,
    /// One gain a row when flag bit 2 is set.
    pub gains: Option<Vec<f32>>,
    /// `n_ranges` × `n_beams` samples, row by row (row 0 nearest the sonar).
    pub image: Vec<f32>,
}

impl SimplePing {
    /// Whether the range demand is in metres (flag bit 0).
    pub fn range_in_metres(&self) -> bool {
        self.flags & 0x01 != 0
    }

    /// The range the image covers, metres.
    pub fn range_m(&self) -> f64 {
        self.n_ranges as f64 * self.range_resolution_m
    }
}

/// Decodes the SimplePingResult `msg` (header included). Errors give the offset within `msg`.
pub fn parse_simple_ping(msg: &[u8]) -> Result<SimplePing, (usize, String)> {
    let header = Header::parse(msg).ok_or((0, "no Oculus message header (magic 0x4f53)".into()))?;
    if header.msg_id != SIMPLE_PING_RESULT {
        return Err((
            6,
            format!("message id {} is not SimplePingResult (35)", header.msg_id),
        ));
    }
    let len = header.message_len();
    if msg.len() < len {
        return Err((
            0,
            format!(
                "message of {len} bytes but only {} present: truncated",
                msg.len()
            ),
        ));
    }
    let msg = &msg[..len];
    let b = Bytes::new(msg);
    let v2 = header.msg_version == 2;
    let shape = Shape::of(&b, &header, v2)?;
    let f = |at: usize| b.f64_le(at).unwrap_or(f64::NAN);
    let u32_at = |at: usize| b.u32_le(at).unwrap_or(0);
    let (p, sos_at, start) = if v2 {
        (89, 145, f(153))
    } else {
        (53, 85, u32_at(93) as f64)
    };
    let bearings_deg = (0..shape.n_beams)
        .map(|i| b.i16_le(shape.fixed + 2 * i).unwrap_or(0) as f64 * 0.01)
        .collect();
    let (image, gains) = shape.image(msg);
    Ok(SimplePing {
        header,
        version: if v2 { 2 } else { 1 },
        master_mode: b.u8(16).unwrap_or(0),
        ping_rate: b.u8(17).unwrap_or(0),
        gamma: b.u8(19).unwrap_or(0),
        flags: shape.flags,
        range_demand: f(21),
        gain_percent: f(29),
        ping_id: u32_at(p),
        status: u32_at(p + 4),
        frequency_hz: f(p + 8),
        temperature_c: f(p + 16),
        pressure_bar: f(p + 24),
        heading_deg: v2.then(|| f(121)),
        pitch_deg: v2.then(|| f(129)),
        roll_deg: v2.then(|| f(137)),
        speed_of_sound_m_s: f(sos_at),
        ping_start_time: start,
        sample_bytes: shape.sample_bytes,
        range_resolution_m: shape.range_resolution_m,
        n_ranges: shape.n_ranges,
        n_beams: shape.n_beams,
        bearings_deg,
        gains,
        image,
    })
}

/// A SimplePingResult's image layout, every size checked against the others and the bytes
/// present.
struct Shape {
    /// Bytes before the bearings.
    fixed: usize,
    flags: u8,
    sample_bytes: usize,
    range_resolution_m: f64,
    n_ranges: usize,
    n_beams: usize,
    image_offset: usize,
    gain_words: bool,
}

impl Shape {
    fn of(b: &Bytes, header: &Header, v2: bool) -> Result<Shape, (usize, String)> {
        let len = b.data.len();
        let fixed = if v2 { V2_LEN } else { V1_LEN };
        if len < fixed {
            return Err((
                10,
                format!(
                    "payload of {} bytes is shorter than a version {} SimplePingResult ({} bytes)",
                    header.payload_size,
                    if v2 { 2 } else { 1 },
                    fixed - HEADER_LEN
                ),
            ));
        }
        let ds_at = if v2 { 161 } else { 97 };
        let data_size = b.u8(ds_at).unwrap_or(u8::MAX);
        let sample_bytes = match data_size {
            0..=3 => data_size as usize + 1,
            other => {
                let why = format!("data size {other} is not 0-3 (8, 16, 24 or 32 bits)");
                return Err((ds_at, why));
            }
        };
        let res_at = ds_at + 1;
        let range_resolution_m = b.f64_le(res_at).unwrap_or(f64::NAN);
        if !(range_resolution_m.is_finite()
            && range_resolution_m > 0.0
            && range_resolution_m < 10.0)
        {
            let why = format!("range resolution {range_resolution_m} m is not in (0, 10)");
            return Err((res_at, why));
        }
        let n_ranges = b.u16_le(res_at + 8).unwrap_or(0) as usize;
        let n_beams = b.u16_le(res_at + 10).unwrap_or(0) as usize;
        if n_ranges == 0 || n_beams == 0 {
            let why = format!("{n_ranges} ranges × {n_beams} beams: an empty image");
            return Err((res_at + 8, why));
        }
        let io_at = if v2 { 190 } else { 110 };
        let image_offset = b.u32_le(io_at).unwrap_or(0) as usize;
        let image_size = b.u32_le(io_at + 4).unwrap_or(0) as usize;
        let flags = b.u8(20).unwrap_or(0);
        let gain_words = flags & 0x04 != 0;
        let row = n_beams * sample_bytes + if gain_words { 4 } else { 0 };
        let bearings_end = fixed + 2 * n_beams;
        if image_offset < bearings_end {
            return Err((io_at, format!("image offset {image_offset} is inside the header or the {n_beams} bearings (which end at {bearings_end})")));
        }
        if image_size != n_ranges * row {
            return Err((io_at + 4, format!("image size {image_size} is not {n_ranges} rows × {row} bytes ({n_beams} beams × {sample_bytes} bytes{})", if gain_words { " + a 4-byte gain" } else { "" })));
        }
        if image_offset
            .checked_add(image_size)
            .is_none_or(|end| end > len)
        {
            return Err((io_at, format!("image of {image_size} bytes at offset {image_offset} runs past the message's {len} bytes")));
        }
        Ok(Shape {
            fixed,
            flags,
            sample_bytes,
            range_resolution_m,
            n_ranges,
            n_beams,
            image_offset,
            gain_words,
        })
    }

    /// The samples, row by row, and the gain of each row where sent.
    fn image(&self, msg: &[u8]) -> (Vec<f32>, Option<Vec<f32>>) {
        let b = Bytes::new(msg);
        let (n, bytes) = (self.n_beams, self.sample_bytes);
        let row = n * bytes + if self.gain_words { 4 } else { 0 };
        let mut image = Vec::with_capacity(self.n_ranges * n);
        let mut gains = self.gain_words.then(|| Vec::with_capacity(self.n_ranges));
        for r in 0..self.n_ranges {
            let mut at = self.image_offset + r * row;
            if let Some(g) = gains.as_mut() {
                g.push(b.f32_le(at).unwrap_or(f32::NAN));
                at += 4;
            }
            // Unsigned little-endian samples of 1 to 4 bytes (checked to fit by `of`).
            image.extend(msg[at..at + n * bytes].chunks_exact(bytes).map(|c| {
                let mut w = [0u8; 4];
                w[..bytes].copy_from_slice(c);
                u32::from_le_bytes(w) as f32
            }));
        }
        (image, gains)
    }
}

/// Encodes a SimplePingResult (the inverse of [`parse_simple_ping`]): for the device emulator
/// and the tests. The image is written at the first 8-byte boundary after the bearings.
pub fn encode_simple_ping(p: &SimplePing) -> Vec<u8> {
    let v2 = p.version == 2;
    let fixed = if v2 { V2_LEN } else { V1_LEN };
    let image_offset = (fixed + 2 * p.n_beams).next_multiple_of(8);
    let row = p.n_beams * p.sample_bytes + if p.gains.is_some() { 4 } else { 0 };
    let image_size = p.n_ranges * row;
    let len = image_offset + image_size;
    let mut out = Vec::with_capacity(len);
    Header {
        msg_id: SIMPLE_PING_RESULT,
        msg_version: if v2 { 2 } else { 0 },
        payload_size: (len - HEADER_LEN) as u32,
        ..p.header
    }
    .write(&mut out);
    out.extend_from_slice(&[
        p.master_mode,
        p.ping_rate,
        0,
        p.gamma,
        p.flags | if p.gains.is_some() { 0x04 } else { 0 },
    ]);
    for v in [p.range_demand, p.gain_percent, p.speed_of_sound_m_s, 0.0] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    if v2 {
        out.extend_from_slice(&[0u8; 36]);
    }
    out.extend_from_slice(&p.ping_id.to_le_bytes());
    out.extend_from_slice(&p.status.to_le_bytes());
    let f = |out: &mut Vec<u8>, v: f64| out.extend_from_slice(&v.to_le_bytes());
    f(&mut out, p.frequency_hz);
    f(&mut out, p.temperature_c);
    f(&mut out, p.pressure_bar);
    if v2 {
        for v in [p.heading_deg, p.pitch_deg, p.roll_deg] {
            f(&mut out, v.unwrap_or(0.0));
        }
        f(&mut out, p.speed_of_sound_m_s);
        f(&mut out, p.ping_start_time);
    } else {
        f(&mut out, p.speed_of_sound_m_s);
        out.extend_from_slice(&(p.ping_start_time as u32).to_le_bytes());
    }
    out.push((p.sample_bytes.clamp(1, 4) - 1) as u8);
    f(&mut out, p.range_resolution_m);
    out.extend_from_slice(&(p.n_ranges as u16).to_le_bytes());
    out.extend_from_slice(&(p.n_beams as u16).to_le_bytes());
    if v2 {
        out.extend_from_slice(&[0u8; 16]);
    }
    for v in [image_offset as u32, image_size as u32, len as u32] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    debug_assert_eq!(out.len(), fixed);
    for &b in &p.bearings_deg {
        out.extend_from_slice(&((b * 100.0).round() as i16).to_le_bytes());
    }
    out.resize(image_offset, 0);
    for r in 0..p.n_ranges {
        if let Some(g) = &p.gains {
            out.extend_from_slice(&g.get(r).copied().unwrap_or(1.0).to_le_bytes());
        }
        for &v in &p.image[r * p.n_beams..(r + 1) * p.n_beams] {
            let v = v.max(0.0) as u32;
            out.extend_from_slice(&v.to_le_bytes()[..p.sample_bytes]);
        }
    }
    out
}

/// What a reader met besides good pings.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Skipped {
    /// Whole messages of other kinds (status, fire, ...), by message id.
    pub other_messages: std::collections::BTreeMap<u16, u64>,
    /// SimplePingResults that failed a check (each with a warning).
    pub bad_pings: u64,
    /// Bytes between messages that were not a message header.
    pub garbage_bytes: u64,
}

/// Messages back to back in a byte slice (a capture file).
pub struct Reader<'a> {
    name: String,
    data: &'a [u8],
    offset: usize,
    pub skipped: Skipped,
    /// A warning per fault, with its byte offset; at most [`MAX_WARNINGS`] kept.
    pub warnings: Vec<ReadWarning>,
}

/// Warnings kept per reader (the counts in [`Skipped`] go on).
pub const MAX_WARNINGS: usize = 100;

impl<'a> Reader<'a> {
    pub fn new(name: &str, data: &'a [u8]) -> Self {
        Reader {
            name: name.to_string(),
            data,
            offset: 0,
            skipped: Skipped::default(),
            warnings: Vec::new(),
        }
    }

    /// Byte offset of the next message (the file length once read).
    pub fn offset(&self) -> usize {
        self.offset
    }

    fn warn(&mut self, at: usize, message: String) {
        if self.warnings.len() < MAX_WARNINGS {
            self.warnings.push(ReadWarning::at(&self.name, at, message));
        }
    }

    /// The next offset at or after `from` where a plausible header starts, or the end.
    fn resync(&self, from: usize) -> usize {
        (from..self.data.len())
            .find(|&i| plausible(&self.data[i..]))
            .unwrap_or(self.data.len())
    }
}

/// A header with the magic, a payload under [`MAX_PAYLOAD`], a message id under 256.
fn plausible(b: &[u8]) -> bool {
    Header::parse(b).is_some_and(|h| (h.payload_size as usize) <= MAX_PAYLOAD && h.msg_id < 256)
}

impl Iterator for Reader<'_> {
    type Item = (usize, SimplePing);

    /// The next good SimplePingResult and its byte offset.
    fn next(&mut self) -> Option<(usize, SimplePing)> {
        loop {
            let at = self.offset;
            if at >= self.data.len() {
                return None;
            }
            let rest = &self.data[at..];
            if !plausible(rest) {
                let next = self.resync(at + 1);
                let why = if rest.len() < HEADER_LEN {
                    format!("{} trailing bytes, not a message header", rest.len())
                } else {
                    format!("no message header (magic 0x4f53, payload under {MAX_PAYLOAD} bytes); skipped {} bytes to the next", next - at)
                };
                self.warn(at, why);
                self.skipped.garbage_bytes += (next - at) as u64;
                self.offset = next;
                continue;
            }
            let h = Header::parse(rest).expect("plausible");
            let len = h.message_len();
            if rest.len() < len {
                self.warn(
                    at,
                    format!(
                        "message {} of {len} bytes but only {} remain: truncated",
                        h.msg_id,
                        rest.len()
                    ),
                );
                self.skipped.garbage_bytes += rest.len() as u64;
                self.offset = self.data.len();
                return None;
            }
            self.offset = at + len;
            if h.msg_id != SIMPLE_PING_RESULT {
                *self.skipped.other_messages.entry(h.msg_id).or_default() += 1;
                continue;
            }
            match parse_simple_ping(&rest[..len]) {
                Ok(p) => return Some((at, p)),
                Err((off, why)) => {
                    self.skipped.bad_pings += 1;
                    self.warn(at + off, format!("SimplePingResult skipped: {why}"));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small ping: `beams` beams over ±30°, `ranges` rows, sample = row + beam.
    pub(crate) fn ping(version: u8, sample_bytes: usize, gains: bool) -> SimplePing {
        let (ranges, beams) = (5, 4);
        SimplePing {
            header: Header {
                src_id: 7892,
                dst_id: 0,
                msg_id: SIMPLE_PING_RESULT,
                msg_version: 0,
                payload_size: 0,
            },
            version,
            master_mode: 2,
            ping_rate: 0,
            gamma: 127,
            flags: 0x19,
            range_demand: 2.0,
            gain_percent: 50.0,
            ping_id: 9,
            status: 0,
            frequency_hz: 2.1e6,
            temperature_c: 12.0,
            pressure_bar: 1.0,
            heading_deg: (version == 2).then_some(10.0),
            pitch_deg: (version == 2).then_some(1.0),
            roll_deg: (version == 2).then_some(-1.0),
            speed_of_sound_m_s: 1490.0,
            ping_start_time: 1234.0,
            sample_bytes,
            range_resolution_m: 0.4,
            n_ranges: ranges,
            n_beams: beams,
            bearings_deg: vec![-30.0, -10.0, 10.0, 30.0],
            gains: gains.then(|| vec![1.0, 2.0, 3.0, 4.0, 5.0]),
            image: (0..ranges * beams)
                .map(|i| ((i / beams) * 40 + i % beams) as f32)
                .collect(),
        }
    }

    #[test]
    fn every_version_and_sample_size_round_trips() {
        for version in [1, 2] {
            for bytes in 1..=4 {
                for gains in [false, true] {
                    let p = ping(version, bytes, gains);
                    let msg = encode_simple_ping(&p);
                    let q = parse_simple_ping(&msg).unwrap();
                    assert_eq!(q.image, p.image, "v{version} {bytes} bytes gains {gains}");
                    assert_eq!(q.gains, p.gains);
                    assert_eq!(q.bearings_deg, p.bearings_deg);
                    assert_eq!(
                        (q.version, q.sample_bytes, q.n_ranges, q.n_beams),
                        (version, bytes, 5, 4)
                    );
                    assert_eq!(q.heading_deg, p.heading_deg);
                    assert_eq!(q.ping_start_time, 1234.0);
                    assert!((q.range_m() - 2.0).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn inconsistent_sizes_are_errors_with_their_offset() {
        let good = encode_simple_ping(&ping(1, 1, false));
        let mut m = good.clone();
        m[97] = 7; // data size
        assert_eq!(parse_simple_ping(&m).unwrap_err().0, 97);
        let mut m = good.clone();
        m[114..118].copy_from_slice(&999u32.to_le_bytes()); // image size
        let (at, why) = parse_simple_ping(&m).unwrap_err();
        assert_eq!(at, 114);
        assert!(why.contains("5 rows × 4 bytes"), "{why}");
        let mut m = good.clone();
        m[110..114].copy_from_slice(&u32::MAX.to_le_bytes()); // image offset
        assert_eq!(parse_simple_ping(&m).unwrap_err().0, 110);
        let mut m = good.clone();
        m[108..110].copy_from_slice(&0u16.to_le_bytes()); // no beams
        assert!(parse_simple_ping(&m).unwrap_err().1.contains("empty image"));
        let mut m = good.clone();
        m[98..106].copy_from_slice(&f64::NAN.to_le_bytes());
        assert_eq!(parse_simple_ping(&m).unwrap_err().0, 98);
        assert!(parse_simple_ping(&good[..good.len() - 1])
            .unwrap_err()
            .1
            .contains("truncated"));
    }

    #[test]
    fn a_stream_skips_and_counts_what_it_cannot_use() {
        let good = encode_simple_ping(&ping(2, 2, true));
        let mut bad = encode_simple_ping(&ping(1, 1, false));
        bad[97] = 9;
        let mut status = Vec::new();
        Header {
            src_id: 1,
            dst_id: 0,
            msg_id: STATUS,
            msg_version: 0,
            payload_size: 4,
        }
        .write(&mut status);
        status.extend_from_slice(&[0; 4]);
        let mut stream = good.clone();
        stream.extend_from_slice(b"garbage!");
        stream.extend_from_slice(&bad);
        stream.extend_from_slice(&status);
        stream.extend_from_slice(&good);
        stream.extend_from_slice(&good[..100]);
        let mut r = Reader::new("t.raw", &stream);
        let offsets: Vec<usize> = r.by_ref().map(|(at, _)| at).collect();
        let second = good.len() + 8 + bad.len() + status.len();
        assert_eq!(offsets, vec![0, second]);
        assert_eq!(r.skipped.garbage_bytes, 8 + 100);
        assert_eq!(r.skipped.bad_pings, 1);
        assert_eq!(r.skipped.other_messages.get(&STATUS), Some(&1));
        let at: Vec<u64> = r.warnings.iter().map(|w| w.offset).collect();
        assert_eq!(
            at,
            vec![
                good.len() as u64,
                (good.len() + 8 + 97) as u64,
                (second + good.len()) as u64
            ]
        );
    }

    #[test]
    fn a_huge_payload_size_is_garbage_not_an_allocation() {
        let mut m = Vec::new();
        Header {
            src_id: 1,
            dst_id: 0,
            msg_id: SIMPLE_PING_RESULT,
            msg_version: 0,
            payload_size: u32::MAX,
        }
        .write(&mut m);
        m.extend_from_slice(&[0; 64]);
        let mut r = Reader::new("t.raw", &m);
        assert!(r.next().is_none());
        assert_eq!(r.skipped.garbage_bytes, m.len() as u64);
    }
}

//! eXtended Triton Format (XTF) reader (Triton Imaging "XTF File Format X41"), little-endian.
//!
//! A 1024-byte file header with 128-byte channel descriptions (`CHANINFO`) from offset 256 (a
//! further 1024-byte block for every 8 channels beyond 6), then packets. Every packet starts
//! with magic 0xFACE, a header type and its whole length, so packets of unknown types are
//! skipped by length and counted. Decoded: sonar pings (type 0, 8- and 16-bit samples), attitude
//! (3) and raw position (107). Navigation packets (42) are skipped and counted like any other
//! undecoded type: no file at hand carries one to check a decoder against.

use super::bytes::Bytes;
use super::time::utc;
use super::{FormatError, ReadWarning};
use sonarflow_runtime::Timestamp;
use std::collections::BTreeMap;

pub const MAGIC: u16 = 0xFACE;
pub const FILE_HEADER_LEN: usize = 1024;
const CHANINFO_LEN: usize = 128;
const PING_HEADER_LEN: usize = 256;
const CHAN_HEADER_LEN: usize = 64;

pub const TYPE_SONAR: u8 = 0;
pub const TYPE_ATTITUDE: u8 = 3;
pub const TYPE_NAVIGATION: u8 = 42;
pub const TYPE_POS_RAW_NAVIGATION: u8 = 107;

/// What a channel records, from `CHANINFO.TypeOfChannel`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ChannelRole {
    Subbottom,
    Port,
    Starboard,
    Bathymetry,
    Other(u8),
}

/// One `CHANINFO` entry.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ChanInfo {
    pub role: ChannelRole,
    pub sub_channel: u8,
    pub bytes_per_sample: u16,
    pub name: String,
    pub frequency_hz: f64,
}

/// The file header.
#[derive(Clone, Debug, serde::Serialize)]
pub struct XtfHeader {
    pub system_type: u8,
    pub recording_program: String,
    pub sonar_name: String,
    /// 0 metres (projected), 3 latitude/longitude.
    pub nav_units: u16,
    pub sonar_channels: u16,
    pub bathy_channels: u16,
    pub channels: Vec<ChanInfo>,
}

/// One channel of a sonar ping.
#[derive(Clone, Debug)]
pub struct XtfChannel {
    pub channel_number: u16,
    pub role: ChannelRole,
    pub slant_range_m: f64,
    pub time_duration_s: f64,
    pub frequency_hz: f64,
    pub bytes_per_sample: u16,
    pub samples: Vec<f32>,
}

/// A sonar ping packet with its header fields.
#[derive(Clone, Debug)]
pub struct XtfPing {
    pub offset: u64,
    pub ping_number: u32,
    pub time: Option<Timestamp>,
    /// As stored: half the sound speed (one-way travel convention), m/s.
    pub sound_velocity_half_m_s: f64,
    pub sensor_lat_deg: f64,
    pub sensor_lon_deg: f64,
    pub sensor_depth_m: f64,
    pub altitude_m: f64,
    pub pitch_deg: f64,
    pub roll_deg: f64,
    pub heading_deg: f64,
    /// `SensorSpeed`, knots.
    pub speed_knots: f64,
    pub channels: Vec<XtfChannel>,
}

impl XtfPing {
    /// Whether the ping header carries a position (ping 0 of many logs has all zeros).
    pub fn has_position(&self) -> bool {
        self.sensor_lat_deg != 0.0 || self.sensor_lon_deg != 0.0
    }
}

/// An attitude packet (type 3).
#[derive(Clone, Debug)]
pub struct XtfAttitude {
    pub time: Option<Timestamp>,
    pub pitch_deg: f64,
    pub roll_deg: f64,
    pub heave_m: f64,
    pub heading_deg: f64,
}

/// A position packet (type 107 raw navigation, or 42 navigation).
#[derive(Clone, Debug)]
pub struct XtfPosition {
    pub time: Option<Timestamp>,
    /// Latitude or northing, as the file's `nav_units` say.
    pub y: f64,
    /// Longitude or easting.
    pub x: f64,
    pub altitude_m: f64,
}

/// One packet.
#[derive(Clone, Debug)]
pub enum XtfRecord {
    Sonar(XtfPing),
    Attitude(XtfAttitude),
    Position(XtfPosition),
    /// A packet whose type this reader does not decode; skipped by its length.
    Skipped {
        header_type: u8,
        offset: u64,
        len: u32,
    },
}

/// Iterates the packets of an XTF file held in memory.
pub struct XtfReader<'a> {
    name: String,
    data: &'a [u8],
    pub header: XtfHeader,
    offset: usize,
    done: bool,
    pub warnings: Vec<ReadWarning>,
    /// Packets seen, by header type.
    pub counts: BTreeMap<u8, u64>,
}

fn parse_header(name: &str, data: &[u8]) -> Result<XtfHeader, FormatError> {
    let b = Bytes::new(data);
    if data.len() < FILE_HEADER_LEN {
        return Err(FormatError::new(
            name,
            data.len() as u64,
            format!(
                "not an XTF file: {} bytes, shorter than the 1024-byte file header",
                data.len()
            ),
        ));
    }
    if data[0] != 0x7B {
        return Err(FormatError::new(
            name,
            0,
            format!(
                "not an XTF file: FileFormat byte is 0x{:02X}, expected 0x7B",
                data[0]
            ),
        ));
    }
    let sonar_channels = b.u16_le(166).unwrap_or(0);
    let bathy_channels = b.u16_le(168).unwrap_or(0);
    let snippet = b.u8(170).unwrap_or(0) as u16;
    let forward = b.u8(171).unwrap_or(0) as u16;
    let echo = b.u16_le(172).unwrap_or(0);
    let interf = b.u8(174).unwrap_or(0) as u16;
    let total = [
        sonar_channels,
        bathy_channels,
        snippet,
        forward,
        echo,
        interf,
    ]
    .iter()
    .map(|&n| n as usize)
    .sum::<usize>();
    let mut channels = Vec::new();
    for i in 0..total.min(64) {
        // Six entries fit the first 1024 bytes; further blocks of 1024 follow the header, but
        // only if the file declares them, which none of ours do beyond 6. Read where they are.
        let at = 256 + i * CHANINFO_LEN;
        let Some(type_of_channel) = b.u8(at) else {
            break;
        };
        let role = match type_of_channel {
            0 => ChannelRole::Subbottom,
            1 => ChannelRole::Port,
            2 => ChannelRole::Starboard,
            3 => ChannelRole::Bathymetry,
            o => ChannelRole::Other(o),
        };
        channels.push(ChanInfo {
            role,
            sub_channel: b.u8(at + 1).unwrap_or(0),
            bytes_per_sample: b.u16_le(at + 6).unwrap_or(0),
            name: b.text(at + 12, 16).unwrap_or_default(),
            frequency_hz: b.f32_le(at + 32).unwrap_or(0.0) as f64 * 1000.0,
        });
    }
    Ok(XtfHeader {
        system_type: data[1],
        recording_program: b.text(2, 8).unwrap_or_default(),
        sonar_name: b.text(18, 16).unwrap_or_default(),
        nav_units: b.u16_le(164).unwrap_or(0),
        sonar_channels,
        bathy_channels,
        channels,
    })
}

impl<'a> XtfReader<'a> {
    pub fn new(name: &str, data: &'a [u8]) -> Result<Self, FormatError> {
        let header = parse_header(name, data)?;
        // Files with more than 6 channels have extra 1024-byte header blocks.
        let extra = header.channels.len().saturating_sub(6).div_ceil(8) * 1024;
        Ok(XtfReader {
            name: name.to_string(),
            data,
            header,
            offset: FILE_HEADER_LEN + extra,
            done: false,
            warnings: Vec::new(),
            counts: BTreeMap::new(),
        })
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// Byte offset of the next packet.
    pub fn offset(&self) -> usize {
        self.offset
    }

    fn warn(&mut self, offset: usize, message: String) {
        self.warnings
            .push(ReadWarning::at(&self.name, offset, message));
        self.done = true;
    }

    fn parse_ping(&mut self, at: usize, rec: Bytes<'a>) -> Option<XtfPing> {
        let time = calendar(rec, 14, rec.u8(21)? as u64 * 10_000_000)?;
        let n_chans = rec.u16_le(4)? as usize;
        let mut ping = XtfPing {
            offset: at as u64,
            ping_number: rec.u32_le(28)?,
            time,
            sound_velocity_half_m_s: rec.f32_le(32)? as f64,
            sensor_lat_deg: rec.f64_le(160)?,
            sensor_lon_deg: rec.f64_le(168)?,
            sensor_depth_m: rec.f32_le(192)? as f64,
            altitude_m: rec.f32_le(196)? as f64,
            pitch_deg: rec.f32_le(204)? as f64,
            roll_deg: rec.f32_le(208)? as f64,
            heading_deg: rec.f32_le(212)? as f64,
            speed_knots: rec.f32_le(152)? as f64,
            channels: Vec::with_capacity(n_chans),
        };
        let mut p = PING_HEADER_LEN;
        for _ in 0..n_chans {
            let Some(ch) = rec.slice(p, CHAN_HEADER_LEN) else {
                self.warn(
                    at + p,
                    "sonar ping: channel header runs past the record".into(),
                );
                return None;
            };
            let ch = Bytes::new(ch);
            let channel_number = ch.u16_le(0)?;
            let num_samples = ch.u32_le(42)? as usize;
            let info = self.header.channels.get(channel_number as usize);
            let Some(info) = info else {
                self.warn(
                    at + p,
                    format!(
                        "sonar ping {}: channel number {channel_number} has no CHANINFO entry ({} declared)",
                        ping.ping_number,
                        self.header.channels.len()
                    ),
                );
                return None;
            };
            let bps = info.bytes_per_sample;
            let role = info.role;
            let info_freq = info.frequency_hz;
            let len = num_samples.saturating_mul(bps as usize);
            let Some(raw) = rec.slice(p + CHAN_HEADER_LEN, len) else {
                self.warn(
                    at + p,
                    format!(
                        "sonar ping {}: {num_samples} samples of {bps} bytes run past the record",
                        ping.ping_number
                    ),
                );
                return None;
            };
            let samples: Vec<f32> = match bps {
                1 => raw.iter().map(|&v| v as f32).collect(),
                2 => raw
                    .chunks_exact(2)
                    .map(|c| u16::from_le_bytes([c[0], c[1]]) as f32)
                    .collect(),
                4 => raw
                    .chunks_exact(4)
                    .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f32)
                    .collect(),
                other => {
                    self.warn(
                        at + p,
                        format!("sonar ping: unsupported BytesPerSample {other} in CHANINFO"),
                    );
                    return None;
                }
            };
            let freq_khz = ch.u16_le(26)? as f64;
            ping.channels.push(XtfChannel {
                channel_number,
                role,
                slant_range_m: ch.f32_le(4)? as f64,
                time_duration_s: ch.f32_le(16)? as f64,
                frequency_hz: if freq_khz > 0.0 {
                    freq_khz * 1000.0
                } else {
                    info_freq
                },
                bytes_per_sample: bps,
                samples,
            });
            p += CHAN_HEADER_LEN + len;
        }
        Some(ping)
    }
}

fn attitude(rec: Bytes<'_>) -> Option<XtfAttitude> {
    let ms = rec.u16_le(61)? as u64;
    Some(XtfAttitude {
        time: calendar(rec, 54, ms * 1_000_000)?,
        pitch_deg: rec.f32_le(30)? as f64,
        roll_deg: rec.f32_le(34)? as f64,
        heave_m: rec.f32_le(38)? as f64,
        heading_deg: rec.f32_le(50)? as f64,
    })
}

/// Year (u16) at `at`, then month, day, hour, minute and second (u8), plus `nanos`.
fn calendar(rec: Bytes<'_>, at: usize, nanos: u64) -> Option<Option<Timestamp>> {
    Some(utc(
        rec.u16_le(at)? as i64,
        rec.u8(at + 2)? as u32,
        rec.u8(at + 3)? as u32,
        rec.u8(at + 4)? as u32,
        rec.u8(at + 5)? as u32,
        rec.u8(at + 6)? as u32,
        nanos,
    ))
}

fn pos_raw(rec: Bytes<'_>) -> Option<XtfPosition> {
    // MicroSeconds holds units of 0.0001 s (0..9999).
    let tenth_ms = rec.u16_le(21)? as u64;
    Some(XtfPosition {
        time: calendar(rec, 14, tenth_ms * 100_000)?,
        y: rec.f64_le(23)?,
        x: rec.f64_le(31)?,
        altitude_m: rec.f64_le(39)?,
    })
}

impl<'a> Iterator for XtfReader<'a> {
    type Item = XtfRecord;

    fn next(&mut self) -> Option<XtfRecord> {
        if self.done || self.offset >= self.data.len() {
            return None;
        }
        let at = self.offset;
        let b = Bytes::new(&self.data[at..]);
        let (Some(magic), Some(header_type), Some(len)) = (b.u16_le(0), b.u8(2), b.u32_le(10))
        else {
            self.warn(
                at,
                format!(
                    "{} trailing byte(s): too short for a packet header",
                    self.data.len() - at
                ),
            );
            return None;
        };
        if magic != MAGIC {
            self.warn(
                at,
                format!(
                    "expected packet magic 0xFACE, found 0x{magic:04X}: garbled or trailing data"
                ),
            );
            return None;
        }
        let len_usize = len as usize;
        if len_usize < 14 {
            self.warn(
                at,
                format!("packet length {len} is shorter than a packet header"),
            );
            return None;
        }
        let Some(rec) = b.slice(0, len_usize) else {
            self.warn(
                at,
                format!(
                    "packet of type {header_type} declares {len} bytes but only {} remain: truncated",
                    self.data.len() - at
                ),
            );
            return None;
        };
        let rec = Bytes::new(rec);
        self.offset = at + len_usize;
        let short = |s: &mut Self| {
            s.warn(
                at,
                format!("packet of type {header_type} is too short for its fields"),
            );
        };
        let item = match header_type {
            TYPE_SONAR => match self.parse_ping(at, rec) {
                Some(p) => XtfRecord::Sonar(p),
                None => {
                    if !self.done {
                        short(self);
                    }
                    return None;
                }
            },
            TYPE_ATTITUDE => match attitude(rec) {
                Some(a) => XtfRecord::Attitude(a),
                None => {
                    short(self);
                    return None;
                }
            },
            TYPE_POS_RAW_NAVIGATION => match pos_raw(rec) {
                Some(p) => XtfRecord::Position(p),
                None => {
                    short(self);
                    return None;
                }
            },
            other => XtfRecord::Skipped {
                header_type: other,
                offset: at as u64,
                len,
            },
        };
        *self.counts.entry(header_type).or_default() += 1;
        Some(item)
    }
}

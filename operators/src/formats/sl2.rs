//! Lowrance SL2 reader, little-endian.
//!
//! An 8-byte file header (u16 format 2 = sl2, u16 version, u16 block size, u16 0), then frames:
//! a 144-byte header (own offset @0, frame size @28, channel @32, packet size @34, frame index
//! @36, upper/lower limit @40/@44 in feet, frequency code @50, water depth @64 in feet, GPS speed
//! @100 in knots, temperature @104, lon/lat @108/@112 as spherical Mercator with R =
//! 6356752.3142 m, course @120 and heading @128 in radians, altitude @124 in feet, flags @132,
//! time @140 in ms) and `packet size` u8 samples.
//! Channels: 0 primary, 1 secondary, 2 down scan, 3 side left, 4 side right, 5 composite side.

use super::bytes::Bytes;
use super::{FormatError, ReadWarning};

pub const HEADER_LEN: usize = 8;
pub const FRAME_HEADER_LEN: usize = 144;
pub const MERCATOR_RADIUS_M: f64 = 6_356_752.314_2;

#[derive(Clone, Debug, serde::Serialize)]
pub struct Sl2Header {
    pub format: u16,
    pub version: u16,
    pub block_size: u16,
}

/// One frame.
#[derive(Clone, Debug)]
pub struct Sl2Frame {
    pub offset: u64,
    pub channel: u16,
    pub frame_index: u32,
    pub upper_limit_ft: f32,
    pub lower_limit_ft: f32,
    pub frequency_code: u8,
    pub depth_ft: f32,
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub gps_speed_knots: f32,
    pub temperature_c: f32,
    pub course_rad: f32,
    pub heading_rad: f32,
    pub altitude_ft: f32,
    pub time_ms: u32,
    pub samples: Vec<u8>,
    /// The file ended inside this frame's samples; `samples` holds what was there.
    pub truncated: bool,
    /// Samples the header declared.
    pub declared_samples: usize,
}

pub fn channel_name(ch: u16) -> &'static str {
    match ch {
        0 => "primary",
        1 => "secondary",
        2 => "down_scan",
        3 => "side_left",
        4 => "side_right",
        5 => "side_composite",
        _ => "other",
    }
}

/// Frequency in Hz of a frequency code (the centre of chirp bands).
pub fn frequency_hz(code: u8) -> f64 {
    match code {
        0 => 200e3,
        1 => 50e3,
        2 => 83e3,
        3 => 455e3,
        4 => 800e3,
        5 => 38e3,
        6 => 28e3,
        7 => 170e3,
        8 => 120e3,
        9 => 50e3,
        10 => 35e3,
        _ => f64::NAN,
    }
}

/// Mercator (x, y) of SL2 to (lat, lon) degrees.
pub fn to_lat_lon(x: i32, y: i32) -> (f64, f64) {
    let lon = x as f64 / MERCATOR_RADIUS_M;
    let lat = 2.0 * (y as f64 / MERCATOR_RADIUS_M).exp().atan() - std::f64::consts::FRAC_PI_2;
    (lat.to_degrees(), lon.to_degrees())
}

pub struct Sl2Reader<'a> {
    name: String,
    data: &'a [u8],
    pub header: Sl2Header,
    offset: usize,
    done: bool,
    pub warnings: Vec<ReadWarning>,
}

impl<'a> Sl2Reader<'a> {
    pub fn new(name: &str, data: &'a [u8]) -> Result<Self, FormatError> {
        let b = Bytes::new(data);
        let (Some(format), Some(version), Some(block_size)) =
            (b.u16_le(0), b.u16_le(2), b.u16_le(4))
        else {
            return Err(FormatError::new(
                name,
                0,
                "not an SL2 file: shorter than its 8-byte header",
            ));
        };
        if format != 2 {
            return Err(FormatError::new(
                name,
                0,
                format!(
                    "not an SL2 file: format field is {format}, expected 2 (1 is SLG, 3 is SL3)"
                ),
            ));
        }
        Ok(Sl2Reader {
            name: name.to_string(),
            data,
            header: Sl2Header {
                format,
                version,
                block_size,
            },
            offset: HEADER_LEN,
            done: false,
            warnings: Vec::new(),
        })
    }

    /// Byte offset of the next record (the file length once fully read).
    pub fn offset(&self) -> usize {
        self.offset
    }

    fn warn(&mut self, offset: usize, message: String) {
        self.warnings
            .push(ReadWarning::at(&self.name, offset, message));
        self.done = true;
    }
}

impl Iterator for Sl2Reader<'_> {
    type Item = Sl2Frame;

    fn next(&mut self) -> Option<Sl2Frame> {
        if self.done || self.offset >= self.data.len() {
            return None;
        }
        let at = self.offset;
        let remaining = self.data.len() - at;
        let Some(h) = self.data.get(at..at + FRAME_HEADER_LEN) else {
            self.warn(
                at,
                format!("{remaining} trailing byte(s): too short for a frame header"),
            );
            return None;
        };
        let h = Bytes::new(h);
        let own = h.u32_le(0).unwrap_or(0);
        let frame_size = h.u16_le(28).unwrap_or(0) as usize;
        let packet = h.u16_le(34).unwrap_or(0) as usize;
        if own as usize != at || frame_size < FRAME_HEADER_LEN {
            self.warn(
                at,
                format!("garbled frame header (own offset field {own}, frame size {frame_size})"),
            );
            return None;
        }
        let x = h.i32_le(108).unwrap_or(0);
        let y = h.i32_le(112).unwrap_or(0);
        let (lat_deg, lon_deg) = to_lat_lon(x, y);
        let start = at + FRAME_HEADER_LEN;
        let avail = self.data.len().saturating_sub(start).min(packet);
        let truncated = avail < packet;
        let frame = Sl2Frame {
            offset: at as u64,
            channel: h.u16_le(32).unwrap_or(0),
            frame_index: h.u32_le(36).unwrap_or(0),
            upper_limit_ft: h.f32_le(40).unwrap_or(0.0),
            lower_limit_ft: h.f32_le(44).unwrap_or(0.0),
            frequency_code: h.u8(50).unwrap_or(0),
            depth_ft: h.f32_le(64).unwrap_or(0.0),
            lat_deg,
            lon_deg,
            gps_speed_knots: h.f32_le(100).unwrap_or(0.0),
            temperature_c: h.f32_le(104).unwrap_or(0.0),
            course_rad: h.f32_le(120).unwrap_or(0.0),
            heading_rad: h.f32_le(128).unwrap_or(0.0),
            altitude_ft: h.f32_le(124).unwrap_or(0.0),
            time_ms: h.u32_le(140).unwrap_or(0),
            samples: self.data[start..start + avail].to_vec(),
            truncated,
            declared_samples: packet,
        };
        if truncated {
            self.warn(
                at,
                format!(
                    "last frame cut short: {avail} of {packet} sample bytes (file ends at {})",
                    self.data.len()
                ),
            );
        } else {
            self.offset = at + frame_size.max(FRAME_HEADER_LEN + packet);
        }
        Some(frame)
    }
}

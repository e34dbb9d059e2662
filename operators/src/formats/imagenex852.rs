//! Imagenex 852 `.852` files (scanning sonar head and echo sounder), big-endian.
//!
//! Each shot is a record of 128, 384 or 640 bytes: a 100-byte file header ("852", the echo byte
//! count index, total bytes, date "DD-MMM-YYYY", time "HH:MM:SS", hundredths ".hh", mode @37,
//! start gain @38, sector @39, train angle @40, pulse length @44, sound velocity @46, operating
//! frequency @87, head id @88), a 12-byte return header ("IGX"/"IMX"/"IPX", head id, range @7,
//! profile range and data bytes as 7-bit low/high pairs @8/@10), the echo bytes (0, 252 or
//! 500), the terminator 0xFC and zero fill. Layout from the manufacturer's "Data storage file
//! format (.852)" sheet.
//!
//! Sound velocity: bit 7 of byte 46 set means the speed is `((b46 & 0x7F) << 8 | b47) / 10`
//! m/s, clear means the default 1500 m/s. (A reader that takes the field little-endian, as
//! some tools do, sees the flag clear and reports 1500.)

use super::bytes::Bytes;
use super::time::utc;
use super::{FormatError, ReadWarning};
use sonarflow_runtime::Timestamp;

pub const HEADER_LEN: usize = 100;
pub const RETURN_HEADER_LEN: usize = 12;
pub const TERMINATOR: u8 = 0xFC;

/// One shot.
#[derive(Clone, Debug)]
pub struct Shot {
    pub offset: u64,
    /// Record size on disk (128, 384 or 640).
    pub record_len: usize,
    /// None when the date/time fields do not parse (some loggers overwrite them).
    pub time: Option<Timestamp>,
    /// The raw date, time and hundredths fields as text.
    pub time_text: String,
    pub mode: u8,
    pub start_gain_db: u8,
    pub sector_size_deg: f64,
    pub train_angle_deg: f64,
    pub pulse_length_us: u8,
    pub sound_speed_m_s: f64,
    /// True when the file gives the speed (flag bit set), false for the 1500 m/s default.
    pub sound_speed_given: bool,
    pub operating_frequency_code: u8,
    pub head_id: u8,
    pub return_kind: String,
    pub range_m: f64,
    /// First-return range the head computed ("profile range"), in its units (cm for the echo
    /// sounder).
    pub profile_range: u16,
    pub echo: Vec<u8>,
}

impl Shot {
    pub fn is_echo_sounder(&self) -> bool {
        (0x11..=0x15).contains(&self.head_id)
    }
}

fn month(m: &str) -> Option<u32> {
    let months = [
        "JAN", "FEB", "MAR", "APR", "MAY", "JUN", "JUL", "AUG", "SEP", "OCT", "NOV", "DEC",
    ];
    months
        .iter()
        .position(|x| x.eq_ignore_ascii_case(m))
        .map(|i| i as u32 + 1)
}

fn parse_time(date: &str, time: &str, hundredths: &str) -> Option<Timestamp> {
    let mut d = date.split('-');
    let day: u32 = d.next()?.parse().ok()?;
    let mon = month(d.next()?)?;
    let year: i64 = d.next()?.parse().ok()?;
    let mut t = time.split(':');
    let h: u32 = t.next()?.parse().ok()?;
    let mi: u32 = t.next()?.parse().ok()?;
    let s: u32 = t.next()?.parse().ok()?;
    let hs: u64 = hundredths.trim_start_matches('.').parse().ok()?;
    if hs > 99 {
        return None;
    }
    utc(year, mon, day, h, mi, s, hs * 10_000_000)
}

/// 7-bit low/high pair as the 852 sends them.
fn seven_bit(lo: u8, hi: u8) -> u16 {
    (((hi & 0x7F) as u16) << 7) | (lo & 0x7F) as u16
}

pub struct Reader852<'a> {
    name: String,
    data: &'a [u8],
    offset: usize,
    done: bool,
    pub warnings: Vec<ReadWarning>,
}

impl<'a> Reader852<'a> {
    pub fn new(name: &str, data: &'a [u8]) -> Result<Self, FormatError> {
        if data.len() < 3 || &data[..3] != b"852" {
            return Err(FormatError::new(
                name,
                0,
                "not an Imagenex 852 file: it does not start with \"852\"",
            ));
        }
        Ok(Reader852 {
            name: name.to_string(),
            data,
            offset: 0,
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

    fn parse(&self, at: usize) -> Result<Shot, (usize, String)> {
        let b = Bytes::new(&self.data[at..]);
        if b.slice(0, 3) != Some(&b"852"[..]) {
            return Err((
                at,
                "expected a record starting with \"852\": garbled or trailing data".into(),
            ));
        }
        let index = b.u8(3).ok_or((at, "record header truncated".to_string()))?;
        let echo_len = match index {
            0 => 0,
            2 => 252,
            3 => 500,
            other => {
                return Err((
                    at + 3,
                    format!("unknown echo byte count index {other} (0, 2 or 3)"),
                ))
            }
        };
        let record_len = b
            .u16_be(4)
            .ok_or((at, "record header truncated".to_string()))? as usize;
        let expected = match echo_len {
            0 => 128,
            252 => 384,
            _ => 640,
        };
        if record_len != expected {
            return Err((
                at + 4,
                format!("record size {record_len} does not match {echo_len} echo bytes (expected {expected})"),
            ));
        }
        let rec = b.slice(0, record_len).ok_or_else(|| {
            (
                at,
                format!(
                    "record of {record_len} bytes but only {} remain: truncated",
                    self.data.len() - at
                ),
            )
        })?;
        let r = Bytes::new(rec);
        let date = r.text(8, 12).unwrap_or_default();
        let time = r.text(20, 9).unwrap_or_default();
        let hund = r.text(29, 4).unwrap_or_default();
        let ss_hi = r.u8(46).unwrap_or(0);
        let ss_lo = r.u8(47).unwrap_or(0);
        let given = ss_hi & 0x80 != 0;
        let sound_speed = if given {
            ((((ss_hi & 0x7F) as u16) << 8) | ss_lo as u16) as f64 / 10.0
        } else {
            1500.0
        };
        let ret = Bytes::new(&rec[HEADER_LEN..]);
        let kind = ret.text(0, 3).unwrap_or_default();
        if !matches!(kind.as_str(), "IGX" | "IMX" | "IPX") {
            return Err((
                at + HEADER_LEN,
                format!("return header `{kind}` is not IGX, IMX or IPX"),
            ));
        }
        let echo_at = HEADER_LEN + RETURN_HEADER_LEN;
        let term = r.u8(echo_at + echo_len).unwrap_or(0);
        if term != TERMINATOR {
            return Err((
                at + echo_at + echo_len,
                format!("expected the terminator 0xFC after the echo bytes, found 0x{term:02X}"),
            ));
        }
        Ok(Shot {
            offset: at as u64,
            record_len,
            time: parse_time(&date, &time, &hund),
            time_text: format!("{date} {time}{hund}"),
            mode: r.u8(37).unwrap_or(0),
            start_gain_db: r.u8(38).unwrap_or(0),
            sector_size_deg: r.u8(39).unwrap_or(0) as f64 * 3.0,
            train_angle_deg: (r.u8(40).unwrap_or(70) as f64 - 70.0) * 3.0,
            pulse_length_us: r.u8(44).unwrap_or(0),
            sound_speed_m_s: sound_speed,
            sound_speed_given: given,
            operating_frequency_code: r.u8(87).unwrap_or(0),
            head_id: ret.u8(3).unwrap_or(0),
            return_kind: kind,
            range_m: ret.u8(7).unwrap_or(0) as f64,
            profile_range: seven_bit(ret.u8(8).unwrap_or(0), ret.u8(9).unwrap_or(0)),
            echo: rec[echo_at..echo_at + echo_len].to_vec(),
        })
    }
}

impl Iterator for Reader852<'_> {
    type Item = Shot;

    fn next(&mut self) -> Option<Shot> {
        if self.done || self.offset >= self.data.len() {
            return None;
        }
        match self.parse(self.offset) {
            Ok(shot) => {
                self.offset += shot.record_len;
                Some(shot)
            }
            Err((at, msg)) => {
                self.warn(at, msg);
                None
            }
        }
    }
}

//! Humminbird recordings: a `.DAT` file and a folder of `Bnnn.SON` / `Bnnn.IDX` beam files,
//! big-endian.
//!
//! The DAT layout depends on its length; the 64-byte layout is decoded (unix time @20, UTM
//! easting @24 and northing @28 in Humminbird's spherical Mercator, file name @32). Each SON
//! ping starts with `C0 DE AB 21`, then tag/value pairs ending with `0x21`: tags `0x5X` carry one
//! byte, tags `0x8X`, `0x9X` and `0xAX` four; then the u8 samples (count from tag `0xA0`).
//! Beams: B000/B001 down-looking (83/200 kHz), B002 port and B003 starboard side-scan.

use super::bytes::Bytes;
use super::{FormatError, ReadWarning};
use sonarflow_runtime::Timestamp;
use std::path::{Path, PathBuf};

pub const PING_MAGIC: [u8; 4] = [0xC0, 0xDE, 0xAB, 0x21];
/// Radius of Humminbird's spherical Mercator projection, metres.
pub const EARTH_RADIUS_M: f64 = 6_378_388.0;

/// The DAT file of a recording.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DatFile {
    pub len: usize,
    pub unix_time_s: u32,
    pub utm_e: i32,
    pub utm_n: i32,
    pub file_name: String,
}

impl DatFile {
    pub fn parse(name: &str, data: &[u8]) -> Result<DatFile, FormatError> {
        let b = Bytes::new(data);
        if data.len() != 64 {
            return Err(FormatError::new(
                name,
                0,
                format!(
                    "Humminbird DAT of {} bytes: only the 64-byte layout is supported",
                    data.len()
                ),
            ));
        }
        if data[0] != 0xC1 {
            return Err(FormatError::new(
                name,
                0,
                format!(
                    "not a Humminbird DAT file: first byte 0x{:02X}, expected 0xC1",
                    data[0]
                ),
            ));
        }
        Ok(DatFile {
            len: data.len(),
            unix_time_s: b.u32_be(20).unwrap_or(0),
            utm_e: b.i32_be(24).unwrap_or(0),
            utm_n: b.i32_be(28).unwrap_or(0),
            file_name: b.text(32, 12).unwrap_or_default(),
        })
    }
}

/// Factor from the spherical-Mercator latitude to geodetic latitude, `tan φ = k · tan φ_s`.
/// Humminbird's northing is a spherical Mercator on R = 6378388 m; the established readers
/// (PyHum, pingverter) apply this factor, and only with it do positions match theirs (to 1e-12
/// degrees on the reference recording; without it latitude is ~0.19° south).
pub const LATITUDE_FACTOR: f64 = 1.006_764_292_7;

/// Humminbird easting/northing to latitude and longitude, degrees.
pub fn to_lat_lon(utm_e: i32, utm_n: i32) -> (f64, f64) {
    let lon = utm_e as f64 / EARTH_RADIUS_M;
    let lat_s = 2.0 * (utm_n as f64 / EARTH_RADIUS_M).exp().atan() - std::f64::consts::FRAC_PI_2;
    let lat = (lat_s.tan() * LATITUDE_FACTOR).atan();
    (lat.to_degrees(), lon.to_degrees())
}

/// One SON ping.
#[derive(Clone, Debug)]
pub struct SonPing {
    pub offset: u64,
    pub record: u32,
    /// Milliseconds since the DAT time.
    pub time_ms: u32,
    pub utm_e: i32,
    pub utm_n: i32,
    pub heading_deg: f64,
    pub speed_m_s: f64,
    pub depth_m: f64,
    pub beam: u8,
    pub frequency_hz: u32,
    pub samples: Vec<u8>,
}

impl SonPing {
    pub fn lat_lon(&self) -> (f64, f64) {
        to_lat_lon(self.utm_e, self.utm_n)
    }

    pub fn time(&self, dat: &DatFile) -> Timestamp {
        Timestamp(dat.unix_time_s as i64 * 1_000_000_000 + self.time_ms as i64 * 1_000_000)
    }
}

/// The offset of the first ping marker at or after `from`.
fn next_marker(data: &[u8], from: usize) -> Option<usize> {
    data.get(from..)?
        .windows(PING_MAGIC.len())
        .position(|w| w == PING_MAGIC)
        .map(|k| from + k)
}

/// Iterates the pings of one SON file held in memory.
pub struct SonReader<'a> {
    name: String,
    data: &'a [u8],
    offset: usize,
    done: bool,
    pub warnings: Vec<ReadWarning>,
}

impl<'a> SonReader<'a> {
    /// A reader from the file's first ping marker: a garbled start (a zeroed first header,
    /// say) is skipped with a warning; a file with no marker at all is refused.
    pub fn new(name: &str, data: &'a [u8]) -> Result<Self, FormatError> {
        let Some(first) = next_marker(data, 0) else {
            return Err(FormatError::new(
                name,
                0,
                "not a Humminbird SON file: no ping (C0 DE AB 21) in it",
            ));
        };
        let mut warnings = Vec::new();
        if first > 0 {
            warnings.push(ReadWarning::at(
                name,
                0,
                format!("no ping at the start: skipped {first} bytes to the first ping marker"),
            ));
        }
        Ok(SonReader {
            name: name.to_string(),
            data,
            offset: first,
            done: false,
            warnings,
        })
    }

    /// Byte offset of the next ping (the file length once fully read).
    pub fn offset(&self) -> usize {
        self.offset
    }

    /// The ping at `offset` (one this reader returned before, by its [`SonPing::offset`]).
    pub fn ping_at(&self, offset: usize) -> Option<SonPing> {
        if offset >= self.data.len() {
            return None;
        }
        self.parse(offset).ok().map(|(p, _)| p)
    }

    fn warn(&mut self, offset: usize, message: String) {
        self.warnings
            .push(ReadWarning::at(&self.name, offset, message));
    }

    fn parse(&self, at: usize) -> Result<(SonPing, usize), (usize, String)> {
        let b = Bytes::new(&self.data[at..]);
        if b.slice(0, 4) != Some(&PING_MAGIC[..]) {
            return Err((
                at,
                "expected a ping (C0 DE AB 21): garbled or trailing data".into(),
            ));
        }
        let mut p = 4;
        let mut ping = SonPing {
            offset: at as u64,
            record: 0,
            time_ms: 0,
            utm_e: 0,
            utm_n: 0,
            heading_deg: 0.0,
            speed_m_s: 0.0,
            depth_m: 0.0,
            beam: 0,
            frequency_hz: 0,
            samples: Vec::new(),
        };
        let mut count = None;
        let truncated = |p: usize| (at + p, "ping header truncated".to_string());
        loop {
            let tag = b.u8(p).ok_or_else(|| truncated(p))?;
            if tag == 0x21 {
                p += 1;
                break;
            }
            match tag >> 4 {
                0x5 => {
                    let v = b.u8(p + 1).ok_or_else(|| truncated(p))?;
                    if tag == 0x50 {
                        ping.beam = v;
                    }
                    p += 2;
                }
                0x8..=0xA => {
                    let v = b.u32_be(p + 1).ok_or_else(|| truncated(p))?;
                    match tag {
                        0x80 => ping.record = v,
                        0x81 => ping.time_ms = v,
                        0x82 => ping.utm_e = v as i32,
                        0x83 => ping.utm_n = v as i32,
                        0x84 => ping.heading_deg = (v & 0xFFFF) as f64 / 10.0,
                        0x85 => ping.speed_m_s = (v & 0xFFFF) as f64 / 10.0,
                        0x87 => ping.depth_m = v as f64 / 10.0,
                        0x92 => ping.frequency_hz = v,
                        0xA0 => count = Some(v as usize),
                        _ => {}
                    }
                    p += 5;
                }
                _ => {
                    return Err((at + p, format!("unknown ping header tag 0x{tag:02X}")));
                }
            }
            if p > 256 {
                return Err((at, "ping header without its end tag 0x21".into()));
            }
        }
        let n = count.ok_or_else(|| {
            (
                at,
                "ping header without a sample count (tag 0xA0)".to_string(),
            )
        })?;
        let samples = b.slice(p, n).ok_or_else(|| {
            (
                at + p,
                format!(
                    "ping {}: {n} samples declared, {} bytes remain: truncated",
                    ping.record,
                    self.data.len() - at - p
                ),
            )
        })?;
        ping.samples = samples.to_vec();
        Ok((ping, p + n))
    }
}

impl Iterator for SonReader<'_> {
    type Item = SonPing;

    /// The next ping. A ping that cannot be read is reported and skipped: reading goes on at
    /// the next ping marker after it (every ping starts with one), so one corrupt ping does
    /// not lose the rest of the file.
    fn next(&mut self) -> Option<SonPing> {
        while !self.done && self.offset < self.data.len() {
            match self.parse(self.offset) {
                Ok((ping, len)) => {
                    self.offset += len;
                    return Some(ping);
                }
                Err((at, msg)) => match next_marker(self.data, self.offset + 1) {
                    Some(next) => {
                        let skipped = next - self.offset;
                        self.warn(at, format!("{msg}; skipped {skipped} bytes to the next ping marker, at offset {next}"));
                        self.offset = next;
                    }
                    None => {
                        self.warn(at, format!("{msg}; no ping after it"));
                        self.done = true;
                    }
                },
            }
        }
        None
    }
}

/// The files of one recording.
#[derive(Clone, Debug)]
pub struct Recording {
    pub dat_path: PathBuf,
    pub dat: DatFile,
    /// (beam number, SON path) for every `Bnnn.SON` present, sorted.
    pub beams: Vec<(u32, PathBuf)>,
}

impl Recording {
    /// Opens a recording from its DAT file, or from the folder of SON files beside it.
    pub fn open(path: &Path) -> Result<Recording, FormatError> {
        let dat_path = if path.is_dir() {
            path.with_extension("DAT")
        } else {
            path.to_path_buf()
        };
        let name = dat_path.display().to_string();
        let data = super::read_file(&dat_path)?;
        let dat = DatFile::parse(&name, &data)?;
        let folder = dat_path.with_extension("");
        let mut beams = Vec::new();
        let entries = std::fs::read_dir(&folder).map_err(|e| {
            FormatError::new(
                &name,
                0,
                format!("cannot list the beam folder `{}`: {e}", folder.display()),
            )
        })?;
        for entry in entries.flatten() {
            let p = entry.path();
            let file = p.file_name().map(|f| f.to_string_lossy().to_uppercase());
            if let Some(f) = file {
                if let Some(num) = f
                    .strip_prefix('B')
                    .and_then(|r| r.strip_suffix(".SON"))
                    .and_then(|n| n.parse::<u32>().ok())
                {
                    beams.push((num, p));
                }
            }
        }
        beams.sort();
        if beams.is_empty() {
            return Err(FormatError::new(
                &name,
                0,
                format!("no Bnnn.SON beam files in `{}`", folder.display()),
            ));
        }
        Ok(Recording {
            dat_path,
            dat,
            beams,
        })
    }

    pub fn beam_path(&self, beam: u32) -> Option<&Path> {
        self.beams
            .iter()
            .find(|(b, _)| *b == beam)
            .map(|(_, p)| p.as_path())
    }
}

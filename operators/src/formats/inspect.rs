//! `sonarflow inspect`: what a user checks first about a log, as text or one JSON object.
//!
//! Field names are stable snake_case (documented in docs/formats.md).

use super::detect::{detect_path, Format};
use super::time::iso8601;
use super::{humminbird, imagenex852, oculus, read_file, sl2, xtf, FormatError, ReadWarning};
use serde::Serialize;
use serde_json::json;
use sonarflow_runtime::Timestamp;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::Path;

/// Statistics of one ping's samples.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Stats {
    pub n: usize,
    pub min: f64,
    pub max: f64,
    pub mean: f64,
    pub sum: f64,
}

impl Stats {
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Stats> {
        let mut n = 0usize;
        let (mut min, mut max, mut sum) = (f64::INFINITY, f64::NEG_INFINITY, 0.0);
        for v in values {
            n += 1;
            min = min.min(v);
            max = max.max(v);
            sum += v;
        }
        (n > 0).then(|| Stats {
            n,
            min,
            max,
            mean: sum / n as f64,
            sum,
        })
    }
}

/// One channel (beam, side) of a log.
#[derive(Clone, Debug, Serialize)]
pub struct ChannelSummary {
    pub name: String,
    pub pings: u64,
    /// Distinct sample counts per ping, ascending.
    pub samples_per_ping: Vec<usize>,
    pub bytes_per_sample: usize,
    pub frequency_hz: Option<f64>,
    /// Slant range of the first ping, metres, where the log records it.
    pub slant_range_m: Option<f64>,
    pub first_ping: Option<Stats>,
    pub last_ping: Option<Stats>,
}

impl ChannelSummary {
    fn new(name: impl Into<String>, bytes_per_sample: usize) -> Self {
        ChannelSummary {
            name: name.into(),
            pings: 0,
            samples_per_ping: Vec::new(),
            bytes_per_sample,
            frequency_hz: None,
            slant_range_m: None,
            first_ping: None,
            last_ping: None,
        }
    }

    fn add(&mut self, samples: impl IntoIterator<Item = f64> + Clone, count: usize) {
        if self.pings == 0 {
            self.first_ping = Stats::of(samples.clone());
        }
        self.last_ping = Stats::of(samples);
        self.pings += 1;
        if let Err(pos) = self.samples_per_ping.binary_search(&count) {
            self.samples_per_ping.insert(pos, count);
        }
    }
}

/// Time covered by a log.
#[derive(Clone, Debug, Serialize)]
pub struct TimeSpan {
    /// "utc" when times are absolute, "relative" when the log only counts from its start.
    pub clock: String,
    pub first_s: f64,
    pub last_s: f64,
    pub duration_s: f64,
    pub first_utc: Option<String>,
    pub last_utc: Option<String>,
}

impl TimeSpan {
    fn utc(first: Timestamp, last: Timestamp) -> Self {
        TimeSpan {
            clock: "utc".into(),
            first_s: first.as_secs_f64(),
            last_s: last.as_secs_f64(),
            duration_s: (last.0 - first.0) as f64 * 1e-9,
            first_utc: Some(iso8601(first)),
            last_utc: Some(iso8601(last)),
        }
    }
}

/// Where the log's positions lie.
#[derive(Clone, Debug, Serialize)]
pub struct NavExtent {
    pub fixes: u64,
    /// Pings without a usable position.
    pub missing: u64,
    pub lat_min: f64,
    pub lat_max: f64,
    pub lon_min: f64,
    pub lon_max: f64,
    /// [lat, lon] of the first and last fix.
    pub first: [f64; 2],
    pub last: [f64; 2],
}

#[derive(Default)]
struct NavAcc {
    fixes: u64,
    missing: u64,
    lat: (f64, f64),
    lon: (f64, f64),
    first: Option<[f64; 2]>,
    last: [f64; 2],
}

impl NavAcc {
    fn add(&mut self, lat: f64, lon: f64) {
        if self.fixes == 0 {
            self.lat = (lat, lat);
            self.lon = (lon, lon);
            self.first = Some([lat, lon]);
        }
        self.fixes += 1;
        self.lat = (self.lat.0.min(lat), self.lat.1.max(lat));
        self.lon = (self.lon.0.min(lon), self.lon.1.max(lon));
        self.last = [lat, lon];
    }

    fn finish(self) -> Option<NavExtent> {
        let first = self.first?;
        Some(NavExtent {
            fixes: self.fixes,
            missing: self.missing,
            lat_min: self.lat.0,
            lat_max: self.lat.1,
            lon_min: self.lon.0,
            lon_max: self.lon.1,
            first,
            last: self.last,
        })
    }
}

#[derive(Default)]
struct TimeAcc {
    first: Option<Timestamp>,
    last: Option<Timestamp>,
}

impl TimeAcc {
    fn add(&mut self, t: Timestamp) {
        self.first = Some(self.first.map_or(t, |f| f.min(t)));
        self.last = Some(self.last.map_or(t, |l| l.max(t)));
    }

    fn finish(&self) -> Option<TimeSpan> {
        Some(TimeSpan::utc(self.first?, self.last?))
    }
}

/// Everything `inspect` reports.
#[derive(Clone, Debug, Serialize)]
pub struct InspectReport {
    pub file: String,
    pub format: String,
    pub size_bytes: u64,
    /// Records by kind (`sonar`, `attitude`, `frames_ch2`, ...).
    pub records: BTreeMap<String, u64>,
    pub channels: Vec<ChannelSummary>,
    pub time: Option<TimeSpan>,
    pub navigation: Option<NavExtent>,
    /// Packets of types this reader does not decode, skipped by length, by type.
    pub unknown_packets: BTreeMap<String, u64>,
    pub warnings: Vec<ReadWarning>,
    /// Format-specific facts (header fields, quirks).
    pub details: serde_json::Value,
}

/// Inspects a file (or a Humminbird DAT file or recording folder).
pub fn inspect(path: &Path) -> Result<InspectReport, FormatError> {
    let name = path.display().to_string();
    let format = detect_path(path)
        .map_err(|e| FormatError::io(path, e))?
        .ok_or_else(|| {
            FormatError::new(
                &name,
                0,
                "unrecognised format: not XTF, SL2, Humminbird, Imagenex 852, Oculus or MCAP",
            )
        })?;
    match format {
        Format::Xtf => inspect_xtf(path),
        Format::Humminbird => inspect_humminbird(path),
        Format::Sl2 => inspect_sl2(path),
        Format::Imagenex852 => inspect_852(path),
        Format::Oculus => inspect_oculus(path),
        other => Err(FormatError::new(
            &name,
            0,
            format!(
                "recognised as {} but sonarflow does not read it yet",
                other.name()
            ),
        )),
    }
}

fn report(path: &Path, format: Format, size: u64) -> InspectReport {
    InspectReport {
        file: path.display().to_string(),
        format: format.name().to_string(),
        size_bytes: size,
        records: BTreeMap::new(),
        channels: Vec::new(),
        time: None,
        navigation: None,
        unknown_packets: BTreeMap::new(),
        warnings: Vec::new(),
        details: json!({}),
    }
}

fn type_name(t: u8) -> String {
    match t {
        xtf::TYPE_SONAR => "sonar".into(),
        xtf::TYPE_ATTITUDE => "attitude".into(),
        xtf::TYPE_NAVIGATION => "navigation".into(),
        xtf::TYPE_POS_RAW_NAVIGATION => "pos_raw_navigation".into(),
        other => format!("type_{other}"),
    }
}

pub fn inspect_xtf(path: &Path) -> Result<InspectReport, FormatError> {
    let data = read_file(path)?;
    let name = path.display().to_string();
    let mut reader = xtf::XtfReader::new(&name, &data)?;
    let mut r = report(path, Format::Xtf, data.len() as u64);
    let header = reader.header.clone();
    let mut chans: Vec<ChannelSummary> = header
        .channels
        .iter()
        .map(|c| {
            let mut s = ChannelSummary::new(c.name.clone(), c.bytes_per_sample as usize);
            s.frequency_hz = Some(c.frequency_hz);
            s
        })
        .collect();
    let mut nav = NavAcc::default();
    let mut time = TimeAcc::default();
    let mut first_attitude = None;
    let mut last_attitude_time = None;
    let mut ping_numbers = (u32::MAX, 0u32);
    let mut record_sizes = BTreeSet::new();
    let mut sound_velocities = BTreeSet::new();
    let mut first_nav_ping = None;
    for rec in reader.by_ref() {
        match rec {
            xtf::XtfRecord::Sonar(p) => {
                if let Some(t) = p.time {
                    time.add(t);
                }
                ping_numbers = (
                    ping_numbers.0.min(p.ping_number),
                    ping_numbers.1.max(p.ping_number),
                );
                sound_velocities.insert(format!("{}", p.sound_velocity_half_m_s));
                if p.has_position() {
                    nav.add(p.sensor_lat_deg, p.sensor_lon_deg);
                    if first_nav_ping.is_none() {
                        first_nav_ping = Some(json!({
                            "ping_number": p.ping_number,
                            "lat_deg": p.sensor_lat_deg, "lon_deg": p.sensor_lon_deg,
                            "heading_deg": p.heading_deg, "altitude_m": p.altitude_m,
                            "depth_m": p.sensor_depth_m, "speed_knots": p.speed_knots,
                            "pitch_deg": p.pitch_deg, "roll_deg": p.roll_deg,
                        }));
                    }
                } else {
                    nav.missing += 1;
                }
                record_sizes.insert(0);
                for ch in &p.channels {
                    if let Some(s) = chans.get_mut(ch.channel_number as usize) {
                        if s.pings == 0 {
                            s.slant_range_m = Some(ch.slant_range_m);
                            s.frequency_hz = Some(ch.frequency_hz);
                        }
                        s.add(ch.samples.iter().map(|&v| v as f64), ch.samples.len());
                    }
                }
            }
            xtf::XtfRecord::Attitude(a) => {
                if let Some(t) = a.time {
                    time.add(t);
                    last_attitude_time = Some(t);
                }
                if first_attitude.is_none() {
                    first_attitude = Some(json!({
                        "time_utc": a.time.map(iso8601),
                        "pitch_deg": a.pitch_deg, "roll_deg": a.roll_deg,
                        "heave_m": a.heave_m, "heading_deg": a.heading_deg,
                    }));
                }
            }
            xtf::XtfRecord::Position(p) => {
                if let Some(t) = p.time {
                    time.add(t);
                }
                if header.nav_units == 3 && (p.x != 0.0 || p.y != 0.0) {
                    nav.add(p.y, p.x);
                }
            }
            xtf::XtfRecord::Skipped { header_type, .. } => {
                *r.unknown_packets
                    .entry(header_type.to_string())
                    .or_default() += 1;
            }
        }
    }
    let _ = record_sizes;
    for (t, n) in &reader.counts {
        r.records.insert(type_name(*t), *n);
    }
    r.channels = chans;
    r.time = time.finish();
    r.navigation = nav.finish();
    r.warnings = reader.warnings.clone();
    r.details = json!({
        "system_type": header.system_type,
        "recording_program": header.recording_program,
        "sonar_name": header.sonar_name,
        "nav_units": header.nav_units,
        "sonar_channels": header.sonar_channels,
        "bathy_channels": header.bathy_channels,
        "channel_roles": header.channels.iter().map(|c| c.role).collect::<Vec<_>>(),
        "ping_number_range": if ping_numbers.0 <= ping_numbers.1 { json!([ping_numbers.0, ping_numbers.1]) } else { json!(null) },
        "sound_velocity_half_m_s": sound_velocities.into_iter().collect::<Vec<_>>(),
        "first_ping_with_navigation": first_nav_ping,
        "first_attitude": first_attitude,
        "last_attitude_utc": last_attitude_time.map(iso8601),
        "bytes_read": reader.offset(),
    });
    Ok(r)
}

pub fn inspect_humminbird(path: &Path) -> Result<InspectReport, FormatError> {
    let rec = humminbird::Recording::open(path)?;
    let mut r = report(&rec.dat_path, Format::Humminbird, 64);
    let mut time = TimeAcc::default();
    let mut nav = NavAcc::default();
    let mut beams = Vec::new();
    let mut total = rec.dat.len as u64;
    for (beam, son_path) in &rec.beams {
        let data = read_file(son_path)?;
        total += data.len() as u64;
        let name = son_path.display().to_string();
        let mut reader = humminbird::SonReader::new(&name, &data)?;
        let mut s = ChannelSummary::new(format!("B{beam:03}"), 1);
        let mut first = None;
        let mut last = None;
        for p in reader.by_ref() {
            time.add(p.time(&rec.dat));
            if *beam == 2 {
                // One beam's positions stand for the recording's track.
                let (lat, lon) = p.lat_lon();
                nav.add(lat, lon);
            }
            if s.pings == 0 {
                s.frequency_hz = Some(p.frequency_hz as f64);
                let (lat, lon) = p.lat_lon();
                first = Some(
                    json!({"lat_deg": lat, "lon_deg": lon, "heading_deg": p.heading_deg,
                    "speed_m_s": p.speed_m_s, "depth_m": p.depth_m, "time_ms": p.time_ms}),
                );
            }
            let (lat, lon) = p.lat_lon();
            last = Some(json!({"lat_deg": lat, "lon_deg": lon}));
            s.add(p.samples.iter().map(|&v| v as f64), p.samples.len());
        }
        let idx_path = son_path.with_extension("IDX");
        let idx_entries = std::fs::metadata(&idx_path).ok().map(|m| m.len() / 8);
        beams.push(json!({
            "beam": beam, "file": name, "bytes": data.len(), "bytes_read": reader.offset(),
            "consumed_exactly": reader.offset() == data.len(),
            "idx_entries": idx_entries, "first_ping": first, "last_ping": last,
        }));
        r.records.insert(format!("pings_b{beam:03}"), s.pings);
        r.warnings.extend(reader.warnings.clone());
        r.channels.push(s);
    }
    r.size_bytes = total;
    r.time = time.finish();
    r.navigation = nav.finish();
    let (lat, lon) = humminbird::to_lat_lon(rec.dat.utm_e, rec.dat.utm_n);
    r.details = json!({
        "dat": rec.dat,
        "dat_time_utc": iso8601(Timestamp(rec.dat.unix_time_s as i64 * 1_000_000_000)),
        "dat_position": {"lat_deg": lat, "lon_deg": lon},
        "beams": beams,
    });
    Ok(r)
}

pub fn inspect_sl2(path: &Path) -> Result<InspectReport, FormatError> {
    let data = read_file(path)?;
    let name = path.display().to_string();
    let mut reader = sl2::Sl2Reader::new(&name, &data)?;
    let mut r = report(path, Format::Sl2, data.len() as u64);
    let mut chans: BTreeMap<u16, ChannelSummary> = BTreeMap::new();
    let mut nav = NavAcc::default();
    let mut first_frame = None;
    let mut truncated = 0u64;
    let mut t_first = None;
    let mut t_last = 0u32;
    let mut frames = 0u64;
    let mut per_channel: BTreeMap<u16, u64> = BTreeMap::new();
    for f in reader.by_ref() {
        frames += 1;
        *per_channel.entry(f.channel).or_default() += 1;
        if f.truncated {
            truncated += 1;
        }
        if first_frame.is_none() {
            first_frame = Some(
                json!({"channel": f.channel, "lat_deg": f.lat_deg, "lon_deg": f.lon_deg,
                "depth_ft": f.depth_ft, "time_ms": f.time_ms}),
            );
        }
        t_first.get_or_insert(f.time_ms);
        t_last = t_last.max(f.time_ms);
        nav.add(f.lat_deg, f.lon_deg);
        let s = chans.entry(f.channel).or_insert_with(|| {
            let mut s = ChannelSummary::new(
                format!("ch{} {}", f.channel, sl2::channel_name(f.channel)),
                1,
            );
            s.frequency_hz = Some(sl2::frequency_hz(f.frequency_code));
            s.slant_range_m = Some((f.lower_limit_ft - f.upper_limit_ft.min(0.0)) as f64 * 0.3048);
            s
        });
        if !f.truncated {
            s.add(f.samples.iter().map(|&v| v as f64), f.samples.len());
        }
    }
    r.records.insert("frames".into(), frames);
    // Frame counts include a truncated last frame; channel statistics do not.
    for (ch, n) in &per_channel {
        r.records.insert(format!("frames_ch{ch}"), *n);
    }
    r.channels = chans.into_values().collect();
    if let Some(first) = t_first {
        r.time = Some(TimeSpan {
            clock: "relative".into(),
            first_s: first as f64 / 1000.0,
            last_s: t_last as f64 / 1000.0,
            duration_s: (t_last.saturating_sub(first)) as f64 / 1000.0,
            first_utc: None,
            last_utc: None,
        });
    }
    r.navigation = nav.finish();
    r.warnings = reader.warnings.clone();
    r.details = json!({
        "header": reader.header,
        "first_frame": first_frame,
        "truncated_frames": truncated,
    });
    Ok(r)
}

pub fn inspect_852(path: &Path) -> Result<InspectReport, FormatError> {
    let data = read_file(path)?;
    let name = path.display().to_string();
    let mut reader = imagenex852::Reader852::new(&name, &data)?;
    let mut r = report(path, Format::Imagenex852, data.len() as u64);
    let mut time = TimeAcc::default();
    let mut chans: BTreeMap<u8, ChannelSummary> = BTreeMap::new();
    let mut bad_times = 0u64;
    let mut echo_total = 0u64;
    let mut record_sizes = BTreeSet::new();
    let mut ranges = BTreeSet::new();
    let mut speeds = BTreeSet::new();
    let mut first_time_text = None;
    for shot in reader.by_ref() {
        match shot.time {
            Some(t) => time.add(t),
            None => bad_times += 1,
        }
        first_time_text.get_or_insert(shot.time_text.clone());
        *r.records
            .entry(shot.return_kind.to_lowercase())
            .or_default() += 1;
        record_sizes.insert(shot.record_len);
        ranges.insert(shot.range_m as u64);
        speeds.insert(format!(
            "{}{}",
            shot.sound_speed_m_s,
            if shot.sound_speed_given {
                ""
            } else {
                " (default)"
            }
        ));
        echo_total += shot.echo.iter().map(|&v| v as u64).sum::<u64>();
        let s = chans.entry(shot.head_id).or_insert_with(|| {
            let mut s = ChannelSummary::new(format!("head 0x{:02X}", shot.head_id), 1);
            s.slant_range_m = Some(shot.range_m);
            s
        });
        s.add(shot.echo.iter().map(|&v| v as f64), shot.echo.len());
    }
    r.channels = chans.into_values().collect();
    r.time = time.finish();
    r.warnings = reader.warnings.clone();
    r.details = json!({
        "record_sizes": record_sizes,
        "ranges_m": ranges,
        "sound_speeds_m_s": speeds,
        "echo_byte_total": echo_total,
        "records_with_malformed_time": bad_times,
        "first_time_fields": first_time_text,
    });
    Ok(r)
}

/// An Oculus capture: its SimplePingResults per source device, the image shape, the demand
/// and what was skipped. Version 2 pings carry the device's clock (seconds from power-up);
/// version 1 pings have no usable time, so the report has none.
pub fn inspect_oculus(path: &Path) -> Result<InspectReport, FormatError> {
    let data = read_file(path)?;
    let name = path.display().to_string();
    let mut reader = oculus::Reader::new(&name, &data);
    let mut r = report(path, Format::Oculus, data.len() as u64);
    let mut chans: BTreeMap<u16, ChannelSummary> = BTreeMap::new();
    let (mut versions, mut shapes, mut resolutions) =
        (BTreeSet::new(), BTreeSet::new(), BTreeSet::new());
    let (mut ranges, mut gains, mut speeds, mut freqs) = (
        BTreeSet::new(),
        BTreeSet::new(),
        BTreeSet::new(),
        BTreeSet::new(),
    );
    let (mut ids, mut bearings, mut gain_words, mut image_means) =
        (None::<(u32, u32)>, None::<(f64, f64)>, 0u64, Vec::new());
    let mut device_time: Option<(f64, f64)> = None;
    let mut first_fields = None;
    while let Some((_, p)) = reader.next() {
        data.release_before(reader.offset());
        versions.insert(p.version);
        shapes.insert(format!(
            "{} x {} x {} bit",
            p.n_ranges,
            p.n_beams,
            8 * p.sample_bytes
        ));
        resolutions.insert(format!("{}", p.range_resolution_m));
        ranges.insert(format!(
            "{}{}",
            p.range_demand,
            if p.range_in_metres() { " m" } else { " %" }
        ));
        gains.insert(format!("{}", p.gain_percent));
        speeds.insert(format!("{}", p.speed_of_sound_m_s));
        freqs.insert(format!("{}", p.frequency_hz));
        ids = Some(ids.map_or((p.ping_id, p.ping_id), |(a, b)| {
            (a.min(p.ping_id), b.max(p.ping_id))
        }));
        let (lo, hi) = (p.bearings_deg[0], p.bearings_deg[p.n_beams - 1]);
        bearings = Some(bearings.map_or((lo, hi), |(a, b)| (a.min(lo), b.max(hi))));
        gain_words += p.gains.is_some() as u64;
        if p.version == 2 && p.ping_start_time.is_finite() {
            let t = p.ping_start_time;
            device_time = Some(device_time.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
        }
        first_fields.get_or_insert_with(|| json!({
            "src_id": p.header.src_id, "dst_id": p.header.dst_id, "msg_version": p.header.msg_version,
            "master_mode": p.master_mode, "ping_rate": p.ping_rate, "gamma": p.gamma, "flags": p.flags,
            "ping_start_time": p.ping_start_time, "temperature_c": p.temperature_c, "pressure_bar": p.pressure_bar,
            "heading_deg": p.heading_deg, "pitch_deg": p.pitch_deg, "roll_deg": p.roll_deg,
        }));
        let stats = Stats::of(p.image.iter().map(|&v| v as f64));
        image_means.push(stats.as_ref().map_or(f64::NAN, |s| s.mean));
        *r.records.entry("simple_ping_result".into()).or_default() += 1;
        let s = chans.entry(p.header.src_id).or_insert_with(|| {
            let mut s = ChannelSummary::new(format!("oculus {}", p.header.src_id), p.sample_bytes);
            s.frequency_hz = Some(p.frequency_hz);
            s.slant_range_m = Some(p.range_m());
            s
        });
        s.add(p.image.iter().map(|&v| v as f64), p.image.len());
    }
    for (id, n) in &reader.skipped.other_messages {
        r.unknown_packets.insert(format!("message_{id}"), *n);
    }
    r.channels = chans.into_values().collect();
    r.time = device_time.map(|(a, b)| TimeSpan {
        clock: "device (seconds from power-up)".into(),
        first_s: a,
        last_s: b,
        duration_s: b - a,
        first_utc: None,
        last_utc: None,
    });
    r.warnings = reader.warnings.clone();
    r.details = json!({
        "versions": versions,
        "images": shapes,
        "range_resolution_m": resolutions,
        "range_demand": ranges,
        "gain_percent": gains,
        "speed_of_sound_m_s": speeds,
        "frequency_hz": freqs,
        "ping_id_range": ids.map(|(a, b)| [a, b]),
        "bearing_range_deg": bearings.map(|(a, b)| [a, b]),
        "pings_with_gain_words": gain_words,
        "image_means": image_means,
        "skipped": reader.skipped,
        "first_ping": first_fields,
    });
    Ok(r)
}

impl InspectReport {
    /// The human-readable form.
    pub fn text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{}: {} ({} bytes)",
            self.file, self.format, self.size_bytes
        );
        if !self.records.is_empty() {
            let list: Vec<String> = self
                .records
                .iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect();
            let _ = writeln!(s, "records: {}", list.join(", "));
        }
        if !self.unknown_packets.is_empty() {
            let list: Vec<String> = self
                .unknown_packets
                .iter()
                .map(|(k, v)| format!("type {k}: {v}"))
                .collect();
            let _ = writeln!(s, "skipped (unknown types, by length): {}", list.join(", "));
        }
        if let Some(t) = &self.time {
            match (&t.first_utc, &t.last_utc) {
                (Some(a), Some(b)) => {
                    let _ = writeln!(s, "time: {a} .. {b} ({:.2} s)", t.duration_s);
                }
                _ => {
                    let _ = writeln!(
                        s,
                        "time (relative to log start): {:.3} s .. {:.3} s",
                        t.first_s, t.last_s
                    );
                }
            }
        }
        if let Some(n) = &self.navigation {
            let _ = writeln!(
                s,
                "navigation: {} fixes ({} pings without), lat {:.6} .. {:.6}, lon {:.6} .. {:.6}",
                n.fixes, n.missing, n.lat_min, n.lat_max, n.lon_min, n.lon_max
            );
            let _ = writeln!(
                s,
                "  first {:.8}, {:.8}; last {:.8}, {:.8}",
                n.first[0], n.first[1], n.last[0], n.last[1]
            );
        }
        for c in &self.channels {
            let spp: Vec<String> = c.samples_per_ping.iter().map(|n| n.to_string()).collect();
            let _ = write!(
                s,
                "channel {}: {} pings, {} samples/ping, {} byte(s)/sample",
                c.name,
                c.pings,
                spp.join("/"),
                c.bytes_per_sample
            );
            if let Some(f) = c.frequency_hz {
                let _ = write!(s, ", {:.1} kHz", f / 1000.0);
            }
            if let Some(rg) = c.slant_range_m {
                let _ = write!(s, ", range {rg:.2} m");
            }
            let _ = writeln!(s);
            if let Some(st) = &c.first_ping {
                let _ = writeln!(
                    s,
                    "  first ping: n {} min {} max {} mean {:.6}",
                    st.n, st.min, st.max, st.mean
                );
            }
        }
        for w in &self.warnings {
            let _ = writeln!(s, "warning: byte {}: {}", w.offset, w.message);
        }
        let _ = writeln!(
            s,
            "details: {}",
            serde_json::to_string(&self.details).unwrap_or_default()
        );
        s
    }
}

//! `source.humminbird`: a Humminbird recording (DAT + Bnnn.SON) as side-scan and echo pings.
//!
//! B002 (port) and B003 (starboard) pings are paired by their order in the two files (their
//! times are checked to agree within 200 ms) into side-scan pings; B000 and B001 are emitted as
//! down-looking echo pings. Everything is emitted in time order.
//!
//! Humminbird files do not record the range or sample rate. `sample_resolution_m` defaults to
//! 0.02 m, estimated from the reference recording: the bottom return of the down-looking beams
//! against the depth the unit recorded gives 0.018-0.020 m per sample. Set it for other units.

use super::common::{NavFrame, Origin};
use crate::formats::humminbird::{Recording, SonPing, SonReader};
use crate::formats::{read_file, Mapped};
use crate::msg::{EchoPing, NavState, SampleFormat, SidescanGeometry, SidescanPing};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, Kind, NodeImpl, OpError, Operator, Out, PortSpec, Source,
    SourceContext, StopSignal, Timestamp,
};
use std::path::PathBuf;
use std::sync::Arc;

/// Parameters of `source.humminbird`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The recording's DAT file, or its folder of SON files, relative to the graph file.
    pub path: String,
    /// Slant-range size of one sample, metres. Default 0.02 (see the module documentation).
    #[serde(default = "default_resolution")]
    pub sample_resolution_m: f64,
    /// Sound speed, m/s, reported with the pings (the unit assumes it). Default 1500.
    #[serde(default = "default_sound_speed")]
    pub sound_speed_m_s: f64,
    /// Anchor of the local NED frame (default: the first fix).
    #[serde(default)]
    pub origin: Origin,
    /// The side-scan's mounting and beam (logs do not record it): `geometry = {
    /// mounting_angle_deg = 20, vertical_opening_deg = 50 }`. Default: 25°, 60°, 1°, no lever
    /// arm (the landmark paper's sonar).
    #[serde(default)]
    pub geometry: SidescanGeometry,
}

fn default_resolution() -> f64 {
    0.02
}
fn default_sound_speed() -> f64 {
    1500.0
}

pub struct HumminbirdSource {
    path: PathBuf,
    node: String,
    cfg: Config,
    sensor: Arc<SidescanGeometry>,
    /// The recording's pings in time order, without their samples, and its SON files, read
    /// when the graph starts (see [`HumminbirdSource::events`]).
    events: Vec<Event>,
    files: Vec<(u32, Mapped)>,
}

const SIDESCAN: Out<SidescanPing> = Out::new("sidescan", "B002 port + B003 starboard");
const ECHO: Out<EchoPing> = Out::new(
    "echo",
    "B000 (83 kHz) and B001 (200 kHz) down-looking pings",
);
const NAV: Out<NavState> = Out::new("nav", "the position of each side-scan ping");

impl Operator for HumminbirdSource {
    const NAME: &'static str = "source.humminbird";
    const SUMMARY: &'static str =
        "Side-scan (B002/B003) and down-looking (B000/B001) pings from a Humminbird recording";
    const KIND: Kind = Kind::Source;
    type Config = Config;

    fn outputs() -> Vec<PortSpec> {
        vec![SIDESCAN.spec(), ECHO.spec(), NAV.spec()]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::positive("sample_resolution_m", c.sample_resolution_m)?;
        NavFrame::new(c.origin)?;
        c.geometry.check("geometry")?;
        let sensor = Arc::new(c.geometry.clone());
        Ok(NodeImpl::Source(Box::new(HumminbirdSource {
            path: ctx.resolve_path(&c.path),
            node: ctx.node.clone(),
            cfg: c,
            sensor,
            events: Vec::new(),
            files: Vec::new(),
        })))
    }
}

/// A ping to emit, its samples left in the file: a side-scan ping with the offsets of its
/// port (B002) and starboard (B003) pings, or an echo ping with its beam and offset.
enum Event {
    Side(SidescanPing, [u64; 2]),
    Echo(EchoPing, u32, u64),
}

impl Event {
    fn time(&self) -> Timestamp {
        match self {
            Event::Side(p, _) => p.time,
            Event::Echo(p, ..) => p.time,
        }
    }
}

/// A ping without its samples, and how many it has.
type Header = (SonPing, usize);

/// The pings of one beam without their samples (read again when the graph runs), each with
/// its number of samples; the beam's file joins `files`; and the faults found in it.
fn read_beam(
    rec: &Recording,
    beam: u32,
    files: &mut Vec<(u32, Mapped)>,
) -> Result<(Vec<Header>, Vec<String>), OpError> {
    let Some(path) = rec.beam_path(beam) else {
        return Ok((Vec::new(), Vec::new()));
    };
    let data = read_file(path).map_err(|e| OpError::new(e.to_string()))?;
    let name = path.display().to_string();
    let mut reader = SonReader::new(&name, &data).map_err(|e| OpError::new(e.to_string()))?;
    let mut pings = Vec::new();
    while let Some(mut p) = reader.next() {
        data.release_before(reader.offset());
        let n = std::mem::take(&mut p.samples).len();
        pings.push((p, n));
    }
    let warnings = reader.warnings.iter().map(|w| w.to_string()).collect();
    drop(reader);
    data.rewind();
    files.push((beam, data));
    Ok((pings, warnings))
}

/// How far apart in time a port and a starboard ping may be to form one swath, ms: the two
/// sides are pinged together (their record numbers interleave).
const PAIR_MS: u32 = 200;

/// Port and starboard pings paired by time (both lists are in time order): each pair the
/// nearest in time of each other, within [`PAIR_MS`]; and how many of either had no partner. A ping lost on one side (a corrupt stretch of
/// its file) then costs its own pair only, not every pair after it.
/// The pairs are given as indices into the two lists.
fn pair_by_time(port: &[SonPing], stbd: &[SonPing]) -> (Vec<(usize, usize)>, usize) {
    let (mut i, mut j) = (0, 0);
    let (mut pairs, mut unpaired) = (Vec::new(), 0);
    let gap = |a: &SonPing, b: &SonPing| a.time_ms.abs_diff(b.time_ms);
    while i < port.len() && j < stbd.len() {
        let (p, s) = (&port[i], &stbd[j]);
        let d = gap(p, s);
        // Each pair is each other's nearest: a ping whose neighbour is nearer to the other
        // side's ping has no partner.
        if port.get(i + 1).is_some_and(|q| gap(q, s) < d) {
            (i, unpaired) = (i + 1, unpaired + 1);
        } else if stbd.get(j + 1).is_some_and(|t| gap(p, t) < d) {
            (j, unpaired) = (j + 1, unpaired + 1);
        } else if d <= PAIR_MS {
            pairs.push((i, j));
            (i, j) = (i + 1, j + 1);
        } else if p.time_ms < s.time_ms {
            (i, unpaired) = (i + 1, unpaired + 1);
        } else {
            (j, unpaired) = (j + 1, unpaired + 1);
        }
    }
    (pairs, unpaired + (port.len() - i) + (stbd.len() - j))
}

impl HumminbirdSource {
    /// The ping's navigation, None where it has no position fix: units write a zero northing
    /// or easting before their first GPS fix, and [`NavFrame::state`] drops impossible ones.
    fn nav(&self, frame: &mut NavFrame, p: &SonPing, t: Timestamp) -> Option<NavState> {
        if p.utm_n == 0 || p.utm_e == 0 {
            frame.rejected += 1;
            return None;
        }
        let (lat, lon) = p.lat_lon();
        let mut nav = frame.state(t, lat, lon)?;
        nav.heading_deg = Some(p.heading_deg);
        nav.speed_m_s = Some(p.speed_m_s);
        nav.depth_m = Some(0.0);
        nav.altitude_m = Some(p.depth_m);
        Some(nav)
    }

    /// The first pass: every ping's header (its samples are read when the graph runs), the
    /// side-scan pings paired by time, navigation, plausible times, in time order.
    fn events(
        &self,
        rec: &Recording,
        node: &str,
        files: &mut Vec<(u32, Mapped)>,
    ) -> Result<Vec<Event>, OpError> {
        let dat = &rec.dat;
        let res = self.cfg.sample_resolution_m;
        let mut frame = NavFrame::new(self.cfg.origin).map_err(|e| OpError::new(e.to_string()))?;
        let mut events = Vec::new();
        let (port, w2) = read_beam(rec, 2, files)?;
        let (stbd, w3) = read_beam(rec, 3, files)?;
        let (port, port_n): (Vec<SonPing>, Vec<usize>) = port.into_iter().unzip();
        let (stbd, stbd_n): (Vec<SonPing>, Vec<usize>) = stbd.into_iter().unzip();
        for w in w2.iter().chain(&w3) {
            tracing::warn!(node, "{w}");
        }
        let (pairs, unpaired) = pair_by_time(&port, &stbd);
        if unpaired > 0 {
            tracing::warn!(
                node,
                "B002 has {} pings and B003 {}: {unpaired} ping(s) without a ping of the other side within {PAIR_MS} ms dropped",
                port.len(),
                stbd.len(),
            );
        }
        for (i, j) in pairs {
            let (p, s) = (&port[i], &stbd[j]);
            let t = p.time(dat);
            let n = port_n[i].max(stbd_n[j]);
            let ping = SidescanPing {
                time: t,
                ping_number: p.record as u64,
                port: Vec::new(),
                starboard: Vec::new(),
                bin_size_m: res,
                range_m: res * n as f64,
                sample_format: SampleFormat::U8,
                frequency_hz: p.frequency_hz as f64,
                sound_speed_m_s: self.cfg.sound_speed_m_s,
                nav: self.nav(&mut frame, p, t),
                sensor: self.sensor.clone(),
            };
            events.push(Event::Side(ping, [p.offset, s.offset]));
        }
        for beam in [0, 1] {
            let (pings, warnings) = read_beam(rec, beam, files)?;
            for w in warnings {
                tracing::warn!(node, "{w}");
            }
            for (p, n) in pings {
                let t = p.time(dat);
                let ping = EchoPing {
                    time: t,
                    ping_number: p.record as u64,
                    channel: format!("B{beam:03}"),
                    range_m: res * n as f64,
                    samples: Vec::new(),
                    bin_size_m: res,
                    sample_format: SampleFormat::U8,
                    frequency_hz: p.frequency_hz as f64,
                    sound_speed_m_s: self.cfg.sound_speed_m_s,
                    depth_m: Some(p.depth_m),
                    nav: self.nav(&mut frame, &p, t),
                };
                events.push(Event::Echo(ping, beam, p.offset));
            }
        }
        let name = rec.dat_path.display().to_string();
        frame.warn_rejected(node, &name);
        let off = super::common::drop_implausible_times(&mut events, |e| e.time());
        if off > 0 {
            tracing::warn!(node, "{name}: dropped {off} ping(s) whose time lies more than {} days from the recording's median", super::common::MAX_FROM_MEDIAN_S / 86_400);
        }
        events.sort_by_key(|e| e.time());
        Ok(events)
    }
}

#[async_trait]
impl Source for HumminbirdSource {
    /// Reads the file before the graph starts: one that cannot be read, or holds no record, is
    /// a run error naming it, and no node has run (nothing is written).
    async fn prepare(&mut self, _: &StopSignal) -> Result<(), OpError> {
        let rec = Recording::open(&self.path).map_err(|e| OpError::new(e.to_string()))?;
        let mut files = Vec::new();
        self.events = self.events(&rec, &self.node, &mut files)?;
        self.files = files;
        if !self.events.iter().any(|e| matches!(e, Event::Side(..))) {
            return Err(OpError::new(format!(
                "{}: no readable side-scan ping",
                self.path.display()
            )));
        }
        Ok(())
    }

    /// The second pass: each ping's samples read from its file as it goes out.
    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        let events = std::mem::take(&mut self.events);
        let files = std::mem::take(&mut self.files);
        let mut readers = Vec::new();
        for (beam, data) in &files {
            let reader = SonReader::new("", data).map_err(|e| OpError::new(e.to_string()))?;
            readers.push((*beam, data, reader));
        }
        // A ping's samples, as f32, from beam `beam` at `offset` (read before, so readable).
        let samples = |beam: u32, offset: u64| -> Vec<f32> {
            let Some((_, data, reader)) = readers.iter().find(|(b, ..)| *b == beam) else {
                return Vec::new();
            };
            let ping = reader.ping_at(offset as usize);
            data.release_before(offset as usize);
            ping.map_or_else(Vec::new, |p| p.samples.iter().map(|&v| v as f32).collect())
        };
        ctx.set_length(events.len() as u64);
        for e in events {
            if !ctx.pace(e.time()).await {
                break;
            }
            match e {
                Event::Side(mut p, [port, stbd]) => {
                    p.port = samples(2, port);
                    p.starboard = samples(3, stbd);
                    if let Some(nav) = &p.nav {
                        ctx.out.send(&NAV, p.time, nav.clone()).await;
                    }
                    ctx.out.send(&SIDESCAN, p.time, p).await;
                }
                Event::Echo(mut p, beam, offset) => {
                    p.samples = samples(beam, offset);
                    ctx.out.send(&ECHO, p.time, p).await;
                }
            }
            ctx.advance(1);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ping(time_ms: u32) -> SonPing {
        SonPing {
            offset: 0,
            record: time_ms,
            time_ms,
            utm_e: 1,
            utm_n: 1,
            heading_deg: 0.0,
            speed_m_s: 0.0,
            depth_m: 0.0,
            beam: 2,
            frequency_hz: 0,
            samples: Vec::new(),
        }
    }

    /// A ping lost on one side costs its own pair only; pairing by index had shifted every
    /// later pair.
    #[test]
    fn sides_pair_by_time() {
        let port: Vec<SonPing> = [0, 100, 200, 300, 400].map(ping).into();
        let stbd: Vec<SonPing> = [2, 102, 302, 402, 502].map(ping).into();
        let (pairs, unpaired) = pair_by_time(&port, &stbd);
        let times: Vec<(u32, u32)> = (pairs.iter())
            .map(|&(p, s)| (port[p].time_ms, stbd[s].time_ms))
            .collect();
        // Port 200 has no starboard ping of its own (302 is port 300's); starboard 502 none.
        assert_eq!(times, [(0, 2), (100, 102), (300, 302), (400, 402)]);
        assert_eq!(unpaired, 2);
        // A gap beyond the window pairs nothing.
        let far = [ping(900)];
        let (pairs, unpaired) = pair_by_time(&port[..1], &far);
        assert!(pairs.is_empty());
        assert_eq!(unpaired, 2);
    }
}

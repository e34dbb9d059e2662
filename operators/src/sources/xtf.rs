//! `source.xtf`: side-scan pings and navigation from an XTF log.
//!
//! Navigation comes from the ping header where it is set; where it is not, from separate
//! position (107/42) and attitude (3) packets interpolated to the ping time. A ping with no
//! navigation either way is emitted with `nav: None` and counted, never placed at 0,0.

use super::common::{interpolate, interpolate_angle, NavFrame, Origin, KNOTS_TO_M_S};
use crate::formats::xtf::{ChannelRole, XtfPing, XtfReader, XtfRecord};
use crate::formats::{read_file, FormatError, Mapped};
use crate::msg::{NavState, SampleFormat, SidescanGeometry, SidescanPing};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    BuildContext, ConfigError, Kind, NodeImpl, OpError, Operator, Out, PortSpec, Source,
    SourceContext, StopSignal, Timestamp,
};
use std::path::PathBuf;
use std::sync::Arc;

/// Parameters of `source.xtf`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The XTF file, relative to the graph file. Required.
    pub path: String,
    /// Anchor of the local NED frame (default: the first fix).
    #[serde(default)]
    pub origin: Origin,
    /// The side-scan's mounting and beam (logs do not record it): `geometry = {
    /// mounting_angle_deg = 20, vertical_opening_deg = 50 }`. Default: 25°, 60°, 1°, no lever
    /// arm (the landmark paper's sonar).
    #[serde(default)]
    pub geometry: SidescanGeometry,
}

pub struct XtfSource {
    path: PathBuf,
    origin: Origin,
    sensor: Arc<SidescanGeometry>,
    /// The file and its index, read when the graph starts.
    file: Option<(Mapped, Index)>,
}

const PINGS: Out<SidescanPing> = Out::new("pings", "side-scan pings (port and starboard channels)");
const NAV: Out<NavState> = Out::new("nav", "the navigation attached to each ping");

impl Operator for XtfSource {
    const NAME: &'static str = "source.xtf";
    const SUMMARY: &'static str = "Side-scan pings and navigation from an XTF file";
    const KIND: Kind = Kind::Source;
    type Config = Config;

    fn outputs() -> Vec<PortSpec> {
        vec![PINGS.spec(), NAV.spec()]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        NavFrame::new(c.origin)?;
        c.geometry.check("geometry")?;
        Ok(NodeImpl::Source(Box::new(XtfSource {
            path: ctx.resolve_path(&c.path),
            origin: c.origin,
            sensor: Arc::new(c.geometry),
            file: None,
        })))
    }
}

/// Separate navigation and attitude packets, as time series.
#[derive(Default)]
struct Series {
    lat: Vec<(Timestamp, f64)>,
    lon: Vec<(Timestamp, f64)>,
    roll: Vec<(Timestamp, f64)>,
    pitch: Vec<(Timestamp, f64)>,
    heading: Vec<(Timestamp, f64)>,
}

/// Converts the pings of an XTF file, with statistics of what could not be placed.
pub struct Converted {
    pub pings: Vec<SidescanPing>,
    pub without_nav: u64,
    pub without_time: u64,
    pub without_sides: u64,
    pub skipped_packets: u64,
    /// Position fixes dropped as impossible (see [`NavFrame::state`]).
    pub rejected_fixes: u64,
    pub warnings: Vec<crate::formats::ReadWarning>,
}

/// What a first pass over an XTF file finds: the navigation and attitude series (from their
/// own packets) and the span of plausible ping times. The pings themselves are read in a
/// second pass ([`Pings`]), one at a time.
pub struct Index {
    latlon: bool,
    series: Series,
    span: Option<super::common::PlausibleTimes>,
    /// Pings with a time, and those of them outside the plausible span.
    timed: u64,
    off: u64,
    pub skipped_packets: u64,
}

impl Index {
    /// The pings that will be emitted, at most (those with a plausible time).
    pub fn pings(&self) -> u64 {
        self.timed - self.off
    }
}

/// The first pass: see [`Index`]. `release` is told the offset reached after each record
/// (see [`Mapped::release_before`]).
pub fn index(name: &str, data: &[u8], release: &dyn Fn(usize)) -> Result<Index, FormatError> {
    let mut reader = XtfReader::new(name, data)?;
    let latlon = reader.header.nav_units == 3;
    let mut series = Series::default();
    let mut times = Vec::new();
    let mut skipped = 0;
    while let Some(rec) = reader.next() {
        release(reader.offset());
        match rec {
            XtfRecord::Sonar(p) => times.extend(p.time),
            XtfRecord::Position(p) => {
                if let (Some(t), true) = (p.time, latlon && (p.x != 0.0 || p.y != 0.0)) {
                    series.lat.push((t, p.y));
                    series.lon.push((t, p.x));
                }
            }
            XtfRecord::Attitude(a) => {
                if let Some(t) = a.time {
                    series.roll.push((t, a.roll_deg));
                    series.pitch.push((t, a.pitch_deg));
                    series.heading.push((t, a.heading_deg));
                }
            }
            XtfRecord::Skipped { .. } => skipped += 1,
        }
    }
    for s in [
        &mut series.lat,
        &mut series.lon,
        &mut series.roll,
        &mut series.pitch,
        &mut series.heading,
    ] {
        s.sort_by_key(|(t, _)| *t);
    }
    let span = super::common::PlausibleTimes::of(times.clone());
    Ok(Index {
        latlon,
        series,
        off: span.map_or(0, |s| s.outside(&times)),
        timed: times.len() as u64,
        span,
        skipped_packets: skipped,
    })
}

/// The second pass: the pings of an XTF file as [`SidescanPing`]s of the geometry `sensor`,
/// one at a time, counting those that cannot be placed.
pub struct Pings<'a> {
    reader: XtfReader<'a>,
    index: &'a Index,
    frame: NavFrame,
    sensor: Arc<SidescanGeometry>,
    pub without_nav: u64,
    /// Pings without a time, or with one outside the log's plausible span.
    pub without_time: u64,
    pub without_sides: u64,
}

impl<'a> Pings<'a> {
    pub fn new(
        name: &str,
        data: &'a [u8],
        index: &'a Index,
        origin: Origin,
        sensor: Arc<SidescanGeometry>,
    ) -> Result<Self, FormatError> {
        Ok(Pings {
            reader: XtfReader::new(name, data)?,
            index,
            frame: NavFrame::new(origin).map_err(|e| FormatError::new(name, 0, e.to_string()))?,
            sensor,
            without_nav: 0,
            without_time: 0,
            without_sides: 0,
        })
    }

    /// The byte offset reached in the file.
    pub fn offset(&self) -> usize {
        self.reader.offset()
    }

    /// Faults met in the file (the pings before each are kept).
    pub fn warnings(&self) -> &[crate::formats::ReadWarning] {
        &self.reader.warnings
    }

    /// Position fixes dropped as impossible (see [`NavFrame::state`]).
    pub fn rejected_fixes(&self) -> u64 {
        self.frame.rejected
    }
}

impl Iterator for Pings<'_> {
    type Item = SidescanPing;

    fn next(&mut self) -> Option<SidescanPing> {
        loop {
            let XtfRecord::Sonar(p) = self.reader.next()? else {
                continue;
            };
            let time = match (p.time, self.index.span) {
                (Some(t), Some(span)) if span.holds(t) => t,
                _ => {
                    self.without_time += 1;
                    continue;
                }
            };
            let nav = nav_for(
                &p,
                time,
                self.index.latlon,
                &self.index.series,
                &mut self.frame,
            );
            if nav.is_none() {
                self.without_nav += 1;
            }
            let Some((port, stbd, bytes, range, freq)) = sides(&p) else {
                self.without_sides += 1;
                continue;
            };
            let n = port.len().max(stbd.len()).max(1);
            return Some(SidescanPing {
                time,
                ping_number: p.ping_number as u64,
                port,
                starboard: stbd,
                bin_size_m: range / n as f64,
                range_m: range,
                sample_format: if bytes == 1 {
                    SampleFormat::U8
                } else {
                    SampleFormat::U16
                },
                frequency_hz: freq,
                sound_speed_m_s: 2.0 * p.sound_velocity_half_m_s,
                nav,
                sensor: self.sensor.clone(),
            });
        }
    }
}

/// Reads every ping of an XTF file held in memory into [`SidescanPing`]s of the side-scan
/// geometry `sensor` (both passes, the pings collected: for tests and small files).
pub fn convert(
    name: &str,
    data: &[u8],
    origin: Origin,
    sensor: Arc<SidescanGeometry>,
) -> Result<Converted, FormatError> {
    let index = index(name, data, &|_| {})?;
    let mut pings = Pings::new(name, data, &index, origin, sensor)?;
    let collected: Vec<SidescanPing> = pings.by_ref().collect();
    Ok(Converted {
        pings: collected,
        without_nav: pings.without_nav,
        without_time: pings.without_time,
        without_sides: pings.without_sides,
        skipped_packets: index.skipped_packets,
        rejected_fixes: pings.rejected_fixes(),
        warnings: pings.warnings().to_vec(),
    })
}

type Sides = (Vec<f32>, Vec<f32>, u16, f64, f64);

/// XTF stores the port channel far to near (so that port followed by starboard is an image
/// row); sonarflow's pings have bin 0 nearest on both sides, so port is reversed. On the Iver2
/// log the water column (blind zone) sits at the end of the stored port channel and at the
/// start of the starboard one.
fn sides(p: &XtfPing) -> Option<Sides> {
    let port = p.channels.iter().find(|c| c.role == ChannelRole::Port)?;
    let stbd = p
        .channels
        .iter()
        .find(|c| c.role == ChannelRole::Starboard)?;
    let mut port_samples = port.samples.clone();
    port_samples.reverse();
    Some((
        port_samples,
        stbd.samples.clone(),
        port.bytes_per_sample,
        port.slant_range_m.max(stbd.slant_range_m),
        port.frequency_hz,
    ))
}

fn nav_for(
    p: &XtfPing,
    time: Timestamp,
    latlon: bool,
    s: &Series,
    frame: &mut NavFrame,
) -> Option<NavState> {
    let (lat, lon) = if p.has_position() && latlon {
        (p.sensor_lat_deg, p.sensor_lon_deg)
    } else {
        (interpolate(&s.lat, time)?, interpolate(&s.lon, time)?)
    };
    let mut nav = frame.state(time, lat, lon)?;
    let header_attitude = p.roll_deg != 0.0 || p.pitch_deg != 0.0 || p.heading_deg != 0.0;
    if header_attitude {
        nav.roll_deg = Some(p.roll_deg);
        nav.pitch_deg = Some(p.pitch_deg);
        nav.heading_deg = Some(p.heading_deg);
    } else {
        nav.roll_deg = interpolate(&s.roll, time);
        nav.pitch_deg = interpolate(&s.pitch, time);
        nav.heading_deg = interpolate_angle(&s.heading, time);
    }
    nav.depth_m = (p.sensor_depth_m != 0.0).then_some(p.sensor_depth_m);
    nav.altitude_m = (p.altitude_m != 0.0).then_some(p.altitude_m);
    nav.speed_m_s = (p.speed_knots != 0.0).then_some(p.speed_knots * KNOTS_TO_M_S);
    Some(nav)
}

#[async_trait]
impl Source for XtfSource {
    /// Reads the file's index before the graph starts: one that cannot be read, or holds no
    /// ping, is a run error naming it, and no node has run (nothing is written).
    async fn prepare(&mut self, _: &StopSignal) -> Result<(), OpError> {
        let name = self.path.display().to_string();
        let data = read_file(&self.path).map_err(|e| OpError::new(e.to_string()))?;
        let index = index(&name, &data, &|offset| data.release_before(offset))
            .map_err(|e| OpError::new(e.to_string()))?;
        if index.pings() == 0 {
            return Err(OpError::new(format!("{name}: no readable side-scan ping")));
        }
        self.file = Some((data, index));
        Ok(())
    }

    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        let name = self.path.display().to_string();
        let Some((data, index)) = self.file.take() else {
            return Err(OpError::new("source.xtf run before it was prepared"));
        };
        if index.skipped_packets > 0 {
            tracing::info!(node = %ctx.node, "{name}: {} packet(s) of types not decoded, skipped by length", index.skipped_packets);
        }
        let mut pings = Pings::new(&name, &data, &index, self.origin, self.sensor.clone())
            .map_err(|e| OpError::new(e.to_string()))?;
        ctx.set_length(index.pings());
        data.rewind();
        while let Some(ping) = pings.next() {
            data.release_before(pings.offset());
            if !ctx.pace(ping.time).await {
                break;
            }
            if let Some(nav) = &ping.nav {
                ctx.out.send(&NAV, ping.time, nav.clone()).await;
            }
            ctx.out.send(&PINGS, ping.time, ping).await;
            ctx.advance(1);
        }
        for w in pings.warnings() {
            tracing::warn!(node = %ctx.node, "{w}; the pings before it are kept");
        }
        if pings.without_nav > 0 {
            tracing::warn!(node = %ctx.node, "{name}: {} ping(s) have no navigation (emitted with nav = None); {} of them had an impossible position fix (not finite, |lat| > 90, lon outside [-180, 360], or a jump faster than {} m/s)", pings.without_nav, pings.rejected_fixes(), super::common::MAX_SPEED_M_S);
        }
        if pings.without_time > 0 || pings.without_sides > 0 {
            tracing::warn!(node = %ctx.node, "{name}: dropped {} ping(s) with an invalid time and {} without both port and starboard channels", pings.without_time, pings.without_sides);
        }
        Ok(())
    }
}

//! `source.sl2`: a Lowrance SL2 log, every channel.
//!
//! Side-scan: channel 3 (left) and the next channel 4 (right) frame make one ping; the
//! composite channel 5 is split into halves, the first (port, stored far to near) reversed so
//! that bin 0 is nearest on both sides. Channels 0, 1 and 2 (primary, secondary, down scan) are
//! echo pings. SL2 times count milliseconds from the start of the log, so pings carry that
//! relative time. A truncated last frame is not emitted (the reader warns with its offset).

use super::common::{NavFrame, Origin, PlausibleTimes, FEET_TO_M, KNOTS_TO_M_S};
use crate::formats::sl2::{channel_name, frequency_hz, Sl2Frame, Sl2Reader};
use crate::formats::{read_file, Mapped};
use crate::msg::{EchoPing, NavState, SampleFormat, SidescanGeometry, SidescanPing};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    BuildContext, ConfigError, Kind, NodeImpl, OpError, Operator, Out, PortSpec, Source,
    SourceContext, StopSignal, Timestamp,
};
use std::path::PathBuf;
use std::sync::Arc;

/// Parameters of `source.sl2`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The SL2 file, relative to the graph file. Required.
    pub path: String,
    /// Sound speed reported with the pings, m/s. Default 1500.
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

fn default_sound_speed() -> f64 {
    1500.0
}

pub struct Sl2Source {
    path: PathBuf,
    /// The file and what a first pass over it found, when the graph starts.
    data: Option<(Mapped, Pass)>,
    cfg: Config,
    sensor: Arc<SidescanGeometry>,
}

const SIDESCAN: Out<SidescanPing> = Out::new("sidescan", "channels 3+4, and 5 split in halves");
const ECHO: Out<EchoPing> = Out::new("echo", "channels 0, 1, 2 (primary, secondary, down scan)");
const NAV: Out<NavState> = Out::new("nav", "the position of every frame");

impl Operator for Sl2Source {
    const NAME: &'static str = "source.sl2";
    const SUMMARY: &'static str =
        "Side-scan and echo pings from a Lowrance SL2 log (every channel)";
    const KIND: Kind = Kind::Source;
    type Config = Config;

    fn outputs() -> Vec<PortSpec> {
        vec![SIDESCAN.spec(), ECHO.spec(), NAV.spec()]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        let path = ctx.resolve_path(&c.path);
        let data = None;
        NavFrame::new(c.origin)?;
        c.geometry.check("geometry")?;
        let sensor = Arc::new(c.geometry.clone());
        Ok(NodeImpl::Source(Box::new(Sl2Source {
            path,
            data,
            cfg: c,
            sensor,
        })))
    }
}

fn nav(frame: &mut NavFrame, f: &Sl2Frame, t: Timestamp) -> Option<NavState> {
    let mut n = frame.state(t, f.lat_deg, f.lon_deg)?;
    n.heading_deg = Some((f.heading_rad as f64).to_degrees().rem_euclid(360.0));
    n.speed_m_s = Some(f.gps_speed_knots as f64 * KNOTS_TO_M_S);
    n.depth_m = Some(0.0);
    n.altitude_m = Some(f.depth_ft as f64 * FEET_TO_M);
    Some(n)
}

fn time(f: &Sl2Frame) -> Timestamp {
    Timestamp(f.time_ms as i64 * 1_000_000)
}

impl Sl2Source {
    fn side(
        &self,
        f: &Sl2Frame,
        port: Vec<f32>,
        stbd: Vec<f32>,
        n: &Option<NavState>,
    ) -> SidescanPing {
        let range_m = f.lower_limit_ft as f64 * FEET_TO_M;
        let bins = port.len().max(stbd.len()).max(1);
        SidescanPing {
            time: time(f),
            ping_number: f.frame_index as u64,
            port,
            starboard: stbd,
            bin_size_m: range_m / bins as f64,
            range_m,
            sample_format: SampleFormat::U8,
            frequency_hz: frequency_hz(f.frequency_code),
            sound_speed_m_s: self.cfg.sound_speed_m_s,
            nav: n.clone(),
            sensor: self.sensor.clone(),
        }
    }
}

/// What the first pass over a log found.
struct Pass {
    span: PlausibleTimes,
    frames: u64,
    /// Frames whose time is outside the span.
    off: u64,
}

#[async_trait]
impl Source for Sl2Source {
    /// Reads the file before the graph starts: one that cannot be read, or holds no record, is
    /// a run error naming it, and no node has run (nothing is written).
    async fn prepare(&mut self, _: &StopSignal) -> Result<(), OpError> {
        let name = self.path.display().to_string();
        let data = read_file(&self.path).map_err(|e| OpError::new(e.to_string()))?;
        let reader = Sl2Reader::new(&name, &data).map_err(|e| OpError::new(e.to_string()))?;
        // The first pass keeps the times only: the frames are read again, one at a time.
        let mut reader = reader;
        let mut times = Vec::new();
        while let Some(f) = reader.next() {
            data.release_before(reader.offset());
            times.push(time(&f));
        }
        let Some(span) = PlausibleTimes::of(times.clone()) else {
            return Err(OpError::new(format!("{name}: no readable frame")));
        };
        let pass = Pass {
            span,
            frames: times.len() as u64,
            off: span.outside(&times),
        };
        self.data = Some((data, pass));
        Ok(())
    }

    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        let name = self.path.display().to_string();
        let Some((data, pass)) = self.data.take() else {
            return Err(OpError::new("source.sl2 run before it was prepared"));
        };
        let mut reader = Sl2Reader::new(&name, &data).map_err(|e| OpError::new(e.to_string()))?;
        let off = pass.off;
        if off > 0 {
            tracing::warn!(node = %ctx.node, "{name}: dropped {off} frame(s) whose time lies more than {} days from the log's median", super::common::MAX_FROM_MEDIAN_S / 86_400);
        }
        let mut frame = NavFrame::new(self.cfg.origin).map_err(|e| OpError::new(e.to_string()))?;
        let mut left: Option<Sl2Frame> = None;
        let mut unpaired = 0u64;
        let mut truncated = 0u64;
        ctx.set_length(pass.frames - off);
        data.rewind();
        while let Some(f) = reader.next() {
            data.release_before(reader.offset());
            if !pass.span.holds(time(&f)) {
                continue;
            }
            if f.truncated {
                truncated += 1;
                continue;
            }
            let t = time(&f);
            if !ctx.pace(t).await {
                break;
            }
            let n = nav(&mut frame, &f, t);
            if let Some(n) = &n {
                ctx.out.send(&NAV, t, n.clone()).await;
            }
            let samples: Vec<f32> = f.samples.iter().map(|&v| v as f32).collect();
            match f.channel {
                3 => {
                    if left.replace(f).is_some() {
                        unpaired += 1;
                    }
                }
                4 => match left.take() {
                    Some(l) => {
                        let port = l.samples.iter().map(|&v| v as f32).collect();
                        let ping = self.side(&f, port, samples, &n);
                        ctx.out.send(&SIDESCAN, t, ping).await;
                    }
                    None => unpaired += 1,
                },
                5 => {
                    let half = samples.len() / 2;
                    let mut port = samples[..half].to_vec();
                    port.reverse();
                    let stbd = samples[half..].to_vec();
                    let ping = self.side(&f, port, stbd, &n);
                    ctx.out.send(&SIDESCAN, t, ping).await;
                }
                ch => {
                    let range = (f.lower_limit_ft - f.upper_limit_ft) as f64 * FEET_TO_M;
                    let ping = EchoPing {
                        time: t,
                        ping_number: f.frame_index as u64,
                        channel: format!("sl2 ch{ch} {}", channel_name(ch)),
                        bin_size_m: range / samples.len().max(1) as f64,
                        range_m: range,
                        samples,
                        sample_format: SampleFormat::U8,
                        frequency_hz: frequency_hz(f.frequency_code),
                        sound_speed_m_s: self.cfg.sound_speed_m_s,
                        depth_m: Some(f.depth_ft as f64 * FEET_TO_M),
                        nav: n,
                    };
                    ctx.out.send(&ECHO, t, ping).await;
                }
            }
            ctx.advance(1);
        }
        if left.is_some() {
            unpaired += 1;
        }
        for w in &reader.warnings {
            tracing::warn!(node = %ctx.node, "{w}; the frames before it are kept");
        }
        frame.warn_rejected(&ctx.node, &name);
        if unpaired > 0 || truncated > 0 {
            tracing::warn!(
                node = %ctx.node,
                "{name}: dropped {unpaired} side frame(s) without their other side and {truncated} truncated frame(s)"
            );
        }
        Ok(())
    }
}

//! `source.oculus`: Oculus M-series captures (raw network messages back to back) as
//! forward-looking sonar images.
//!
//! Time: version 2 pings carry the sonar's own clock (seconds from power-up), used relative to
//! the first ping; version 1 pings carry a counter of no published unit, so they are stamped
//! `ping_interval_s` apart from zero. Either way the device's value is kept in
//! `FlsImage::device_time`. Messages of other kinds are skipped and counted; a ping that fails
//! a check is skipped, counted and warned about with its byte offset; the reader resynchronises
//! on the next message header after garbage.

use crate::formats::oculus::{Reader, SimplePing};
use crate::formats::{read_file, Mapped};
use crate::msg::{FlsImage, SampleFormat};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, Kind, NodeImpl, OpError, Operator, Out, PortSpec, Source,
    SourceContext, StopSignal, Timestamp,
};
use std::path::PathBuf;

/// Parameters of `source.oculus`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The capture file, relative to the graph file. Required.
    pub path: String,
    /// Time between pings for version 1 messages (their own time stamp has no published
    /// unit), seconds. Default 0.1 (the Oculus's normal 10 Hz ping rate).
    #[serde(default = "default_interval")]
    pub ping_interval_s: f64,
    /// Vertical opening of the beams, degrees, passed on with the images (the capture does
    /// not record it). Default: not set.
    #[serde(default)]
    pub vertical_aperture_deg: Option<f64>,
    /// Tilt of the sonar's axis below the horizontal, degrees (the mounting). Default: not set.
    #[serde(default)]
    pub tilt_deg: Option<f64>,
}

fn default_interval() -> f64 {
    0.1
}

pub struct OculusSource {
    path: PathBuf,
    /// The file and its number of good pings, when the graph starts.
    data: Option<(Mapped, u64)>,
    cfg: Config,
}

const IMAGES: Out<FlsImage> = Out::new("images", "one polar image per SimplePingResult");

impl Operator for OculusSource {
    const NAME: &'static str = "source.oculus";
    const SUMMARY: &'static str = "Forward-looking sonar images from an Oculus capture";
    const KIND: Kind = Kind::Source;
    type Config = Config;

    fn outputs() -> Vec<PortSpec> {
        vec![IMAGES.spec()]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::positive("ping_interval_s", c.ping_interval_s)?;
        if let Some(v) = c.vertical_aperture_deg {
            check::in_range("vertical_aperture_deg", v, 0.1, 90.0)?;
        }
        if let Some(v) = c.tilt_deg {
            check::in_range("tilt_deg", v, -90.0, 90.0)?;
        }
        Ok(NodeImpl::Source(Box::new(OculusSource {
            path: ctx.resolve_path(&c.path),
            data: None,
            cfg: c,
        })))
    }
}

/// The image of one decoded ping.
pub fn fls_image(p: &SimplePing, index: u64, t: Timestamp) -> FlsImage {
    FlsImage {
        time: t,
        ping_number: index,
        device_ping_id: Some(p.ping_id as u64),
        source: format!("oculus {}", p.header.src_id),
        bearings_deg: p.bearings_deg.clone(),
        range_resolution_m: p.range_resolution_m,
        start_range_m: 0.0,
        n_ranges: p.n_ranges,
        intensity: p.image.clone(),
        row_gains: p.gains.clone(),
        sample_format: match p.sample_bytes {
            1 => SampleFormat::U8,
            2 => SampleFormat::U16,
            3 => SampleFormat::U24,
            _ => SampleFormat::U32,
        },
        frequency_hz: p.frequency_hz,
        sound_speed_m_s: p.speed_of_sound_m_s,
        gain_percent: p.gain_percent.is_finite().then_some(p.gain_percent),
        device_time: p.ping_start_time.is_finite().then_some(p.ping_start_time),
        vertical_aperture_deg: None,
        tilt_deg: None,
        nav: None,
    }
}

#[async_trait]
impl Source for OculusSource {
    /// Reads the file before the graph starts: one that cannot be read, or holds no good ping,
    /// is a run error naming it, and no node has run.
    async fn prepare(&mut self, _: &StopSignal) -> Result<(), OpError> {
        let name = self.path.display().to_string();
        let data = read_file(&self.path).map_err(|e| OpError::new(e.to_string()))?;
        let mut reader = Reader::new(&name, &data);
        let mut pings = 0u64;
        while reader.next().is_some() {
            data.release_before(reader.offset());
            pings += 1;
        }
        if pings == 0 {
            let why = (reader.warnings.first()).map_or("empty".to_string(), |w| w.to_string());
            return Err(OpError::new(format!(
                "{name}: no readable Oculus SimplePingResult ({why})"
            )));
        }
        self.data = Some((data, pings));
        Ok(())
    }

    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        let name = self.path.display().to_string();
        let Some((data, pings)) = self.data.take() else {
            return Err(OpError::new("source.oculus run before it was prepared"));
        };
        let mut reader = Reader::new(&name, &data);
        ctx.set_length(pings);
        data.rewind();
        let step = self.cfg.ping_interval_s;
        let mut first_device: Option<f64> = None;
        let mut last = Timestamp(i64::MIN);
        let mut i = 0u64;
        while let Some((_, p)) = reader.next() {
            data.release_before(reader.offset());
            // Version 2: the sonar's seconds from power-up, relative to the first ping, kept
            // in order (a clock that steps back is held at the last time).
            let secs = if p.version == 2 && p.ping_start_time.is_finite() {
                p.ping_start_time - *first_device.get_or_insert(p.ping_start_time)
            } else {
                i as f64 * step
            };
            let t = Timestamp::from_secs_f64(secs).max(last);
            last = t;
            if !ctx.pace(t).await {
                break;
            }
            let mut img = fls_image(&p, i, t);
            img.vertical_aperture_deg = self.cfg.vertical_aperture_deg;
            img.tilt_deg = self.cfg.tilt_deg;
            ctx.out.send(&IMAGES, t, img).await;
            ctx.advance(1);
            i += 1;
        }
        for w in &reader.warnings {
            tracing::warn!(node = %ctx.node, "{w}");
        }
        let s = &reader.skipped;
        if s.bad_pings + s.garbage_bytes > 0 || !s.other_messages.is_empty() {
            tracing::warn!(
                node = %ctx.node,
                "{name}: skipped {} bad ping(s), {} byte(s) between messages, other messages {:?} (by id)",
                s.bad_pings,
                s.garbage_bytes,
                s.other_messages
            );
        }
        Ok(())
    }
}

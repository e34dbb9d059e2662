//! `source.imagenex852`: Imagenex 852 shots as echo pings.
//!
//! Some loggers overwrite the time fields (with return-header bytes); such shots are stamped
//! `ping_interval_s` after the previous one (from zero if none had a valid time), and their
//! number is reported.

use crate::formats::imagenex852::{Reader852, Shot};
use crate::formats::{read_file, Mapped};
use crate::msg::{EchoPing, SampleFormat};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, Kind, NodeImpl, OpError, Operator, Out, PortSpec, Source,
    SourceContext, StopSignal, Timestamp,
};
use std::path::PathBuf;

/// Parameters of `source.imagenex852`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The .852 file, relative to the graph file. Required.
    pub path: String,
    /// Time between shots for shots whose time fields are malformed, seconds. Default 0.1.
    #[serde(default = "default_interval")]
    pub ping_interval_s: f64,
    /// Transmit frequency reported with the pings, Hz. Default 330000 (the 852 echo sounder;
    /// the file does not record it).
    #[serde(default = "default_frequency")]
    pub frequency_hz: f64,
}

fn default_interval() -> f64 {
    0.1
}
fn default_frequency() -> f64 {
    330e3
}

pub struct Source852 {
    path: PathBuf,
    /// The file and its number of shots, when the graph starts.
    data: Option<(Mapped, u64)>,
    cfg: Config,
}

const ECHO: Out<EchoPing> = Out::new("echo", "one ping per shot (0, 252 or 500 bins)");

impl Operator for Source852 {
    const NAME: &'static str = "source.imagenex852";
    const SUMMARY: &'static str = "Echo pings from an Imagenex 852 file";
    const KIND: Kind = Kind::Source;
    type Config = Config;

    fn outputs() -> Vec<PortSpec> {
        vec![ECHO.spec()]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::positive("ping_interval_s", c.ping_interval_s)?;
        Ok(NodeImpl::Source(Box::new(Source852 {
            path: ctx.resolve_path(&c.path),
            data: None,
            cfg: c,
        })))
    }
}

/// The echo ping of one shot at time `t`.
pub fn echo_ping(shot: &Shot, index: u64, t: Timestamp, frequency_hz: f64) -> EchoPing {
    let n = shot.echo.len();
    EchoPing {
        time: t,
        ping_number: index,
        channel: format!("852 head {}", shot.head_id),
        samples: shot.echo.iter().map(|&v| v as f32).collect(),
        bin_size_m: if n > 0 { shot.range_m / n as f64 } else { 0.0 },
        range_m: shot.range_m,
        sample_format: SampleFormat::U8,
        frequency_hz,
        sound_speed_m_s: shot.sound_speed_m_s,
        depth_m: (shot.is_echo_sounder() && shot.profile_range > 0)
            .then(|| shot.profile_range as f64 / 100.0),
        nav: None,
    }
}

#[async_trait]
impl Source for Source852 {
    /// Reads the file before the graph starts: one that cannot be read, or holds no record, is
    /// a run error naming it, and no node has run (nothing is written).
    async fn prepare(&mut self, _: &StopSignal) -> Result<(), OpError> {
        let name = self.path.display().to_string();
        let data = read_file(&self.path).map_err(|e| OpError::new(e.to_string()))?;
        // A first pass counts the shots; they are read again, one at a time, when the graph
        // runs.
        let mut reader = Reader852::new(&name, &data).map_err(|e| OpError::new(e.to_string()))?;
        let mut shots = 0u64;
        while reader.next().is_some() {
            data.release_before(reader.offset());
            shots += 1;
        }
        if shots == 0 {
            return Err(OpError::new(format!("{name}: no readable shot")));
        }
        self.data = Some((data, shots));
        Ok(())
    }

    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        let name = self.path.display().to_string();
        let Some((data, shots)) = self.data.take() else {
            return Err(OpError::new(
                "source.imagenex852 run before it was prepared",
            ));
        };
        let mut reader = Reader852::new(&name, &data).map_err(|e| OpError::new(e.to_string()))?;
        let step = (self.cfg.ping_interval_s * 1e9) as i64;
        let mut last: Option<Timestamp> = None;
        let mut restamped = 0u64;
        ctx.set_length(shots);
        data.rewind();
        let mut i = 0;
        while let Some(shot) = reader.next() {
            data.release_before(reader.offset());
            let shot = &shot;
            let t = match shot.time {
                Some(t) => t,
                None => {
                    restamped += 1;
                    Timestamp(last.map_or(0, |l| l.0 + step))
                }
            };
            last = Some(t);
            if !ctx.pace(t).await {
                break;
            }
            ctx.out
                .send(&ECHO, t, echo_ping(shot, i, t, self.cfg.frequency_hz))
                .await;
            ctx.advance(1);
            i += 1;
        }
        for w in &reader.warnings {
            tracing::warn!(node = %ctx.node, "{w}; the shots before it are kept");
        }
        if restamped > 0 {
            tracing::warn!(
                node = %ctx.node,
                "{name}: {restamped} shot(s) had malformed time fields; stamped {} s apart",
                self.cfg.ping_interval_s
            );
        }
        Ok(())
    }
}

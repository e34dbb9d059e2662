//! `util.tick`: a timer and counter source.

use crate::check::{self, ConfigError};
use crate::clock::ClockMode;
use crate::error::OpError;
use crate::io::SourceContext;
use crate::message::Message;
use crate::operator::{BuildContext, Kind, NodeImpl, Operator, Source};
use crate::ports::Out;
use crate::ports::PortSpec;
use crate::time::Timestamp;
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A counter value emitted by `util.tick`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub struct Tick {
    /// 0 for the first tick.
    pub seq: u64,
    /// Padding of `payload_bytes` zero bytes, to load a link in tests and link trials; absent
    /// (and not serialised) by default.
    #[serde(default, skip_serializing_if = "Vec::is_empty", with = "serde_bytes")]
    #[schemars(with = "Option<Vec<u8>>")]
    pub pad: Vec<u8>,
}

impl Message for Tick {
    const TYPE_NAME: &'static str = "Tick";
}

/// Parameters of `util.tick`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Sensor time between ticks, seconds. Default 0.1.
    pub period_s: f64,
    /// Number of ticks, then end of stream. Default: unlimited (until stopped).
    pub count: Option<u64>,
    /// Sensor time of the first tick in replay mode, seconds. Default 0.
    pub start_s: f64,
    /// Zero bytes carried by each tick, 0 to 16 MiB: a load for link trials.
    /// Default 0.
    pub payload_bytes: u64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            period_s: 0.1,
            count: None,
            start_s: 0.0,
            payload_bytes: 0,
        }
    }
}

pub struct TickSource {
    config: Config,
}

/// The most padding a tick carries (`payload_bytes`).
const MAX_PAD: u64 = 16 << 20;

const OUT: Out<Tick> = Out::new("out", "one Tick per period");

impl Operator for TickSource {
    const NAME: &'static str = "util.tick";
    const SUMMARY: &'static str = "Emits a counter every `period_s` of sensor time, `count` times";
    const KIND: Kind = Kind::Source;
    type Config = Config;

    fn outputs() -> Vec<PortSpec> {
        vec![OUT.spec()]
    }

    fn build(config: Config, _ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::positive("period_s", config.period_s)?;
        check::in_range(
            "payload_bytes",
            config.payload_bytes as f64,
            0.0,
            MAX_PAD as f64,
        )?;
        Ok(NodeImpl::Source(Box::new(TickSource { config })))
    }
}

#[async_trait]
impl Source for TickSource {
    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        if let Some(n) = self.config.count {
            ctx.set_length(n);
        }
        let live = ctx.clock.mode() == ClockMode::Live;
        let start = if live {
            ctx.clock.now()
        } else {
            Timestamp::from_secs_f64(self.config.start_s)
        };
        let period_ns = (self.config.period_s * 1e9).round() as i64;
        let mut seq = 0u64;
        while self.config.count.is_none_or(|n| seq < n) {
            let t = Timestamp(start.0 + seq as i64 * period_ns);
            if !ctx.pace(t).await {
                break;
            }
            let pad = vec![0; self.config.payload_bytes as usize];
            ctx.out.send(&OUT, t, Tick { seq, pad }).await;
            ctx.advance(1);
            seq += 1;
        }
        Ok(())
    }
}

//! `util.meter`: message rate of a stream, per window of sensor time.

use crate::check::{self, ConfigError};
use crate::error::OpError;
use crate::io::Outputs;
use crate::message::Message;
use crate::operator::{BuildContext, Kind, NodeImpl, Operator, Process};
use crate::ports::PortSpec;
use crate::ports::{Dynamic, In, Out, Received};
use crate::time::Timestamp;
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// How many messages a stream carried in one window of sensor time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Meter {
    /// Sensor time the window starts at.
    pub window_start: Timestamp,
    /// Window length, seconds.
    pub window_s: f64,
    pub messages: u64,
    /// `messages / window_s`.
    pub rate_hz: f64,
}

impl Message for Meter {
    const TYPE_NAME: &'static str = "Meter";
}

/// Parameters of `util.meter`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Window length in sensor time, seconds. Default 1.
    pub window_s: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config { window_s: 1.0 }
    }
}

pub struct MeterOp {
    window_ns: i64,
    start: Option<i64>,
    count: u64,
}

const IN: In<Dynamic> = In::new("in", "the stream to measure");
const OUT: Out<Meter> = Out::new(
    "out",
    "one Meter per window (windows with no message are emitted as 0)",
);

impl Operator for MeterOp {
    const NAME: &'static str = "util.meter";
    const SUMMARY: &'static str = "Counts messages per window of sensor time and emits the rate";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![IN.spec()]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![OUT.spec()]
    }
    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::positive("window_s", c.window_s)?;
        Ok(NodeImpl::Process(Box::new(MeterOp {
            window_ns: (c.window_s * 1e9).round() as i64,
            start: None,
            count: 0,
        })))
    }
}

impl MeterOp {
    async fn emit(&mut self, start: i64, out: &mut Outputs) {
        let window_s = self.window_ns as f64 * 1e-9;
        let m = Meter {
            window_start: Timestamp(start),
            window_s,
            messages: self.count,
            rate_hz: self.count as f64 / window_s,
        };
        out.send(&OUT, Timestamp(start + self.window_ns), m).await;
        self.count = 0;
    }
}

#[async_trait]
impl Process for MeterOp {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        let t = msg.time().0;
        let mut start = *self.start.get_or_insert(t);
        while t >= start + self.window_ns {
            self.emit(start, out).await;
            start += self.window_ns;
        }
        self.start = Some(start);
        self.count += 1;
        Ok(())
    }

    async fn on_finish(&mut self, out: &mut Outputs) -> Result<(), OpError> {
        if let Some(start) = self.start {
            if self.count > 0 {
                self.emit(start, out).await;
            }
        }
        Ok(())
    }
}

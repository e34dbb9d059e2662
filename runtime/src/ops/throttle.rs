//! `util.throttle`: thins a stream to at most `max_rate_hz` in sensor time.
//!
//! Decisions use message timestamps, not wall time, so the same input gives the same output.
//! Every message it holds back is counted as discarded in the node metrics.

use crate::check::{self, ConfigError};
use crate::error::OpError;
use crate::io::Outputs;
use crate::operator::{BuildContext, Kind, NodeImpl, Operator, Process};
use crate::ports::PortSpec;
use crate::ports::{Dynamic, In, Out, Received};
use crate::time::Timestamp;
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;

/// Parameters of `util.throttle`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Highest output rate, messages per second of sensor time. Required.
    pub max_rate_hz: f64,
}

pub struct Throttle {
    min_gap_ns: i64,
    last: Option<Timestamp>,
}

const IN: In<Dynamic> = In::new("in", "any message");
const OUT: Out<Dynamic> = Out::new("out", "the thinned stream").same_as("in");

impl Operator for Throttle {
    const NAME: &'static str = "util.throttle";
    const SUMMARY: &'static str = "Passes at most `max_rate_hz` messages per second of sensor time";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![IN.spec()]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![OUT.spec()]
    }
    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::positive("max_rate_hz", c.max_rate_hz)?;
        Ok(NodeImpl::Process(Box::new(Throttle {
            min_gap_ns: (1e9 / c.max_rate_hz).round() as i64,
            last: None,
        })))
    }
}

#[async_trait]
impl Process for Throttle {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        let packet = msg.packet;
        let due = self
            .last
            .is_none_or(|last| packet.time.0 - last.0 >= self.min_gap_ns);
        if due {
            self.last = Some(packet.time);
            out.forward(&OUT, packet).await;
        } else {
            out.discard(1);
        }
        Ok(())
    }
}

//! `util.throttle`: thins a stream to at most `max_rate_hz` in sensor time.
//!
//! Decisions use message timestamps, not wall time, so the same input gives the same output.
//! Every message it holds back is counted as discarded in the node metrics.

use crate::exec::Outputs;
use crate::message::Packet;
use crate::operator::{
    BuildContext, Kind, NodeImpl, OpError, Operator, PortSpec, PortType, Process,
};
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

impl Operator for Throttle {
    const NAME: &'static str = "util.throttle";
    const SUMMARY: &'static str = "Passes at most `max_rate_hz` messages per second of sensor time";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::new("in", PortType::Any, "any message")]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::new(
            "out",
            PortType::SameAs("in"),
            "the thinned stream",
        )]
    }
    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, String> {
        if !(c.max_rate_hz > 0.0 && c.max_rate_hz.is_finite()) {
            return Err(format!(
                "`max_rate_hz` must be positive, got {}",
                c.max_rate_hz
            ));
        }
        Ok(NodeImpl::Process(Box::new(Throttle {
            min_gap_ns: (1e9 / c.max_rate_hz).round() as i64,
            last: None,
        })))
    }
}

#[async_trait]
impl Process for Throttle {
    async fn on_message(
        &mut self,
        _: usize,
        packet: Packet,
        out: &mut Outputs,
    ) -> Result<(), OpError> {
        let due = self
            .last
            .is_none_or(|last| packet.time.0 - last.0 >= self.min_gap_ns);
        if due {
            self.last = Some(packet.time);
            out.send(0, packet).await;
        } else {
            out.discard(1);
        }
        Ok(())
    }
}

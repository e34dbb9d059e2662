//! `util.sample`: resamples a stream at the times of a trigger (newest message wins).
//!
//! Inputs are merged in sensor-time order, so at each trigger tick the node holds the newest
//! `in` message not later than the tick. With `repeat = false` (default) a message is emitted
//! at most once; messages overtaken before a tick are counted as discarded.

use super::tick::Tick;
use crate::check::ConfigError;
use crate::error::OpError;
use crate::io::Outputs;
use crate::message::Packet;
use crate::operator::{BuildContext, Kind, NodeImpl, Operator, Process};
use crate::ports::PortSpec;
use crate::ports::{Dynamic, In, Out, Received};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;

/// Parameters of `util.sample`.
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Emit the held message again at every tick, even when nothing new arrived. Default false.
    pub repeat: bool,
}

pub struct Sample {
    repeat: bool,
    held: Option<Packet>,
    fresh: bool,
}

const IN: In<Dynamic> = In::new("in", "the stream to resample");
const TRIGGER: In<Tick> = In::new("trigger", "when to emit (e.g. a util.tick)");
const OUT: Out<Dynamic> = Out::new("out", "the newest `in` message at each tick").same_as("in");

impl Operator for Sample {
    const NAME: &'static str = "util.sample";
    const SUMMARY: &'static str = "Emits the newest `in` message at each `trigger` tick";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![IN.spec(), TRIGGER.spec()]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![OUT.spec()]
    }
    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Process(Box::new(Sample {
            repeat: c.repeat,
            held: None,
            fresh: false,
        })))
    }
}

#[async_trait]
impl Process for Sample {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        if msg.is(&IN) {
            if self.fresh {
                out.discard(1);
            }
            self.held = Some(msg.packet);
            self.fresh = true;
            return Ok(());
        }
        if let Some(held) = &self.held {
            if self.fresh || self.repeat {
                out.forward(&OUT, held.clone()).await;
                self.fresh = false;
            }
        }
        Ok(())
    }

    async fn on_finish(&mut self, out: &mut Outputs) -> Result<(), OpError> {
        if self.fresh {
            out.discard(1);
        }
        Ok(())
    }
}

//! `util.log`: a sink that logs messages through `tracing`.

use crate::check::{self, ConfigError};
use crate::error::OpError;
use crate::io::Outputs;
use crate::operator::{BuildContext, Kind, NodeImpl, Operator, Process};
use crate::ports::PortSpec;
use crate::ports::{Dynamic, In, Received};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;

/// Parameters of `util.log`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Log one message in `every`. Default 1 (all).
    pub every: u64,
}

impl Default for Config {
    fn default() -> Self {
        Config { every: 1 }
    }
}

pub struct Log {
    node: String,
    every: u64,
    seen: u64,
}

const IN: In<Dynamic> = In::new("in", "any messages, from any number of outputs").many();

impl Operator for Log {
    const NAME: &'static str = "util.log";
    const SUMMARY: &'static str =
        "Logs each message's time and type (level info, target sonarflow::log)";
    const KIND: Kind = Kind::Sink;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![IN.spec()]
    }
    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::at_least("every", c.every, 1)?;
        Ok(NodeImpl::Process(Box::new(Log {
            node: ctx.node.clone(),
            every: c.every,
            seen: 0,
        })))
    }
}

#[async_trait]
impl Process for Log {
    async fn on_message(&mut self, msg: Received, _: &mut Outputs) -> Result<(), OpError> {
        let packet = &msg.packet;
        if self.seen.is_multiple_of(self.every) {
            tracing::info!(target: "sonarflow::log", node = %self.node, time = %packet.time, "{}", packet.type_name);
        }
        self.seen += 1;
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        tracing::info!(target: "sonarflow::log", node = %self.node, "{} message(s) in total", self.seen);
        Ok(())
    }
}

//! `util.null`: a sink that accepts and counts everything.

use crate::check::ConfigError;
use crate::error::OpError;
use crate::io::Outputs;
use crate::operator::{BuildContext, Kind, NodeImpl, Operator, Process};
use crate::ports::PortSpec;
use crate::ports::{Dynamic, In, Received};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;

/// `util.null` takes no parameters.
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {}

pub struct Null;

const IN: In<Dynamic> = In::new("in", "any messages, from any number of outputs").many();

impl Operator for Null {
    const NAME: &'static str = "util.null";
    const SUMMARY: &'static str =
        "Accepts every message and does nothing (the count is in the metrics)";
    const KIND: Kind = Kind::Sink;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![IN.spec()]
    }
    fn build(_: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Process(Box::new(Null)))
    }
}

#[async_trait]
impl Process for Null {
    async fn on_message(&mut self, _: Received, _: &mut Outputs) -> Result<(), OpError> {
        Ok(())
    }
}

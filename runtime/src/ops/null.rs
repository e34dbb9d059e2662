//! `util.null`: a sink that accepts and counts everything.

use crate::exec::Outputs;
use crate::message::Packet;
use crate::operator::{
    BuildContext, Kind, NodeImpl, OpError, Operator, PortSpec, PortType, Process,
};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;

/// `util.null` takes no parameters.
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {}

pub struct Null;

impl Operator for Null {
    const NAME: &'static str = "util.null";
    const SUMMARY: &'static str =
        "Accepts every message and does nothing (the count is in the metrics)";
    const KIND: Kind = Kind::Sink;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::new(
            "in",
            PortType::Any,
            "any messages, from any number of outputs",
        )
        .many()]
    }
    fn build(_: Config, _: &BuildContext) -> Result<NodeImpl, String> {
        Ok(NodeImpl::Process(Box::new(Null)))
    }
}

#[async_trait]
impl Process for Null {
    async fn on_message(&mut self, _: usize, _: Packet, _: &mut Outputs) -> Result<(), OpError> {
        Ok(())
    }
}

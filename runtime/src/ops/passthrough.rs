//! `util.passthrough`: forwards every message unchanged (the same `Arc`).

use crate::exec::Outputs;
use crate::message::Packet;
use crate::operator::{
    BuildContext, Kind, NodeImpl, OpError, Operator, PortSpec, PortType, Process,
};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;

/// `util.passthrough` takes no parameters.
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {}

pub struct Passthrough;

impl Operator for Passthrough {
    const NAME: &'static str = "util.passthrough";
    const SUMMARY: &'static str = "Forwards every message unchanged";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::new("in", PortType::Any, "any message")]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::new("out", PortType::SameAs("in"), "what came in")]
    }
    fn build(_: Config, _: &BuildContext) -> Result<NodeImpl, String> {
        Ok(NodeImpl::Process(Box::new(Passthrough)))
    }
}

#[async_trait]
impl Process for Passthrough {
    async fn on_message(
        &mut self,
        _: usize,
        packet: Packet,
        out: &mut Outputs,
    ) -> Result<(), OpError> {
        out.send(0, packet).await;
        Ok(())
    }
}

//! `util.passthrough`: forwards every message unchanged (the same `Arc`).

use crate::check::ConfigError;
use crate::error::OpError;
use crate::io::Outputs;
use crate::operator::{BuildContext, Kind, NodeImpl, Operator, Process};
use crate::ports::PortSpec;
use crate::ports::{Dynamic, In, Out, Received};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;

/// `util.passthrough` takes no parameters.
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {}

pub struct Passthrough;

const IN: In<Dynamic> = In::new("in", "any message");
const OUT: Out<Dynamic> = Out::new("out", "what came in").same_as("in");

impl Operator for Passthrough {
    const NAME: &'static str = "util.passthrough";
    const SUMMARY: &'static str = "Forwards every message unchanged";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![IN.spec()]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![OUT.spec()]
    }
    fn build(_: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Process(Box::new(Passthrough)))
    }
}

#[async_trait]
impl Process for Passthrough {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        out.forward(&OUT, msg.packet).await;
        Ok(())
    }
}

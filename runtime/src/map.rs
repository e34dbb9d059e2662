//! Operators that are a function of one message: one input, one output, each message mapped on
//! its own. Implement [`Map`] (the Config, the two ports, one function) and register
//! [`MapNode<YourMap>`]; the runtime does the receiving, sending and counting.
//!
//! A map that returns `Ok(None)` consumes the message by design: it is counted as discarded in
//! the node's metrics, never lost silently. The output keeps the input's sensor time.

use crate::check::ConfigError;
use crate::error::OpError;
use crate::io::Outputs;
use crate::message::Message;
use crate::operator::{BuildContext, Kind, NodeImpl, Operator, Process};
use crate::ports::PortSpec;
use crate::ports::{In, Out, Received};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::de::DeserializeOwned;

/// A 1-in/1-out transform. See `docs/writing-an-operator.md`.
pub trait Map: Sized + Send + 'static {
    /// Registry name, `group.name`.
    const NAME: &'static str;
    /// One line for `sonarflow operators`.
    const SUMMARY: &'static str;
    /// The parameters (often the map itself: `type Config = Self`).
    type Config: DeserializeOwned + JsonSchema;
    type In: Message;
    type Out: Message;
    const INPUT: In<Self::In>;
    const OUTPUT: Out<Self::Out>;

    /// Checks the parameters and makes the map.
    fn new(config: Self::Config, ctx: &BuildContext) -> Result<Self, ConfigError>;

    /// One message in, at most one out (`None`: consumed, counted as discarded).
    fn map(&mut self, input: &Self::In) -> Result<Option<Self::Out>, OpError>;

    /// End of stream: report what was counted (a warning, a summary).
    fn finish(&mut self) -> Result<(), OpError> {
        Ok(())
    }
}

/// The graph node of a [`Map`]: register `MapNode<M>`.
pub struct MapNode<M>(M);

impl<M: Map> Operator for MapNode<M> {
    const NAME: &'static str = M::NAME;
    const SUMMARY: &'static str = M::SUMMARY;
    const KIND: Kind = Kind::Transform;
    type Config = M::Config;

    fn inputs() -> Vec<PortSpec> {
        vec![M::INPUT.spec()]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![M::OUTPUT.spec()]
    }
    fn build(config: M::Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Process(Box::new(MapNode(M::new(config, ctx)?))))
    }
}

#[async_trait]
impl<M: Map> Process for MapNode<M> {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        let mapped = self.0.map(msg.as_ref(&M::INPUT)?)?;
        match mapped {
            Some(value) => out.send(&M::OUTPUT, msg.time(), value).await,
            None => out.discard(1),
        }
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        self.0.finish()
    }
}

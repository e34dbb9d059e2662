//! Operators: what a graph node runs, and the registry that maps operator names to them.
//!
//! An operator is one of two kinds. A [`Source`] has no inputs and runs until it has nothing more
//! to emit or is asked to stop. A [`Process`] (transform or sink) is called once per input message
//! and once more at end of stream to flush. Both are built from a typed `Config` that serde
//! checks before anything runs.

pub use crate::check::ConfigError;
use crate::error::OpError;
use crate::io::{Outputs, SourceContext, StopSignal};
use crate::message::MsgType;
use crate::ports::Received;
use crate::ports::{PortSpec, PortType};
use crate::time::Timestamp;
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::de::DeserializeOwned;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

/// The kind of node an operator makes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Source,
    Transform,
    Sink,
}

impl Kind {
    pub fn as_str(self) -> &'static str {
        match self {
            Kind::Source => "source",
            Kind::Transform => "transform",
            Kind::Sink => "sink",
        }
    }
}

/// What a node receives while it is built.
pub struct BuildContext {
    /// The node id in the graph.
    pub node: String,
    /// Message types known to the registry, by name.
    pub types: BTreeMap<&'static str, MsgType>,
    /// The folder of the graph file that declared the node: relative paths in parameters are
    /// resolved against it.
    pub base_dir: PathBuf,
}

impl BuildContext {
    /// A context for building a node outside a graph (tests, tools): no message types known,
    /// relative paths resolved against `base_dir`.
    pub fn new(node: impl Into<String>, base_dir: impl Into<PathBuf>) -> Self {
        BuildContext {
            node: node.into(),
            types: BTreeMap::new(),
            base_dir: base_dir.into(),
        }
    }

    pub fn message_type(&self, name: &str) -> Option<MsgType> {
        self.types.get(name).copied()
    }

    /// Resolves a path parameter relative to the graph file's folder.
    pub fn resolve_path(&self, p: &str) -> PathBuf {
        let path = PathBuf::from(p);
        if path.is_absolute() {
            path
        } else {
            self.base_dir.join(path)
        }
    }
}

/// A transform or sink: called for each input message, in sensor-time order across its inputs
/// unless the node asks for arrival order.
#[async_trait]
pub trait Process: Send + 'static {
    /// One message arrived; [`Received::on`] with the port's handle tells which input.
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError>;

    /// Called on every node before any node runs: a bridge opens its link here and may wait
    /// for its peer (until `stop`). An error stops the run before it starts.
    async fn prepare(&mut self, _stop: &StopSignal) -> Result<(), OpError> {
        Ok(())
    }

    /// Called once before the first message, with the node's input edges.
    async fn on_start(&mut self, _info: &NodeInfo) -> Result<(), OpError> {
        Ok(())
    }

    /// Every input has ended: flush what is held and finish.
    async fn on_finish(&mut self, _out: &mut Outputs) -> Result<(), OpError> {
        Ok(())
    }

    /// Whether the node wants [`Process::on_idle`]; false (the default) never calls it.
    fn wants_idle(&self) -> bool {
        false
    }

    /// Every input is empty for now and the node is about to wait. A node that gathers
    /// messages while more are queued (the zenoh publisher packs them into one sample) sends
    /// what it holds here, so nothing it holds waits for a later message. Called before every
    /// wait when [`Process::wants_idle`] says so.
    async fn on_idle(&mut self, _out: &mut Outputs) -> Result<(), OpError> {
        Ok(())
    }

    /// The type of an output declared [`PortType::FromConfig`].
    fn output_type(&self, _output: &str) -> Option<MsgType> {
        None
    }

    /// How often to look at the inputs' watermarks while no message is waiting; None (the
    /// default) never does. Bridges to other processes use it to pass time progress on.
    fn watermark_interval(&self) -> Option<std::time::Duration> {
        None
    }

    /// Every input is empty and the producers have moved on to sensor time `time` (nothing
    /// earlier will arrive). Called at most every [`Process::watermark_interval`], only when
    /// `time` advanced.
    async fn on_watermark(&mut self, _time: Timestamp, _out: &mut Outputs) -> Result<(), OpError> {
        Ok(())
    }
}

/// A node with no inputs.
#[async_trait]
pub trait Source: Send + 'static {
    /// Called on every node before any node runs (see [`Process::prepare`]).
    async fn prepare(&mut self, _stop: &StopSignal) -> Result<(), OpError> {
        Ok(())
    }

    /// Emits messages until done (return `Ok`) or until `ctx.stop` fires.
    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError>;

    /// The type of an output declared [`PortType::FromConfig`].
    fn output_type(&self, _output: &str) -> Option<MsgType> {
        None
    }

    /// Outputs chosen by the configuration (a replay source has one per recorded channel);
    /// None keeps the operator's declared outputs.
    fn dynamic_outputs(&self) -> Option<Vec<PortSpec>> {
        None
    }
}

/// One input edge of a running node.
#[derive(Clone, Debug)]
pub struct InputEdge {
    /// Index of the input port.
    pub port: usize,
    /// The output feeding it, `node.port`.
    pub from: String,
    pub ty: Option<MsgType>,
}

/// What a node learns about itself when it starts.
#[derive(Clone, Debug)]
pub struct NodeInfo {
    pub id: String,
    pub inputs: Vec<InputEdge>,
    /// Every node's and edge's counters while the graph runs.
    pub metrics: crate::metrics::LiveMetrics,
}

/// A built node, ready to run.
pub enum NodeImpl {
    Source(Box<dyn Source>),
    Process(Box<dyn Process>),
}

impl NodeImpl {
    pub fn output_type(&self, output: &str) -> Option<MsgType> {
        match self {
            NodeImpl::Source(s) => s.output_type(output),
            NodeImpl::Process(p) => p.output_type(output),
        }
    }

    pub fn dynamic_outputs(&self) -> Option<Vec<PortSpec>> {
        match self {
            NodeImpl::Source(s) => s.dynamic_outputs(),
            NodeImpl::Process(_) => None,
        }
    }
}

/// An operator type: its name, documentation, ports, typed configuration and constructor.
pub trait Operator: Sized {
    /// Registry name, `group.name` (`util.tick`, `sss.blind_zone`).
    const NAME: &'static str;
    /// One line for `sonarflow operators`.
    const SUMMARY: &'static str;
    const KIND: Kind;
    /// Parameters: `serde(deny_unknown_fields)`, every field documented with unit and default.
    type Config: DeserializeOwned + JsonSchema;

    fn inputs() -> Vec<PortSpec> {
        Vec::new()
    }
    fn outputs() -> Vec<PortSpec> {
        Vec::new()
    }

    /// What the operator holds back before it sends (a batch, a window), for `check`: a node
    /// that merges in time order two paths from one source, one through such a node, waits for
    /// it while the other path queues up (see `graph::validate`'s hold-back warning). None: it
    /// sends as it receives.
    const HOLDS_BACK: Option<&'static str> = None;

    /// Checks the configuration and builds the node. Errors here stop the graph before it runs
    /// and point at the key they name ([`crate::check`] has the common checks).
    fn build(config: Self::Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError>;
}

/// Type-erased constructor from a parsed parameter table.
pub type BuildFn =
    fn(toml::de::ValueDeserializer<'_>, &BuildContext) -> Result<NodeImpl, BuildError>;

/// Why a node could not be built.
#[derive(Debug)]
pub enum BuildError {
    /// The parameters did not deserialize: message and span in the graph file.
    Config {
        message: String,
        span: Option<std::ops::Range<usize>>,
    },
    /// The parameters were well-formed but the operator refused them.
    Invalid(ConfigError),
}

/// The registry entry of one operator.
#[derive(Clone)]
pub struct OperatorSpec {
    pub name: &'static str,
    pub summary: &'static str,
    pub kind: Kind,
    pub inputs: Vec<PortSpec>,
    pub outputs: Vec<PortSpec>,
    /// See [`Operator::HOLDS_BACK`].
    pub holds_back: Option<&'static str>,
    pub schema: fn() -> schemars::Schema,
    pub build: BuildFn,
}

impl OperatorSpec {
    pub fn input(&self, name: &str) -> Option<(usize, &PortSpec)> {
        self.inputs.iter().enumerate().find(|(_, p)| p.name == name)
    }

    pub fn output(&self, name: &str) -> Option<(usize, &PortSpec)> {
        self.outputs
            .iter()
            .enumerate()
            .find(|(_, p)| p.name == name)
    }

    /// The parameters as (name, type, default, description), from the config's JSON schema.
    pub fn params(&self) -> Vec<ParamDoc> {
        ParamDoc::from_schema(&(self.schema)())
    }
}

fn build_erased<O: Operator>(
    de: toml::de::ValueDeserializer<'_>,
    ctx: &BuildContext,
) -> Result<NodeImpl, BuildError> {
    let config = O::Config::deserialize(de).map_err(|e| BuildError::Config {
        message: e.message().to_string(),
        span: e.span(),
    })?;
    O::build(config, ctx).map_err(BuildError::Invalid)
}

use serde::Deserialize as _;

/// Documentation of one parameter.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ParamDoc {
    pub name: String,
    #[serde(rename = "type")]
    pub ty: String,
    pub required: bool,
    pub default: Option<serde_json::Value>,
    pub doc: String,
}

impl ParamDoc {
    fn from_schema(schema: &schemars::Schema) -> Vec<ParamDoc> {
        let root = schema.as_value();
        let required: Vec<&str> = root
            .get("required")
            .and_then(|r| r.as_array())
            .map(|a| a.iter().filter_map(|v| v.as_str()).collect())
            .unwrap_or_default();
        let Some(props) = root.get("properties").and_then(|p| p.as_object()) else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for (name, p) in props {
            let doc = p
                .get("description")
                .and_then(|d| d.as_str())
                .unwrap_or("")
                .replace('\n', " ");
            // A nested table (`origin = { lat_deg = .., lon_deg = .. }`): list its fields as
            // `origin.lat_deg`, which is also how `--set` addresses them.
            let nested = p
                .get("$ref")
                .and_then(|r| r.as_str())
                .and_then(|r| {
                    root.pointer(&format!("/$defs/{}", r.rsplit('/').next().unwrap_or(r)))
                })
                .filter(|d| d.get("properties").is_some());
            if let Some(def) = nested {
                let sub = ParamDoc::from_schema(
                    &schemars::Schema::try_from(def.clone()).unwrap_or_default(),
                );
                for s in sub {
                    out.push(ParamDoc {
                        name: format!("{name}.{}", s.name),
                        doc: s.doc,
                        ..s
                    });
                }
                continue;
            }
            out.push(ParamDoc {
                name: name.clone(),
                ty: describe_schema_type(root, p),
                required: required.contains(&name.as_str()),
                default: p.get("default").cloned(),
                doc,
            });
        }
        out
    }
}

fn describe_schema_type(root: &serde_json::Value, p: &serde_json::Value) -> String {
    if let Some(r) = p.get("$ref").and_then(|r| r.as_str()) {
        let name = r.rsplit('/').next().unwrap_or(r);
        let def = root.pointer(&format!("/$defs/{name}"));
        if let Some(values) = def.and_then(enum_values) {
            return values;
        }
        return name.to_string();
    }
    if let Some(values) = enum_values(p) {
        return values;
    }
    for key in ["anyOf", "oneOf"] {
        if let Some(alts) = p.get(key).and_then(|a| a.as_array()) {
            let parts: Vec<String> = alts
                .iter()
                .map(|a| describe_schema_type(root, a))
                .filter(|s| s != "null")
                .collect();
            return parts.join(" | ");
        }
    }
    match p.get("type") {
        Some(serde_json::Value::String(t)) => {
            if t == "array" {
                let item = p
                    .get("items")
                    .map(|i| describe_schema_type(root, i))
                    .unwrap_or_else(|| "any".into());
                format!("[{item}]")
            } else {
                t.clone()
            }
        }
        Some(serde_json::Value::Array(ts)) => ts
            .iter()
            .filter_map(|t| t.as_str())
            .filter(|t| *t != "null")
            .collect::<Vec<_>>()
            .join(" | "),
        _ => "any".to_string(),
    }
}

fn enum_values(v: &serde_json::Value) -> Option<String> {
    if let Some(e) = v.get("enum").and_then(|e| e.as_array()) {
        return Some(
            e.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(" | "),
        );
    }
    if let Some(alts) = v.get("oneOf").and_then(|a| a.as_array()) {
        let consts: Option<Vec<String>> = alts
            .iter()
            .map(|a| a.get("const").map(|c| c.to_string()))
            .collect();
        return consts.map(|c| c.join(" | "));
    }
    None
}

/// Maps operator names to their specs.
#[derive(Clone, Default)]
pub struct Registry {
    ops: BTreeMap<&'static str, Arc<OperatorSpec>>,
    types: BTreeMap<&'static str, MsgType>,
}

impl Registry {
    pub fn new() -> Self {
        Registry::default()
    }

    /// Registers operator `O`. A second registration under the same name replaces the first.
    pub fn register<O: Operator + 'static>(&mut self) -> &mut Self {
        let spec = OperatorSpec {
            name: O::NAME,
            summary: O::SUMMARY,
            kind: O::KIND,
            inputs: O::inputs(),
            outputs: O::outputs(),
            holds_back: O::HOLDS_BACK,
            schema: || schemars::schema_for!(O::Config),
            build: build_erased::<O>,
        };
        for p in spec.inputs.iter().chain(&spec.outputs) {
            if let PortType::Is(t) = p.ty {
                self.types.insert(t.name, t);
            }
        }
        self.ops.insert(O::NAME, Arc::new(spec));
        self
    }

    /// Makes a message type known by name (types on registered operators' ports are known
    /// already).
    pub fn register_type<T: crate::Message>(&mut self) -> &mut Self {
        let t = MsgType::of::<T>();
        self.types.insert(t.name, t);
        self
    }

    /// A message type by its name (recordings and connectors name types).
    pub fn message_type(&self, name: &str) -> Option<MsgType> {
        self.types.get(name).copied()
    }

    /// Every known message type, by name.
    pub fn message_types(&self) -> BTreeMap<&'static str, MsgType> {
        self.types.clone()
    }

    pub fn get(&self, name: &str) -> Option<&Arc<OperatorSpec>> {
        self.ops.get(name)
    }

    pub fn names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.ops.keys().copied()
    }

    pub fn specs(&self) -> impl Iterator<Item = &Arc<OperatorSpec>> {
        self.ops.values()
    }
}

//! `sink.mcap_view`: records its inputs into an MCAP file Foxglove and Lichtblick open as
//! they are: the channels `sink.foxglove` serves (well-known protobuf schemas, see
//! [`super`]), written by the SDK's MCAP writer, and beside them (`native = true`, the
//! default) each edge's native channel as `sink.mcap` writes it (CBOR), so `source.mcap`
//! replays the same file. Log times are sensor times.

use super::{Publisher, ViewConfig};
use async_trait::async_trait;
use foxglove::{Context, McapWriterHandle};
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, Dynamic, In, Kind, NodeImpl, NodeInfo, OpError, Operator,
    Outputs, PortSpec, Process, Received,
};
use std::io::BufWriter;
use std::path::PathBuf;
use std::sync::Arc;

/// Parameters of `sink.mcap_view`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Output file, relative to the graph file; an existing file is replaced. Required.
    pub path: String,
    /// Also write each edge's native (CBOR) channel, so `source.mcap` can replay the file.
    /// Default true.
    #[serde(default = "yes")]
    pub native: bool,
    /// Largest chunk, bytes: what a killed process can lose at most. Default 1048576.
    #[serde(default = "default_chunk")]
    pub chunk_size_bytes: u64,
    /// How the inputs are drawn (waterfall size, image rate, fan width).
    #[serde(default)]
    pub view: ViewConfig,
}

fn yes() -> bool {
    true
}
fn default_chunk() -> u64 {
    1 << 20
}

pub struct McapViewSink {
    path: PathBuf,
    config: Config,
    ctx: Arc<Context>,
    writer: Option<McapWriterHandle<BufWriter<std::fs::File>>>,
    publisher: Option<Publisher>,
    node: String,
}

const IN: In<Dynamic> = In::new("in", "the outputs to record, any number").many();

impl Operator for McapViewSink {
    const NAME: &'static str = "sink.mcap_view";
    const SUMMARY: &'static str =
        "Records its inputs into an MCAP file Foxglove opens (well-known schemas, and the native channels)";
    const KIND: Kind = Kind::Sink;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![IN.spec()]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::count_in("chunk_size_bytes", c.chunk_size_bytes, 1024, 1 << 30)?;
        c.view.check()?;
        Ok(NodeImpl::Process(Box::new(McapViewSink {
            path: ctx.resolve_path(&c.path),
            config: c,
            ctx: Context::new(),
            writer: None,
            publisher: None,
            node: ctx.node.clone(),
        })))
    }
}

#[async_trait]
impl Process for McapViewSink {
    async fn on_start(&mut self, info: &NodeInfo) -> Result<(), OpError> {
        super::super::create_parent(&self.path)?;
        let file = std::fs::File::create(&self.path)
            .map_err(|e| OpError::new(format!("cannot create `{}`: {e}", self.path.display())))?;
        let options = foxglove::McapWriteOptions::new()
            .compression(None)
            .chunk_size(Some(self.config.chunk_size_bytes))
            .profile("sonarflow")
            .library(concat!("sonarflow ", env!("CARGO_PKG_VERSION")));
        // The writer first: channels made after it are written to it as they are made.
        let writer = self
            .ctx
            .mcap_writer_with_options(options)
            .create(BufWriter::new(file))
            .map_err(|e| OpError::new(format!("{}: {e}", self.path.display())))?;
        self.writer = Some(writer);
        self.publisher = Some(Publisher::new(
            &self.ctx,
            &info.inputs,
            self.config.view.clone(),
            self.config.native,
        )?);
        Ok(())
    }

    async fn on_message(&mut self, msg: Received, _: &mut Outputs) -> Result<(), OpError> {
        let Some(publisher) = self.publisher.as_mut() else {
            return Err(OpError::new(
                "sink.mcap_view received a message before it started",
            ));
        };
        publisher.publish(msg.edge(), &msg.packet)
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        if let Some(p) = &self.publisher {
            p.log_report(&self.node);
        }
        if let Some(w) = self.writer.take() {
            w.close()
                .map_err(|e| OpError::new(format!("{}: {e}", self.path.display())))?;
            tracing::info!("wrote {}", self.path.display());
        }
        Ok(())
    }
}

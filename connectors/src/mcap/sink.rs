//! `sink.mcap`: records any set of edges into an MCAP file.

use super::{MESSAGE_ENCODING, META_FINGERPRINT, META_TYPE, SCHEMA_ENCODING};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, Dynamic, In, Kind, MsgType, NodeImpl, NodeInfo, OpError,
    Operator, Outputs, PortSpec, Process, Received,
};
use std::collections::BTreeMap;
use std::fs::File;
use std::path::PathBuf;

/// Parameters of `sink.mcap`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Output file, relative to the graph file. Required.
    pub path: String,
    /// Largest chunk, bytes: what a killed process can lose at most. Default 1048576.
    #[serde(default = "default_chunk")]
    pub chunk_size_bytes: u64,
}

fn default_chunk() -> u64 {
    1 << 20
}

struct Channel {
    id: u16,
    ty: MsgType,
    sequence: u32,
}

pub struct McapSink {
    path: PathBuf,
    chunk_size: u64,
    writer: Option<mcap::Writer<File>>,
    channels: Vec<Channel>,
    buf: Vec<u8>,
    written: u64,
}

const IN: In<Dynamic> = In::new("in", "the outputs to record, any number").many();

impl Operator for McapSink {
    const NAME: &'static str = "sink.mcap";
    const SUMMARY: &'static str =
        "Records its input edges into an MCAP file (one channel per edge, CBOR messages)";
    const KIND: Kind = Kind::Sink;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![IN.spec()]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::count_in("chunk_size_bytes", c.chunk_size_bytes, 1024, 1 << 30)?;
        Ok(NodeImpl::Process(Box::new(McapSink {
            path: ctx.resolve_path(&c.path),
            chunk_size: c.chunk_size_bytes,
            writer: None,
            channels: Vec::new(),
            buf: Vec::new(),
            written: 0,
        })))
    }
}

/// The writer's error with its cause: the crate's I/O error says "I/O error from writing"
/// and keeps the reason (a full disk) in its source.
fn mcap_err(path: &std::path::Path) -> impl Fn(mcap::McapError) -> OpError + '_ {
    move |e| {
        let mut text = format!("{}: {e}", path.display());
        let mut cause = std::error::Error::source(&e);
        while let Some(c) = cause {
            text.push_str(&format!(": {c}"));
            cause = c.source();
        }
        OpError::new(text)
    }
}

#[async_trait]
impl Process for McapSink {
    async fn on_start(&mut self, info: &NodeInfo) -> Result<(), OpError> {
        if let Some(dir) = self.path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| OpError::new(format!("cannot create `{}`: {e}", dir.display())))?;
        }
        let file = File::create(&self.path)
            .map_err(|e| OpError::new(format!("cannot create `{}`: {e}", self.path.display())))?;
        let opts = mcap::WriteOptions::new()
            .compression(None)
            .chunk_size(Some(self.chunk_size))
            .profile("sonarflow")
            .library(concat!("sonarflow ", env!("CARGO_PKG_VERSION")));
        let mut w = opts.create(file).map_err(mcap_err(&self.path))?;
        let mut schemas: BTreeMap<&'static str, u16> = BTreeMap::new();
        for edge in &info.inputs {
            let ty = edge.ty.ok_or_else(|| {
                OpError::new(format!(
                    "cannot record `{}`: its message type is not known",
                    edge.from
                ))
            })?;
            let schema_id = match schemas.get(ty.name) {
                Some(&id) => id,
                None => {
                    let schema = serde_json::to_vec(ty.schema().as_value()).unwrap_or_default();
                    let id = w
                        .add_schema(ty.name, SCHEMA_ENCODING, &schema)
                        .map_err(mcap_err(&self.path))?;
                    schemas.insert(ty.name, id);
                    id
                }
            };
            let meta = BTreeMap::from([
                (META_TYPE.to_string(), ty.name.to_string()),
                (
                    META_FINGERPRINT.to_string(),
                    format!("{:016x}", ty.fingerprint()),
                ),
            ]);
            let id = w
                .add_channel(schema_id, &edge.from, MESSAGE_ENCODING, &meta)
                .map_err(mcap_err(&self.path))?;
            self.channels.push(Channel {
                id,
                ty,
                sequence: 0,
            });
        }
        self.writer = Some(w);
        Ok(())
    }

    async fn on_message(&mut self, msg: Received, _: &mut Outputs) -> Result<(), OpError> {
        // One channel per input edge, in the order of `NodeInfo::inputs`.
        let edge = msg.edge();
        let p = msg.packet;
        let (Some(w), Some(ch)) = (self.writer.as_mut(), self.channels.get_mut(edge)) else {
            return Err(OpError::new(
                "sink.mcap received a message before it started",
            ));
        };
        self.buf.clear();
        ch.ty
            .to_cbor(&p.data, &mut self.buf)
            .map_err(OpError::new)?;
        let t = p.time.0.max(0) as u64;
        let header = mcap::records::MessageHeader {
            channel_id: ch.id,
            sequence: ch.sequence,
            log_time: t,
            publish_time: t,
        };
        ch.sequence = ch.sequence.wrapping_add(1);
        w.write_to_known_channel(&header, &self.buf)
            .map_err(mcap_err(&self.path))?;
        self.written += 1;
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        if let Some(mut w) = self.writer.take() {
            w.finish().map_err(mcap_err(&self.path))?;
            tracing::info!("wrote {} ({} messages)", self.path.display(), self.written);
        }
        Ok(())
    }
}

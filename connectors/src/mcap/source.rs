//! `source.mcap`: replays a recording into a graph, one output per recorded channel.

use super::{MESSAGE_ENCODING, META_FINGERPRINT};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    BuildContext, ConfigError, Kind, MsgType, NodeImpl, OpError, Operator, Packet, PortId,
    PortSpec, PortType, Source, SourceContext, Timestamp,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Parameters of `source.mcap`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The recording, relative to the graph file. Required.
    pub path: String,
    /// Channels to replay: topics (`"sim.pings"`), or topics with their message type
    /// (`{ name = "sim.pings", type = "SidescanPing" }`). When every channel names its type the
    /// graph checks without the recording, and the file is verified against them when the
    /// graph runs. Default: every channel of the recording (read when the graph is checked).
    pub channels: Option<Vec<ChannelDecl>>,
}

/// One channel to replay.
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum ChannelDecl {
    /// A topic; its type is read from the recording.
    Topic(String),
    /// A topic and the message type it carries.
    Typed {
        name: String,
        #[serde(rename = "type")]
        type_name: String,
    },
}

impl ChannelDecl {
    fn topic(&self) -> &str {
        match self {
            ChannelDecl::Topic(t) => t,
            ChannelDecl::Typed { name, .. } => name,
        }
    }
}

/// A recorded channel: its topic and message type.
#[derive(Clone, Debug)]
pub struct RecordedChannel {
    pub id: u16,
    pub topic: String,
    pub type_name: String,
    pub fingerprint: Option<String>,
    pub encoding: String,
}

/// What a scan of a recording found.
pub struct Scan {
    pub channels: Vec<RecordedChannel>,
    /// Messages per channel id, before any fault.
    pub counts: BTreeMap<u16, u64>,
    pub first_time: Option<u64>,
    pub last_time: Option<u64>,
    /// The fault that ended the scan early (a recording cut short).
    pub fault: Option<String>,
}

/// The longest record a recording may hold (a chunk, typically a few MB): a corrupt or hostile
/// length beyond it is an error, not an allocation.
const MAX_RECORD: usize = 1 << 30;

/// Iterates the messages of a recording as it reads it (memory stays flat in the file's
/// size), tolerating a cut-short end; every chunk's CRC is checked, so a corrupt chunk ends
/// the stream with an error instead of replaying bad bytes. A file that is not MCAP gives an
/// error first.
pub fn messages<R: std::io::Read>(source: R) -> super::guarded::Messages<R> {
    let options = mcap::sans_io::LinearReaderOptions::default()
        .with_skip_end_magic(true)
        .with_validate_chunk_crcs(true)
        .with_record_length_limit(MAX_RECORD);
    super::guarded::Messages::new(source, options)
}

/// Opens a recording for [`messages`], buffered.
pub fn open(path: &Path) -> Result<std::io::BufReader<std::fs::File>, String> {
    let file =
        std::fs::File::open(path).map_err(|e| format!("cannot read `{}`: {e}", path.display()))?;
    Ok(std::io::BufReader::with_capacity(1 << 20, file))
}

/// Reads the channels and counts of a recording (to its last complete chunk), streaming.
pub fn scan<R: std::io::Read>(source: R) -> Result<Scan, super::guarded::ReadError> {
    let mut s = Scan {
        channels: Vec::new(),
        counts: BTreeMap::new(),
        first_time: None,
        last_time: None,
        fault: None,
    };
    for m in messages(source) {
        match m {
            Ok(m) => {
                let c = &m.channel;
                if !s.channels.iter().any(|x| x.id == c.id) {
                    s.channels.push(RecordedChannel {
                        id: c.id,
                        topic: c.topic.clone(),
                        type_name: c
                            .schema
                            .as_ref()
                            .map(|x| x.name.clone())
                            .unwrap_or_default(),
                        fingerprint: c.metadata.get(META_FINGERPRINT).cloned(),
                        encoding: c.message_encoding.clone(),
                    });
                }
                *s.counts.entry(c.id).or_default() += 1;
                s.first_time = Some(s.first_time.map_or(m.log_time, |t| t.min(m.log_time)));
                s.last_time = Some(s.last_time.map_or(m.log_time, |t| t.max(m.log_time)));
            }
            // Nothing readable at all: not a recording.
            Err(e) if s.channels.is_empty() => return Err(e),
            Err(e) => {
                s.fault = Some(e.to_string());
                break;
            }
        }
    }
    Ok(s)
}

/// A channel the node replays, as declared or as found in the recording.
struct Replayed {
    topic: &'static str,
    ty: MsgType,
}

pub struct McapSource {
    path: PathBuf,
    replayed: Vec<Replayed>,
}

/// Checks that a recorded channel can be replayed as `ty`.
fn check_channel(ch: &RecordedChannel, ty: MsgType) -> Result<(), String> {
    if ch.encoding != MESSAGE_ENCODING {
        return Err(format!(
            "channel `{}` is encoded `{}`; sonarflow replays `cbor`",
            ch.topic, ch.encoding
        ));
    }
    if ch.type_name != ty.name {
        return Err(format!(
            "channel `{}` carries `{}`, declared `{}`",
            ch.topic, ch.type_name, ty.name
        ));
    }
    let local = format!("{:016x}", ty.fingerprint());
    match &ch.fingerprint {
        Some(fp) if *fp != local => Err(format!(
            "channel `{}`: recorded `{}` has schema fingerprint {fp}, this build's `{}` has {local}: the type changed since the recording",
            ch.topic, ch.type_name, ty.name
        )),
        _ => Ok(()),
    }
}

fn leak(s: &str) -> &'static str {
    // Port names live as long as the program (the registry's are constants); a graph has few.
    Box::leak(s.to_string().into_boxed_str())
}

/// The channels of a graph that declares every channel's type: no file is read.
fn declared(
    decls: &[ChannelDecl],
    ctx: &BuildContext,
) -> Option<Result<Vec<Replayed>, ConfigError>> {
    let mut out = Vec::new();
    for d in decls {
        let ChannelDecl::Typed { name, type_name } = d else {
            return None;
        };
        let Some(ty) = ctx.message_type(type_name) else {
            return Some(Err(ConfigError::key(
                "channels",
                format!("channel `{name}`: `{type_name}` is not a message type this build knows"),
            )));
        };
        out.push(Replayed {
            topic: leak(name),
            ty,
        });
    }
    Some(Ok(out))
}

/// The channels found in the recording (all of them, or the topics asked for).
fn recorded(
    path: &Path,
    wanted: Option<&Vec<ChannelDecl>>,
    ctx: &BuildContext,
) -> Result<Vec<Replayed>, ConfigError> {
    let data = open(path).map_err(|e| ConfigError::key("path", e))?;
    let scan = scan(data).map_err(|e| {
        ConfigError::key(
            "path",
            format!("`{}` is not a readable MCAP file: {e}", path.display()),
        )
    })?;
    if let Some(w) = wanted {
        for d in w {
            if !scan.channels.iter().any(|ch| ch.topic == d.topic()) {
                let have: Vec<&str> = scan.channels.iter().map(|c| c.topic.as_str()).collect();
                return Err(ConfigError::key(
                    "channels",
                    format!(
                        "`{}` has no channel `{}` (it has {})",
                        path.display(),
                        d.topic(),
                        have.join(", ")
                    ),
                ));
            }
        }
    }
    let mut out = Vec::new();
    for ch in &scan.channels {
        if wanted.is_some_and(|w| !w.iter().any(|d| d.topic() == ch.topic)) {
            continue;
        }
        let ty = ctx.message_type(&ch.type_name).ok_or_else(|| {
            ConfigError::key(
                "path",
                format!(
                    "channel `{}` carries `{}`, a message type this build does not know",
                    ch.topic, ch.type_name
                ),
            )
        })?;
        check_channel(ch, ty).map_err(|e| ConfigError::key("channels", e))?;
        out.push(Replayed {
            topic: leak(&ch.topic),
            ty,
        });
    }
    Ok(out)
}

impl Operator for McapSource {
    const NAME: &'static str = "source.mcap";
    const SUMMARY: &'static str =
        "Replays an MCAP recording: one output per recorded channel, named after it (`node.port`)";
    const KIND: Kind = Kind::Source;
    type Config = Config;

    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::new(
            "<topic>",
            PortType::FromConfig,
            "one output per recorded channel, named after the channel (e.g. `sim.pings`)",
        )]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        let path = ctx.resolve_path(&c.path);
        let replayed = match c.channels.as_deref().and_then(|d| declared(d, ctx)) {
            Some(r) => r?,
            None => recorded(&path, c.channels.as_ref(), ctx)?,
        };
        Ok(NodeImpl::Source(Box::new(McapSource { path, replayed })))
    }
}

#[async_trait]
impl Source for McapSource {
    fn dynamic_outputs(&self) -> Option<Vec<PortSpec>> {
        Some(
            (self.replayed.iter())
                .map(|r| PortSpec::new(r.topic, PortType::Is(r.ty), "a recorded channel"))
                .collect(),
        )
    }

    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        let name = self.path.display().to_string();
        let found = scan(open(&self.path).map_err(OpError::new)?)
            .map_err(|e| OpError::new(format!("`{name}` is not a readable MCAP file: {e}")))?;
        // The channels as the graph declared them, verified against the file.
        let mut by_channel: BTreeMap<u16, (PortId, MsgType)> = BTreeMap::new();
        for r in &self.replayed {
            let ch = (found.channels.iter())
                .find(|ch| ch.topic == r.topic)
                .ok_or_else(|| {
                    OpError::new(format!(
                        "{name}: the recording has no channel `{}`",
                        r.topic
                    ))
                })?;
            check_channel(ch, r.ty).map_err(|e| OpError::new(format!("{name}: {e}")))?;
            let port = ctx
                .out
                .port(r.topic)
                .ok_or_else(|| OpError::new(format!("source.mcap has no output `{}`", r.topic)))?;
            by_channel.insert(ch.id, (port, r.ty));
        }
        let data = open(&self.path).map_err(OpError::new)?;
        let stream = messages(data);
        let mut replayed = 0u64;
        for m in stream {
            let m = match m {
                Ok(m) => m,
                Err(e) => {
                    tracing::warn!(node = %ctx.node, "{name}: recording ends early ({e}); replayed the {replayed} message(s) before it");
                    break;
                }
            };
            let Some(&(port, ty)) = by_channel.get(&m.channel.id) else {
                continue;
            };
            let payload = ty.from_cbor(&m.data).map_err(|e| {
                OpError::new(format!(
                    "{name}: message {} on `{}` does not decode as `{}`: {e}",
                    m.sequence, m.channel.topic, ty.name
                ))
            })?;
            let t = Timestamp(m.log_time as i64);
            if !ctx.pace(t).await {
                break;
            }
            let packet = Packet {
                time: t,
                data: payload,
                type_name: ty.name,
            };
            ctx.out.send_packet(port, packet).await;
            replayed += 1;
        }
        Ok(())
    }
}

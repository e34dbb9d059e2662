//! `source.mcap`: replays a recording into a graph, one output per recorded channel.

use super::{MESSAGE_ENCODING, META_FINGERPRINT};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    BuildContext, Kind, MsgType, NodeImpl, OpError, Operator, Packet, PortSpec, PortType, Source,
    SourceContext, Timestamp,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Parameters of `source.mcap`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The recording, relative to the graph file. Required.
    pub path: String,
    /// Channels (`node.port` topics) to replay. Default: all.
    pub channels: Option<Vec<String>>,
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

/// Iterates the messages of a recording, tolerating a cut-short end.
pub fn messages(
    data: &[u8],
) -> Result<
    impl Iterator<Item = Result<mcap::Message<'static>, mcap::McapError>> + '_,
    mcap::McapError,
> {
    mcap::MessageStream::new_with_options(data, mcap::read::Options::IgnoreEndMagic.into())
}

/// Reads the channels and counts of a recording (to its last complete chunk).
pub fn scan(data: &[u8]) -> Result<Scan, mcap::McapError> {
    let mut s = Scan {
        channels: Vec::new(),
        counts: BTreeMap::new(),
        first_time: None,
        last_time: None,
        fault: None,
    };
    for m in messages(data)? {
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
            Err(e) => {
                s.fault = Some(e.to_string());
                break;
            }
        }
    }
    Ok(s)
}

struct Out {
    channel: u16,
    ty: MsgType,
}

pub struct McapSource {
    path: PathBuf,
    data: Vec<u8>,
    outs: Vec<Out>,
    ports: Vec<PortSpec>,
}

fn read(path: &Path) -> Result<Vec<u8>, String> {
    std::fs::read(path).map_err(|e| format!("cannot read `{}`: {e}", path.display()))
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

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, String> {
        let path = ctx.resolve_path(&c.path);
        let data = read(&path)?;
        let scan = scan(&data)
            .map_err(|e| format!("`{}` is not a readable MCAP file: {e}", path.display()))?;
        let mut outs = Vec::new();
        let mut ports = Vec::new();
        let wanted: Option<&Vec<String>> = c.channels.as_ref();
        if let Some(w) = wanted {
            for name in w {
                if !scan.channels.iter().any(|ch| &ch.topic == name) {
                    let have: Vec<&str> = scan.channels.iter().map(|c| c.topic.as_str()).collect();
                    return Err(format!(
                        "`{}` has no channel `{name}` (it has {})",
                        path.display(),
                        have.join(", ")
                    ));
                }
            }
        }
        for ch in &scan.channels {
            if wanted.is_some_and(|w| !w.contains(&ch.topic)) {
                continue;
            }
            if ch.encoding != MESSAGE_ENCODING {
                return Err(format!(
                    "channel `{}` is encoded `{}`; sonarflow replays `cbor`",
                    ch.topic, ch.encoding
                ));
            }
            let ty = ctx.message_type(&ch.type_name).ok_or_else(|| {
                format!(
                    "channel `{}` carries `{}`, a message type this build does not know",
                    ch.topic, ch.type_name
                )
            })?;
            let local = format!("{:016x}", ty.fingerprint());
            if let Some(fp) = &ch.fingerprint {
                if *fp != local {
                    return Err(format!(
                        "channel `{}`: recorded `{}` has schema fingerprint {fp}, this build's `{}` has {local}: the type changed since the recording",
                        ch.topic, ch.type_name, ty.name
                    ));
                }
            }
            let name: &'static str = Box::leak(ch.topic.clone().into_boxed_str());
            ports.push(PortSpec::new(name, PortType::Is(ty), "a recorded channel"));
            outs.push(Out { channel: ch.id, ty });
        }
        Ok(NodeImpl::Source(Box::new(McapSource {
            path,
            data,
            outs,
            ports,
        })))
    }
}

#[async_trait]
impl Source for McapSource {
    fn dynamic_outputs(&self) -> Option<Vec<PortSpec>> {
        Some(self.ports.clone())
    }

    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        let by_channel: BTreeMap<u16, (usize, MsgType)> = self
            .outs
            .iter()
            .enumerate()
            .map(|(i, o)| (o.channel, (i, o.ty)))
            .collect();
        let name = self.path.display().to_string();
        let stream = messages(&self.data).map_err(|e| OpError::new(format!("{name}: {e}")))?;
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
            ctx.out
                .send(
                    port,
                    Packet {
                        time: t,
                        data: payload,
                        type_name: ty.name,
                    },
                )
                .await;
            replayed += 1;
        }
        Ok(())
    }
}

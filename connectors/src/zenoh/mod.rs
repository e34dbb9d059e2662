//! Zenoh connectors: `zenoh.publish` and `zenoh.subscribe`, which also carry the edges of a
//! graph that spans several hosts (see `sonarflow_runtime::graph::deploy`).
//!
//! The wire format (key expressions, payload, the attachment header, batches, source info,
//! end markers and liveliness) is written once, in `docs/deployment.md` ("On the wire" and
//! "Batches"); `Header` and `batch_push` / `batch_items` below are its code.

pub mod publish;
pub mod session;
pub mod subscribe;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use sonarflow_runtime::{check, ConfigError, MsgType, OpError};

pub use session::SessionConfig;

/// The operator that publishes an edge to other hosts.
pub const PUBLISH: &str = "zenoh.publish";
/// The operator that receives an edge from another host.
pub const SUBSCRIBE: &str = "zenoh.subscribe";

/// The sample header carried as the attachment.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    pub kind: SampleKind,
    pub type_name: String,
    pub fingerprint: u64,
    pub time_ns: i64,
    pub seq: u64,
}

/// What a sample carries; on the wire the number of its position (data 0, watermark 1, end 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleKind {
    Data = 0,
    Watermark = 1,
    End = 2,
    Batch = 3,
}

/// The header's fields, in their order on the wire.
const HEADER_FIELDS: &str = "[kind, type, fingerprint, time_ns, seq]";

impl Header {
    pub fn encode(&self) -> Vec<u8> {
        let mut buf = Vec::with_capacity(48);
        header_prefix(&mut buf, self.kind, &self.type_name, self.fingerprint);
        header_suffix(&mut buf, self.time_ns, self.seq);
        buf
    }

    /// Reads a header; the error says which field is wrong.
    pub fn decode(bytes: &[u8]) -> Result<Header, String> {
        let bad = |what: &str| format!("{what} (a header is the CBOR array {HEADER_FIELDS})");
        let (major, n, rest) = cbor_read_head(bytes).ok_or_else(|| bad("empty or truncated"))?;
        if major != 4 || n != 5 {
            return Err(bad(
                "not an array of 5 (an older sonarflow's header is a map)",
            ));
        }
        let (kind, rest) = match cbor_read_head(rest) {
            Some((0, 0, r)) => (SampleKind::Data, r),
            Some((0, 1, r)) => (SampleKind::Watermark, r),
            Some((0, 2, r)) => (SampleKind::End, r),
            Some((0, 3, r)) => (SampleKind::Batch, r),
            _ => return Err(bad("`kind` is not 0, 1, 2 or 3")),
        };
        let (type_name, rest) = match cbor_read_head(rest) {
            Some((3, len, r)) => {
                let len = usize::try_from(len).ok().filter(|&l| l <= r.len());
                let len = len.ok_or_else(|| bad("`type` is truncated"))?;
                let name =
                    std::str::from_utf8(&r[..len]).map_err(|_| bad("`type` is not UTF-8"))?;
                (name.to_string(), &r[len..])
            }
            _ => return Err(bad("`type` is not a text string")),
        };
        let (fingerprint, rest) = match cbor_read_head(rest) {
            Some((0, fp, r)) => (fp, r),
            _ => return Err(bad("`fingerprint` is not an unsigned integer")),
        };
        let (time_ns, rest) =
            cbor_read_int(rest).ok_or_else(|| bad("`time_ns` is not a 64-bit integer"))?;
        let (seq, rest) = match cbor_read_head(rest) {
            Some((0, seq, r)) => (seq, r),
            _ => return Err(bad("`seq` is not an unsigned integer")),
        };
        if !rest.is_empty() {
            return Err(bad(&format!("{} byte(s) after the header", rest.len())));
        }
        Ok(Header {
            kind,
            type_name,
            fingerprint,
            time_ns,
            seq,
        })
    }
}

/// The part of a header that stays the same within a stream of one kind.
fn header_prefix(v: &mut Vec<u8>, kind: SampleKind, type_name: &str, fingerprint: u64) {
    v.push(0x85); // an array of 5
    cbor_head(v, 0, kind as u64);
    cbor_text(v, type_name);
    cbor_head(v, 0, fingerprint);
}

fn header_suffix(v: &mut Vec<u8>, time_ns: i64, seq: u64) {
    cbor_int(v, time_ns);
    cbor_head(v, 0, seq);
}

/// A CBOR integer.
fn cbor_int(v: &mut Vec<u8>, n: i64) {
    if n >= 0 {
        cbor_head(v, 0, n as u64);
    } else {
        cbor_head(v, 1, (-1 - n) as u64);
    }
}

/// Appends one message of a batch's payload: its time, then its CBOR.
pub fn batch_push(batch: &mut Vec<u8>, time_ns: i64, message: &[u8]) {
    cbor_int(batch, time_ns);
    batch.extend_from_slice(message);
}

/// The messages of a batch's payload: (time, the message's CBOR) each, or an error naming
/// the byte where the payload stops making sense.
pub fn batch_items(payload: &[u8]) -> impl Iterator<Item = Result<(i64, &[u8]), String>> {
    let mut rest = payload;
    let mut failed = false;
    std::iter::from_fn(move || {
        if rest.is_empty() || failed {
            return None;
        }
        let at = payload.len() - rest.len();
        let item = (|| {
            let (time, r) = cbor_read_int(rest)
                .ok_or_else(|| format!("byte {at}: a message's time is not an integer"))?;
            let n = sonarflow_runtime::cbor::item_len(r).map_err(|e| {
                format!("byte {}: {}", payload.len() - r.len() + e.offset, e.message)
            })?;
            let (message, r) = r.split_at(n);
            rest = r;
            Ok((time, message))
        })();
        failed = item.is_err();
        Some(item)
    })
}

/// Writes and reads the headers of one stream quickly: the part that never changes (kind,
/// type, fingerprint) is encoded once; time and sequence number are appended per sample.
pub struct HeaderCodec {
    prefixes: [Vec<u8>; 4],
}

impl HeaderCodec {
    pub fn new(ty: &MsgType) -> Self {
        let fp = ty.fingerprint();
        let prefix = |kind: SampleKind| {
            let mut v = Vec::new();
            header_prefix(&mut v, kind, ty.name, fp);
            v
        };
        HeaderCodec {
            prefixes: [
                prefix(SampleKind::Data),
                prefix(SampleKind::Watermark),
                prefix(SampleKind::End),
                prefix(SampleKind::Batch),
            ],
        }
    }

    fn prefix(&self, kind: SampleKind) -> &[u8] {
        &self.prefixes[kind as usize]
    }

    pub fn write(&self, kind: SampleKind, time_ns: i64, seq: u64) -> Vec<u8> {
        let p = self.prefix(kind);
        let mut v = Vec::with_capacity(p.len() + 18);
        v.extend_from_slice(p);
        header_suffix(&mut v, time_ns, seq);
        v
    }

    /// (time, seq) of a data sample of exactly this stream's type and schema, without a full
    /// decode; None for anything else (which then takes [`Header::decode`]).
    pub fn read_data(&self, bytes: &[u8]) -> Option<(i64, u64)> {
        self.read(SampleKind::Data, bytes)
    }

    /// As [`Self::read_data`], for a batch.
    pub fn read_batch(&self, bytes: &[u8]) -> Option<(i64, u64)> {
        self.read(SampleKind::Batch, bytes)
    }

    fn read(&self, kind: SampleKind, bytes: &[u8]) -> Option<(i64, u64)> {
        let rest = bytes.strip_prefix(self.prefix(kind))?;
        let (time, rest) = cbor_read_int(rest)?;
        let (major, seq, rest) = cbor_read_head(rest)?;
        (major == 0 && rest.is_empty()).then_some((time, seq))
    }
}

/// A CBOR integer that fits an i64.
fn cbor_read_int(b: &[u8]) -> Option<(i64, &[u8])> {
    let (major, n, rest) = cbor_read_head(b)?;
    let v = match major {
        0 => i64::try_from(n).ok()?,
        1 => -1 - i64::try_from(n).ok()?,
        _ => return None,
    };
    Some((v, rest))
}

fn cbor_head(v: &mut Vec<u8>, major: u8, n: u64) {
    let m = major << 5;
    match n {
        0..=23 => v.push(m | n as u8),
        24..=0xff => v.extend_from_slice(&[m | 24, n as u8]),
        0x100..=0xffff => {
            v.push(m | 25);
            v.extend_from_slice(&(n as u16).to_be_bytes());
        }
        0x1_0000..=0xffff_ffff => {
            v.push(m | 26);
            v.extend_from_slice(&(n as u32).to_be_bytes());
        }
        _ => {
            v.push(m | 27);
            v.extend_from_slice(&n.to_be_bytes());
        }
    }
}

fn cbor_text(v: &mut Vec<u8>, s: &str) {
    cbor_head(v, 3, s.len() as u64);
    v.extend_from_slice(s.as_bytes());
}

fn cbor_read_head(b: &[u8]) -> Option<(u8, u64, &[u8])> {
    let (&first, rest) = b.split_first()?;
    let major = first >> 5;
    let (n, rest) = match first & 0x1f {
        n @ 0..=23 => (n as u64, rest),
        24 => (*rest.first()? as u64, &rest[1..]),
        25 => (
            u16::from_be_bytes(rest.get(..2)?.try_into().ok()?) as u64,
            &rest[2..],
        ),
        26 => (
            u32::from_be_bytes(rest.get(..4)?.try_into().ok()?) as u64,
            &rest[4..],
        ),
        27 => (
            u64::from_be_bytes(rest.get(..8)?.try_into().ok()?),
            &rest[8..],
        ),
        _ => return None,
    };
    Some((major, n, rest))
}

/// Delivery guarantee asked of the transport.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Reliability {
    #[default]
    Reliable,
    BestEffort,
}

/// What a publisher does when the link cannot keep up.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Congestion {
    /// Drop (counted on both sides): the producing host never waits for the link.
    #[default]
    Drop,
    /// Wait for the link: nothing is lost, but a slow or stuck receiver stalls the producer.
    Block,
}

/// Zenoh priority of the samples.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Priority {
    RealTime,
    InteractiveHigh,
    InteractiveLow,
    DataHigh,
    #[default]
    Data,
    DataLow,
    Background,
}

/// What a subscriber does when its producer goes away (liveliness lost).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum OnLost {
    /// Fail the node with "link lost": the rest of the graph drains and the run exits 1.
    #[default]
    Exit,
    /// Keep waiting for the producer to come back.
    Wait,
}

/// Link options of an edge between hosts (`link = { ... }` on the edge), or of an explicit
/// connector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LinkConfig {
    /// "reliable" (default) or "best_effort".
    #[serde(default)]
    pub reliability: Reliability,
    /// "drop" (default: the producer never stalls; losses counted on both sides) or "block".
    #[serde(default)]
    pub congestion: Congestion,
    /// Zenoh priority: "real_time", "interactive_high", "interactive_low", "data_high",
    /// "data" (default), "data_low", "background".
    #[serde(default)]
    pub priority: Priority,
    /// Send each sample at once instead of batching (lower latency, less throughput).
    /// Default false.
    #[serde(default)]
    pub express: bool,
    /// Send one message in `decimate` (thin links). Default 1: all.
    #[serde(default = "one")]
    pub decimate: u32,
    /// At most this many messages per second of sensor time (thin links). Default: no limit.
    #[serde(default)]
    pub max_rate_hz: Option<f64>,
    /// The publisher waits for a subscriber before the graph starts, so a receiver started
    /// later misses nothing. Default false.
    #[serde(default)]
    pub wait_for_subscriber: bool,
    /// After its last message the publisher waits up to this long for subscribers to take
    /// everything and leave, seconds. Default 30.
    #[serde(default = "default_linger")]
    pub linger_s: f64,
    /// When the producer goes away: "exit" (default) or "wait".
    #[serde(default)]
    pub on_lost: OnLost,
    /// Samples held: the publisher's send queue under "drop", the subscriber's receive
    /// queue. Default 256.
    #[serde(default = "default_queue")]
    pub queue: usize,
    /// Keep the last `latch` messages (and the end marker) for subscribers that join later:
    /// they ask for them (a zenoh query on the key) before they take the stream. For
    /// messages sent once or seldom, such as ground truth or a configuration. 0 to 1000,
    /// default 0 (none kept).
    #[serde(default)]
    pub latch: usize,
    /// The message type, where the graph cannot tell it (read by the graph loader).
    #[serde(default, rename = "type")]
    pub type_name: Option<String>,
}

/// The link options a subscriber takes (`link = { ... }` of `zenoh.subscribe`; on an edge
/// between hosts, the subscribing host's share of the edge's `link` table).
/// Its fields repeat those of [`LinkConfig`] rather than being flattened into it: serde's
/// `deny_unknown_fields`, which makes a misspelt option an error, does not work with `flatten`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SubscribeLinkConfig {
    /// When the producer goes away: "exit" (default) or "wait".
    #[serde(default)]
    pub on_lost: OnLost,
    /// Samples held in the receive queue. Default 256.
    #[serde(default = "default_queue")]
    pub queue: usize,
    /// Ask the publisher for the messages it latched (its `latch`) before taking the stream:
    /// any value above 0 asks. Default 0 (does not ask).
    #[serde(default)]
    pub latch: usize,
    /// The message type, where the graph cannot tell it (read by the graph loader).
    #[serde(default, rename = "type")]
    pub type_name: Option<String>,
}

impl SubscribeLinkConfig {
    /// Its keys, for the graph loader (which gives a subscriber only these of an edge's
    /// link table).
    pub const KEYS: &'static [&'static str] = &["on_lost", "queue", "latch", "type"];

    /// The full link options with the publisher's at their defaults (what the endpoint checks).
    pub fn to_link(&self) -> LinkConfig {
        LinkConfig {
            on_lost: self.on_lost,
            queue: self.queue,
            latch: self.latch,
            type_name: self.type_name.clone(),
            ..LinkConfig::default()
        }
    }
}

impl Default for SubscribeLinkConfig {
    fn default() -> Self {
        LinkConfig::default().subscriber()
    }
}

impl LinkConfig {
    /// The subscriber's share.
    pub fn subscriber(&self) -> SubscribeLinkConfig {
        SubscribeLinkConfig {
            on_lost: self.on_lost,
            queue: self.queue,
            latch: self.latch,
            type_name: self.type_name.clone(),
        }
    }
}

impl Default for LinkConfig {
    fn default() -> Self {
        LinkConfig {
            reliability: Reliability::default(),
            congestion: Congestion::default(),
            priority: Priority::default(),
            express: false,
            decimate: 1,
            max_rate_hz: None,
            wait_for_subscriber: false,
            linger_s: default_linger(),
            on_lost: OnLost::default(),
            queue: default_queue(),
            latch: 0,
            type_name: None,
        }
    }
}

fn one() -> u32 {
    1
}

fn default_linger() -> f64 {
    30.0
}

fn default_queue() -> usize {
    256
}

impl LinkConfig {
    fn check(&self) -> Result<(), ConfigError> {
        check::at_least("link.decimate", self.decimate, 1)?;
        if let Some(r) = self.max_rate_hz {
            check::positive("link.max_rate_hz", r)?;
        }
        check::non_negative("link.linger_s", self.linger_s)?;
        check::count_in("link.queue", self.queue, 1, 1 << 20)?;
        check::count_in("link.latch", self.latch, 0, 1000)
    }
}

/// What both connectors are built from: a checked key, the message type, the session (its
/// zenoh config file resolved against the graph file) and the link options.
pub(crate) struct Endpoint {
    pub key: String,
    pub ty: MsgType,
    pub session: SessionConfig,
    pub config_path: Option<std::path::PathBuf>,
    pub link: LinkConfig,
}

impl Endpoint {
    pub fn new(
        key: String,
        type_name: &str,
        session: SessionConfig,
        link: LinkConfig,
        ctx: &sonarflow_runtime::BuildContext,
    ) -> Result<Endpoint, ConfigError> {
        check_key(&key).map_err(|e| ConfigError::key("key", e))?;
        session.check()?;
        link.check()?;
        Ok(Endpoint {
            ty: message_type(type_name, &ctx.types).map_err(|e| ConfigError::key("type", e))?,
            config_path: session.config.as_deref().map(|p| ctx.resolve_path(p)),
            key,
            session,
            link,
        })
    }
}

/// The message type `name`, or an error listing the known ones.
fn message_type(
    name: &str,
    types: &std::collections::BTreeMap<&'static str, MsgType>,
) -> Result<MsgType, String> {
    types.get(name).copied().ok_or_else(|| {
        let known: Vec<&str> = types.keys().copied().collect();
        format!(
            "unknown message type `{name}`; the types are {}",
            known.join(", ")
        )
    })
}

/// Checks a key expression as zenoh will.
fn check_key(key: &str) -> Result<(), String> {
    ::zenoh::key_expr::KeyExpr::try_from(key.to_string())
        .map(|_| ())
        .map_err(|e| format!("`{key}` is not a valid key expression: {e}"))
}

fn zerr(what: &str) -> impl Fn(::zenoh::Error) -> OpError + '_ {
    move |e| OpError::new(format!("{what}: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use sonarflow_runtime::ops::Tick;

    #[test]
    fn the_fast_header_is_the_header_and_plain_cbor() {
        let ty = MsgType::of::<Tick>();
        let codec = HeaderCodec::new(&ty);
        for kind in [SampleKind::Data, SampleKind::Watermark, SampleKind::End] {
            for (time, seq) in [
                (0, 0),
                (23, 24),
                (-1, 255),
                (-1_000_000_000, 65_536),
                (1_765_000_000_000_000_000, 4_294_967_296),
                (i64::MAX, u64::MAX),
                (i64::MIN, 7),
            ] {
                let bytes = codec.write(kind, time, seq);
                let slow = Header {
                    kind,
                    type_name: "Tick".into(),
                    fingerprint: ty.fingerprint(),
                    time_ns: time,
                    seq,
                };
                assert_eq!(bytes, slow.encode(), "{kind:?} {time} {seq}");
                assert_eq!(Header::decode(&bytes).unwrap(), slow);
                // What any CBOR decoder (here ciborium's) reads from it.
                let v: ciborium::Value = ciborium::from_reader(&bytes[..]).unwrap();
                let a = v.as_array().expect("an array");
                assert_eq!(a.len(), 5);
                assert_eq!(a[0].as_integer(), Some((kind as u8).into()));
                assert_eq!(a[1].as_text(), Some("Tick"));
                assert_eq!(a[2].as_integer(), Some(ty.fingerprint().into()));
                assert_eq!(a[3].as_integer(), Some(time.into()));
                assert_eq!(a[4].as_integer(), Some(seq.into()));
                let fast = codec.read_data(&bytes);
                if kind == SampleKind::Data {
                    assert_eq!(fast, Some((time, seq)));
                } else {
                    assert_eq!(fast, None);
                }
            }
        }
    }

    #[test]
    fn the_fast_reader_refuses_other_types_and_truncations() {
        let tick = HeaderCodec::new(&MsgType::of::<Tick>());
        let bytes = tick.write(SampleKind::Data, 5, 6);
        for cut in 0..bytes.len() {
            assert_eq!(tick.read_data(&bytes[..cut]), None, "cut at {cut}");
            assert!(Header::decode(&bytes[..cut]).is_err(), "cut at {cut}");
        }
        let other = Header {
            kind: SampleKind::Data,
            type_name: "Tick".into(),
            fingerprint: 0,
            time_ns: 5,
            seq: 6,
        };
        assert_eq!(tick.read_data(&other.encode()), None);
        assert_eq!(Header::decode(&other.encode()).unwrap(), other);
    }

    #[test]
    fn a_batch_gives_back_its_messages_and_refuses_a_broken_one() {
        let messages: Vec<(i64, Vec<u8>)> = vec![
            (-5, vec![0x43, 1, 2, 3]),                           // h'010203'
            (0, vec![0x82, 0x01, 0x61, b'a']),                   // [1, "a"]
            (i64::MAX, vec![0xa1, 0x00, 0xf6]),                  // {0: null}
            (1_700_000_000_000_000_000, vec![0x9f, 0x01, 0xff]), // [_ 1]
        ];
        let mut batch = Vec::new();
        for (t, m) in &messages {
            batch_push(&mut batch, *t, m);
        }
        let back: Vec<(i64, Vec<u8>)> = batch_items(&batch)
            .map(|r| r.map(|(t, m)| (t, m.to_vec())))
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(back, messages);
        assert_eq!(batch_items(&[]).count(), 0);
        // Cut inside the last message: the first three come back, then an error naming a
        // byte, then nothing more.
        let cut = &batch[..batch.len() - 1];
        let items: Vec<_> = batch_items(cut).collect();
        assert_eq!(items.len(), 4);
        assert!(items[..3].iter().all(Result::is_ok));
        let err = items[3].as_ref().unwrap_err();
        assert!(err.starts_with("byte "), "{err}");
        // A time that is not an integer.
        let err = batch_items(&[0x61, b'x', 0x00])
            .next()
            .unwrap()
            .unwrap_err();
        assert!(err.contains("byte 0") && err.contains("time"), "{err}");
    }

    #[test]
    fn a_bad_header_is_an_error_that_names_the_field() {
        let good = Header {
            kind: SampleKind::End,
            type_name: "Tick".into(),
            fingerprint: 9,
            time_ns: -3,
            seq: 1,
        }
        .encode();
        let with = |i: usize, b: u8| {
            let mut v = good.clone();
            v[i] = b;
            Header::decode(&v).unwrap_err()
        };
        assert!(
            with(0, 0xa5).contains("older sonarflow"),
            "{}",
            with(0, 0xa5)
        );
        assert!(with(1, 0x04).contains("`kind`"));
        assert!(with(2, 0x44).contains("`type`"));
        assert!(with(3, 0xff).contains("`type` is not UTF-8"));
        assert!(with(7, 0x20).contains("`fingerprint`"));
        assert!(with(8, 0x40).contains("`time_ns`"));
        assert!(with(9, 0x20).contains("`seq`"));
        let mut long = good.clone();
        long.push(0);
        assert!(Header::decode(&long)
            .unwrap_err()
            .contains("1 byte(s) after"));
        // Any bytes at all: an error or a header, never a panic.
        for b in 0..=255u8 {
            for i in 0..good.len() {
                let mut v = good.clone();
                v[i] = b;
                let _ = Header::decode(&v);
            }
        }
    }
}

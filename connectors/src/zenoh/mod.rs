//! Zenoh connectors: `zenoh.publish` and `zenoh.subscribe`, which also carry the edges of a
//! graph that spans several hosts (see `sonarflow_runtime::graph::deploy`).
//!
//! # On the wire
//!
//! Every output gets its own key expression, `sonarflow/{deployment}/{node}/{port}` for the
//! edges between hosts (the explicit operators take any `key`). A sample is
//!
//! - payload: the message as CBOR (RFC 8949) of its serde form, the same bytes an MCAP
//!   recording holds; encoding `application/cbor` with the sonarflow type name as its schema;
//! - attachment: a CBOR map `{kind, type, fingerprint, time_ns, seq}`: `kind` is `"data"`,
//!   `"watermark"` (no payload: the producer will send nothing earlier than `time_ns`) or
//!   `"end"` (no payload: the stream is over); `type` and `fingerprint` (16 hex digits, FNV-1a
//!   of the type's name and JSON Schema) let a subscriber refuse a message it would decode
//!   into garbage; `time_ns` is the sensor time; `seq` counts data samples from 0, so a
//!   subscriber can count what it missed.
//!
//! A publisher also declares a liveliness token on its key; subscribers watch it to tell a
//! lost producer from a quiet one.

pub mod publish;
pub mod session;
pub mod subscribe;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use sonarflow_runtime::{MsgType, OpError};

pub use session::SessionConfig;

/// The operator that publishes an edge to other hosts.
pub const PUBLISH: &str = "zenoh.publish";
/// The operator that receives an edge from another host.
pub const SUBSCRIBE: &str = "zenoh.subscribe";

/// The sample header carried as the attachment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub kind: SampleKind,
    #[serde(rename = "type")]
    pub type_name: String,
    pub fingerprint: String,
    pub time_ns: i64,
    pub seq: u64,
}

/// What a sample carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SampleKind {
    Data,
    Watermark,
    End,
}

impl Header {
    pub fn encode(&self) -> Vec<u8> {
        let mut buf = Vec::with_capacity(64);
        // Writing a small map into a Vec cannot fail.
        let _ = ciborium::into_writer(self, &mut buf);
        buf
    }

    pub fn decode(bytes: &[u8]) -> Result<Header, String> {
        ciborium::from_reader(bytes).map_err(|e| e.to_string())
    }
}

/// The fingerprint of a type as the header writes it.
pub fn fingerprint_hex(ty: &MsgType) -> String {
    format!("{:016x}", ty.fingerprint())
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
    /// The subscriber's receive queue, samples. Default 256.
    #[serde(default = "default_queue")]
    pub queue: usize,
    /// The message type, where the graph cannot tell it (read by the graph loader).
    #[serde(default, rename = "type")]
    pub type_name: Option<String>,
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
    fn check(&self) -> Result<(), String> {
        if self.decimate == 0 {
            return Err("`link.decimate` must be at least 1".into());
        }
        if let Some(r) = self.max_rate_hz {
            if !(r > 0.0 && r.is_finite()) {
                return Err("`link.max_rate_hz` must be a positive number".into());
            }
        }
        if !(self.linger_s >= 0.0 && self.linger_s.is_finite()) {
            return Err("`link.linger_s` must be zero or more seconds".into());
        }
        if self.queue == 0 {
            return Err("`link.queue` must be at least 1".into());
        }
        Ok(())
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

//! The bench's parts: the blob message, the source and sink that time it (`Shared`, `Marks`,
//! `OneWay`), and the bare-zenoh publisher and subscriber operators of the `graph_bare_*`
//! variant.

use super::{median, warm_up};
pub use async_trait::async_trait;
pub use criterion::{Criterion, Throughput};
pub use schemars::JsonSchema;
pub use serde::{Deserialize, Serialize};
pub use sonarflow::runtime::graph::{self, SourceMap};
pub use sonarflow::runtime::{
    self as rt, BuildContext, ConfigError, Dynamic, In, Kind, Message, NodeImpl, OpError, Operator,
    Out, Outputs, PortSpec, Process, Received, Registry, Source, SourceContext, Timestamp,
};
pub use std::path::Path;
pub use std::sync::atomic::{AtomicU16, AtomicU64, Ordering};
pub use std::sync::{Arc, Mutex};
pub use std::time::{Duration, Instant};
pub use tokio::sync::Notify;

/// A payload of a given size (a CBOR byte string on the wire).
#[derive(Clone, Serialize, Deserialize, JsonSchema)]
pub struct Blob {
    #[serde(with = "serde_bytes")]
    #[schemars(with = "Vec<u8>")]
    pub bytes: Vec<u8>,
}
impl Message for Blob {
    const TYPE_NAME: &'static str = "Blob";
}

pub const BLOBS: Out<Blob> = Out::new("out", "");
pub const BLOBS_IN: In<Blob> = In::new("in", "");
pub const ANY_IN: In<Dynamic> = In::new("in", "");

/// Shared between the source and the sink of one run.
pub struct Shared {
    pub blob: Arc<Blob>,
    /// Wait for each message to arrive before sending the next.
    pub ping_pong: bool,
    pub ack: Notify,
    pub received: AtomicU64,
    /// Messages in the batch.
    pub count: u64,
    pub marks: Marks,
    pub one_way: OneWay,
}

/// What one batch of one variant measured, per message after the warm-up.
#[derive(Clone, Copy)]
pub struct Figure {
    /// The mean: the timed span over the messages in it.
    pub mean: Duration,
    /// Throughput only: the median over the span's 32 windows (in ping-pong mode, the mean).
    pub steady: Duration,
}

/// Arrival times of a throughput batch: at the end of the warm-up, then after every
/// `every` messages (32 windows). The median window is the steady rate, clear of the
/// millisecond stalls a virtual machine's 2 cores see now and then; the mean includes them.
pub struct Marks {
    pub warm_up: AtomicU64,
    pub every: AtomicU64,
    pub at: Mutex<Vec<Instant>>,
}

impl Marks {
    pub fn new(count: u64) -> Marks {
        let m = Marks {
            warm_up: AtomicU64::new(0),
            every: AtomicU64::new(1),
            at: Mutex::new(Vec::new()),
        };
        m.reset(count);
        m
    }

    pub fn reset(&self, count: u64) {
        let warm_up = warm_up(count);
        self.warm_up.store(warm_up, Ordering::Release);
        self.every
            .store(((count - warm_up) / 32).max(1), Ordering::Release);
        self.at.lock().unwrap().clear();
    }

    pub fn warm_up(&self) -> u64 {
        self.warm_up.load(Ordering::Acquire)
    }

    /// The `n`-th message (from 1) arrived.
    pub fn arrived(&self, n: u64) {
        let (warm_up, every) = (self.warm_up(), self.every.load(Ordering::Acquire));
        if n >= warm_up && (n - warm_up).is_multiple_of(every) {
            self.at.lock().unwrap().push(Instant::now());
        }
    }

    pub fn figure(&self) -> Figure {
        let at = self.at.lock().unwrap();
        let every = self.every.load(Ordering::Acquire) as u32;
        let windows: Vec<f64> = at.windows(2).map(|w| (w[1] - w[0]).as_secs_f64()).collect();
        let Some((first, last)) = at.first().zip(at.last()).filter(|_| !windows.is_empty()) else {
            return Figure {
                mean: Duration::ZERO,
                steady: Duration::ZERO,
            };
        };
        Figure {
            mean: (*last - *first) / (windows.len() as u32 * every),
            steady: Duration::from_secs_f64(median(windows)) / every,
        }
    }
}

/// One-way times of messages sent one at a time: when the one in flight left, and the sum.
pub struct OneWay {
    pub base: Instant,
    pub sent_ns: AtomicU64,
    pub sum_ns: AtomicU64,
}

impl OneWay {
    pub fn new() -> OneWay {
        OneWay {
            base: Instant::now(),
            sent_ns: AtomicU64::new(0),
            sum_ns: AtomicU64::new(0),
        }
    }

    pub fn sent(&self) {
        self.sent_ns
            .store(self.base.elapsed().as_nanos() as u64, Ordering::Release);
    }

    pub fn received(&self) {
        let now = self.base.elapsed().as_nanos() as u64;
        let sent = self.sent_ns.load(Ordering::Acquire);
        self.sum_ns
            .fetch_add(now.saturating_sub(sent), Ordering::AcqRel);
    }

    pub fn take(&self) -> Duration {
        Duration::from_nanos(self.sum_ns.swap(0, Ordering::AcqRel))
    }
}

impl Shared {
    /// The batch's figure after the warm-up: the mean one-way time in ping-pong mode, else the
    /// time per message.
    pub fn figure(&self) -> Figure {
        if self.ping_pong {
            let mean = self.one_way.take() / (self.count - self.marks.warm_up()) as u32;
            Figure { mean, steady: mean }
        } else {
            self.marks.figure()
        }
    }
}

pub static SHARED: Mutex<Option<Arc<Shared>>> = Mutex::new(None);

pub fn shared() -> Arc<Shared> {
    SHARED.lock().unwrap().clone().expect("bench state set")
}

#[derive(Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CountConfig {
    pub count: u64,
}

pub struct BlobSource {
    pub count: u64,
}
impl Operator for BlobSource {
    const NAME: &'static str = "bench.blobs";
    const SUMMARY: &'static str = "sends `count` blobs (one at a time in ping-pong mode)";
    const KIND: Kind = Kind::Source;
    type Config = CountConfig;
    fn outputs() -> Vec<PortSpec> {
        vec![BLOBS.spec()]
    }
    fn build(c: CountConfig, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Source(Box::new(BlobSource { count: c.count })))
    }
}
#[async_trait]
impl Source for BlobSource {
    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        let s = shared();
        for k in 0..self.count {
            if s.ping_pong && k >= s.marks.warm_up() {
                s.one_way.sent();
            }
            ctx.out
                .send_arc(&BLOBS, Timestamp(k as i64), s.blob.clone())
                .await;
            if s.ping_pong {
                s.ack.notified().await;
            }
        }
        Ok(())
    }
}

pub struct BlobSink;
impl Operator for BlobSink {
    const NAME: &'static str = "bench.received";
    const SUMMARY: &'static str = "counts blobs; the last one stops the clock";
    const KIND: Kind = Kind::Sink;
    type Config = CountConfig;
    fn inputs() -> Vec<PortSpec> {
        vec![ANY_IN.spec()]
    }
    fn build(c: CountConfig, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        let _ = c.count; // the shared state knows the batch
        Ok(NodeImpl::Process(Box::new(BlobSink)))
    }
}
#[async_trait]
impl Process for BlobSink {
    async fn on_message(&mut self, msg: Received, _: &mut Outputs) -> Result<(), OpError> {
        let p = msg.packet;
        std::hint::black_box(p.as_ref::<Blob>()?.bytes.len());
        let s = shared();
        let n = s.received.fetch_add(1, Ordering::AcqRel) + 1;
        if s.ping_pong {
            if n > s.marks.warm_up() {
                s.one_way.received();
            }
        } else {
            s.marks.arrived(n);
        }
        s.ack.notify_one();
        Ok(())
    }
}

#[derive(Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RawConfig {
    /// Listen (publisher) or connect (subscriber) endpoint.
    pub endpoint: String,
    #[serde(default)]
    pub count: u64,
}

pub fn op_err(e: impl std::fmt::Display) -> OpError {
    OpError::new(e.to_string())
}

pub fn raw_session_config(key: &str, endpoint: &str) -> zenoh::Config {
    let mut c = zenoh::Config::default();
    c.insert_json5("listen/endpoints", "[]").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    c.insert_json5(key, &format!(r#"["{endpoint}"]"#)).unwrap();
    c
}

/// Bare zenoh in a graph: puts the blob's bytes as they are.
pub struct RawPublish {
    pub endpoint: String,
    pub session: Option<zenoh::Session>,
    pub publisher: Option<zenoh::pubsub::Publisher<'static>>,
}
impl Operator for RawPublish {
    const NAME: &'static str = "bench.raw_publish";
    const SUMMARY: &'static str = "puts each blob's bytes on bench/raw, nothing else";
    const KIND: Kind = Kind::Sink;
    type Config = RawConfig;
    fn inputs() -> Vec<PortSpec> {
        vec![BLOBS_IN.spec()]
    }
    fn build(c: RawConfig, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Process(Box::new(RawPublish {
            endpoint: c.endpoint,
            session: None,
            publisher: None,
        })))
    }
}
#[async_trait]
impl Process for RawPublish {
    async fn prepare(&mut self, _: &rt::StopSignal) -> Result<(), OpError> {
        let s = zenoh::open(raw_session_config("listen/endpoints", &self.endpoint))
            .await
            .map_err(op_err)?;
        let p = s
            .declare_publisher("bench/raw")
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .await
            .map_err(op_err)?;
        while !p
            .matching_status()
            .await
            .map(|m| m.matching())
            .unwrap_or(false)
        {
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
        self.publisher = Some(p);
        self.session = Some(s);
        Ok(())
    }
    async fn on_message(&mut self, msg: Received, _: &mut Outputs) -> Result<(), OpError> {
        let p = msg.packet;
        let bytes = p.as_ref::<Blob>()?.bytes.clone();
        if let Some(publisher) = &self.publisher {
            publisher.put(bytes).await.map_err(op_err)?;
        }
        Ok(())
    }
    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        // Samples still queued in this session die with it: keep it until the subscriber
        // has them all (as `zenoh.publish` lingers for its subscribers), at most 10 s.
        let s = shared();
        let deadline = Instant::now() + Duration::from_secs(10);
        while s.received.load(Ordering::Acquire) < s.count && Instant::now() < deadline {
            tokio::time::sleep(Duration::from_millis(1)).await;
        }
        Ok(())
    }
}

/// Bare zenoh in a graph: each sample's bytes as a blob, until `count` arrived.
pub struct RawSubscribe {
    pub endpoint: String,
    pub count: u64,
    pub session: Option<zenoh::Session>,
    pub subscriber: Option<
        zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    >,
}
impl Operator for RawSubscribe {
    const NAME: &'static str = "bench.raw_subscribe";
    const SUMMARY: &'static str = "sends the bytes of each sample on bench/raw as a blob";
    const KIND: Kind = Kind::Source;
    type Config = RawConfig;
    fn outputs() -> Vec<PortSpec> {
        vec![BLOBS.spec()]
    }
    fn build(c: RawConfig, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Source(Box::new(RawSubscribe {
            endpoint: c.endpoint,
            count: c.count,
            session: None,
            subscriber: None,
        })))
    }
}
#[async_trait]
impl Source for RawSubscribe {
    async fn prepare(&mut self, _: &rt::StopSignal) -> Result<(), OpError> {
        let s = zenoh::open(raw_session_config("connect/endpoints", &self.endpoint))
            .await
            .map_err(op_err)?;
        let sub = s
            .declare_subscriber("bench/raw")
            .with(zenoh::handlers::FifoChannel::new(256))
            .await
            .map_err(op_err)?;
        self.subscriber = Some(sub);
        self.session = Some(s);
        Ok(())
    }
    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        let Some(sub) = self.subscriber.take() else {
            return Ok(());
        };
        for k in 0..self.count {
            let sample = sub.recv_async().await.map_err(op_err)?;
            let blob = Blob {
                bytes: sample.payload().to_bytes().into_owned(),
            };
            ctx.out.send(&BLOBS, Timestamp(k as i64), blob).await;
        }
        Ok(())
    }
}

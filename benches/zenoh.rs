//! The zenoh connector against bare zenoh, measured in the same run, across zenoh sessions of
//! this process linked over loopback TCP. The two graphs of a run each have their own tokio
//! runtime, as two processes would.
//!
//! - `zenoh_latency/*`: one message in flight at a time, 64 B and 64 KB; the figure is the
//!   one-way time from the send to its arrival (the acknowledgement that releases the next
//!   send is not timed). Ours: a graph source → `zenoh.publish` | `zenoh.subscribe` → a sink;
//!   bare: `put` → a subscriber callback.
//! - `zenoh_throughput/*`: a stream of messages, as fast as the link takes them (congestion
//!   "block" on both, so nothing is dropped). The span after the warm-up is cut into 32
//!   windows; the figure is the median window's time per message (the steady rate), and the
//!   mean over the whole span, stalls included, is printed beside it.
//!
//! Both figures leave out the first fifth of each batch (the warm-up): a graph's zenoh
//! sessions are new in every batch, and until their declarations have settled every variant
//! is slower, by an amount that varies from batch to batch.
//!
//! Ours carries more than bare zenoh does: the message as CBOR, the sonarflow header
//! (type, schema fingerprint, time, sequence number) and two graph edges. A third variant,
//! `graph_bare_*`, splits the difference: the same two graphs with a minimal publisher and
//! subscriber that put and take raw bytes (no CBOR, no header, no sequence, no liveliness),
//! i.e. bare zenoh with the graph's task hand-overs.
//!
//! The ratios (`ratio:` lines at the end) come from rounds: every sample of `sonarflow_*` runs
//! one batch of each variant back to back, in rotating order, so that the three see the same
//! machine; the median of the rounds' ratios is printed with their range. ours / bare, ours /
//! graph-bare (what the connector itself adds) and graph-bare / bare (what the graph's edges
//! add). `bare_*` and `graph_bare_*` are also timed on their own, for criterion's report.

use async_trait::async_trait;
use criterion::{Criterion, Throughput};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use sonarflow::runtime::graph::{self, SourceMap};
use sonarflow::runtime::{
    self as rt, BuildContext, ConfigError, Dynamic, In, Kind, Message, NodeImpl, OpError, Operator,
    Out, Outputs, PortSpec, Process, Received, Registry, Source, SourceContext, Timestamp,
};
use std::path::Path;
use std::sync::atomic::{AtomicU16, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::Notify;

const SIZES: [(&str, usize); 2] = [("64B", 64), ("64KB", 64 << 10)];

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("tokio runtime")
}

/// A fresh loopback port per run (a closed listener's port may linger).
fn port() -> u16 {
    static NEXT: AtomicU16 = AtomicU16::new(17600);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

/// A payload of a given size (a CBOR byte string on the wire).
#[derive(Clone, Serialize, Deserialize, JsonSchema)]
struct Blob {
    #[serde(with = "serde_bytes")]
    #[schemars(with = "Vec<u8>")]
    bytes: Vec<u8>,
}
impl Message for Blob {
    const TYPE_NAME: &'static str = "Blob";
}

const BLOBS: Out<Blob> = Out::new("out", "");
const BLOBS_IN: In<Blob> = In::new("in", "");
const ANY_IN: In<Dynamic> = In::new("in", "");

/// Shared between the source and the sink of one run.
struct Shared {
    blob: Arc<Blob>,
    /// Wait for each message to arrive before sending the next.
    ping_pong: bool,
    ack: Notify,
    received: AtomicU64,
    /// Messages in the batch.
    count: u64,
    marks: Marks,
    one_way: OneWay,
}

/// What one batch of one variant measured, per message after the warm-up.
#[derive(Clone, Copy)]
struct Figure {
    /// The mean: the timed span over the messages in it.
    mean: Duration,
    /// Throughput only: the median over the span's 32 windows (in ping-pong mode, the mean).
    steady: Duration,
}

/// Arrival times of a throughput batch: at the end of the warm-up, then after every
/// `every` messages (32 windows). The median window is the steady rate, clear of the
/// millisecond stalls a virtual machine's 2 cores see now and then; the mean includes them.
struct Marks {
    warm_up: AtomicU64,
    every: AtomicU64,
    at: Mutex<Vec<Instant>>,
}

impl Marks {
    fn new(count: u64) -> Marks {
        let m = Marks {
            warm_up: AtomicU64::new(0),
            every: AtomicU64::new(1),
            at: Mutex::new(Vec::new()),
        };
        m.reset(count);
        m
    }

    fn reset(&self, count: u64) {
        let warm_up = warm_up(count);
        self.warm_up.store(warm_up, Ordering::Release);
        self.every
            .store(((count - warm_up) / 32).max(1), Ordering::Release);
        self.at.lock().unwrap().clear();
    }

    fn warm_up(&self) -> u64 {
        self.warm_up.load(Ordering::Acquire)
    }

    /// The `n`-th message (from 1) arrived.
    fn arrived(&self, n: u64) {
        let (warm_up, every) = (self.warm_up(), self.every.load(Ordering::Acquire));
        if n >= warm_up && (n - warm_up).is_multiple_of(every) {
            self.at.lock().unwrap().push(Instant::now());
        }
    }

    fn figure(&self) -> Figure {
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
struct OneWay {
    base: Instant,
    sent_ns: AtomicU64,
    sum_ns: AtomicU64,
}

impl OneWay {
    fn new() -> OneWay {
        OneWay {
            base: Instant::now(),
            sent_ns: AtomicU64::new(0),
            sum_ns: AtomicU64::new(0),
        }
    }

    fn sent(&self) {
        self.sent_ns
            .store(self.base.elapsed().as_nanos() as u64, Ordering::Release);
    }

    fn received(&self) {
        let now = self.base.elapsed().as_nanos() as u64;
        let sent = self.sent_ns.load(Ordering::Acquire);
        self.sum_ns
            .fetch_add(now.saturating_sub(sent), Ordering::AcqRel);
    }

    fn take(&self) -> Duration {
        Duration::from_nanos(self.sum_ns.swap(0, Ordering::AcqRel))
    }
}

impl Shared {
    /// The batch's figure after the warm-up: the mean one-way time in ping-pong mode, else the
    /// time per message.
    fn figure(&self) -> Figure {
        if self.ping_pong {
            let mean = self.one_way.take() / (self.count - self.marks.warm_up()) as u32;
            Figure { mean, steady: mean }
        } else {
            self.marks.figure()
        }
    }
}

static SHARED: Mutex<Option<Arc<Shared>>> = Mutex::new(None);

fn shared() -> Arc<Shared> {
    SHARED.lock().unwrap().clone().expect("bench state set")
}

#[derive(Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
struct CountConfig {
    count: u64,
}

struct BlobSource {
    count: u64,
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

struct BlobSink;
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
struct RawConfig {
    /// Listen (publisher) or connect (subscriber) endpoint.
    endpoint: String,
    #[serde(default)]
    count: u64,
}

fn op_err(e: impl std::fmt::Display) -> OpError {
    OpError::new(e.to_string())
}

fn raw_session_config(key: &str, endpoint: &str) -> zenoh::Config {
    let mut c = zenoh::Config::default();
    c.insert_json5("listen/endpoints", "[]").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    c.insert_json5(key, &format!(r#"["{endpoint}"]"#)).unwrap();
    c
}

/// Bare zenoh in a graph: puts the blob's bytes as they are.
struct RawPublish {
    endpoint: String,
    session: Option<zenoh::Session>,
    publisher: Option<zenoh::pubsub::Publisher<'static>>,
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
struct RawSubscribe {
    endpoint: String,
    count: u64,
    session: Option<zenoh::Session>,
    subscriber: Option<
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

fn plan(registry: &Registry, text: &str) -> rt::Plan {
    let mut sources = SourceMap::new();
    graph::plan_text(Path::new("bench.toml"), text, &[], registry, &mut sources)
        .unwrap_or_else(|d| panic!("{}", d[0].render(&sources)))
}

/// Our connector: `count` blobs from one graph to another, returns the time from the first
/// send to the last arrival.
fn ours(registry: &Registry, rts: &Runtimes, count: u64, shared: Shared) -> Figure {
    *SHARED.lock().unwrap() = Some(Arc::new(shared));
    let p = port();
    let link = r#"link = { congestion = "block", wait_for_subscriber = true, linger_s = 10.0 }"#;
    let publisher = format!(
        r#"
        [nodes.src]
        operator = "bench.blobs"
        count = {count}
        [nodes.out]
        operator = "zenoh.publish"
        key = "bench/blobs"
        type = "Blob"
        session = {{ listen = ["tcp/127.0.0.1:{p}"] }}
        {link}
        inputs.in = "src.out"
        "#
    );
    let subscriber = format!(
        r#"
        [nodes.in]
        operator = "zenoh.subscribe"
        key = "bench/blobs"
        type = "Blob"
        session = {{ connect = ["tcp/127.0.0.1:{p}"] }}
        [nodes.sink]
        operator = "bench.received"
        count = {count}
        inputs.in = "in.out"
        "#
    );
    let elapsed = run_pair(registry, rts, &publisher, &subscriber, count);
    if std::env::var_os("ZENOH_BENCH_TRACE").is_some() {
        eprintln!("ours: {count} messages, {:?} per message", elapsed.mean);
    }
    elapsed
}

/// The two runtimes of a run: the publishing graph's and the subscribing graph's.
struct Runtimes {
    publisher: tokio::runtime::Runtime,
    subscriber: tokio::runtime::Runtime,
}

/// Runs the subscriber graph, then the publisher graph, each in its own runtime; returns the
/// batch's figure (see [`Shared::figure`]).
fn run_pair(
    registry: &Registry,
    rts: &Runtimes,
    publisher: &str,
    subscriber: &str,
    count: u64,
) -> Figure {
    let a = plan(registry, publisher);
    let b = plan(registry, subscriber);
    // The subscriber first, so the publisher finds it while it prepares.
    let sub = rts.subscriber.spawn(rt::run(b, rt::RunOptions::default()));
    std::thread::sleep(Duration::from_millis(50));
    let ra = rts
        .publisher
        .block_on(rt::run(a, rt::RunOptions::default()));
    let rb = rts.subscriber.block_on(sub).expect("subscriber run");
    assert!(ra.ok() && rb.ok(), "{:?} {:?}", ra.failures, rb.failures);
    let s = self::shared();
    assert_eq!(s.received.load(Ordering::Acquire), count);
    s.figure()
}

/// Bare zenoh between the same two graphs: raw bytes, no connector.
fn graph_bare(registry: &Registry, rts: &Runtimes, count: u64, shared: Shared) -> Figure {
    *SHARED.lock().unwrap() = Some(Arc::new(shared));
    let endpoint = format!("tcp/127.0.0.1:{}", port());
    let publisher = format!(
        r#"
        [nodes.src]
        operator = "bench.blobs"
        count = {count}
        [nodes.out]
        operator = "bench.raw_publish"
        endpoint = "{endpoint}"
        inputs.in = "src.out"
        "#
    );
    let subscriber = format!(
        r#"
        [nodes.in]
        operator = "bench.raw_subscribe"
        endpoint = "{endpoint}"
        count = {count}
        [nodes.sink]
        operator = "bench.received"
        count = {count}
        inputs.in = "in.out"
        "#
    );
    run_pair(registry, rts, &publisher, &subscriber, count)
}

/// Two bare sessions linked over loopback, with a publisher and a subscriber.
struct Bare {
    _a: zenoh::Session,
    _b: zenoh::Session,
    publisher: zenoh::pubsub::Publisher<'static>,
    received: Arc<AtomicU64>,
    ack: Arc<Notify>,
    one_way: Arc<OneWay>,
    marks: Arc<Marks>,
    _sub: zenoh::pubsub::Subscriber<()>,
}

async fn bare() -> Bare {
    let p = port();
    let cfg = |key: &str, value: String| {
        let mut c = zenoh::Config::default();
        c.insert_json5("listen/endpoints", "[]").unwrap();
        c.insert_json5("scouting/multicast/enabled", "false")
            .unwrap();
        c.insert_json5(key, &value).unwrap();
        c
    };
    let a = zenoh::open(cfg("listen/endpoints", format!(r#"["tcp/127.0.0.1:{p}"]"#)))
        .await
        .unwrap();
    let b = zenoh::open(cfg(
        "connect/endpoints",
        format!(r#"["tcp/127.0.0.1:{p}"]"#),
    ))
    .await
    .unwrap();
    let received = Arc::new(AtomicU64::new(0));
    let ack = Arc::new(Notify::new());
    let one_way = Arc::new(OneWay::new());
    let marks = Arc::new(Marks::new(1));
    let (r, n, w, m) = (
        received.clone(),
        ack.clone(),
        one_way.clone(),
        marks.clone(),
    );
    let sub = b
        .declare_subscriber("bench/bare")
        .callback(move |s| {
            std::hint::black_box(s.payload().len());
            let k = r.fetch_add(1, Ordering::AcqRel) + 1;
            // One-way times only in ping-pong mode (nothing was sent one at a time otherwise).
            if w.sent_ns.load(Ordering::Acquire) != 0 {
                if k > m.warm_up() {
                    w.received();
                }
            } else {
                m.arrived(k);
            }
            n.notify_one();
        })
        .await
        .unwrap();
    let publisher = a
        .declare_publisher("bench/bare")
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .await
        .unwrap();
    while !publisher.matching_status().await.unwrap().matching() {
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    Bare {
        _a: a,
        _b: b,
        publisher,
        received,
        ack,
        one_way,
        marks,
        _sub: sub,
    }
}

impl Bare {
    async fn send(&self, count: u64, bytes: &[u8], ping_pong: bool) -> Figure {
        self.received.store(0, Ordering::Release);
        self.one_way.take();
        self.one_way.sent_ns.store(0, Ordering::Release);
        self.marks.reset(count);
        let warm_up = self.marks.warm_up();
        for k in 0..count {
            if ping_pong && k >= warm_up {
                self.one_way.sent();
            }
            self.publisher.put(bytes.to_vec()).await.unwrap();
            if ping_pong {
                self.ack.notified().await;
            }
        }
        while self.received.load(Ordering::Acquire) < count {
            self.ack.notified().await;
        }
        if ping_pong {
            let mean = self.one_way.take() / (count - warm_up) as u32;
            Figure { mean, steady: mean }
        } else {
            self.marks.figure()
        }
    }
}

/// Messages at the start of a batch that are not timed: a fifth.
fn warm_up(count: u64) -> u64 {
    (count / 5).max(1)
}

fn state(bytes: &[u8], ping_pong: bool, count: u64) -> Shared {
    Shared {
        blob: Arc::new(Blob {
            bytes: bytes.to_vec(),
        }),
        ping_pong,
        ack: Notify::new(),
        received: AtomicU64::new(0),
        count,
        marks: Marks::new(count),
        one_way: OneWay::new(),
    }
}

/// Per-message seconds of one round, bare, graph-bare and ours: steady and mean.
#[derive(Clone, Copy, Default)]
struct Round {
    steady: [f64; 3],
    mean: [f64; 3],
}

/// The rounds of each group and size, in the order they ran.
static ROUNDS: Mutex<Vec<(String, &'static str, Vec<Round>)>> = Mutex::new(Vec::new());

fn bench(c: &mut Criterion, group: &str, ping_pong: bool) {
    let mut registry = sonarflow::registry();
    registry
        .register::<BlobSource>()
        .register::<BlobSink>()
        .register::<RawPublish>()
        .register::<RawSubscribe>();
    let rts = Runtimes {
        publisher: runtime(),
        subscriber: runtime(),
    };
    let mut g = c.benchmark_group(group);
    // ZENOH_BENCH_SAMPLES: more rounds for steadier ratios (default 10).
    let samples = std::env::var("ZENOH_BENCH_SAMPLES")
        .ok()
        .and_then(|b| b.parse().ok())
        .unwrap_or(10);
    g.sample_size(samples);
    g.measurement_time(Duration::from_secs(6));
    g.warm_up_time(Duration::from_secs(1));
    for (name, size) in SIZES {
        let bytes = vec![7u8; size];
        g.throughput(Throughput::Elements(1));
        let link = rts.publisher.block_on(bare());
        // Each sample sends one batch of messages and reports the mean per message (a graph
        // takes a while to start, so criterion's own iteration counts would stay at 1).
        let batch = match (ping_pong, size) {
            (true, _) => 300,
            (false, 64) => 20000,
            (false, _) => 1000,
        };
        let batch = std::env::var("ZENOH_BENCH_BATCH")
            .ok()
            .and_then(|b| b.parse().ok())
            .unwrap_or(batch);
        let per = |f: Figure, iters: u64| f.steady * iters as u32;
        let bare_batch = || rts.publisher.block_on(link.send(batch, &bytes, ping_pong));
        let graph_batch = || graph_bare(&registry, &rts, batch, state(&bytes, ping_pong, batch));
        let ours_batch = || ours(&registry, &rts, batch, state(&bytes, ping_pong, batch));
        g.bench_function(format!("bare_{name}"), |b| {
            b.iter_custom(|iters| per(bare_batch(), iters))
        });
        g.bench_function(format!("graph_bare_{name}"), |b| {
            b.iter_custom(|iters| per(graph_batch(), iters))
        });
        let mut rounds: Vec<Round> = Vec::new();
        g.bench_function(format!("sonarflow_{name}"), |b| {
            b.iter_custom(|iters| {
                // One batch of each variant, starting with a different one each round.
                let mut round = Round::default();
                for k in 0..3 {
                    let v = (rounds.len() + k) % 3;
                    let f = match v {
                        0 => bare_batch(),
                        1 => graph_batch(),
                        _ => ours_batch(),
                    };
                    round.steady[v] = f.steady.as_secs_f64();
                    round.mean[v] = f.mean.as_secs_f64();
                }
                rounds.push(round);
                Duration::from_secs_f64(round.steady[2] * iters as f64)
            })
        });
        ROUNDS
            .lock()
            .unwrap()
            .push((group.to_string(), name, rounds));
        drop(link);
    }
    g.finish();
}

// ---------------------------------------------------------------- ratios

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// "median (min-max)" of one quantity over the rounds.
fn spread(rounds: &[[f64; 3]], f: impl Fn(&[f64; 3]) -> f64) -> (f64, String) {
    let v: Vec<f64> = rounds.iter().map(f).collect();
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let m = median(v);
    (m, format!("{m:.2} ({lo:.2}-{hi:.2})"))
}

/// Which of a round's figures a ratio line reads.
type Pick = fn(&Round) -> [f64; 3];

fn print_ratios() {
    for (group, name, rounds) in ROUNDS.lock().unwrap().iter() {
        if rounds.is_empty() {
            continue;
        }
        let throughput = group.ends_with("throughput");
        let figures: &[(&str, Pick)] = if throughput {
            &[
                ("steady rate (median window)", |r| r.steady),
                ("whole span (mean, stalls included)", |r| r.mean),
            ]
        } else {
            &[("mean one-way time", |r| r.mean)]
        };
        for &(what, pick) in figures {
            let rs: Vec<[f64; 3]> = rounds.iter().map(pick).collect();
            let us = |i: usize| median(rs.iter().map(|r| r[i] * 1e6).collect());
            let (_, total) = spread(&rs, |r| r[2] / r[0]);
            let (connector, conn) = spread(&rs, |r| r[2] / r[1]);
            let (_, edges) = spread(&rs, |r| r[1] / r[0]);
            println!(
                "ratio: {group} {name}, {what}, over {} rounds, median (range): \
                 sonarflow / bare zenoh = {total}; \
                 the connector itself (sonarflow / bare zenoh in the same graphs) = {conn} [{}]; \
                 the graph's edges (graphs with bare zenoh / bare zenoh) = {edges}; \
                 per message: bare {:.2} us, graph-bare {:.2} us, sonarflow {:.2} us; target <= 1.2",
                rounds.len(),
                if connector <= 1.2 { "met" } else { "not met" },
                us(0),
                us(1),
                us(2),
            );
        }
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c, "zenoh_latency", true);
    bench(&mut c, "zenoh_throughput", false);
    c.final_summary();
    print_ratios();
}

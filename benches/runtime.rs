//! Runtime overhead, each figure against a baseline measured in the same run:
//!
//! - `pipeline/*`: throughput of a 3-stage pipeline (source → 2 passthroughs → sink) of small
//!   messages through sonarflow, against the same shape hand-wired with bare
//!   `tokio::sync::mpsc` channels of the same capacity.
//! - `hop_latency/*`: per-hop latency of one message at a time (ping-pong) along a chain of
//!   passthroughs, with a 64 B and a 4 MB payload. Messages travel as `Arc`, so the size should
//!   not matter.
//!
//! Ratios are printed at the end (`ratio:` lines) from criterion's estimates.

use async_trait::async_trait;
use criterion::{Criterion, Throughput};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use sonarflow::runtime::graph::{self, SourceMap};
use sonarflow::runtime::ops::Tick;
use sonarflow::runtime::{
    self as rt, BuildContext, ConfigError, Dynamic, In, Kind, Message, NodeImpl, OpError, Operator,
    Out, Outputs, PortSpec, Process, Received, Registry, Source, SourceContext, Timestamp,
};
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::{mpsc, Notify};

const PIPELINE_MESSAGES: u64 = 100_000;
const CAPACITY: usize = 16;
const HOPS: usize = 4;

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("tokio runtime")
}

// ---------------------------------------------------------------- pipeline throughput

fn pipeline_graph(n: u64) -> String {
    format!(
        r#"
        [nodes.src]
        operator = "util.tick"
        count = {n}
        rate = "max"
        [nodes.a]
        operator = "util.passthrough"
        inputs.in = {{ from = "src.out", capacity = {CAPACITY} }}
        [nodes.b]
        operator = "util.passthrough"
        inputs.in = {{ from = "a.out", capacity = {CAPACITY} }}
        [nodes.sink]
        operator = "util.null"
        inputs.in = {{ from = "b.out", capacity = {CAPACITY} }}
        "#
    )
}

fn plan(registry: &Registry, text: &str) -> rt::Plan {
    let mut sources = SourceMap::new();
    match graph::plan_text(Path::new("bench.toml"), text, &[], registry, &mut sources) {
        Ok(p) => p,
        Err(d) => panic!(
            "{}",
            d.iter().map(|d| d.render(&sources)).collect::<String>()
        ),
    }
}

async fn bare_tokio_pipeline(n: u64) -> u64 {
    let (tx0, mut rx0) = mpsc::channel::<(Timestamp, Arc<Tick>)>(CAPACITY);
    let (tx1, mut rx1) = mpsc::channel::<(Timestamp, Arc<Tick>)>(CAPACITY);
    let (tx2, mut rx2) = mpsc::channel::<(Timestamp, Arc<Tick>)>(CAPACITY);
    let src = tokio::spawn(async move {
        for seq in 0..n {
            let t = Timestamp(seq as i64 * 100_000_000);
            if tx0
                .send((
                    t,
                    Arc::new(Tick {
                        seq,
                        pad: Vec::new(),
                    }),
                ))
                .await
                .is_err()
            {
                break;
            }
        }
    });
    let a = tokio::spawn(async move {
        while let Some(m) = rx0.recv().await {
            if tx1.send(m).await.is_err() {
                break;
            }
        }
    });
    let b = tokio::spawn(async move {
        while let Some(m) = rx1.recv().await {
            if tx2.send(m).await.is_err() {
                break;
            }
        }
    });
    let sink = tokio::spawn(async move {
        let mut count = 0u64;
        while let Some(_m) = rx2.recv().await {
            count += 1;
        }
        count
    });
    let _ = (src.await, a.await, b.await);
    sink.await.unwrap_or(0)
}

fn bench_pipeline(c: &mut Criterion) {
    let registry = sonarflow::registry();
    let rt = runtime();
    let mut g = c.benchmark_group("pipeline");
    g.throughput(Throughput::Elements(PIPELINE_MESSAGES));
    g.sample_size(20);
    g.measurement_time(Duration::from_secs(8));
    let text = pipeline_graph(PIPELINE_MESSAGES);
    g.bench_function("sonarflow", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let p = plan(&registry, &text);
                let t0 = Instant::now();
                let report = rt.block_on(rt::run(p, rt::RunOptions::default()));
                total += t0.elapsed();
                assert_eq!(
                    report.node("sink").map(|n| n.messages_in),
                    Some(PIPELINE_MESSAGES)
                );
            }
            total
        })
    });
    g.bench_function("bare_tokio_mpsc", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let t0 = Instant::now();
                let n = rt.block_on(bare_tokio_pipeline(PIPELINE_MESSAGES));
                total += t0.elapsed();
                assert_eq!(n, PIPELINE_MESSAGES);
            }
            total
        })
    });
    g.finish();
}

// ---------------------------------------------------------------- per-hop latency

/// A payload of a given size.
#[derive(Clone, Serialize, Deserialize, JsonSchema)]
struct Blob {
    bytes: Vec<u8>,
}
impl Message for Blob {
    const TYPE_NAME: &'static str = "Blob";
}

const BLOBS: Out<Blob> = Out::new("out", "");
const ANY_IN: In<Dynamic> = In::new("in", "");

/// Shared between the ping source and the ack sink of one run.
struct PingPong {
    ack: Notify,
    elapsed: Mutex<Duration>,
}

static PING: Mutex<Option<Arc<PingPong>>> = Mutex::new(None);
static BLOB: Mutex<Option<Arc<Blob>>> = Mutex::new(None);

fn ping() -> Arc<PingPong> {
    PING.lock().unwrap().clone().expect("ping state set")
}

#[derive(Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
struct PingConfig {
    count: u64,
}
struct PingSource {
    count: u64,
}
impl Operator for PingSource {
    const NAME: &'static str = "bench.ping";
    const SUMMARY: &'static str = "sends one blob, waits for the ack, repeats";
    const KIND: Kind = Kind::Source;
    type Config = PingConfig;
    fn outputs() -> Vec<PortSpec> {
        vec![BLOBS.spec()]
    }
    fn build(c: PingConfig, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Source(Box::new(PingSource { count: c.count })))
    }
}
#[async_trait]
impl Source for PingSource {
    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        let state = ping();
        let blob = BLOB.lock().unwrap().clone().expect("blob set");
        let mut total = Duration::ZERO;
        for k in 0..self.count {
            let t0 = Instant::now();
            ctx.out
                .send_arc(&BLOBS, Timestamp(k as i64), blob.clone())
                .await;
            state.ack.notified().await;
            total += t0.elapsed();
        }
        *state.elapsed.lock().unwrap() = total;
        Ok(())
    }
}

#[derive(Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
struct AckConfig {}
struct AckSink;
impl Operator for AckSink {
    const NAME: &'static str = "bench.ack";
    const SUMMARY: &'static str = "acknowledges every message";
    const KIND: Kind = Kind::Sink;
    type Config = AckConfig;
    fn inputs() -> Vec<PortSpec> {
        vec![ANY_IN.spec()]
    }
    fn build(_: AckConfig, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Process(Box::new(AckSink)))
    }
}
#[async_trait]
impl Process for AckSink {
    async fn on_message(&mut self, msg: Received, _: &mut Outputs) -> Result<(), OpError> {
        let p = msg.packet;
        // Touch the payload so the message is really used.
        std::hint::black_box(p.as_ref::<Blob>()?.bytes.len());
        ping().ack.notify_one();
        Ok(())
    }
}

fn chain_graph(count: u64) -> String {
    let mut s = format!("[nodes.src]\noperator = \"bench.ping\"\ncount = {count}\n");
    let mut prev = "src".to_string();
    for h in 0..HOPS - 1 {
        s.push_str(&format!(
            "[nodes.h{h}]\noperator = \"util.passthrough\"\ninputs.in = \"{prev}.out\"\n"
        ));
        prev = format!("h{h}");
    }
    s.push_str(&format!(
        "[nodes.sink]\noperator = \"bench.ack\"\ninputs.in = \"{prev}.out\"\n"
    ));
    s
}

fn bench_latency(c: &mut Criterion) {
    let mut registry = sonarflow::registry();
    registry.register::<PingSource>().register::<AckSink>();
    let rt = runtime();
    let mut g = c.benchmark_group("hop_latency");
    g.sample_size(30);
    for (name, size) in [("64B", 64usize), ("4MB", 4 << 20)] {
        *BLOB.lock().unwrap() = Some(Arc::new(Blob {
            bytes: vec![7u8; size],
        }));
        g.bench_function(name, |b| {
            b.iter_custom(|iters| {
                // One iteration is one message crossing one hop.
                let messages = iters.div_ceil(HOPS as u64).max(1);
                *PING.lock().unwrap() = Some(Arc::new(PingPong {
                    ack: Notify::new(),
                    elapsed: Mutex::new(Duration::ZERO),
                }));
                let p = plan(&registry, &chain_graph(messages));
                let report = rt.block_on(rt::run(p, rt::RunOptions::default()));
                assert!(report.ok());
                let total = *ping().elapsed.lock().unwrap();
                total.mul_f64(iters as f64 / (messages * HOPS as u64) as f64)
            })
        });
    }
    g.finish();
}

// ---------------------------------------------------------------- ratios

fn mean_ns(group: &str, function: &str) -> Option<f64> {
    let dir = std::env::var("CARGO_TARGET_DIR").unwrap_or_else(|_| "target".into());
    let path = format!("{dir}/criterion/{group}/{function}/new/estimates.json");
    let text = std::fs::read_to_string(path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v["mean"]["point_estimate"].as_f64()
}

fn print_ratios() {
    if let (Some(ours), Some(base)) = (
        mean_ns("pipeline", "sonarflow"),
        mean_ns("pipeline", "bare_tokio_mpsc"),
    ) {
        let per_msg = |ns: f64| ns / PIPELINE_MESSAGES as f64;
        println!(
            "ratio: pipeline sonarflow / bare tokio mpsc = {:.2} ({:.0} ns vs {:.0} ns per message, target <= 1.5)",
            ours / base,
            per_msg(ours),
            per_msg(base)
        );
    }
    if let (Some(big), Some(small)) = (mean_ns("hop_latency", "4MB"), mean_ns("hop_latency", "64B"))
    {
        println!(
            "ratio: hop latency 4 MB / 64 B = {:.2} ({:.2} us vs {:.2} us per hop, target <= 2)",
            big / small,
            big / 1e3,
            small / 1e3
        );
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench_pipeline(&mut c);
    bench_latency(&mut c);
    c.final_summary();
    print_ratios();
}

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

mod zenoh_parts;

use zenoh_parts::*;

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

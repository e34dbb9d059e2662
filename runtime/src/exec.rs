//! Running a [`Plan`]: one tokio task per node, bounded queues between them, sensor-time merge
//! of inputs, end-of-stream propagation, stop on error, panic or Ctrl-C, and metrics.

pub use crate::channel::Policy;
use crate::channel::{edge, EdgeCounters, EdgeLinks, EdgeReceiver, EdgeSender, TryRecv};
use crate::clock::Clock;
use crate::graph::Plan;
use crate::message::{Message, Packet};
use crate::metrics::{EdgeReport, NodeCounters, NodeReport, RunReport};
use crate::operator::{InputEdge, NodeImpl, NodeInfo, OpError, SourceContext};
use crate::time::Timestamp;
use futures::FutureExt;
use std::panic::AssertUnwindSafe;
use std::sync::atomic::{fence, AtomicBool, AtomicI64, Ordering};
use std::sync::Arc;
use std::time::Instant;
use tokio::sync::Notify;

/// How a node with several inputs orders what it receives.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Merge {
    /// In sensor-time order: wait until every open input has a message or has ended, then take
    /// the earliest (ties by input order). Results do not depend on scheduling.
    #[default]
    Time,
    /// As messages arrive (lower latency, not reproducible).
    Arrival,
}

/// Asks sources to stop. Cheap to clone.
#[derive(Clone, Default)]
pub struct StopSignal {
    inner: Arc<(AtomicBool, Notify)>,
}

impl StopSignal {
    pub fn new() -> Self {
        StopSignal::default()
    }

    pub fn stop(&self) {
        self.inner.0.store(true, Ordering::SeqCst);
        self.inner.1.notify_waiters();
    }

    pub fn is_stopped(&self) -> bool {
        self.inner.0.load(Ordering::SeqCst)
    }

    /// Completes once [`StopSignal::stop`] has been called.
    pub async fn wait(&self) {
        loop {
            let notified = self.inner.1.notified();
            tokio::pin!(notified);
            notified.as_mut().enable();
            if self.is_stopped() {
                return;
            }
            notified.await;
        }
    }
}

/// A progress bar for a source that knows its length (hidden when stderr is not a terminal).
#[derive(Clone)]
pub(crate) struct Progress {
    multi: indicatif::MultiProgress,
    bar: Arc<std::sync::OnceLock<indicatif::ProgressBar>>,
    name: String,
}

impl Progress {
    pub(crate) fn set_length(&self, len: u64) {
        let bar = self.bar.get_or_init(|| {
            let b = self.multi.add(indicatif::ProgressBar::new(len));
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{prefix:>12} [{bar:30}] {pos}/{len} {per_sec} eta {eta}",
            ) {
                b.set_style(style.progress_chars("=> "));
            }
            b.set_prefix(self.name.clone());
            b
        });
        bar.set_length(len);
    }

    pub(crate) fn advance(&self, n: u64) {
        if let Some(b) = self.bar.get() {
            b.inc(n);
        }
    }

    fn finish(&self) {
        if let Some(b) = self.bar.get() {
            b.finish_and_clear();
        }
    }
}

/// The output ports of a running node.
pub struct Outputs {
    ports: Vec<Vec<EdgeSender>>,
    counters: Arc<NodeCounters>,
    /// This node's watermark (see [`crate::channel::EdgeLinks`]).
    watermark: Arc<AtomicI64>,
    out_of_order: u64,
    // Node-local counts, published to `counters` when the node ends.
    sent: u64,
    unconnected: u64,
    discarded: u64,
    link_lost: u64,
    blocked_ns: u64,
}

impl Drop for Outputs {
    fn drop(&mut self) {
        let c = &self.counters;
        c.sent.fetch_add(self.sent, Ordering::Relaxed);
        c.unconnected.fetch_add(self.unconnected, Ordering::Relaxed);
        c.discarded.fetch_add(self.discarded, Ordering::Relaxed);
        c.link_lost.fetch_add(self.link_lost, Ordering::Relaxed);
        c.blocked_ns.fetch_add(self.blocked_ns, Ordering::Relaxed);
        c.out_of_order
            .fetch_add(self.out_of_order, Ordering::Relaxed);
    }
}

impl Outputs {
    /// Sends `packet` on output `port` to every connected input (the same `Arc` to each). Waits
    /// where a `block` edge is full.
    pub async fn send(&mut self, port: usize, packet: Packet) {
        self.sent += 1;
        // Sensor time only moves forward across a node's outputs; a node that sends an
        // earlier message than it already sent is counted (merges downstream rely on it).
        let wm = self.watermark.load(Ordering::Relaxed);
        if packet.time.0 > wm {
            self.watermark.store(packet.time.0, Ordering::Release);
        } else if packet.time.0 < wm {
            self.out_of_order += 1;
        }
        let Some(senders) = self.ports.get_mut(port) else {
            return;
        };
        let Some((last, rest)) = senders.split_last_mut() else {
            self.unconnected += 1;
            return;
        };
        for s in rest.iter_mut() {
            self.blocked_ns += send_one(s, packet.clone()).await;
        }
        self.blocked_ns += send_one(last, packet).await;
    }

    /// Sends a value (wrapped in a new `Arc`).
    pub async fn send_msg<T: Message>(&mut self, port: usize, time: Timestamp, value: T) {
        self.send(port, Packet::new(time, value)).await;
    }

    /// Counts `n` messages the operator consumed without passing on by design (a throttle, a
    /// decimator), so the metrics show them.
    pub fn discard(&mut self, n: u64) {
        self.discarded += n;
    }

    /// Counts `n` messages a bridge knows were lost on its link: sent while nothing was
    /// listening, or missing from the sequence it received.
    pub fn link_lost(&mut self, n: u64) {
        self.link_lost += n;
    }

    /// Promises that nothing earlier than `time` will be sent (a bridge passing on a remote
    /// producer's progress): merges downstream may take messages up to it.
    pub fn advance_to(&mut self, time: Timestamp) {
        let wm = self.watermark.load(Ordering::Relaxed);
        if time.0 > wm {
            self.watermark.store(time.0, Ordering::Release);
            for s in self.ports.iter().flatten() {
                s.nudge();
            }
        }
    }

    /// Whether anything listens on `port`.
    pub fn is_connected(&self, port: usize) -> bool {
        self.ports.get(port).is_some_and(|p| !p.is_empty())
    }
}

/// Sends on one edge; returns the nanoseconds spent waiting for room.
async fn send_one(s: &mut EdgeSender, packet: Packet) -> u64 {
    match s.try_send(packet) {
        Ok(()) => 0,
        Err(packet) => {
            let t0 = Instant::now();
            s.send(packet).await;
            t0.elapsed().as_nanos() as u64
        }
    }
}

struct InQueue {
    rx: EdgeReceiver,
    port: usize,
    feedback: bool,
    head: Option<Packet>,
    closed: bool,
    /// The producer's watermark, read just before the queue was last found empty.
    watermark: i64,
}

/// The input queues of one node, merged.
struct Inputs {
    queues: Vec<InQueue>,
    notify: Arc<Notify>,
    waiting: Arc<AtomicBool>,
    merge: Merge,
    cursor: usize,
    /// More than one input to order, or the node asked for them: watermarks are needed.
    merging: bool,
}

impl Inputs {
    fn fill(&mut self) {
        for q in &mut self.queues {
            if q.head.is_none() && !q.closed {
                // Read the watermark first: a message pushed after the emptiness check below
                // cannot be earlier than it.
                let wm = if self.merging {
                    q.rx.watermark()
                } else {
                    i64::MIN
                };
                match q.rx.try_recv() {
                    TryRecv::Item(p) => q.head = Some(p),
                    TryRecv::Closed => q.closed = true,
                    TryRecv::Empty => q.watermark = wm,
                }
            }
        }
    }

    /// The time up to which every input is known to be complete while all are empty: the
    /// least watermark of the open ones (None while a message waits or nothing is open).
    fn idle_watermark(&mut self) -> Option<i64> {
        self.fill();
        let open = self.queues.iter().filter(|q| !q.feedback && !q.closed);
        if self.queues.iter().any(|q| q.head.is_some()) {
            return None;
        }
        open.map(|q| q.watermark).min()
    }

    /// The next message if one can be taken without waiting: (edge index, port, packet).
    fn try_next(&mut self) -> Option<(usize, usize, Packet)> {
        self.fill();
        let i = self.pick()?;
        let q = &mut self.queues[i];
        q.head.take().map(|p| (i, q.port, p))
    }

    /// Which queue's head to take now, if any may be taken.
    fn pick(&mut self) -> Option<usize> {
        match self.merge {
            Merge::Time => {
                // The earliest head (ties by input order) may go once no empty, open input can
                // still bring something earlier: its producer's watermark has passed it.
                let (t, i) = self
                    .queues
                    .iter()
                    .enumerate()
                    .filter_map(|(i, q)| q.head.as_ref().map(|h| (h.time.0, i)))
                    .min()?;
                let blocked = self.queues.iter().enumerate().any(|(j, q)| {
                    !q.feedback
                        && q.head.is_none()
                        && !q.closed
                        && (q.watermark < t || (q.watermark == t && j <= i))
                });
                (!blocked).then_some(i)
            }
            Merge::Arrival => {
                let n = self.queues.len();
                let found = (0..n)
                    .map(|k| (self.cursor + k) % n)
                    .find(|&i| self.queues[i].head.is_some());
                if let Some(i) = found {
                    self.cursor = (i + 1) % n;
                }
                found
            }
        }
    }

    /// The next message and its input port, or None at end of stream (every input other than
    /// feedback inputs has ended and been drained).
    async fn next(&mut self) -> Option<(usize, usize, Packet)> {
        loop {
            self.fill();
            let pending_main = self
                .queues
                .iter()
                .filter(|q| !q.feedback)
                .any(|q| q.head.is_some() || !q.closed);
            if !pending_main {
                return None;
            }
            if let Some(i) = self.pick() {
                let q = &mut self.queues[i];
                if let Some(p) = q.head.take() {
                    return Some((i, q.port, p));
                }
            }
            // Announce the wait, then look once more before sleeping: a producer that pushed
            // in between either was seen now or saw the flag and left a permit.
            self.waiting.store(true, Ordering::SeqCst);
            fence(Ordering::SeqCst);
            self.fill();
            if let Some(i) = self.pick() {
                self.waiting.store(false, Ordering::Relaxed);
                let q = &mut self.queues[i];
                if let Some(p) = q.head.take() {
                    return Some((i, q.port, p));
                }
            }
            self.notify.notified().await;
            self.waiting.store(false, Ordering::Relaxed);
        }
    }
}

/// Options of one run.
#[derive(Clone, Default)]
pub struct RunOptions {
    /// Show progress bars for sources that know their length.
    pub progress: bool,
    /// Stop signal (Ctrl-C); a new one is made when None.
    pub stop: Option<StopSignal>,
}

/// A node that failed.
#[derive(Clone, Debug, serde::Serialize)]
pub struct NodeFailure {
    pub node: String,
    pub operator: String,
    pub error: String,
    pub panicked: bool,
}

/// Runs the plan to completion: until every node has finished, after end of stream, a stop, or
/// a failure (which stops the sources and lets the rest drain).
pub async fn run(mut plan: Plan, opts: RunOptions) -> RunReport {
    let stop = opts.stop.clone().unwrap_or_default();
    let started = Instant::now();
    let prepared = futures::future::join_all(plan.nodes.iter_mut().map(|nd| {
        let stop = stop.clone();
        async move {
            let r = match &mut nd.imp {
                NodeImpl::Source(s) => s.prepare(&stop).await,
                NodeImpl::Process(p) => p.prepare(&stop).await,
            };
            r.err().map(|e| NodeFailure {
                node: nd.id.clone(),
                operator: nd.spec.name.to_string(),
                error: e.message,
                panicked: false,
            })
        }
    }))
    .await;
    let failures: Vec<NodeFailure> = prepared.into_iter().flatten().collect();
    if !failures.is_empty() {
        for f in &failures {
            tracing::error!(node = %f.node, "node failed to start: {}", f.error);
        }
        return RunReport {
            graph: plan.name,
            wall_s: started.elapsed().as_secs_f64(),
            stopped: false,
            nodes: Vec::new(),
            edges: Vec::new(),
            failures,
        };
    }
    // The clock starts once every node is ready.
    let clock = Clock::new(plan.clock);
    let multi = if opts.progress {
        indicatif::MultiProgress::new()
    } else {
        indicatif::MultiProgress::with_draw_target(indicatif::ProgressDrawTarget::hidden())
    };

    let n = plan.nodes.len();
    let links: Vec<EdgeLinks> = (0..n).map(|_| EdgeLinks::default()).collect();
    let mut senders: Vec<Vec<Vec<EdgeSender>>> = plan
        .nodes
        .iter()
        .map(|nd| (0..nd.outputs.len()).map(|_| Vec::new()).collect())
        .collect();
    let mut receivers: Vec<Vec<InQueue>> = (0..n).map(|_| Vec::new()).collect();
    let mut edge_counters = Vec::new();
    let mut infos: Vec<NodeInfo> = plan
        .nodes
        .iter()
        .map(|nd| NodeInfo {
            id: nd.id.clone(),
            inputs: Vec::new(),
        })
        .collect();
    for e in &plan.edges {
        infos[e.to.0].inputs.push(InputEdge {
            port: e.to.1,
            from: plan.edge_names(e).0,
            ty: plan.nodes[e.from.0].output_types[e.from.1],
        });
        let counters = Arc::new(EdgeCounters::default());
        let l = EdgeLinks {
            consumer: links[e.to.0].consumer.clone(),
            consumer_waiting: links[e.to.0].consumer_waiting.clone(),
            watermark: links[e.from.0].watermark.clone(),
        };
        let (tx, rx) = edge(e.capacity, e.policy, l, counters.clone());
        senders[e.from.0][e.from.1].push(tx);
        receivers[e.to.0].push(InQueue {
            rx,
            port: e.to.1,
            feedback: e.feedback,
            head: None,
            closed: false,
            watermark: i64::MIN,
        });
        let (from, to) = plan.edge_names(e);
        edge_counters.push((from, to, plan.edge_type(e), e.policy, e.capacity, counters));
    }

    let mut node_counters = Vec::new();
    let mut handles = Vec::new();
    let mut receivers = receivers.into_iter();
    let mut senders = senders.into_iter();
    for ((nd, link), info) in plan.nodes.into_iter().zip(links).zip(infos) {
        let counters = Arc::new(NodeCounters::default());
        node_counters.push((nd.id.clone(), nd.spec.name, counters.clone()));
        let outputs = Outputs {
            ports: senders.next().unwrap_or_default(),
            counters: counters.clone(),
            watermark: link.watermark.clone(),
            out_of_order: 0,
            sent: 0,
            unconnected: 0,
            discarded: 0,
            link_lost: 0,
            blocked_ns: 0,
        };
        let queues = receivers.next().unwrap_or_default();
        let id = nd.id.clone();
        let operator = nd.spec.name.to_string();
        let task: futures::future::BoxFuture<'static, Result<(), OpError>> = match nd.imp {
            NodeImpl::Source(mut src) => {
                let progress = Progress {
                    multi: multi.clone(),
                    bar: Arc::new(std::sync::OnceLock::new()),
                    name: id.clone(),
                };
                let mut ctx = SourceContext {
                    out: outputs,
                    clock: clock.clone(),
                    rate: nd.rate,
                    stop: stop.clone(),
                    node: id.clone(),
                    progress: Some(progress.clone()),
                    paced: std::time::Duration::ZERO,
                };
                let counters = counters.clone();
                async move {
                    let t0 = Instant::now();
                    let r = src.run(&mut ctx).await;
                    counters.add_busy(t0.elapsed().saturating_sub(ctx.paced));
                    progress.finish();
                    r
                }
                .boxed()
            }
            NodeImpl::Process(mut p) => {
                let tick = p.watermark_interval();
                let merging = queues.iter().filter(|q| !q.feedback).count() > 1 || tick.is_some();
                let mut inputs = Inputs {
                    queues,
                    notify: link.consumer.clone(),
                    waiting: link.consumer_waiting.clone(),
                    merge: nd.merge,
                    cursor: 0,
                    merging,
                };
                let mut out = outputs;
                let counters = counters.clone();
                async move {
                    p.on_start(&info).await?;
                    let by_edge = p.edge_inputs();
                    let idle = p.wants_idle();
                    let mut received = 0u64;
                    let mut busy = std::time::Duration::ZERO;
                    let mut result = Ok(());
                    // The clock is read when the node wakes and when it goes back to waiting,
                    // not per message: back-to-back messages are one busy stretch.
                    let mut batch_start = Instant::now();
                    let mut forwarded = i64::MIN;
                    // One timer for the node's life, re-armed when it fires: a new timer per
                    // wait would be registered (and the timer driver woken) once per message.
                    let mut ticker = tick.map(|every| Box::pin(tokio::time::sleep(every)));
                    loop {
                        let next = match inputs.try_next() {
                            Some(n) => Some(n),
                            None => {
                                if idle {
                                    result = p.on_idle(&mut out).await;
                                    if result.is_err() {
                                        break;
                                    }
                                }
                                busy += batch_start.elapsed();
                                let n = match (tick, ticker.as_mut()) {
                                    (Some(every), Some(ticker)) => {
                                        let r = tokio::select! {
                                            n = inputs.next() => Some(n),
                                            _ = ticker.as_mut() => None,
                                        };
                                        match r {
                                            Some(n) => n,
                                            None => {
                                                ticker
                                                    .as_mut()
                                                    .reset(tokio::time::Instant::now() + every);
                                                batch_start = Instant::now();
                                                if let Some(wm) = inputs.idle_watermark() {
                                                    if wm > forwarded {
                                                        forwarded = wm;
                                                        result = p
                                                            .on_watermark(Timestamp(wm), &mut out)
                                                            .await;
                                                        if result.is_err() {
                                                            break;
                                                        }
                                                    }
                                                }
                                                continue;
                                            }
                                        }
                                    }
                                    _ => inputs.next().await,
                                };
                                batch_start = Instant::now();
                                n
                            }
                        };
                        let Some((edge, port, packet)) = next else {
                            break;
                        };
                        received += 1;
                        let input = if by_edge { edge } else { port };
                        result = p.on_message(input, packet, &mut out).await;
                        if result.is_err() {
                            break;
                        }
                    }
                    busy += batch_start.elapsed();
                    drop(inputs);
                    if result.is_ok() {
                        let t0 = Instant::now();
                        result = p.on_finish(&mut out).await;
                        busy += t0.elapsed();
                    }
                    counters.received.fetch_add(received, Ordering::Relaxed);
                    counters.add_busy(busy);
                    result
                }
                .boxed()
            }
        };
        let stop = stop.clone();
        handles.push(tokio::spawn(async move {
            let result = AssertUnwindSafe(task).catch_unwind().await;
            let failure = match result {
                Ok(Ok(())) => None,
                Ok(Err(e)) => Some(NodeFailure {
                    node: id.clone(),
                    operator: operator.clone(),
                    error: e.message,
                    panicked: false,
                }),
                Err(panic) => Some(NodeFailure {
                    node: id.clone(),
                    operator: operator.clone(),
                    error: panic_message(&panic),
                    panicked: true,
                }),
            };
            if let Some(f) = &failure {
                tracing::error!(node = %f.node, "node failed: {}", f.error);
                stop.stop();
            }
            failure
        }));
    }

    let mut failures = Vec::new();
    for h in handles {
        match h.await {
            Ok(Some(f)) => failures.push(f),
            Ok(None) => {}
            Err(e) => failures.push(NodeFailure {
                node: "?".into(),
                operator: "?".into(),
                error: e.to_string(),
                panicked: e.is_panic(),
            }),
        }
    }
    let wall = started.elapsed();

    RunReport {
        graph: plan.name,
        wall_s: wall.as_secs_f64(),
        stopped: stop.is_stopped() && failures.is_empty(),
        nodes: node_counters
            .into_iter()
            .map(|(id, op, c)| NodeReport::from_counters(id, op, &c))
            .collect(),
        edges: edge_counters
            .into_iter()
            .map(|(from, to, ty, policy, capacity, c)| {
                EdgeReport::from_counters(from, to, ty, policy, capacity, &c)
            })
            .collect(),
        failures,
    }
}

fn panic_message(p: &Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        format!("panicked: {s}")
    } else if let Some(s) = p.downcast_ref::<String>() {
        format!("panicked: {s}")
    } else {
        "panicked".to_string()
    }
}

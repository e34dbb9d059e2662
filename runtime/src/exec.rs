//! Running a [`Plan`]: one tokio task per node, bounded queues between them, sensor-time merge
//! of inputs, end-of-stream propagation, stop on error, panic or Ctrl-C, and metrics.

use crate::channel::{
    edge, EdgeCounters, EdgeLinks, EdgeReceiver, Merge, NodeWait, TryRecv, ANY_INPUT,
};
use crate::clock::Clock;
use crate::error::OpError;
use crate::graph::Plan;
use crate::io::{Outputs, Progress, SourceContext, StopSignal};
use crate::message::Packet;
use crate::metrics::{EdgeMetrics, EdgeReport, NodeCounters, NodeFailure, NodeReport, RunReport};
use crate::operator::{InputEdge, NodeImpl, NodeInfo};
use crate::ports::Received;
use crate::time::Timestamp;
use crate::watchdog::{Watched, WatchedEdge};
use futures::FutureExt;
use std::panic::AssertUnwindSafe;
use std::sync::atomic::{fence, AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;
use tokio::sync::Notify;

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
    /// The queues holding a message the merge waits to take may spill past their capacity
    /// (see [`crate::channel`]'s overflow) while the merge waits on another input.
    spilling: bool,
    /// What the node waits on, for the watchdog.
    wait: Arc<NodeWait>,
}

impl Inputs {
    fn new(queues: Vec<InQueue>, link: &EdgeLinks, merge: Merge, watermarks: bool) -> Self {
        let merging = queues.iter().filter(|q| !q.feedback).count() > 1 || watermarks;
        Inputs {
            queues,
            notify: link.consumer.clone(),
            waiting: link.consumer_waiting.clone(),
            merge,
            cursor: 0,
            merging,
            spilling: false,
            wait: link.wait.clone(),
        }
    }

    /// The inputs the merge waits on now, for the watchdog (see [`NodeWait::inputs`]): those
    /// that keep the earliest message from going, or any input while none holds one.
    fn waited_inputs(&self) -> u64 {
        let earliest = (self.queues.iter().enumerate())
            .filter_map(|(i, q)| q.head.as_ref().map(|h| (h.time.0, i)))
            .min();
        let Some((t, i)) = earliest.filter(|_| self.merge == Merge::Time) else {
            return ANY_INPUT;
        };
        let mut mask = 0;
        for (j, q) in self.queues.iter().enumerate() {
            let holds_back = !q.feedback
                && q.head.is_none()
                && !q.closed
                && (q.watermark < t || (q.watermark == t && j <= i));
            if holds_back {
                if j >= 63 {
                    // Too many inputs to name: "any" only ever makes a node less stuck.
                    return ANY_INPUT;
                }
                mask |= 1 << j;
            }
        }
        mask
    }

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

    /// Whether the messages come out in time order (one input, or a time-ordered merge): then a
    /// message's time is itself progress.
    fn in_time_order(&self) -> bool {
        self.merge == Merge::Time || self.queues.len() == 1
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
        self.stop_spilling();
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
                self.stop_spilling();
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
                self.stop_spilling();
                let q = &mut self.queues[i];
                if let Some(p) = q.head.take() {
                    return Some((i, q.port, p));
                }
            }
            self.start_spilling();
            {
                // Cleared however the wait ends (a node's timer may cancel it).
                let _waiting = self.wait.waiting_for(self.waited_inputs());
                self.notify.notified().await;
            }
            self.waiting.store(false, Ordering::Relaxed);
        }
    }

    /// The merge waits on an input while others hold messages: the producers may go on past
    /// their queues' capacity, so none of them waits for this node while it waits for another.
    fn start_spilling(&mut self) {
        // Still spilling unless a producer ended it (a message into an empty queue).
        let still = self.spilling && self.queues.first().is_some_and(|q| q.rx.spill_allowed());
        if self.merge != Merge::Time {
            return;
        }
        if still {
            // A producer that saw the flag cleared for a moment may have gone to wait.
            for q in self.queues.iter().filter(|q| q.rx.producer_waits()) {
                q.rx.wake_producer();
            }
            return;
        }
        // Every queue may spill: one that is empty now may fill while the merge waits, and
        // its producer must not wait either (the inputs waited on are empty, so they do not).
        let Some(first) = self.queues.first() else {
            return;
        };
        if !self.queues.iter().any(|q| q.head.is_some()) {
            return;
        }
        // The flag is shared by the inputs: set once, then every producer woken, so that
        // whichever comes last (this store or a producer's clearing) is seen by all.
        first.rx.allow_spill(true);
        for q in &self.queues {
            q.rx.wake_producer();
        }
        self.spilling = true;
    }

    fn stop_spilling(&mut self) {
        if self.spilling {
            if let Some(first) = self.queues.first() {
                first.rx.allow_spill(false);
            }
            self.spilling = false;
        }
    }
}

/// Options of one run.
#[derive(Clone, Default)]
pub struct RunOptions {
    /// Where sources that know their length show their progress (None: nowhere).
    pub progress: Option<Arc<dyn Progress>>,
    /// Stop signal (Ctrl-C); a new one is made when None.
    pub stop: Option<StopSignal>,
}

/// Runs the plan to completion: until every node has finished, after end of stream, a stop, or
/// a failure (which stops the sources and lets the rest drain).
pub async fn run(mut plan: Plan, opts: RunOptions) -> RunReport {
    let stop = opts.stop.clone().unwrap_or_default();
    let started = Instant::now();
    let failures = prepare(&mut plan, &stop).await;
    if !failures.is_empty() {
        for f in &failures {
            tracing::error!(node = %f.node, "node failed to start: {}", f.error);
        }
        return RunReport {
            graph: plan.name,
            wall_s: started.elapsed().as_secs_f64(),
            peak_rss_mib: crate::metrics::peak_rss_mib(),
            stopped: false,
            nodes: Vec::new(),
            edges: Vec::new(),
            failures,
        };
    }
    // The clock starts once every node is ready.
    let clock = Clock::new(plan.clock);
    let Wiring {
        mut senders,
        mut receivers,
        infos,
        live,
        links,
        edges,
        watched,
    } = wire(&plan);
    let node_counters: Vec<(String, &'static str, Arc<NodeCounters>)> = (plan.nodes.iter())
        .map(|nd| {
            (
                nd.id.clone(),
                nd.spec.name,
                Arc::new(NodeCounters::default()),
            )
        })
        .collect();
    // Every counter exists before any node runs, so a node reading them sees them all.
    live.fill(node_counters.clone(), edges.clone());
    let mut handles = Vec::new();
    let nodes_and_counters = plan.nodes.into_iter().zip(node_counters.iter());
    for ((nd, (_, _, counters)), (link, info)) in
        nodes_and_counters.zip(links.into_iter().zip(infos))
    {
        let counters = counters.clone();
        let outputs = Outputs::new(
            senders.next().unwrap_or_default(),
            nd.outputs.iter().map(|p| p.name).collect(),
            counters.clone(),
            link.watermark.clone(),
        );
        let id = nd.id.clone();
        let operator = nd.spec.name.to_string();
        // Every node has its (possibly empty) list of input queues, in node order.
        let queues = receivers.next().unwrap_or_default();
        let task = match nd.imp {
            NodeImpl::Source(src) => {
                let ctx = SourceContext::new(
                    outputs,
                    clock.clone(),
                    nd.rate,
                    stop.clone(),
                    id.clone(),
                    opts.progress.clone(),
                );
                source_task(src, ctx, counters)
            }
            NodeImpl::Process(p) => {
                let input_names = nd.spec.inputs.iter().map(|p| p.name).collect();
                let inputs = Inputs::new(queues, &link, nd.merge, p.watermark_interval().is_some());
                process_task(p, inputs, input_names, outputs, info, counters)
            }
        };
        let handle = spawn_node(task, id.clone(), operator.clone(), stop.clone());
        handles.push((id, operator, handle));
    }
    // The watchdog ends a run whose nodes wait on each other for good (see crate::watchdog).
    let deadlock = Arc::new(std::sync::Mutex::new(None));
    let watchdog = {
        let (stop, deadlock) = (stop.clone(), deadlock.clone());
        tokio::spawn(async move {
            let diagnostic = watched.watch().await;
            tracing::error!("{diagnostic}");
            *deadlock.lock().unwrap_or_else(|e| e.into_inner()) = Some(diagnostic);
            stop.abort();
        })
    };
    let mut failures = join_nodes(handles, &stop).await;
    watchdog.abort();
    let _ = watchdog.await;
    if let Some(d) = deadlock.lock().unwrap_or_else(|e| e.into_inner()).take() {
        for f in &mut failures {
            f.error = "ended by the deadlock below, without draining".into();
        }
        failures.push(NodeFailure {
            node: "(graph)".into(),
            operator: "deadlock".into(),
            error: d,
            panicked: false,
        });
    }
    RunReport {
        graph: plan.name,
        wall_s: started.elapsed().as_secs_f64(),
        peak_rss_mib: crate::metrics::peak_rss_mib(),
        stopped: stop.is_stopped() && failures.is_empty(),
        nodes: node_counters
            .into_iter()
            .map(|(id, op, c)| NodeReport::from_counters(id, op, &c))
            .collect(),
        edges: edges
            .into_iter()
            .map(|(from, to, ty, policy, capacity, c)| {
                EdgeReport::from_counters(from, to, ty, policy, capacity, &c)
            })
            .collect(),
        failures,
    }
}

/// Waits for every node's task; after an abort, cancels the ones still running (their
/// counters are published as their outputs are dropped) and reports each as aborted.
async fn join_nodes(
    handles: Vec<(String, String, tokio::task::JoinHandle<Option<NodeFailure>>)>,
    stop: &StopSignal,
) -> Vec<NodeFailure> {
    let mut failures = Vec::new();
    let mut handles = handles.into_iter();
    for (node, operator, mut h) in handles.by_ref() {
        let joined = tokio::select! {
            r = &mut h => Some(r),
            _ = stop.aborted() => None,
        };
        match joined {
            Some(Ok(Some(f))) => failures.push(f),
            Some(Ok(None)) => {}
            Some(Err(e)) => failures.push(NodeFailure {
                node,
                operator,
                error: e.to_string(),
                panicked: e.is_panic(),
            }),
            None => {
                cancel(h).await;
                failures.push(aborted(node, operator));
                break;
            }
        }
    }
    for (node, operator, h) in handles {
        if h.is_finished() {
            if let Ok(Some(f)) = h.await {
                failures.push(f);
            }
        } else {
            cancel(h).await;
            failures.push(aborted(node, operator));
        }
    }
    failures
}

/// Cancels a node's task and gives it a moment to be dropped, so that what it counted is in
/// the report; a task stuck in a computation that never yields is left behind.
async fn cancel(h: tokio::task::JoinHandle<Option<NodeFailure>>) {
    h.abort();
    let _ = tokio::time::timeout(std::time::Duration::from_millis(500), h).await;
}

fn aborted(node: String, operator: String) -> NodeFailure {
    NodeFailure {
        node,
        operator,
        error: "aborted (a second Ctrl-C): ended without draining".into(),
        panicked: false,
    }
}

/// Calls every node's `prepare` (bridges open their links), all at once.
async fn prepare(plan: &mut Plan, stop: &StopSignal) -> Vec<NodeFailure> {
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
    prepared.into_iter().flatten().collect()
}

/// The queues of a plan: each node's output senders and input queues, in node order.
struct Wiring {
    senders: std::vec::IntoIter<Vec<Vec<crate::channel::EdgeSender>>>,
    receivers: std::vec::IntoIter<Vec<InQueue>>,
    infos: Vec<NodeInfo>,
    live: crate::metrics::LiveMetrics,
    links: Vec<EdgeLinks>,
    edges: Vec<EdgeMetrics>,
    watched: Watched,
}

/// Makes one bounded queue per edge.
fn wire(plan: &Plan) -> Wiring {
    let n = plan.nodes.len();
    let links: Vec<EdgeLinks> = (0..n).map(|_| EdgeLinks::default()).collect();
    let mut senders: Vec<Vec<Vec<_>>> = (plan.nodes.iter())
        .map(|nd| (0..nd.outputs.len()).map(|_| Vec::new()).collect())
        .collect();
    let mut receivers: Vec<Vec<InQueue>> = (0..n).map(|_| Vec::new()).collect();
    let mut edges = Vec::new();
    let mut watched = Watched {
        nodes: (plan.nodes.iter().zip(&links))
            .map(|(nd, l)| (nd.id.clone(), l.wait.clone()))
            .collect(),
        edges: Vec::new(),
        inputs: vec![Vec::new(); n],
    };
    let live = crate::metrics::LiveMetrics::default();
    let mut infos: Vec<NodeInfo> = (plan.nodes.iter())
        .map(|nd| NodeInfo {
            id: nd.id.clone(),
            inputs: Vec::new(),
            metrics: live.clone(),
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
            wait: links[e.from.0].wait.clone(),
            may_spill: links[e.to.0].may_spill.clone(),
            id: edges.len(),
        };
        let (tx, rx) = edge(e.capacity, e.policy, l, counters.clone());
        let (from, to) = plan.edge_names(e);
        watched.edges.push(WatchedEdge {
            from_node: e.from.0,
            to_node: e.to.0,
            from,
            to,
            capacity: e.capacity,
            probe: tx.probe(),
        });
        watched.inputs[e.to.0].push(edges.len());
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
        edges.push((from, to, plan.edge_type(e), e.policy, e.capacity, counters));
    }
    Wiring {
        senders: senders.into_iter(),
        receivers: receivers.into_iter(),
        infos,
        live,
        links,
        edges,
        watched,
    }
}

type Task = futures::future::BoxFuture<'static, Result<(), OpError>>;

/// A source's task: run it, then count its busy time (time spent pacing excepted).
fn source_task(
    mut src: Box<dyn crate::operator::Source>,
    mut ctx: SourceContext,
    counters: Arc<NodeCounters>,
) -> Task {
    async move {
        let t0 = Instant::now();
        let r = src.run(&mut ctx).await;
        counters.add_busy(t0.elapsed().saturating_sub(ctx.paced));
        ctx.finish_progress();
        r
    }
    .boxed()
}

/// A transform's or sink's task: its inputs merged, message by message, then `on_finish`.
fn process_task(
    mut p: Box<dyn crate::operator::Process>,
    mut inputs: Inputs,
    input_names: Vec<&'static str>,
    mut out: Outputs,
    info: NodeInfo,
    counters: Arc<NodeCounters>,
) -> Task {
    async move {
        p.on_start(&info).await?;
        let mut clock = BusyClock::start();
        let mut received = 0u64;
        let mut result = Ok(());
        let mut waiter = Waiter::new(p.watermark_interval(), p.wants_idle());
        loop {
            let next = match inputs.try_next() {
                Some(n) => Some(n),
                None => match waiter
                    .wait(&mut inputs, &mut *p, &mut out, &mut clock)
                    .await
                {
                    Ok(n) => n,
                    Err(e) => {
                        result = Err(e);
                        break;
                    }
                },
            };
            let Some((edge, port, packet)) = next else {
                break;
            };
            if inputs.in_time_order() {
                waiter.delivered(packet.time.0);
            }
            received += 1;
            let msg = Received::new(packet, input_names[port], edge);
            result = p.on_message(msg, &mut out).await;
            if result.is_err() {
                break;
            }
        }
        clock.pause();
        drop(inputs);
        if result.is_ok() {
            clock.resume();
            result = p.on_finish(&mut out).await;
            clock.pause();
        }
        counters.received.fetch_add(received, Ordering::Relaxed);
        counters.add_busy(clock.busy);
        result
    }
    .boxed()
}

/// Busy time of a node: read when it wakes and when it goes back to waiting, not per message
/// (back-to-back messages are one busy stretch).
struct BusyClock {
    busy: std::time::Duration,
    since: Instant,
}

impl BusyClock {
    fn start() -> Self {
        BusyClock {
            busy: std::time::Duration::ZERO,
            since: Instant::now(),
        }
    }
    fn pause(&mut self) {
        self.busy += self.since.elapsed();
    }
    fn resume(&mut self) {
        self.since = Instant::now();
    }
}

/// How a node waits while its inputs are empty: `on_idle` first where it asks for it, and a
/// timer for its watermarks where it has an interval (one timer for the node's life, re-armed
/// when it fires: a new timer per wait would wake the timer driver once per message).
struct Waiter {
    tick: Option<(std::time::Duration, std::pin::Pin<Box<tokio::time::Sleep>>)>,
    idle: bool,
    forwarded: i64,
}

impl Waiter {
    fn new(tick: Option<std::time::Duration>, idle: bool) -> Self {
        Waiter {
            tick: tick.map(|every| (every, Box::pin(tokio::time::sleep(every)))),
            idle,
            forwarded: i64::MIN,
        }
    }

    /// A message at `time` was delivered in time order: a watermark not past it says nothing
    /// new and is not passed on.
    fn delivered(&mut self, time: i64) {
        self.forwarded = self.forwarded.max(time);
    }

    /// Waits for the next message (None at end of stream), passing watermarks on meanwhile.
    async fn wait(
        &mut self,
        inputs: &mut Inputs,
        p: &mut dyn crate::operator::Process,
        out: &mut Outputs,
        clock: &mut BusyClock,
    ) -> Result<Option<(usize, usize, Packet)>, OpError> {
        if self.idle {
            p.on_idle(out).await?;
        }
        clock.pause();
        let Some((every, ticker)) = self.tick.as_mut() else {
            let n = inputs.next().await;
            clock.resume();
            return Ok(n);
        };
        loop {
            tokio::select! {
                n = inputs.next() => {
                    clock.resume();
                    return Ok(n);
                }
                _ = ticker.as_mut() => {
                    ticker.as_mut().reset(tokio::time::Instant::now() + *every);
                    clock.resume();
                    if let Some(wm) = inputs.idle_watermark() {
                        if wm > self.forwarded {
                            self.forwarded = wm;
                            p.on_watermark(Timestamp(wm), out).await?;
                        }
                    }
                    if self.idle {
                        p.on_idle(out).await?;
                    }
                    clock.pause();
                }
            }
        }
    }
}

/// Spawns a node's task; a failure or panic stops the graph's sources.
fn spawn_node(
    task: Task,
    id: String,
    operator: String,
    stop: StopSignal,
) -> tokio::task::JoinHandle<Option<NodeFailure>> {
    tokio::spawn(async move {
        let result = AssertUnwindSafe(task).catch_unwind().await;
        let failure = match result {
            Ok(Ok(())) => None,
            Ok(Err(e)) => Some(NodeFailure {
                node: id,
                operator,
                error: e.message,
                panicked: false,
            }),
            Err(panic) => Some(NodeFailure {
                node: id,
                operator,
                error: panic_message(&panic),
                panicked: true,
            }),
        };
        if let Some(f) = &failure {
            tracing::error!(node = %f.node, "node failed: {}", f.error);
            stop.stop();
        }
        failure
    })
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

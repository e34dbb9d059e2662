//! What a running operator sees of the engine: its outputs, the stop signal, and for a source
//! the clock and the progress display.

use crate::channel::EdgeSender;
use crate::clock::{Clock, Rate};
use crate::message::{Message, Packet};
use crate::metrics::NodeCounters;
use crate::ports::{same_name, Out};
use crate::time::Timestamp;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::Arc;
use std::time::Instant;
use tokio::sync::Notify;

/// Asks sources to stop (the graph then drains), or the run to end at once (`abort`). Cheap
/// to clone.
#[derive(Clone, Default)]
pub struct StopSignal {
    inner: Arc<(AtomicBool, Notify)>,
    abort: Arc<(AtomicBool, Notify)>,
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
        wait_flag(&self.inner).await
    }

    /// Ends the run without draining: the engine stops waiting for its nodes, cancels them
    /// and reports what was counted so far (a second Ctrl-C).
    pub fn abort(&self) {
        self.stop();
        self.abort.0.store(true, Ordering::SeqCst);
        self.abort.1.notify_waiters();
    }

    pub fn is_aborted(&self) -> bool {
        self.abort.0.load(Ordering::SeqCst)
    }

    /// Completes once [`StopSignal::abort`] has been called.
    pub async fn aborted(&self) {
        wait_flag(&self.abort).await
    }
}

async fn wait_flag(flag: &(AtomicBool, Notify)) {
    loop {
        let notified = flag.1.notified();
        tokio::pin!(notified);
        notified.as_mut().enable();
        if flag.0.load(Ordering::SeqCst) {
            return;
        }
        notified.await;
    }
}

/// Shows the progress of sources that know their length. The engine knows no display: the
/// front end provides one (the command line draws bars on a terminal) through
/// [`crate::RunOptions::progress`].
pub trait Progress: Send + Sync {
    /// Source `node` will emit `len` items.
    fn start(&self, node: &str, len: u64) -> Box<dyn ProgressItem>;
}

/// The progress of one source.
pub trait ProgressItem: Send + Sync {
    /// The source now expects `len` items in all.
    fn set_length(&self, len: u64);
    /// `n` more items are done.
    fn advance(&self, n: u64);
    /// The source has ended.
    fn finish(&self);
}

/// The output ports of a running node.
pub struct Outputs {
    ports: Vec<Vec<EdgeSender>>,
    /// The output ports' names, in declaration order (`ports[i]` is `names[i]`).
    names: Vec<&'static str>,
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

/// An output port found by name at run time (outputs chosen by configuration, such as a
/// replay source's channels). Declared ports are addressed by their [`Out`] handle instead.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PortId(usize);

impl Outputs {
    pub(crate) fn new(
        ports: Vec<Vec<EdgeSender>>,
        names: Vec<&'static str>,
        counters: Arc<NodeCounters>,
        watermark: Arc<AtomicI64>,
    ) -> Self {
        Outputs {
            ports,
            names,
            counters,
            watermark,
            out_of_order: 0,
            sent: 0,
            unconnected: 0,
            discarded: 0,
            link_lost: 0,
            blocked_ns: 0,
        }
    }

    fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| same_name(n, name))
    }

    /// Sends `value` on `port` to every connected input. Waits where a `block` edge is full.
    pub async fn send<T: Message>(&mut self, port: &Out<T>, time: Timestamp, value: T) {
        self.forward(port, Packet::new(time, value)).await;
    }

    /// Sends a value already shared (no copy).
    pub async fn send_arc<T: Message>(&mut self, port: &Out<T>, time: Timestamp, value: Arc<T>) {
        self.forward(port, Packet::from_arc(time, value)).await;
    }

    /// Sends a packet as it is (generic operators pass on what they received).
    pub async fn forward<T>(&mut self, port: &Out<T>, packet: Packet) {
        let i = self.index(port.name);
        debug_assert!(i.is_some(), "output `{}` is not declared", port.name);
        self.send_index(i, packet).await;
    }

    /// The output named `name`, among the node's outputs (declared or chosen by configuration).
    pub fn port(&self, name: &str) -> Option<PortId> {
        self.index(name).map(PortId)
    }

    /// Sends on an output found by [`Outputs::port`].
    pub async fn send_packet(&mut self, port: PortId, packet: Packet) {
        self.send_index(Some(port.0), packet).await;
    }

    /// Sends `packet` to every input connected to output `port` (the same `Arc` to each).
    async fn send_index(&mut self, port: Option<usize>, packet: Packet) {
        self.sent += 1;
        // Sensor time only moves forward across a node's outputs; a node that sends an
        // earlier message than it already sent is counted (merges downstream rely on it).
        let wm = self.watermark.load(Ordering::Relaxed);
        if packet.time.0 > wm {
            self.watermark.store(packet.time.0, Ordering::Release);
        } else if packet.time.0 < wm {
            self.out_of_order += 1;
        }
        let Some(senders) = port.and_then(|i| self.ports.get_mut(i)) else {
            self.unconnected += 1;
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
    pub fn is_connected<T>(&self, port: &Out<T>) -> bool {
        self.index(port.name)
            .is_some_and(|i| self.ports.get(i).is_some_and(|p| !p.is_empty()))
    }
}

/// Sends on one edge; returns the nanoseconds spent waiting for room. A send that made the
/// edge drop a message (its consumer is behind) yields to the scheduler: a producer that never
/// waits would otherwise keep its worker thread, and the consumer it wakes would rarely run
/// (a dropping edge then delivered a handful of millions).
async fn send_one(s: &mut EdgeSender, packet: Packet) -> u64 {
    let dropped = s.dropped();
    match s.try_send(packet) {
        Ok(()) => {
            if s.dropped() > dropped {
                tokio::task::yield_now().await;
            }
            0
        }
        Err(packet) => {
            let t0 = Instant::now();
            s.send(packet).await;
            t0.elapsed().as_nanos() as u64
        }
    }
}

/// What a source sees while it runs.
pub struct SourceContext {
    pub out: Outputs,
    pub clock: Clock,
    pub rate: Rate,
    pub stop: StopSignal,
    pub node: String,
    pub(crate) progress: Option<Arc<dyn Progress>>,
    pub(crate) bar: Option<Box<dyn ProgressItem>>,
    /// Time spent waiting for sensor time to come due (not busy).
    pub(crate) paced: std::time::Duration,
}

impl SourceContext {
    pub(crate) fn new(
        out: Outputs,
        clock: Clock,
        rate: Rate,
        stop: StopSignal,
        node: String,
        progress: Option<Arc<dyn Progress>>,
    ) -> Self {
        SourceContext {
            out,
            clock,
            rate,
            stop,
            node,
            progress,
            bar: None,
            paced: std::time::Duration::ZERO,
        }
    }

    /// Waits until sensor time `t` is due by the clock and this source's rate. Returns false when
    /// the graph is stopping (the source should return).
    pub async fn pace(&mut self, t: Timestamp) -> bool {
        if self.stop.is_stopped() {
            return false;
        }
        if self.rate == Rate::Max {
            return true;
        }
        let t0 = std::time::Instant::now();
        let wait = self.clock.wait_until(t, self.rate);
        let due = tokio::select! {
            _ = wait => true,
            _ = self.stop.wait() => false,
        };
        self.paced += t0.elapsed();
        due
    }

    /// Announces how many items the source will emit (drives the progress bar).
    pub fn set_length(&mut self, len: u64) {
        match (&self.bar, &self.progress) {
            (Some(bar), _) => bar.set_length(len),
            (None, Some(p)) => self.bar = Some(p.start(&self.node, len)),
            (None, None) => {}
        }
    }

    /// Advances the progress bar by `n` items.
    pub fn advance(&mut self, n: u64) {
        if let Some(bar) = &self.bar {
            bar.advance(n);
        }
    }

    /// Ends the progress bar (the engine calls it when the source returns).
    pub(crate) fn finish_progress(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish();
        }
    }
}

//! Bounded single-producer single-consumer edge queues with a drop policy.
//!
//! Every edge has its own queue (fan-out clones the `Arc` into each). Under `block` a full queue
//! makes the producer wait; under `drop_oldest` and `latest` the oldest message is evicted and
//! counted. A consumer that stops early (a failed node) makes further sends count as undelivered.
//! For every edge: `sent = delivered + dropped + undelivered` once the run is over.
//!
//! The queue is a lock-free bounded ring (`crossbeam_queue::ArrayQueue`, whose `force_push`
//! evicts the oldest element atomically); each end keeps its own counts and publishes them when
//! it is dropped, so the hot path touches no shared counters.

use crate::message::Packet;
use crossbeam_queue::ArrayQueue;
use serde::Serialize;
use std::sync::atomic::{fence, AtomicBool, AtomicI64, AtomicU64, AtomicUsize, Ordering::*};
use std::sync::Arc;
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

/// What a full queue does with a new message.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Policy {
    /// The producer waits: true backpressure, nothing is lost.
    Block,
    /// The oldest queued message is dropped (and counted).
    DropOldest,
    /// Only the newest message is kept (capacity 1, older ones dropped and counted).
    Latest,
}

/// Counters of one edge, complete once both ends are dropped.
#[derive(Debug, Default)]
pub struct EdgeCounters {
    pub sent: AtomicU64,
    pub delivered: AtomicU64,
    pub dropped: AtomicU64,
    pub undelivered: AtomicU64,
    pub peak_depth: AtomicU64,
    /// Messages that went to the overflow (see [`Shared::overflow`]), and its largest length.
    pub spilled: AtomicU64,
    pub peak_overflow: AtomicU64,
}

/// The most messages an edge's overflow holds; past it the producer waits again (and the
/// graph is told why, see docs/graph-format.md, fan-in, and docs/reliability.md).
pub const MAX_OVERFLOW: usize = 100_000;

struct Shared {
    queue: ArrayQueue<Packet>,
    policy: Policy,
    producer_done: AtomicBool,
    consumer_gone: AtomicBool,
    /// Set by a producer about to wait for room; the consumer wakes it after a pop.
    producer_waiting: AtomicBool,
    /// Wakes the consuming node (shared by all its input queues).
    consumer: Arc<Notify>,
    /// Set while the consuming node waits; every push then wakes it (its merge may be waiting
    /// on this producer's watermark rather than on this queue).
    consumer_waiting: Arc<AtomicBool>,
    /// Sensor time up to which the producing node has sent (on any output): nothing it sends
    /// later is earlier. Shared by all edges of that node.
    watermark: Arc<AtomicI64>,
    /// Wakes a producer waiting for room.
    space: Notify,
    counters: Arc<EdgeCounters>,
    /// Where a `block` edge's messages go while its queue is full and its consumer's
    /// time-ordered merge waits on another input: without it the producer would wait for a
    /// consumer that waits for another producer, which may wait for this one (a source whose
    /// outputs meet again after one path holds messages back). Only the producer adds to it,
    /// only the consumer takes from it, and the consumer takes from the queue first: while it
    /// holds anything, new messages go behind them, so the edge stays first in, first out.
    overflow: std::sync::Mutex<std::collections::VecDeque<Packet>>,
    overflow_len: std::sync::atomic::AtomicUsize,
    /// Set by the consumer while its merge waits on another input (shared by all its input
    /// edges); cleared by the consumer when it takes a message, and by any producer whose
    /// message lands in an empty queue (that message may be what the merge waits for: it is
    /// runnable now, so spilling on while it waits to be scheduled would only grow the
    /// overflows).
    may_spill: Arc<AtomicBool>,
    /// The producing node's wait state (for [`crate::watchdog`]) and this edge's index in the
    /// plan.
    producer_wait: Arc<NodeWait>,
    id: usize,
}

impl Drop for Shared {
    fn drop(&mut self) {
        // Whatever neither end took (a send racing a failed consumer's exit).
        let left = self.queue.len() + self.overflow_len.load(Relaxed);
        self.counters.undelivered.fetch_add(left as u64, Relaxed);
    }
}

/// Producing end of an edge.
pub struct EdgeSender {
    shared: Arc<Shared>,
    sent: u64,
    dropped: u64,
    undelivered: u64,
    peak: usize,
}

/// Consuming end of an edge.
pub struct EdgeReceiver {
    shared: Arc<Shared>,
    delivered: u64,
}

/// Result of a non-blocking receive.
pub enum TryRecv {
    Item(Packet),
    Empty,
    Closed,
}

/// Bit of [`NodeWait::inputs`]: the node waits for any of its open inputs (all are empty).
pub const ANY_INPUT: u64 = 1 << 63;

/// What a node is waiting on, for the watchdog ([`crate::watchdog`]). Written only when the node is about to sleep
/// and when it wakes.
#[derive(Default, Debug)]
pub struct NodeWait {
    /// The output edge (its index in the plan, plus 1) the node waits for room on; 0: none.
    pub sending: AtomicUsize,
    /// The inputs (bit `k`: the node's `k`-th input queue) its merge waits on, or
    /// [`ANY_INPUT`]; 0 while it does not wait for input.
    pub inputs: AtomicU64,
    /// Times the node came out of a wait: one whose count moves is not stuck.
    pub wakes: AtomicU64,
}

impl NodeWait {
    /// The node is about to sleep until its merge can take a message (`inputs`, see
    /// [`NodeWait::inputs`]); the wait is over when the guard is dropped.
    pub fn waiting_for(&self, inputs: u64) -> WaitGuard<'_> {
        self.inputs.store(inputs, Relaxed);
        WaitGuard(self)
    }

    /// The node is about to sleep until edge `edge` has room.
    pub fn waiting_for_room(&self, edge: usize) -> WaitGuard<'_> {
        self.sending.store(edge + 1, Relaxed);
        WaitGuard(self)
    }
}

/// A wait in progress; dropping it (the node woke, or the wait was cancelled) clears it.
pub struct WaitGuard<'a>(&'a NodeWait);

impl Drop for WaitGuard<'_> {
    fn drop(&mut self) {
        self.0.sending.store(0, Relaxed);
        self.0.inputs.store(0, Relaxed);
        self.0.wakes.fetch_add(1, Relaxed);
    }
}

/// The waking and time-progress state an edge shares with its two nodes.
#[derive(Clone, Default)]
pub struct EdgeLinks {
    /// Notifier of the consuming node.
    pub consumer: Arc<Notify>,
    /// The consuming node's "I am waiting" flag.
    pub consumer_waiting: Arc<AtomicBool>,
    /// The producing node's watermark.
    pub watermark: Arc<AtomicI64>,
    /// The producing node's wait state, for [`crate::watchdog`].
    pub wait: Arc<NodeWait>,
    /// The consuming node's permission to spill (see `Shared::may_spill`).
    pub may_spill: Arc<AtomicBool>,
    /// The edge's index in the plan (on a node's own links: unused).
    pub id: usize,
}

/// The watchdog's read-only view of an edge; it does not keep the queue alive.
pub struct EdgeProbe(std::sync::Weak<Shared>);

impl EdgeProbe {
    /// Whether either end has gone (no one waits on it any more).
    pub fn closed(&self) -> bool {
        self.0
            .upgrade()
            .is_none_or(|sh| sh.producer_done.load(Acquire) || sh.consumer_gone.load(Acquire))
    }

    /// Whether a producer waiting for room must go on waiting.
    pub fn full(&self, capacity: usize) -> bool {
        self.0.upgrade().is_some_and(|sh| {
            !sh.consumer_gone.load(Acquire) && sh.queue.len() >= capacity.min(sh.queue.capacity())
        })
    }

    /// Messages in the queue and in its overflow.
    pub fn depth(&self) -> (usize, usize) {
        self.0
            .upgrade()
            .map_or((0, 0), |sh| (sh.queue.len(), sh.overflow_len.load(Acquire)))
    }
}

/// A new edge queue between the nodes `links` name.
pub fn edge(
    capacity: usize,
    policy: Policy,
    links: EdgeLinks,
    counters: Arc<EdgeCounters>,
) -> (EdgeSender, EdgeReceiver) {
    let capacity = if policy == Policy::Latest {
        1
    } else {
        capacity.max(1)
    };
    let shared = Arc::new(Shared {
        queue: ArrayQueue::new(capacity),
        policy,
        producer_done: AtomicBool::new(false),
        consumer_gone: AtomicBool::new(false),
        producer_waiting: AtomicBool::new(false),
        consumer: links.consumer,
        consumer_waiting: links.consumer_waiting,
        watermark: links.watermark,
        space: Notify::new(),
        counters,
        overflow: Default::default(),
        overflow_len: Default::default(),
        may_spill: links.may_spill,
        producer_wait: links.wait,
        id: links.id,
    });
    (
        EdgeSender {
            shared: shared.clone(),
            sent: 0,
            dropped: 0,
            undelivered: 0,
            peak: 0,
        },
        EdgeReceiver {
            shared,
            delivered: 0,
        },
    )
}

impl EdgeSender {
    /// Sends without waiting if there is room (or the policy drops). Returns the packet back
    /// when the queue is full under `block`.
    pub fn try_send(&mut self, packet: Packet) -> Result<(), Packet> {
        let sh = &*self.shared;
        if sh.consumer_gone.load(Acquire) {
            self.sent += 1;
            self.undelivered += 1;
            return Ok(());
        }
        // Whether this message lands at the head of an empty edge (then the consumer may be
        // able to go on with it).
        let mut at_head = false;
        match sh.policy {
            Policy::Block if sh.overflow_len.load(Acquire) == 0 => {
                at_head = sh.queue.is_empty();
                if let Err(packet) = sh.queue.push(packet) {
                    at_head = false;
                    Self::spill(sh, packet)?;
                }
            }
            Policy::Block => Self::spill(sh, packet)?,
            Policy::DropOldest | Policy::Latest => {
                if sh.queue.force_push(packet).is_some() {
                    self.dropped += 1;
                }
            }
        }
        self.sent += 1;
        let depth = sh.queue.len();
        self.peak = self.peak.max(depth);
        if at_head && sh.may_spill.load(Relaxed) {
            sh.may_spill.store(false, Release);
        }
        // Wake the consumer on the first message of an empty queue, or whenever it is waiting
        // (it may wait on this producer's watermark). `Notify` keeps a permit if it is not
        // waiting yet.
        fence(SeqCst);
        if depth <= 1 || sh.consumer_waiting.load(Relaxed) {
            sh.consumer.notify_one();
        }
        Ok(())
    }

    /// Puts `packet` behind the overflow if the consumer lets it (its merge waits on another
    /// input), or behind a non-empty overflow while that drains; otherwise hands it back (the
    /// producer waits for room).
    fn spill(sh: &Shared, packet: Packet) -> Result<(), Packet> {
        let mut o = sh.overflow.lock().unwrap_or_else(|e| e.into_inner());
        let allowed = sh.may_spill.load(Acquire) && o.len() < MAX_OVERFLOW;
        if !allowed {
            // Nothing waits behind the overflow for room in the queue: room there may have
            // come since the producer looked.
            if o.is_empty() {
                return sh.queue.push(packet);
            }
            return Err(packet);
        }
        o.push_back(packet);
        sh.overflow_len.store(o.len(), Release);
        let c = &sh.counters;
        c.spilled.fetch_add(1, Relaxed);
        c.peak_overflow.fetch_max(o.len() as u64, Relaxed);
        Ok(())
    }

    /// Messages this edge has dropped so far (by its policy).
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Sends, waiting for room under `block`.
    pub async fn send(&mut self, mut packet: Packet) {
        loop {
            match self.try_send(packet) {
                Ok(()) => return,
                Err(p) => packet = p,
            }
            let sh = self.shared.clone();
            let notified = sh.space.notified();
            tokio::pin!(notified);
            notified.as_mut().enable();
            sh.producer_waiting.store(true, SeqCst);
            fence(SeqCst);
            // Room may have appeared before the flag was seen: try once more before sleeping.
            match self.try_send(packet) {
                Ok(()) => return,
                Err(p) => packet = p,
            }
            let _waiting = sh.producer_wait.waiting_for_room(sh.id);
            notified.await;
        }
    }

    /// The watchdog's view of this edge.
    pub fn probe(&self) -> EdgeProbe {
        EdgeProbe(Arc::downgrade(&self.shared))
    }
}

impl EdgeSender {
    /// Wakes the consumer if it is waiting: the producer's watermark moved without a message
    /// (see [`crate::io::Outputs::advance_to`]).
    pub fn nudge(&self) {
        fence(SeqCst);
        if self.shared.consumer_waiting.load(Relaxed) {
            self.shared.consumer.notify_one();
        }
    }
}

impl Drop for EdgeSender {
    fn drop(&mut self) {
        let c = &self.shared.counters;
        c.sent.fetch_add(self.sent, Relaxed);
        c.dropped.fetch_add(self.dropped, Relaxed);
        c.undelivered.fetch_add(self.undelivered, Relaxed);
        c.peak_depth.fetch_max(self.peak as u64, Relaxed);
        self.shared.producer_done.store(true, Release);
        self.shared.consumer.notify_one();
    }
}

impl EdgeReceiver {
    /// The producing node's watermark: it will send nothing earlier than this.
    pub fn watermark(&self) -> i64 {
        self.shared.watermark.load(Acquire)
    }

    /// Lets the producers of every input of this consumer spill past a full queue while its
    /// merge waits on another input (`true`), or ends that (`false`). The flag is shared by
    /// the consumer's inputs: set it once, then [`EdgeReceiver::wake_producer`] each input.
    /// (Set once per input instead, a producer that cleared it between two of those stores,
    /// and a producer that saw it cleared and went to wait, left it set with that producer
    /// asleep: the consumer then saw spilling allowed and woke no one, a deadlock under load.)
    pub fn allow_spill(&self, allow: bool) {
        self.shared.may_spill.store(allow, SeqCst);
    }

    /// Wakes this edge's producer if it waits for room (it may spill now). A wake it does not
    /// need is a retry, no more.
    pub fn wake_producer(&self) {
        self.shared.space.notify_one();
    }

    /// Whether this edge's producer has said it waits for room.
    pub fn producer_waits(&self) -> bool {
        self.shared.producer_waiting.load(SeqCst)
    }

    /// Whether the consumer's producers may spill now (a producer may have ended it).
    pub fn spill_allowed(&self) -> bool {
        self.shared.may_spill.load(Acquire)
    }

    fn pop(&self) -> Option<Packet> {
        let sh = &*self.shared;
        sh.queue.pop().or_else(|| {
            if sh.overflow_len.load(Acquire) == 0 {
                return None;
            }
            let mut o = sh.overflow.lock().unwrap_or_else(|e| e.into_inner());
            let p = o.pop_front();
            sh.overflow_len.store(o.len(), Release);
            p
        })
    }

    pub fn try_recv(&mut self) -> TryRecv {
        let sh = &*self.shared;
        let item = self.pop().or_else(|| {
            if sh.producer_done.load(Acquire) {
                // The producer may have pushed just before finishing.
                self.pop()
            } else {
                None
            }
        });
        match item {
            Some(p) => {
                self.delivered += 1;
                fence(SeqCst);
                if sh.producer_waiting.load(Relaxed) && sh.producer_waiting.swap(false, SeqCst) {
                    sh.space.notify_one();
                }
                TryRecv::Item(p)
            }
            None if sh.producer_done.load(Acquire) => TryRecv::Closed,
            None => TryRecv::Empty,
        }
    }
}

impl Drop for EdgeReceiver {
    fn drop(&mut self) {
        let sh = &*self.shared;
        sh.consumer_gone.store(true, SeqCst);
        let mut left = 0u64;
        while self.pop().is_some() {
            left += 1;
        }
        sh.counters.delivered.fetch_add(self.delivered, Relaxed);
        sh.counters.undelivered.fetch_add(left, Relaxed);
        sh.producer_waiting.store(false, SeqCst);
        sh.space.notify_one();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ops::Tick;
    use crate::time::Timestamp;

    fn packet(n: u64) -> Packet {
        Packet::new(
            Timestamp(n as i64),
            Tick {
                seq: n,
                pad: Vec::new(),
            },
        )
    }

    #[test]
    fn block_refuses_when_full_and_counts_balance() {
        let c = Arc::new(EdgeCounters::default());
        let (mut tx, mut rx) = edge(2, Policy::Block, EdgeLinks::default(), c.clone());
        assert!(tx.try_send(packet(0)).is_ok());
        assert!(tx.try_send(packet(1)).is_ok());
        assert!(tx.try_send(packet(2)).is_err(), "full under block");
        assert!(matches!(rx.try_recv(), TryRecv::Item(p) if p.time.0 == 0));
        assert!(tx.try_send(packet(2)).is_ok());
        drop(tx);
        let mut got = vec![];
        loop {
            match rx.try_recv() {
                TryRecv::Item(p) => got.push(p.time.0),
                TryRecv::Closed => break,
                TryRecv::Empty => panic!("closed queue reported empty"),
            }
        }
        assert_eq!(got, vec![1, 2]);
        drop(rx);
        assert_eq!(c.sent.load(Relaxed), 3);
        assert_eq!(c.delivered.load(Relaxed), 3);
        assert_eq!(c.peak_depth.load(Relaxed), 2);
    }

    #[test]
    fn drop_oldest_evicts_and_counts() {
        let c = Arc::new(EdgeCounters::default());
        let (mut tx, mut rx) = edge(3, Policy::DropOldest, EdgeLinks::default(), c.clone());
        for n in 0..10 {
            assert!(tx.try_send(packet(n)).is_ok());
        }
        let mut got = vec![];
        while let TryRecv::Item(p) = rx.try_recv() {
            got.push(p.time.0);
        }
        assert_eq!(got, vec![7, 8, 9], "the newest survive");
        drop((tx, rx));
        assert_eq!(c.dropped.load(Relaxed), 7);
        assert_eq!(
            c.sent.load(Relaxed),
            c.delivered.load(Relaxed) + c.dropped.load(Relaxed)
        );
    }

    #[test]
    fn sends_after_the_consumer_stopped_are_undelivered() {
        let c = Arc::new(EdgeCounters::default());
        let (mut tx, rx) = edge(4, Policy::Block, EdgeLinks::default(), c.clone());
        assert!(tx.try_send(packet(0)).is_ok());
        drop(rx);
        for n in 1..6 {
            assert!(
                tx.try_send(packet(n)).is_ok(),
                "never blocks on a gone consumer"
            );
        }
        drop(tx);
        assert_eq!(c.sent.load(Relaxed), 6);
        assert_eq!(c.undelivered.load(Relaxed), 6);
    }

    #[tokio::test]
    async fn a_blocked_sender_wakes_when_room_appears() {
        let c = Arc::new(EdgeCounters::default());
        let (mut tx, mut rx) = edge(1, Policy::Block, EdgeLinks::default(), c);
        tx.send(packet(0)).await;
        let t = tokio::spawn(async move {
            tx.send(packet(1)).await;
        });
        tokio::task::yield_now().await;
        assert!(matches!(rx.try_recv(), TryRecv::Item(_)));
        t.await.unwrap();
        assert!(matches!(rx.try_recv(), TryRecv::Item(p) if p.time.0 == 1));
    }
}

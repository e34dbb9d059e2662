//! Bounded single-producer single-consumer edge queues with a drop policy.
//!
//! Every edge has its own queue (fan-out clones the `Arc` into each). Under `block` a full queue
//! makes the producer wait; under `drop_oldest` and `latest` the oldest message is evicted and
//! counted. A consumer that stops early (a failed node) makes further sends count as undelivered.
//! For every edge: `sent = delivered + dropped + undelivered` once the run is over.

use crate::message::Packet;
use serde::Serialize;
use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::sync::{Arc, Mutex, MutexGuard};
use tokio::sync::Notify;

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

/// Counters of one edge.
#[derive(Debug, Default)]
pub struct EdgeCounters {
    pub sent: AtomicU64,
    pub delivered: AtomicU64,
    pub dropped: AtomicU64,
    pub undelivered: AtomicU64,
    pub peak_depth: AtomicU64,
}

struct State {
    buf: VecDeque<Packet>,
    producer_done: bool,
    consumer_gone: bool,
    peak: usize,
}

struct Shared {
    state: Mutex<State>,
    capacity: usize,
    policy: Policy,
    /// Wakes the consuming node (shared by all its input queues).
    consumer: Arc<Notify>,
    /// Wakes a producer waiting for room.
    space: Notify,
    counters: Arc<EdgeCounters>,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// Producing end of an edge.
pub struct EdgeSender {
    shared: Arc<Shared>,
}

/// Consuming end of an edge.
pub struct EdgeReceiver {
    shared: Arc<Shared>,
}

/// Result of a non-blocking receive.
pub enum TryRecv {
    Item(Packet),
    Empty,
    Closed,
}

/// A new edge queue; `consumer` is the notifier of the node that owns the receiving end.
pub fn edge(
    capacity: usize,
    policy: Policy,
    consumer: Arc<Notify>,
    counters: Arc<EdgeCounters>,
) -> (EdgeSender, EdgeReceiver) {
    let capacity = if policy == Policy::Latest {
        1
    } else {
        capacity.max(1)
    };
    let shared = Arc::new(Shared {
        state: Mutex::new(State {
            buf: VecDeque::with_capacity(capacity),
            producer_done: false,
            consumer_gone: false,
            peak: 0,
        }),
        capacity,
        policy,
        consumer,
        space: Notify::new(),
        counters,
    });
    (
        EdgeSender {
            shared: shared.clone(),
        },
        EdgeReceiver { shared },
    )
}

impl EdgeSender {
    /// Sends without waiting if there is room (or the policy drops). Returns the packet back
    /// when the queue is full under `block`.
    pub fn try_send(&self, packet: Packet) -> Result<(), Packet> {
        let sh = &*self.shared;
        let mut s = sh.lock();
        if s.consumer_gone {
            drop(s);
            sh.counters.sent.fetch_add(1, Relaxed);
            sh.counters.undelivered.fetch_add(1, Relaxed);
            return Ok(());
        }
        if s.buf.len() >= sh.capacity {
            match sh.policy {
                Policy::Block => return Err(packet),
                Policy::DropOldest | Policy::Latest => {
                    s.buf.pop_front();
                    sh.counters.dropped.fetch_add(1, Relaxed);
                }
            }
        }
        let was_empty = s.buf.is_empty();
        s.buf.push_back(packet);
        let depth = s.buf.len();
        if depth > s.peak {
            s.peak = depth;
            sh.counters.peak_depth.store(depth as u64, Relaxed);
        }
        drop(s);
        sh.counters.sent.fetch_add(1, Relaxed);
        if was_empty {
            sh.consumer.notify_one();
        }
        Ok(())
    }

    /// Sends, waiting for room under `block`. Returns true if it had to wait.
    pub async fn send(&self, mut packet: Packet) -> bool {
        let mut waited = false;
        loop {
            match self.try_send(packet) {
                Ok(()) => return waited,
                Err(p) => packet = p,
            }
            waited = true;
            let notified = self.shared.space.notified();
            // Re-check under the lock after registering interest, so a pop between the failed
            // try and the wait is not missed (`notify_one` also stores a permit).
            {
                let s = self.shared.lock();
                if s.buf.len() < self.shared.capacity || s.consumer_gone {
                    continue;
                }
            }
            notified.await;
        }
    }
}

impl Drop for EdgeSender {
    fn drop(&mut self) {
        self.shared.lock().producer_done = true;
        self.shared.consumer.notify_one();
    }
}

impl EdgeReceiver {
    pub fn try_recv(&self) -> TryRecv {
        let sh = &*self.shared;
        let mut s = sh.lock();
        let was_full = s.buf.len() >= sh.capacity;
        match s.buf.pop_front() {
            Some(p) => {
                drop(s);
                sh.counters.delivered.fetch_add(1, Relaxed);
                if was_full {
                    sh.space.notify_one();
                }
                TryRecv::Item(p)
            }
            None if s.producer_done => TryRecv::Closed,
            None => TryRecv::Empty,
        }
    }

    pub fn counters(&self) -> &Arc<EdgeCounters> {
        &self.shared.counters
    }
}

impl Drop for EdgeReceiver {
    fn drop(&mut self) {
        let sh = &*self.shared;
        let mut s = sh.lock();
        s.consumer_gone = true;
        let left = s.buf.len() as u64;
        s.buf.clear();
        drop(s);
        sh.counters.undelivered.fetch_add(left, Relaxed);
        sh.space.notify_one();
    }
}

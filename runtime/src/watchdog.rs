//! The stall watchdog: finds nodes that wait on each other and can never go on, and ends the
//! run with a diagnostic instead of hanging.
//!
//! Each node publishes what it waits on, on its slow paths only (a wait that is about to
//! sleep): the output edge it waits for room on ([`NodeWait::sending`]), or the inputs its merge
//! waits on ([`NodeWait::inputs`]). Every 250 ms the watchdog reads those and the queues'
//! lengths and computes the nodes that are stuck: the largest set in which
//!
//! - a node waiting for room on an edge is stuck if the edge's consumer is stuck;
//! - a node whose time-ordered merge waits on particular inputs (it holds a message of another)
//!   is stuck if the producer of any of them is stuck (it needs each to move);
//! - a node waiting for any input (all empty) is stuck if every producer is stuck;
//! - a node that waits on nothing the graph controls (busy, pacing, a timer, the network, a
//!   file) is not stuck.
//!
//! A stuck set that stays the same, with none of its nodes woken, for [`STALL_AFTER`] is a
//! deadlock: no message can move again. The run is aborted, and the failure names the full
//! edges, the inputs waited on and the fixes. (The spill of [`crate::channel`] removes the
//! common cause, a merge of two paths of one source; what is left is a held-back path longer
//! than the overflow's limit, or a loop of `feedback` edges that fills up.)

use crate::channel::{EdgeProbe, NodeWait, ANY_INPUT};
use std::sync::atomic::Ordering::Relaxed;
use std::sync::Arc;
use std::time::Duration;

/// How long a stuck set must stay unchanged before the run is ended.
pub const STALL_AFTER: Duration = Duration::from_millis(1500);

/// How often the watchdog looks.
const EVERY: Duration = Duration::from_millis(250);

/// One edge as the watchdog sees it.
pub struct WatchedEdge {
    pub from_node: usize,
    pub to_node: usize,
    /// `node.port` of each end.
    pub from: String,
    pub to: String,
    pub capacity: usize,
    pub probe: EdgeProbe,
}

/// A graph as the watchdog sees it.
pub struct Watched {
    pub nodes: Vec<(String, Arc<NodeWait>)>,
    pub edges: Vec<WatchedEdge>,
    /// Per node, the plan indices of its input edges in the order of its input queues.
    pub inputs: Vec<Vec<usize>>,
}

/// What a node waits on at one look.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Wait {
    Free,
    Room(usize),
    Inputs(u64),
}

impl Watched {
    fn waits(&self) -> Vec<Wait> {
        self.nodes
            .iter()
            .map(|(_, w)| {
                let sending = w.sending.load(Relaxed);
                let inputs = w.inputs.load(Relaxed);
                if sending > 0 {
                    Wait::Room(sending - 1)
                } else if inputs != 0 {
                    Wait::Inputs(inputs)
                } else {
                    Wait::Free
                }
            })
            .collect()
    }

    /// The input edges a node waiting on `mask` waits on (open ones only).
    fn waited_edges(&self, node: usize, mask: u64) -> Vec<usize> {
        let ins = &self.inputs[node];
        ins.iter()
            .enumerate()
            .filter(|(k, _)| mask & ANY_INPUT != 0 || (*k < 63 && mask & (1 << k) != 0))
            .map(|(_, &e)| e)
            .filter(|&e| !self.edges[e].probe.closed())
            .collect()
    }

    /// The stuck nodes (see the module above): the greatest set closed under the rules.
    fn stuck(&self, waits: &[Wait]) -> Vec<bool> {
        let mut stuck: Vec<bool> = waits.iter().map(|w| *w != Wait::Free).collect();
        loop {
            let mut changed = false;
            for n in 0..waits.len() {
                if !stuck[n] {
                    continue;
                }
                let still = match waits[n] {
                    Wait::Free => false,
                    Wait::Room(e) => {
                        let edge = &self.edges[e];
                        // A queue with room, or one whose consumer has gone, takes the message.
                        edge.probe.full(edge.capacity) && stuck[edge.to_node]
                    }
                    Wait::Inputs(mask) => {
                        let waited = self.waited_edges(n, mask);
                        let producers = waited.iter().map(|&e| self.edges[e].from_node);
                        if waited.is_empty() {
                            false
                        } else if mask & ANY_INPUT != 0 {
                            producers.clone().all(|p| stuck[p])
                        } else {
                            producers.clone().any(|p| stuck[p])
                        }
                    }
                };
                if !still {
                    stuck[n] = false;
                    changed = true;
                }
            }
            if !changed {
                return stuck;
            }
        }
    }

    /// The diagnostic of a stuck set: what each node waits on, and the ways out.
    fn describe(&self, waits: &[Wait], stuck: &[bool]) -> String {
        let mut lines = Vec::new();
        let mut full = Vec::new();
        let mut merges = Vec::new();
        for (n, w) in waits.iter().enumerate() {
            if !stuck[n] {
                continue;
            }
            let id = &self.nodes[n].0;
            match *w {
                Wait::Room(e) => {
                    let edge = &self.edges[e];
                    let (len, over) = edge.probe.depth();
                    let overflow = if over > 0 {
                        format!(" and {over} in its overflow, which is full")
                    } else {
                        String::new()
                    };
                    lines.push(format!(
                        "`{id}` waits for room on `{} -> {}` ({len}/{} queued{overflow})",
                        edge.from, edge.to, edge.capacity
                    ));
                    full.push(format!("`{} -> {}`", edge.from, edge.to));
                }
                Wait::Inputs(mask) => {
                    let waited: Vec<String> = (self.waited_edges(n, mask).iter())
                        .map(|&e| format!("`{}` (from `{}`)", self.edges[e].to, self.edges[e].from))
                        .collect();
                    let how = if mask & ANY_INPUT != 0 {
                        "waits for a message on any of"
                    } else {
                        merges.push(format!("`{id}`"));
                        "holds a message, and its time-ordered merge waits for"
                    };
                    lines.push(format!("`{id}` {how} {}", waited.join(", ")));
                }
                Wait::Free => {}
            }
        }
        let mut fixes = Vec::new();
        if !full.is_empty() {
            fixes.push(format!(
                "a larger `capacity` on {} (the messages one path holds back must fit)",
                full.join(", ")
            ));
        }
        if !merges.is_empty() {
            fixes.push(format!(
                "`merge = \"arrival\"` on {} (no waiting for time order)",
                merges.join(", ")
            ));
        }
        fixes.push(
            "an input that need not be in time order marked `feedback = true`, or a \
             `drop_oldest` policy where losing messages is acceptable"
                .into(),
        );
        format!(
            "deadlock: these nodes wait on each other and no message has moved for {:.1} s:\n  - {}\n  ways out: {}",
            STALL_AFTER.as_secs_f64(),
            lines.join("\n  - "),
            fixes.join("; or ")
        )
    }

    /// Looks every [`EVERY`] until a deadlock is found (its diagnostic) or the graph is done
    /// (the future is then dropped).
    pub async fn watch(self) -> String {
        let mut last: Option<(Vec<bool>, Vec<Wait>, Vec<u64>)> = None;
        let mut since = tokio::time::Instant::now();
        let mut long = LongWaits::default();
        loop {
            tokio::time::sleep(EVERY).await;
            let waits = self.waits();
            let wakes: Vec<u64> = self
                .nodes
                .iter()
                .map(|(_, w)| w.wakes.load(Relaxed))
                .collect();
            long.look(&self, &waits);
            let stuck = self.stuck(&waits);
            if !stuck.iter().any(|&s| s) {
                last = None;
                continue;
            }
            let same = last.as_ref().is_some_and(|(s, w, k)| {
                *s == stuck
                    && stuck
                        .iter()
                        .enumerate()
                        .all(|(n, &st)| !st || (w[n] == waits[n] && k[n] == wakes[n]))
            });
            if !same {
                since = tokio::time::Instant::now();
                last = Some((stuck, waits, wakes));
                continue;
            }
            if since.elapsed() >= STALL_AFTER {
                return self.describe(&waits, &stuck);
            }
        }
    }
}

/// How long a producer may wait for room on an edge into a time-ordered merge that waits on
/// another input, before the watchdog says so (once per edge).
pub const LONG_WAIT: Duration = Duration::from_secs(5);

/// Producers held back for long by a merge that waits on another input: not a deadlock (the
/// other input moves), but a stream stopped for as long as that input takes to catch up with
/// a time far ahead, such as a clock jump in a log.
#[derive(Default)]
struct LongWaits {
    /// Per node: the edge it waits on, since when, and the edge's depth then (a queue the
    /// consumer takes from changes it).
    waiting: std::collections::HashMap<usize, (usize, tokio::time::Instant, (usize, usize))>,
    told: std::collections::HashSet<usize>,
}

impl LongWaits {
    fn look(&mut self, w: &Watched, waits: &[Wait]) {
        for (n, wait) in waits.iter().enumerate() {
            // Waiting for room on an edge into a merge that waits on another input.
            let held = match *wait {
                Wait::Room(e) => match waits[w.edges[e].to_node] {
                    Wait::Inputs(mask) if mask & ANY_INPUT == 0 => Some((e, mask)),
                    _ => None,
                },
                _ => None,
            };
            let Some((e, mask)) = held else {
                self.waiting.remove(&n);
                continue;
            };
            let edge = &w.edges[e];
            let depth = edge.probe.depth();
            let entry = self
                .waiting
                .entry(n)
                .or_insert((e, tokio::time::Instant::now(), depth));
            if entry.0 != e || entry.2 != depth {
                *entry = (e, tokio::time::Instant::now(), depth);
                continue;
            }
            if entry.1.elapsed() < LONG_WAIT || self.told.contains(&e) {
                continue;
            }
            self.told.insert(e);
            let waited: Vec<String> = (w.waited_edges(edge.to_node, mask).iter())
                .map(|&x| format!("`{}` (from `{}`)", w.edges[x].to, w.edges[x].from))
                .collect();
            let (queued, spilled) = edge.probe.depth();
            tracing::warn!(
                "`{}` has waited {:.0} s for room on `{} -> {}` ({queued} queued, {spilled} spilled): `{}`'s time-ordered merge holds its message and waits for {} to reach its time. A time far ahead on `{}` (a clock jump in a log) holds it back until the other input catches up; `merge = \"arrival\"` on `{}` takes messages as they come",
                w.nodes[n].0,
                entry.1.elapsed().as_secs_f64(),
                edge.from,
                edge.to,
                w.nodes[edge.to_node].0,
                waited.join(", "),
                edge.from,
                w.nodes[edge.to_node].0
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::channel::{edge, EdgeCounters, EdgeLinks, EdgeSender, Policy};
    use crate::message::Packet;
    use crate::ops::Tick;
    use crate::time::Timestamp;

    fn tick() -> Packet {
        Packet::new(
            Timestamp(0),
            Tick {
                seq: 0,
                pad: Vec::new(),
            },
        )
    }

    /// Two nodes, `a` and `b`, with an edge each way of capacity 1, `a -> b` full and
    /// `b -> a` full if `both_full`; the senders and receivers are returned to keep them open.
    fn two_node_loop(both_full: bool) -> (Watched, Vec<Box<dyn std::any::Any>>) {
        let mut keep: Vec<Box<dyn std::any::Any>> = Vec::new();
        let mut edges = Vec::new();
        for (id, (from, to)) in [(0, 1), (1, 0)].into_iter().enumerate() {
            let links = EdgeLinks {
                id,
                ..EdgeLinks::default()
            };
            let (mut tx, rx) = edge(1, Policy::Block, links, Arc::new(EdgeCounters::default()));
            if id == 0 || both_full {
                assert!(tx.try_send(tick()).is_ok());
            }
            edges.push(WatchedEdge {
                from_node: from,
                to_node: to,
                from: format!("{}.out", ["a", "b"][from]),
                to: format!("{}.in", ["a", "b"][to]),
                capacity: 1,
                probe: EdgeSender::probe(&tx),
            });
            keep.push(Box::new(tx));
            keep.push(Box::new(rx));
        }
        let w = Watched {
            nodes: vec![
                ("a".into(), Arc::new(NodeWait::default())),
                ("b".into(), Arc::new(NodeWait::default())),
            ],
            edges,
            inputs: vec![vec![1], vec![0]],
        };
        (w, keep)
    }

    #[test]
    fn two_nodes_waiting_for_room_on_each_other_are_stuck() {
        let (w, _keep) = two_node_loop(true);
        let waits = [Wait::Room(0), Wait::Room(1)];
        assert_eq!(w.stuck(&waits), vec![true, true]);
        let d = w.describe(&waits, &w.stuck(&waits));
        assert!(
            d.contains("`a` waits for room on `a.out -> b.in` (1/1 queued)"),
            "{d}"
        );
        assert!(d.contains("a larger `capacity`"), "{d}");
    }

    #[test]
    fn a_wait_on_a_queue_with_room_or_a_free_node_is_not_stuck() {
        // `b -> a` has room: b is not stuck, so neither is a, which waits on b.
        let (w, _keep) = two_node_loop(false);
        assert_eq!(w.stuck(&[Wait::Room(0), Wait::Room(1)]), vec![false, false]);
        // a waits for room on a full edge to b, and b's merge waits on a's input: a cycle.
        let (w, _keep) = two_node_loop(true);
        assert_eq!(w.stuck(&[Wait::Room(0), Wait::Inputs(1)]), vec![true, true]);
        // The same with b busy (free): nobody is stuck.
        assert_eq!(w.stuck(&[Wait::Room(0), Wait::Free]), vec![false, false]);
        // b waits for any input while a is free: not stuck.
        assert_eq!(
            w.stuck(&[Wait::Free, Wait::Inputs(ANY_INPUT)]),
            vec![false, false]
        );
    }
}

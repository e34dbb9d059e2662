//! Per-node and per-edge counters, and the report printed at the end of a run.

use crate::channel::{EdgeCounters, Policy};
use serde::Serialize;
use std::fmt::Write as _;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

/// Counters of one node.
#[derive(Debug, Default)]
pub struct NodeCounters {
    pub received: AtomicU64,
    pub sent: AtomicU64,
    /// Sent on an output nothing is connected to.
    pub unconnected: AtomicU64,
    /// Consumed without passing on, by the operator's design (throttles).
    pub discarded: AtomicU64,
    /// Time inside the operator, including time blocked on full outputs.
    pub busy_ns: AtomicU64,
    /// Time spent waiting for room on `block` edges.
    pub blocked_ns: AtomicU64,
    /// Messages sent with a sensor time earlier than one the node had already sent.
    pub out_of_order: AtomicU64,
    /// Messages a bridge knows were lost on its link (see [`crate::Outputs::link_lost`]).
    pub link_lost: AtomicU64,
}

impl NodeCounters {
    pub fn add_busy(&self, d: Duration) {
        self.busy_ns.fetch_add(d.as_nanos() as u64, Relaxed);
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct NodeReport {
    pub node: String,
    pub operator: String,
    pub messages_in: u64,
    pub messages_out: u64,
    pub unconnected_out: u64,
    pub discarded: u64,
    /// Operator time less time blocked by backpressure, seconds.
    pub busy_s: f64,
    pub blocked_s: f64,
    /// Messages sent earlier in sensor time than one already sent (merges downstream assume
    /// order; these break it).
    pub out_of_order: u64,
    /// Messages lost on a link between hosts, as the bridge at this end counted them.
    pub link_lost: u64,
}

impl NodeReport {
    pub fn from_counters(node: String, operator: &str, c: &NodeCounters) -> Self {
        let busy = c.busy_ns.load(Relaxed);
        let blocked = c.blocked_ns.load(Relaxed);
        NodeReport {
            node,
            operator: operator.to_string(),
            messages_in: c.received.load(Relaxed),
            messages_out: c.sent.load(Relaxed),
            unconnected_out: c.unconnected.load(Relaxed),
            discarded: c.discarded.load(Relaxed),
            busy_s: busy.saturating_sub(blocked) as f64 * 1e-9,
            blocked_s: blocked as f64 * 1e-9,
            out_of_order: c.out_of_order.load(Relaxed),
            link_lost: c.link_lost.load(Relaxed),
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct EdgeReport {
    pub from: String,
    pub to: String,
    #[serde(rename = "type")]
    pub ty: String,
    pub policy: Policy,
    pub capacity: usize,
    pub sent: u64,
    pub delivered: u64,
    /// Evicted by a `drop_oldest` or `latest` policy.
    pub dropped: u64,
    /// Sent after the consumer had stopped (failed), or left in its queue then.
    pub undelivered: u64,
    pub peak_depth: u64,
    /// Messages that went past a full queue into its overflow while the consumer's
    /// time-ordered merge waited on another input (nothing lost), and the overflow's largest
    /// length.
    pub spilled: u64,
    pub peak_overflow: u64,
}

impl EdgeReport {
    pub fn from_counters(
        from: String,
        to: String,
        ty: &str,
        policy: Policy,
        capacity: usize,
        c: &EdgeCounters,
    ) -> Self {
        EdgeReport {
            from,
            to,
            ty: ty.to_string(),
            policy,
            capacity,
            sent: c.sent.load(Relaxed),
            delivered: c.delivered.load(Relaxed),
            dropped: c.dropped.load(Relaxed),
            undelivered: c.undelivered.load(Relaxed),
            peak_depth: c.peak_depth.load(Relaxed),
            spilled: c.spilled.load(Relaxed),
            peak_overflow: c.peak_overflow.load(Relaxed),
        }
    }
}

/// One edge's metrics: from, to, type, policy, capacity and its counters.
pub(crate) type EdgeMetrics = (
    String,
    String,
    &'static str,
    Policy,
    usize,
    Arc<EdgeCounters>,
);

/// The counters of a running graph, for a node that reports them while the graph runs
/// (`sink.foxglove`'s metrics channel). Filled once every node's counters exist, before any
/// node starts; [`LiveMetrics::snapshot`] reads them without stopping anyone.
#[derive(Clone, Default)]
pub struct LiveMetrics(Arc<OnceLock<LiveCounters>>);

struct LiveCounters {
    nodes: Vec<(String, &'static str, Arc<NodeCounters>)>,
    edges: Vec<EdgeMetrics>,
}

impl std::fmt::Debug for LiveMetrics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("LiveMetrics")
    }
}

impl LiveMetrics {
    pub(crate) fn fill(
        &self,
        nodes: Vec<(String, &'static str, Arc<NodeCounters>)>,
        edges: Vec<EdgeMetrics>,
    ) {
        let _ = self.0.set(LiveCounters { nodes, edges });
    }

    /// The counters now, as the end-of-run report gives them (wall time and failures aside);
    /// None outside a running graph.
    pub fn snapshot(&self) -> Option<(Vec<NodeReport>, Vec<EdgeReport>)> {
        let c = self.0.get()?;
        let nodes = (c.nodes.iter())
            .map(|(id, op, n)| NodeReport::from_counters(id.clone(), op, n))
            .collect();
        let edges = (c.edges.iter())
            .map(|(from, to, ty, policy, capacity, e)| {
                EdgeReport::from_counters(from.clone(), to.clone(), ty, *policy, *capacity, e)
            })
            .collect();
        Some((nodes, edges))
    }
}

/// Everything a run measured.
#[derive(Clone, Debug, Serialize)]
pub struct RunReport {
    pub graph: String,
    pub wall_s: f64,
    /// The process's peak resident memory at the end of the run, MiB (Linux's VmHWM: mapped
    /// file pages included); None where the system does not tell.
    pub peak_rss_mib: Option<f64>,
    /// Stopped on request (Ctrl-C) rather than at end of stream.
    pub stopped: bool,
    pub nodes: Vec<NodeReport>,
    pub edges: Vec<EdgeReport>,
    pub failures: Vec<NodeFailure>,
}

impl RunReport {
    pub fn ok(&self) -> bool {
        self.failures.is_empty()
    }

    pub fn node(&self, id: &str) -> Option<&NodeReport> {
        self.nodes.iter().find(|n| n.node == id)
    }

    pub fn edge(&self, to: &str) -> Option<&EdgeReport> {
        self.edges.iter().find(|e| e.to == to)
    }

    /// Messages lost anywhere (dropped by policy or undelivered).
    pub fn total_lost(&self) -> u64 {
        self.edges.iter().map(|e| e.dropped + e.undelivered).sum()
    }

    /// The metrics tables printed at the end of `sonarflow run`.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = write!(s, "graph `{}` ran {:.3} s", self.graph, self.wall_s);
        match self.peak_rss_mib {
            Some(m) => {
                let _ = writeln!(s, ", peak resident memory {m:.0} MiB");
            }
            None => s.push('\n'),
        }
        let w = self
            .nodes
            .iter()
            .map(|n| n.node.len())
            .max()
            .unwrap_or(4)
            .max(4);
        let wo = self
            .nodes
            .iter()
            .map(|n| n.operator.len())
            .max()
            .unwrap_or(8)
            .max(8);
        let _ = writeln!(
            s,
            "{:<w$}  {:<wo$}  {:>10}  {:>10}  {:>9}  {:>9}",
            "node", "operator", "in", "out", "busy s", "blocked s"
        );
        for n in &self.nodes {
            let _ = writeln!(
                s,
                "{:<w$}  {:<wo$}  {:>10}  {:>10}  {:>9.3}  {:>9.3}",
                n.node, n.operator, n.messages_in, n.messages_out, n.busy_s, n.blocked_s
            );
        }
        if !self.edges.is_empty() {
            let we = self
                .edges
                .iter()
                .map(|e| e.from.len() + e.to.len() + 4)
                .max()
                .unwrap_or(4)
                .max(4);
            let _ = writeln!(
                s,
                "\n{:<we$}  {:<11}  {:>10}  {:>10}  {:>8}  {:>11}  {:>10}",
                "edge", "policy", "sent", "delivered", "dropped", "undelivered", "peak/cap"
            );
            for e in &self.edges {
                let name = format!("{} -> {}", e.from, e.to);
                let policy = match e.policy {
                    Policy::Block => "block",
                    Policy::DropOldest => "drop_oldest",
                    Policy::Latest => "latest",
                };
                let _ = writeln!(
                    s,
                    "{:<we$}  {:<11}  {:>10}  {:>10}  {:>8}  {:>11}  {:>10}",
                    name,
                    policy,
                    e.sent,
                    e.delivered,
                    e.dropped,
                    e.undelivered,
                    if e.peak_overflow > 0 {
                        format!("{}/{} +{}", e.peak_depth, e.capacity, e.peak_overflow)
                    } else {
                        format!("{}/{}", e.peak_depth, e.capacity)
                    }
                );
            }
        }
        let lost = self.total_lost();
        if lost > 0 {
            let _ = writeln!(
                s,
                "\n{lost} message(s) dropped or undelivered (see the edge table)"
            );
        }
        for u in self.nodes.iter().filter(|n| n.unconnected_out > 0) {
            let _ = writeln!(
                s,
                "node `{}` sent {} message(s) on outputs with nothing connected",
                u.node, u.unconnected_out
            );
        }
        for o in self.nodes.iter().filter(|n| n.out_of_order > 0) {
            let _ = writeln!(
                s,
                "node `{}` sent {} message(s) out of sensor-time order",
                o.node, o.out_of_order
            );
        }
        for l in self.nodes.iter().filter(|n| n.link_lost > 0) {
            let _ = writeln!(
                s,
                "node `{}` counted {} message(s) lost on its link to another host",
                l.node, l.link_lost
            );
        }
        for d in self.nodes.iter().filter(|n| n.discarded > 0) {
            let _ = writeln!(
                s,
                "node `{}` discarded {} message(s) by design (e.g. throttling)",
                d.node, d.discarded
            );
        }
        for f in &self.failures {
            let _ = writeln!(
                s,
                "\nnode `{}` ({}) failed: {}",
                f.node, f.operator, f.error
            );
        }
        s
    }
}

/// A node that failed.
#[derive(Clone, Debug, serde::Serialize)]
pub struct NodeFailure {
    pub node: String,
    pub operator: String,
    pub error: String,
    pub panicked: bool,
}

/// The process's peak resident memory so far, MiB (`VmHWM` of `/proc/self/status`); None
/// where there is no such file.
pub fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

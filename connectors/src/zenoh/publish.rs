//! `zenoh.publish`: publishes its input on a zenoh key expression.
//!
//! The header of every sample, the watermarks passed on while the input is quiet and the
//! end-of-stream marker are described in the module above. Messages published while no
//! subscriber matches are counted as lost on the link (`link_lost` in the metrics); with
//! `link.wait_for_subscriber` the graph does not start until one matches. Under
//! `congestion = "block"` the messages queued behind each other go as one batch sample
//! (described above), sent as soon as the node's input runs empty.
//!
//! Zenoh's `put` is a blocking call (it waits in the transport's queue when the link is
//! congested and the publisher may block), so no put runs on the runtime's threads: each
//! publisher has a link thread of its own that takes samples from a send queue and puts them.
//! Under `"drop"` the zenoh publisher drops too (congestion control `Drop`) and the node never
//! waits: a frozen or slow receiver costs samples (seen as gaps by the subscriber, counted
//! there) but never stalls the producing graph. Under `"block"` the node waits (asynchronously)
//! for room in the send queue, and the transport for the receiver. The end marker always
//! waits for the link, so a subscriber learns how many messages there were.

use super::session::{self, SessionConfig};
use super::{
    batch_push, zerr, Congestion, Endpoint, HeaderCodec, LinkConfig, Priority, Reliability,
    SampleKind,
};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    BuildContext, ConfigError, Dynamic, In, Kind, MsgType, NodeImpl, NodeInfo, OpError, Operator,
    Outputs, PortSpec, PortType, Process, Received, StopSignal, Timestamp,
};
use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::{oneshot, Notify};
use zenoh::Wait;

/// Parameters of `zenoh.publish`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Key expression to publish on, e.g. "vehicle/landmarks". Required.
    pub key: String,
    /// Message type of the input, e.g. "Landmarks" (`sonarflow operators` lists the types).
    /// Required.
    #[serde(rename = "type")]
    pub type_name: String,
    /// Zenoh session (on a host of a deployment: that host's table).
    #[serde(default)]
    pub session: SessionConfig,
    /// Link options.
    #[serde(default)]
    pub link: LinkConfig,
}

pub struct ZenohPublish {
    key: String,
    ty: MsgType,
    session_cfg: SessionConfig,
    config_path: Option<PathBuf>,
    link: LinkConfig,
    queue: Arc<SendQueue>,
    /// What the link thread says when it has sent the end marker (or failed).
    link_done: Option<oneshot::Receiver<Result<(), OpError>>>,
    matched: Arc<AtomicBool>,
    codec: HeaderCodec,
    last_size: usize,
    seq: u64,
    seen: u64,
    last_sent: Option<Timestamp>,
    last_mark: i64,
    /// Messages held for one sample while more are queued (`congestion = "block"`).
    held: Held,
    /// Data and batch samples sent.
    samples: u64,
    /// What is kept for late subscribers (`link.latch`).
    latch: Option<Arc<Latch>>,
}

/// The last messages of a stream and its end marker, kept for subscribers that join later
/// (`link.latch`): a queryable on the key replies with them, oldest first. It outlives the
/// node (until the process ends), so a stream that is over can still be fetched.
struct Latch {
    capacity: usize,
    kept: Mutex<Kept>,
}

#[derive(Default)]
struct Kept {
    /// (payload, header) of each message.
    messages: VecDeque<(Vec<u8>, Vec<u8>)>,
    /// The end marker's header, once sent.
    end: Option<Vec<u8>>,
}

impl Latch {
    fn keep(&self, payload: &[u8], header: Vec<u8>) {
        let mut k = self.kept.lock().unwrap_or_else(|e| e.into_inner());
        if k.messages.len() == self.capacity {
            k.messages.pop_front();
        }
        k.messages.push_back((payload.to_vec(), header));
    }

    fn end(&self, header: Vec<u8>) {
        self.kept.lock().unwrap_or_else(|e| e.into_inner()).end = Some(header);
    }

    /// Serves queries on `key` until the session closes, on a thread of its own.
    fn serve(
        self: Arc<Self>,
        session: Arc<::zenoh::Session>,
        key: String,
        id: ::zenoh::session::EntityGlobalId,
    ) -> Result<(), OpError> {
        let queryable = session
            .declare_queryable(key.clone())
            .with(::zenoh::handlers::FifoChannel::new(16))
            .wait()
            .map_err(zerr(&key))?;
        let name = format!("zenoh-latch {key}");
        std::thread::Builder::new()
            .name(name)
            .spawn(move || {
                // The session stays open while late subscribers may ask.
                let _session = session;
                while let Ok(query) = queryable.recv() {
                    let replies = {
                        let k = self.kept.lock().unwrap_or_else(|e| e.into_inner());
                        let mut r: Vec<_> = k.messages.iter().cloned().collect();
                        r.extend(k.end.iter().map(|h| (Vec::new(), h.clone())));
                        r
                    };
                    for (sn, (payload, header)) in replies.into_iter().enumerate() {
                        let info = ::zenoh::sample::SourceInfo::new(id, sn as u32);
                        let sent = query
                            .reply(key.clone(), payload)
                            .attachment(header)
                            .source_info(info)
                            .wait();
                        if let Err(e) = sent {
                            tracing::warn!(key = %key, "a late subscriber's query: {e}");
                            break;
                        }
                    }
                }
            })
            .map_err(|e| OpError::new(format!("cannot start a latch thread: {e}")))?;
        Ok(())
    }
}

/// What a link that may wait (`congestion = "block"`) holds between messages: nothing, one
/// message, or a batch of several (see the module above): sent when the node's input runs
/// empty ([`Process::on_idle`]), or when the next message would take the batch past
/// [`BATCH_BYTES`].
#[derive(Default)]
enum Held {
    #[default]
    Nothing,
    One {
        payload: Vec<u8>,
        time: i64,
    },
    Batch {
        payload: Vec<u8>,
        first_time: i64,
        count: u64,
    },
}

/// The most a batch holds.
const BATCH_BYTES: usize = 8 << 10;

/// The queued samples, and whether the node has gone (then the link thread ends once they
/// are out).
#[derive(Default)]
struct Items {
    samples: VecDeque<Outgoing>,
    closed: bool,
}

/// One sample on its way out.
struct Outgoing {
    payload: Vec<u8>,
    header: Vec<u8>,
    /// The end-of-stream marker: the link thread's last sample.
    end: bool,
}

/// The samples between the node and its link thread. Under `congestion = "drop"` the node
/// never waits: a full queue loses its oldest sample (counted here, and seen as a gap in the
/// sequence numbers by the subscriber). Under `"block"` the node waits for room.
struct SendQueue {
    items: Mutex<Items>,
    capacity: usize,
    /// The link thread waits on it for a sample.
    ready: Condvar,
    /// The node waits on it for room.
    space: Notify,
}

impl SendQueue {
    /// Queues a sample; returns how many were evicted to make room.
    async fn push(&self, item: Outgoing, block: bool) -> u64 {
        let mut item = Some(item);
        loop {
            let space = self.space.notified();
            {
                let mut items = self.items.lock().unwrap_or_else(|e| e.into_inner());
                let q = &mut items.samples;
                let mut evicted = 0;
                if q.len() >= self.capacity && !block {
                    while q.len() >= self.capacity {
                        // Watermarks (no payload) are not messages: not counted.
                        if q.pop_front().is_some_and(|o| !o.payload.is_empty()) {
                            evicted += 1;
                        }
                    }
                }
                if q.len() < self.capacity {
                    if let Some(it) = item.take() {
                        q.push_back(it);
                    }
                    drop(items);
                    self.ready.notify_one();
                    return evicted;
                }
            }
            space.await;
        }
    }

    /// Takes the oldest sample, waiting for one; None once the node has gone and nothing is
    /// left. Called on the link thread only.
    fn pop_blocking(&self) -> Option<Outgoing> {
        let mut items = self.items.lock().unwrap_or_else(|e| e.into_inner());
        loop {
            if let Some(it) = items.samples.pop_front() {
                drop(items);
                self.space.notify_one();
                return Some(it);
            }
            if items.closed {
                return None;
            }
            items = self.ready.wait(items).unwrap_or_else(|e| e.into_inner());
        }
    }

    /// The node has gone: the link thread ends when the queue is empty.
    fn close(&self) {
        self.items.lock().unwrap_or_else(|e| e.into_inner()).closed = true;
        self.ready.notify_one();
    }

    fn new(capacity: usize) -> Self {
        SendQueue {
            items: Mutex::new(Items::default()),
            capacity,
            ready: Condvar::new(),
            space: Notify::new(),
        }
    }
}

/// The input; its type is the node's `type` parameter.
const IN: In<Dynamic> = In::new("in", "the messages to publish, of type `type`");

impl Operator for ZenohPublish {
    const NAME: &'static str = "zenoh.publish";
    const SUMMARY: &'static str =
        "Publishes its input on a zenoh key expression (CBOR payload, sonarflow header)";
    const KIND: Kind = Kind::Sink;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::new(IN.name, PortType::FromConfig, IN.doc)]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        let e = Endpoint::new(c.key, &c.type_name, c.session, c.link, ctx)?;
        let ty = e.ty;
        let latch = (e.link.latch > 0).then(|| {
            Arc::new(Latch {
                capacity: e.link.latch,
                kept: Mutex::default(),
            })
        });
        Ok(NodeImpl::Process(Box::new(ZenohPublish {
            key: e.key,
            ty,
            config_path: e.config_path,
            session_cfg: e.session,
            queue: Arc::new(SendQueue::new(e.link.queue)),
            link: e.link,
            link_done: None,
            matched: Arc::new(AtomicBool::new(false)),
            codec: HeaderCodec::new(&ty),
            last_size: 0,
            seq: 0,
            seen: 0,
            last_sent: None,
            last_mark: i64::MIN,
            held: Held::Nothing,
            samples: 0,
            latch,
        })))
    }
}

impl ZenohPublish {
    fn header(&self, kind: SampleKind, time: i64) -> Vec<u8> {
        self.codec.write(kind, time, self.seq)
    }

    /// Queues a sample for the link thread: under `"drop"` at once, counting what the queue
    /// had to drop; under `"block"` when there is room.
    async fn send(&self, payload: Vec<u8>, header: Vec<u8>, out: &mut Outputs) {
        let block = self.link.congestion == Congestion::Block;
        let item = Outgoing {
            payload,
            header,
            end: false,
        };
        let evicted = self.queue.push(item, block).await;
        out.link_lost(evicted);
    }

    /// A link that may wait holds the message while more are queued behind it (`express`
    /// links send each at once).
    async fn gather(
        &mut self,
        payload: Vec<u8>,
        time: i64,
        out: &mut Outputs,
    ) -> Result<(), OpError> {
        let held = match &self.held {
            Held::Nothing => 0,
            Held::One { payload, .. } | Held::Batch { payload, .. } => payload.len(),
        };
        if held > 0 && held + payload.len() + 9 > BATCH_BYTES {
            self.flush(out).await?;
        }
        if self.link.express || payload.len() >= BATCH_BYTES {
            self.held = Held::One { payload, time };
            return self.flush(out).await;
        }
        self.held = match std::mem::take(&mut self.held) {
            Held::Nothing => Held::One { payload, time },
            Held::One {
                payload: first,
                time: first_time,
            } => {
                let mut batch = Vec::with_capacity(2 * (first.len() + payload.len() + 9));
                batch_push(&mut batch, first_time, &first);
                batch_push(&mut batch, time, &payload);
                Held::Batch {
                    payload: batch,
                    first_time,
                    count: 2,
                }
            }
            Held::Batch {
                payload: mut batch,
                first_time,
                count,
            } => {
                batch_push(&mut batch, time, &payload);
                Held::Batch {
                    payload: batch,
                    first_time,
                    count: count + 1,
                }
            }
        };
        Ok(())
    }

    /// Sends what the link holds.
    async fn flush(&mut self, out: &mut Outputs) -> Result<(), OpError> {
        match std::mem::take(&mut self.held) {
            Held::Nothing => {}
            Held::One { payload, time } => {
                let header = self.header(SampleKind::Data, time);
                self.send(payload, header, out).await;
                self.seq += 1;
                self.samples += 1;
            }
            Held::Batch {
                payload,
                first_time,
                count,
            } => {
                let header = self.header(SampleKind::Batch, first_time);
                self.send(payload, header, out).await;
                self.seq += count;
                self.samples += 1;
            }
        }
        Ok(())
    }

    /// Whether the message at `time` passes decimation and the rate limit.
    fn admit(&mut self, time: Timestamp) -> bool {
        self.seen += 1;
        if !(self.seen - 1).is_multiple_of(self.link.decimate as u64) {
            return false;
        }
        if let (Some(rate), Some(last)) = (self.link.max_rate_hz, self.last_sent) {
            let min_gap_ns = (1e9 / rate) as i64;
            if time.0 - last.0 < min_gap_ns {
                return false;
            }
        }
        self.last_sent = Some(time);
        true
    }
}

#[async_trait]
impl Process for ZenohPublish {
    async fn prepare(&mut self, stop: &StopSignal) -> Result<(), OpError> {
        let s = session::shared(&self.session_cfg, self.config_path.as_ref()).await?;
        let reliability = match self.link.reliability {
            Reliability::Reliable => ::zenoh::qos::Reliability::Reliable,
            Reliability::BestEffort => ::zenoh::qos::Reliability::BestEffort,
        };
        // Under "drop" the transport drops too when the receiver does not keep up (the
        // subscriber counts the gaps); it never holds the link thread for long.
        let congestion = match self.link.congestion {
            Congestion::Drop => ::zenoh::qos::CongestionControl::Drop,
            Congestion::Block => ::zenoh::qos::CongestionControl::Block,
        };
        let publisher = s
            .declare_publisher(self.key.clone())
            .encoding(::zenoh::bytes::Encoding::APPLICATION_CBOR.with_schema(self.ty.name))
            .congestion_control(congestion)
            .reliability(reliability)
            .priority(priority(self.link.priority))
            .express(self.link.express)
            .await
            .map_err(zerr(&self.key))?;
        let publisher = Arc::new(publisher);
        // Whether a subscriber matches, looked up every 20 ms. (A matching listener missed
        // subscribers that left with their process in testing; the lookup does not.)
        let matched = self.matched.clone();
        let watched = Arc::downgrade(&publisher);
        tokio::spawn(async move {
            while let Some(p) = watched.upgrade() {
                let m = p
                    .matching_status()
                    .await
                    .map(|m| m.matching())
                    .unwrap_or(false);
                matched.store(m, Ordering::Release);
                drop(p);
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
        });
        let token = s
            .liveliness()
            .declare_token(self.key.clone())
            .await
            .map_err(zerr(&self.key))?;
        if let Some(latch) = &self.latch {
            latch
                .clone()
                .serve(s.clone(), self.key.clone(), publisher.id())?;
        }
        let link = LinkThread {
            queue: self.queue.clone(),
            publisher,
            _token: token,
            session: s,
            key: self.key.clone(),
            priority: priority(self.link.priority),
            linger: Duration::from_secs_f64(self.link.linger_s),
        };
        self.link_done = Some(link.spawn()?);
        if self.link.wait_for_subscriber {
            tracing::info!(key = %self.key, "waiting for a subscriber");
            while !self.matched.load(Ordering::Acquire) && !stop.is_stopped() {
                tokio::select! {
                    _ = tokio::time::sleep(Duration::from_millis(20)) => {}
                    _ = stop.wait() => {}
                }
            }
            tracing::info!(key = %self.key, "subscriber found");
        }
        Ok(())
    }

    async fn on_start(&mut self, info: &NodeInfo) -> Result<(), OpError> {
        for e in &info.inputs {
            if let Some(t) = e.ty {
                if t != self.ty {
                    return Err(OpError::new(format!(
                        "`{}` gives `{}` but this publisher is declared `type = \"{}\"`",
                        e.from, t.name, self.ty.name
                    )));
                }
            }
        }
        Ok(())
    }

    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        let p = msg.packet;
        if !self.admit(p.time) {
            out.discard(1);
            return Ok(());
        }
        // Sized like the last message: growing a large buffer step by step copies it each time.
        let mut payload = Vec::with_capacity(self.last_size + self.last_size / 8);
        self.ty
            .to_cbor(&p.data, &mut payload)
            .map_err(OpError::new)?;
        self.last_size = payload.len();
        if let Some(latch) = &self.latch {
            // The number this message gets: after those held for a batch.
            let held = match &self.held {
                Held::Nothing => 0,
                Held::One { .. } => 1,
                Held::Batch { count, .. } => *count,
            };
            let header = self
                .codec
                .write(SampleKind::Data, p.time.0, self.seq + held);
            latch.keep(&payload, header);
        }
        if !self.matched.load(Ordering::Acquire) {
            // Nobody listens: zenoh sends nothing, and nothing will be received.
            out.link_lost(1);
        }
        if self.link.congestion == Congestion::Block {
            self.gather(payload, p.time.0, out).await?;
        } else {
            // Under "drop" every message stays a sample of its own, so the queue drops and
            // counts single messages.
            let header = self.header(SampleKind::Data, p.time.0);
            self.send(payload, header, out).await;
            self.seq += 1;
            self.samples += 1;
        }
        self.last_mark = self.last_mark.max(p.time.0);
        Ok(())
    }

    fn wants_idle(&self) -> bool {
        self.link.congestion == Congestion::Block
    }

    async fn on_idle(&mut self, out: &mut Outputs) -> Result<(), OpError> {
        self.flush(out).await
    }

    fn watermark_interval(&self) -> Option<Duration> {
        Some(Duration::from_millis(20))
    }

    async fn on_watermark(&mut self, time: Timestamp, out: &mut Outputs) -> Result<(), OpError> {
        self.flush(out).await?;
        if time.0 > self.last_mark {
            self.last_mark = time.0;
            let header = self.header(SampleKind::Watermark, time.0);
            self.send(Vec::new(), header, out).await;
        }
        Ok(())
    }

    async fn on_finish(&mut self, out: &mut Outputs) -> Result<(), OpError> {
        self.flush(out).await?;
        tracing::info!(
            key = %self.key,
            "published {} message(s) in {} sample(s)",
            self.seq,
            self.samples
        );
        let header = self.header(SampleKind::End, self.last_mark.max(0));
        if let Some(latch) = &self.latch {
            latch.end(header.clone());
        }
        // The end marker is never evicted: wait for room.
        let end = Outgoing {
            payload: Vec::new(),
            header,
            end: true,
        };
        let evicted = self.queue.push(end, true).await;
        out.link_lost(evicted);
        if let Some(done) = self.link_done.take() {
            done.await.map_err(|_| {
                OpError::new(format!("{}: the link thread ended unexpectedly", self.key))
            })??;
        }
        Ok(())
    }
}

impl Drop for ZenohPublish {
    fn drop(&mut self) {
        self.queue.close();
    }
}

/// What a publisher's link thread owns: the zenoh side of the link.
struct LinkThread {
    queue: Arc<SendQueue>,
    publisher: Arc<::zenoh::pubsub::Publisher<'static>>,
    _token: ::zenoh::liveliness::LivelinessToken,
    session: Arc<::zenoh::Session>,
    key: String,
    priority: ::zenoh::qos::Priority,
    linger: Duration,
}

impl LinkThread {
    /// Starts the thread; the receiver gets its result once the end marker is out (or a put
    /// failed).
    fn spawn(self) -> Result<oneshot::Receiver<Result<(), OpError>>, OpError> {
        let (tx, rx) = oneshot::channel();
        let key = self.key.clone();
        std::thread::Builder::new()
            .name(format!("zenoh-link {key}"))
            .spawn(move || {
                let _ = tx.send(self.run());
            })
            .map_err(|e| OpError::new(format!("{key}: cannot start its link thread: {e}")))?;
        Ok(rx)
    }

    /// Puts every sample queued until the end marker. Each carries zenoh's source info (this
    /// publisher's id and a sample number), by which a subscriber tells its producer's end
    /// marker from another peer's.
    fn run(self) -> Result<(), OpError> {
        let id = self.publisher.id();
        let mut sn: u32 = 0;
        // None: the node went without an end marker (the run was aborted).
        while let Some(item) = self.queue.pop_blocking() {
            let info = ::zenoh::sample::SourceInfo::new(id, sn);
            sn = sn.wrapping_add(1);
            if item.end {
                // Sent with the publisher's priority (so after its samples), but waiting
                // for the link whatever the publisher's congestion control.
                self.session
                    .put(self.key.clone(), item.payload)
                    .attachment(item.header)
                    .source_info(info)
                    .priority(self.priority)
                    .congestion_control(::zenoh::qos::CongestionControl::Block)
                    .wait()
                    .map_err(zerr(&self.key))?;
                self.linger_for_subscribers();
                return Ok(());
            }
            self.publisher
                .put(item.payload)
                .attachment(item.header)
                .source_info(info)
                .wait()
                .map_err(zerr(&self.key))?;
        }
        Ok(())
    }

    /// Subscribers leave when they have taken the end marker; until then what is queued
    /// towards them must not die with this process.
    fn linger_for_subscribers(&self) {
        let deadline = Instant::now() + self.linger;
        let mut attached = true;
        while Instant::now() < deadline {
            attached = self
                .publisher
                .matching_status()
                .wait()
                .map(|m| m.matching())
                .unwrap_or(false);
            if !attached {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        if attached {
            tracing::warn!(
                key = %self.key,
                "a subscriber was still attached {} s after the end of the stream",
                self.linger.as_secs_f64()
            );
        }
    }
}

fn priority(p: Priority) -> ::zenoh::qos::Priority {
    use ::zenoh::qos::Priority as Z;
    match p {
        Priority::RealTime => Z::RealTime,
        Priority::InteractiveHigh => Z::InteractiveHigh,
        Priority::InteractiveLow => Z::InteractiveLow,
        Priority::DataHigh => Z::DataHigh,
        Priority::Data => Z::Data,
        Priority::DataLow => Z::DataLow,
        Priority::Background => Z::Background,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn queue(capacity: usize) -> SendQueue {
        SendQueue::new(capacity)
    }

    fn item(n: u8) -> Outgoing {
        Outgoing {
            payload: vec![n],
            header: Vec::new(),
            end: false,
        }
    }

    #[tokio::test]
    async fn a_full_queue_drops_its_oldest_and_counts_them() {
        let q = queue(2);
        assert_eq!(q.push(item(1), false).await, 0);
        assert_eq!(q.push(item(2), false).await, 0);
        assert_eq!(q.push(item(3), false).await, 1);
        // A watermark (no payload) evicted is not a lost message.
        let mark = Outgoing {
            payload: Vec::new(),
            header: Vec::new(),
            end: false,
        };
        assert_eq!(q.push(mark, false).await, 1); // evicts 2
        assert_eq!(q.push(item(4), false).await, 1); // evicts 3
        assert_eq!(q.push(item(5), false).await, 0); // evicts the watermark
        assert_eq!(q.pop_blocking().unwrap().payload, vec![4]);
        assert_eq!(q.pop_blocking().unwrap().payload, vec![5]);
    }

    #[tokio::test]
    async fn a_blocking_queue_waits_for_room_and_loses_nothing() {
        let q = Arc::new(queue(1));
        assert_eq!(q.push(item(1), true).await, 0);
        let producer = {
            let q = q.clone();
            tokio::spawn(async move { q.push(item(2), true).await })
        };
        tokio::time::sleep(Duration::from_millis(20)).await;
        assert!(!producer.is_finished(), "the second push waits");
        assert_eq!(q.pop_blocking().unwrap().payload, vec![1]);
        assert_eq!(producer.await.unwrap(), 0);
        assert_eq!(q.pop_blocking().unwrap().payload, vec![2]);
    }
}

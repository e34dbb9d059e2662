//! `zenoh.subscribe`: emits the messages published on a zenoh key expression.
//!
//! It skips, counts (as discarded) and warns about samples it cannot take: without or with a
//! bad header, of another type or schema (naming both), or whose CBOR does not decode; a peer
//! cannot end it with one bad sample. It counts gaps in the sequence numbers as lost on the
//! link (a jump beyond 2²⁴ messages is not counted, only reported), passes the producer's
//! watermarks on, ends with the producer's
//! end-of-stream marker, and watches the producer's liveliness: when it is lost the node
//! fails with "link lost" (`link.on_lost = "exit"`) or waits for it to come back.
//!
//! A stream has one producer: the publisher whose zenoh source info (its entity id) came
//! with the first sample taken. Samples of any other source, and samples without source
//! info, are skipped and counted like bad ones, so another peer on the key can neither end
//! the stream with a forged end marker nor corrupt its counts; once the producer's liveliness
//! is lost, the next producer's samples are taken. (The source info is what the peer says it
//! is: on an open network a peer that reads the traffic can claim the producer's id. Only
//! authentication, `transport.auth` in the zenoh configuration, keeps other peers out.)

use super::session::{self, SessionConfig};
use super::{
    batch_items, zerr, Endpoint, Header, HeaderCodec, LinkConfig, OnLost, SampleKind,
    SubscribeLinkConfig,
};
use ::zenoh::handlers::{FifoChannel, FifoChannelHandler};
use ::zenoh::sample::Sample;
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    BuildContext, ConfigError, Dynamic, Kind, MsgType, NodeImpl, OpError, Operator, Out, Packet,
    PortSpec, Source, SourceContext, StopSignal, Timestamp,
};
use std::path::PathBuf;
use std::sync::Arc;

/// Parameters of `zenoh.subscribe`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Key expression to subscribe to. Required.
    pub key: String,
    /// Message type expected, e.g. "Landmarks". Required.
    #[serde(rename = "type")]
    pub type_name: String,
    /// Zenoh session (on a host of a deployment: that host's table).
    #[serde(default)]
    pub session: SessionConfig,
    /// Link options of the receiving end.
    #[serde(default)]
    pub link: SubscribeLinkConfig,
    /// The host that publishes, for messages. Default: none.
    #[serde(default)]
    pub from_host: Option<String>,
}

pub struct ZenohSubscribe {
    key: String,
    ty: MsgType,
    fingerprint: u64,
    codec: HeaderCodec,
    session_cfg: SessionConfig,
    config_path: Option<PathBuf>,
    link: LinkConfig,
    from: String,
    session: Option<Arc<::zenoh::Session>>,
    subscriber: Option<::zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>>,
    liveliness: Option<::zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>>,
}

/// The output; its type is the node's `type` parameter.
const OUT: Out<Dynamic> = Out::new("out", "the messages received, of type `type`").from_config();

impl Operator for ZenohSubscribe {
    const NAME: &'static str = "zenoh.subscribe";
    const SUMMARY: &'static str =
        "Emits the messages published on a zenoh key expression (checks type and schema)";
    const KIND: Kind = Kind::Source;
    type Config = Config;

    fn outputs() -> Vec<PortSpec> {
        vec![OUT.spec()]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        let from = match &c.from_host {
            Some(h) => format!("`{}` from host `{h}`", c.key),
            None => format!("`{}`", c.key),
        };
        let e = Endpoint::new(c.key, &c.type_name, c.session, c.link.to_link(), ctx)?;
        Ok(NodeImpl::Source(Box::new(ZenohSubscribe {
            fingerprint: e.ty.fingerprint(),
            codec: HeaderCodec::new(&e.ty),
            ty: e.ty,
            config_path: e.config_path,
            key: e.key,
            session_cfg: e.session,
            link: e.link,
            from,
            session: None,
            subscriber: None,
            liveliness: None,
        })))
    }
}

/// What one sample means for the stream.
enum Step {
    Data(Packet, u64),
    /// Several messages, the first numbered `seq` (see the module above).
    Batch(u64),
    Watermark(Timestamp),
    /// The end; `seq` is the number of messages published.
    End(u64),
}

/// Where a stream is: the sequence number expected next, messages received.
#[derive(Default)]
struct Stream {
    next_seq: Option<u64>,
    received: u64,
    /// Samples skipped because they could not be taken (see [`ZenohSubscribe::reject`]).
    rejected: u64,
    /// The producer: the source of the first sample taken since the link came up.
    producer: Option<::zenoh::session::EntityGlobalId>,
    /// Messages fetched from the publisher's latch (`link.latch`), by number, not yet passed
    /// on; and its end marker's count, if it had ended.
    latched: Vec<(u64, Packet)>,
    latched_end: Option<u64>,
    /// The last message passed on from the latch: the stream's copies up to it are skipped.
    latched_upto: Option<u64>,
}

/// A jump of the sequence numbers beyond this many messages is not counted as messages lost
/// (a forged or corrupt number would otherwise count up to 2⁶⁴ of them).
const MAX_GAP: u64 = 1 << 24;

impl ZenohSubscribe {
    /// Passes one sample on; true at the end of the stream.
    async fn take(
        &self,
        sample: &Sample,
        ctx: &mut SourceContext,
        stream: &mut Stream,
    ) -> Result<bool, OpError> {
        let step = match self
            .source(sample, stream)
            .and_then(|_| self.decode(sample))
        {
            Ok(step) => step,
            Err(e) => {
                self.reject(ctx, stream, &e);
                return Ok(false);
            }
        };
        if stream.producer.is_none() {
            stream.producer = sample.source_info().map(|s| *s.source_id());
        }
        match step {
            Step::Data(packet, seq) => {
                self.deliver(packet, seq, ctx, stream).await;
                Ok(false)
            }
            Step::Batch(first) => {
                let bytes = sample.payload().to_bytes();
                for (k, item) in batch_items(&bytes).enumerate() {
                    let seq = first.saturating_add(k as u64);
                    let (time, message) = match item {
                        Ok(item) => item,
                        Err(e) => {
                            let e = format!("{}: batch from message {first}: {e}", self.from);
                            self.reject(ctx, stream, &OpError::new(e));
                            break;
                        }
                    };
                    match self.packet(message, time, seq) {
                        Ok(packet) => self.deliver(packet, seq, ctx, stream).await,
                        Err(e) => self.reject(ctx, stream, &e),
                    }
                }
                Ok(false)
            }
            Step::Watermark(t) => {
                // Not while latched messages (earlier ones) wait to go.
                if stream.latched.is_empty() {
                    ctx.out.advance_to(t);
                }
                Ok(false)
            }
            Step::End(published) => {
                self.pass_latched(Some(published), ctx, stream).await;
                // Messages lost after the last one received.
                if let Some(n) = stream.next_seq {
                    if published > n && published - n <= MAX_GAP {
                        ctx.out.link_lost(published - n);
                    }
                }
                Ok(true)
            }
        }
    }

    /// Asks the publisher's latch (`link.latch`) for what it kept: a subscriber that joins late
    /// still gets the messages sent once. They are passed on before the stream's first message
    /// numbered after them, or after [`LATCH_WAIT`] if none comes.
    async fn fetch_latched(
        &self,
        session: &::zenoh::Session,
        ctx: &mut SourceContext,
        stream: &mut Stream,
    ) -> Result<(), OpError> {
        let replies = session
            .get(self.key.clone())
            // Every reply is on the same key: zenoh's default would keep only the latest.
            .consolidation(::zenoh::query::ConsolidationMode::None)
            .timeout(std::time::Duration::from_secs(2))
            .with(FifoChannel::new(1024))
            .await
            .map_err(zerr(&self.key))?;
        while let Ok(reply) = replies.recv_async().await {
            let Ok(sample) = reply.result() else {
                continue;
            };
            match self
                .source(sample, stream)
                .and_then(|_| self.decode(sample))
            {
                Ok(Step::Data(packet, seq)) => stream.latched.push((seq, packet)),
                Ok(Step::End(published)) => stream.latched_end = Some(published),
                // A latch keeps single messages.
                Ok(Step::Batch(_) | Step::Watermark(_)) => {}
                Err(e) => {
                    self.reject(ctx, stream, &e);
                    continue;
                }
            }
            if stream.producer.is_none() {
                stream.producer = sample.source_info().map(|s| *s.source_id());
            }
        }
        stream.latched.sort_by_key(|(seq, _)| *seq);
        if !stream.latched.is_empty() || stream.latched_end.is_some() {
            tracing::info!(
                "{}: {} message(s) from the publisher's latch{}",
                self.from,
                stream.latched.len(),
                if stream.latched_end.is_some() {
                    " (the stream had ended)"
                } else {
                    ""
                }
            );
        }
        Ok(())
    }

    /// Passes on the latched messages numbered before `before` (all of them for None).
    async fn pass_latched(
        &self,
        before: Option<u64>,
        ctx: &mut SourceContext,
        stream: &mut Stream,
    ) {
        let split = match before {
            Some(b) => stream.latched.partition_point(|(seq, _)| *seq < b),
            None => stream.latched.len(),
        };
        let rest = stream.latched.split_off(split);
        for (seq, packet) in std::mem::replace(&mut stream.latched, rest) {
            if stream.latched_upto.is_some_and(|upto| seq <= upto) {
                continue;
            }
            stream.latched_upto = Some(seq);
            stream.received += 1;
            ctx.out.forward(&OUT, packet).await;
        }
    }

    /// Checks that a sample comes from the stream's producer (see the module above).
    fn source(&self, sample: &Sample, stream: &Stream) -> Result<(), OpError> {
        let Some(info) = sample.source_info() else {
            return Err(OpError::new(format!(
                "{}: a sample without zenoh source info (not from a sonarflow publisher)",
                self.from
            )));
        };
        match stream.producer {
            Some(p) if p != *info.source_id() => Err(OpError::new(format!(
                "{}: a sample from {}, not from the producer of this stream ({})",
                self.from,
                entity(info.source_id()),
                entity(&p)
            ))),
            _ => Ok(()),
        }
    }

    /// Skips a sample (or a batch's message) that cannot be taken: a peer's bad sample must
    /// not end the stream. Counted as discarded in the metrics, with a warning on the 1st,
    /// 10th, 100th, … one.
    fn reject(&self, ctx: &mut SourceContext, stream: &mut Stream, e: &OpError) {
        stream.rejected += 1;
        ctx.out.discard(1);
        let n = stream.rejected;
        if n == 1 || (n as f64).log10().fract() == 0.0 {
            tracing::warn!("skipped a sample that cannot be taken ({n} so far): {e}");
        }
    }

    /// Passes a message on, counting the messages the sequence numbers say were lost.
    async fn deliver(
        &self,
        packet: Packet,
        seq: u64,
        ctx: &mut SourceContext,
        stream: &mut Stream,
    ) {
        if !stream.latched.is_empty() {
            // The stream is live from here: the latched messages after this one come with it.
            self.pass_latched(Some(seq), ctx, stream).await;
            stream.latched.clear();
        }
        if stream.latched_upto.is_some_and(|upto| seq <= upto) {
            // Already passed on from the latch.
            return;
        }
        match stream.next_seq {
            None if seq > 0 => tracing::info!("{}: joined at message {seq}", self.from),
            Some(n) if seq > n && seq - n <= MAX_GAP => ctx.out.link_lost(seq - n),
            Some(n) if seq > n => tracing::warn!(
                "{}: message {seq} after {}: a jump too large to be messages lost, not counted",
                self.from,
                n - 1
            ),
            Some(n) if seq < n => tracing::warn!(
                "{}: the producer restarted (message {seq} after {})",
                self.from,
                n - 1
            ),
            _ => {}
        }
        stream.next_seq = Some(seq.saturating_add(1));
        stream.received += 1;
        ctx.out.forward(&OUT, packet).await;
    }

    fn decode(&self, sample: &Sample) -> Result<Step, OpError> {
        let Some(att) = sample.attachment() else {
            return Err(OpError::new(format!(
                "{}: a sample without a sonarflow header (is the publisher a sonarflow graph?)",
                self.from
            )));
        };
        let att = att.to_bytes();
        if let Some((time, seq)) = self.codec.read_data(&att) {
            return self.data(sample, time, seq);
        }
        if let Some((_, seq)) = self.codec.read_batch(&att) {
            return Ok(Step::Batch(seq));
        }
        let h = Header::decode(&att)
            .map_err(|e| OpError::new(format!("{}: bad sample header: {e}", self.from)))?;
        if h.type_name != self.ty.name || h.fingerprint != self.fingerprint {
            return Err(OpError::new(format!(
                "{}: received `{}` (schema {:016x}), but this link carries `{}` (schema {:016x}); \
                 the two sides disagree on the message type or were built from different versions",
                self.from, h.type_name, h.fingerprint, self.ty.name, self.fingerprint
            )));
        }
        Ok(match h.kind {
            SampleKind::Data => return self.data(sample, h.time_ns, h.seq),
            SampleKind::Batch => Step::Batch(h.seq),
            SampleKind::Watermark => Step::Watermark(Timestamp(h.time_ns)),
            SampleKind::End => Step::End(h.seq),
        })
    }

    fn data(&self, sample: &Sample, time_ns: i64, seq: u64) -> Result<Step, OpError> {
        let bytes = sample.payload().to_bytes();
        Ok(Step::Data(self.packet(&bytes, time_ns, seq)?, seq))
    }

    /// Message `seq`, from its CBOR.
    fn packet(&self, bytes: &[u8], time_ns: i64, seq: u64) -> Result<Packet, OpError> {
        let data = self.ty.from_cbor(bytes).map_err(|e| {
            OpError::new(format!(
                "{}: message {seq} does not decode as `{}`: {e}",
                self.from, self.ty.name
            ))
        })?;
        Ok(Packet {
            time: Timestamp(time_ns),
            data,
            type_name: self.ty.name,
        })
    }
}

impl ZenohSubscribe {
    /// A change of the producer's liveliness: whether it is alive now. Its loss fails the node
    /// (`on_lost = "exit"`) or is waited out.
    fn liveliness(
        &self,
        event: &Sample,
        alive: bool,
        stream: &mut Stream,
    ) -> Result<bool, OpError> {
        match event.kind() {
            ::zenoh::sample::SampleKind::Put => {
                if !alive {
                    tracing::info!("{}: link up", self.from);
                }
                Ok(true)
            }
            ::zenoh::sample::SampleKind::Delete => {
                // A producer that comes back is a new publisher.
                stream.producer = None;
                match self.link.on_lost {
                    OnLost::Exit => Err(OpError::new(format!(
                        "link lost: the producer of {} went away after {} message(s)",
                        self.from, stream.received
                    ))),
                    OnLost::Wait => {
                        tracing::warn!(
                            "{}: link lost after {} message(s); waiting for it to come back",
                            self.from,
                            stream.received
                        );
                        Ok(false)
                    }
                }
            }
        }
    }

    fn warn_unseen(&self) {
        tracing::warn!(
            "{}: no producer seen in {} s; still waiting (is the producing host running and \
             reachable? a stream that ended before this subscriber joined is gone unless its \
             link has `latch`)",
            self.from,
            UNSEEN_AFTER.as_secs()
        );
    }
}

/// How long a subscriber that fetched a publisher's latch waits for the stream itself before
/// passing the latched messages on.
const LATCH_WAIT: std::time::Duration = std::time::Duration::from_millis(500);

/// After how long a subscriber says that it has seen no producer.
const UNSEEN_AFTER: std::time::Duration = std::time::Duration::from_secs(5);

/// A zenoh entity as `session/entity`.
fn entity(id: &::zenoh::session::EntityGlobalId) -> String {
    format!("{}/{}", id.zid(), id.eid())
}

#[async_trait]
impl Source for ZenohSubscribe {
    fn output_type(&self, _: &str) -> Option<MsgType> {
        Some(self.ty)
    }

    async fn prepare(&mut self, _stop: &StopSignal) -> Result<(), OpError> {
        let s = session::shared(&self.session_cfg, self.config_path.as_ref()).await?;
        let sub = s
            .declare_subscriber(self.key.clone())
            .with(FifoChannel::new(self.link.queue))
            .await
            .map_err(zerr(&self.key))?;
        let live = s
            .liveliness()
            .declare_subscriber(self.key.clone())
            .history(true)
            .with(FifoChannel::new(16))
            .await
            .map_err(zerr(&self.key))?;
        self.subscriber = Some(sub);
        self.liveliness = Some(live);
        self.session = Some(s);
        Ok(())
    }

    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        let (Some(sub), Some(live)) = (self.subscriber.take(), self.liveliness.take()) else {
            return Err(OpError::new("zenoh.subscribe run before it was prepared"));
        };
        let mut alive = false;
        let mut stream = Stream::default();
        let stop = ctx.stop.clone();
        // The waits on liveliness and on the stop signal live across iterations: made afresh
        // per sample, each would register and unregister itself every time.
        let stopped = stop.wait();
        tokio::pin!(stopped);
        let mut live_event = Box::pin(live.recv_async());
        let mut live_open = true;
        // The latch is asked until it answers or the stream itself comes (the session may
        // not reach the publisher yet, and a stream that has ended has no liveliness to wait
        // for).
        let mut ask_latch = self.link.latch > 0;
        let mut latch_ask = tokio::time::interval(LATCH_WAIT);
        let latch_wait = tokio::time::sleep(LATCH_WAIT);
        tokio::pin!(latch_wait);
        let mut latch_pending = false;
        // Nothing waits without saying why: a producer never seen is reported once.
        let unseen = tokio::time::sleep(UNSEEN_AFTER);
        tokio::pin!(unseen);
        let mut unseen_reported = false;
        loop {
            tokio::select! {
                biased;
                _ = &mut unseen, if !unseen_reported => {
                    unseen_reported = true;
                    if !alive && stream.received == 0 && stream.next_seq.is_none() {
                        self.warn_unseen();
                    }
                }
                _ = latch_ask.tick(), if ask_latch => {
                    if stream.next_seq.is_some() {
                        ask_latch = false;
                        continue;
                    }
                    if let Some(s) = self.session.clone() {
                        self.fetch_latched(&s, ctx, &mut stream).await?;
                    }
                    if !stream.latched.is_empty() || stream.latched_end.is_some() {
                        ask_latch = false;
                        latch_pending = true;
                        latch_wait.as_mut().reset(tokio::time::Instant::now() + LATCH_WAIT);
                    }
                }
                // Nothing newer came: what the latch gave goes on (and a stream that had
                // ended is over).
                _ = &mut latch_wait, if latch_pending => {
                    latch_pending = false;
                    self.pass_latched(None, ctx, &mut stream).await;
                    if stream.latched_end.is_some() && stream.next_seq.is_none() {
                        tracing::info!(
                            "{}: end of stream (from the latch) after {} message(s)",
                            self.from,
                            stream.received
                        );
                        break;
                    }
                }
                // Data first: what the producer sent before it went away is still taken.
                sample = sub.recv_async() => {
                    let Ok(mut sample) = sample else {
                        return Err(OpError::new(format!("{}: subscription closed", self.from)));
                    };
                    // Take everything already queued before looking at the other events.
                    let ended = loop {
                        if self.take(&sample, ctx, &mut stream).await? {
                            break true;
                        }
                        match sub.try_recv() {
                            Ok(Some(next)) => sample = next,
                            _ => break false,
                        }
                    };
                    if ended {
                        tracing::info!(
                            "{}: end of stream after {} message(s)",
                            self.from,
                            stream.received
                        );
                        break;
                    }
                }
                event = &mut live_event, if live_open => {
                    live_event.set(live.recv_async());
                    let Ok(event) = event else {
                        // The session is closing: no more liveliness news.
                        live_open = false;
                        continue;
                    };
                    alive = self.liveliness(&event, alive, &mut stream)?;
                }
                _ = &mut stopped => break,
            }
        }
        if stream.rejected > 0 {
            tracing::warn!(
                "{}: {} sample(s) skipped that could not be taken (no or bad header, another type, bad CBOR)",
                self.from,
                stream.rejected
            );
        }
        // Leaving tells the producer that everything was taken.
        drop(live_event);
        drop(sub);
        drop(live);
        Ok(())
    }
}

//! The test operators and the graph runner of `runtime_behaviour.rs`: sources, sinks and
//! transforms with the behaviours the runtime's tests need (slow, jittered, failing, sparse,
//! batching, stuck).

pub use async_trait::async_trait;
pub use schemars::JsonSchema;
pub use serde::{Deserialize, Serialize};
pub use sonarflow::runtime::graph::{self, SourceMap};
pub use sonarflow::runtime::ops::Tick;
pub use sonarflow::runtime::{
    self as rt, BuildContext, ConfigError, Dynamic, In, Kind, Message, NodeImpl, OpError, Operator,
    Out, Outputs, PortSpec, Process, Received, Registry, RunReport, Source, SourceContext,
    Timestamp,
};

pub const ANY_IN: In<Dynamic> = In::new("in", "");
pub const ITEMS: Out<Item> = Out::new("out", "");
pub const TICKS_IN: In<Tick> = In::new("in", "");
pub const TICKS: Out<Tick> = Out::new("out", "");
pub const QUIET: Out<Item> = Out::new("quiet", "");
pub const BUSY: Out<Item> = Out::new("busy", "");
pub use std::collections::HashMap;
pub use std::path::Path;
pub use std::sync::{Arc, Mutex};
pub use std::time::Duration;

/// What the recording sinks saw, by recorder key.
#[derive(Default, Clone)]
pub struct Seen {
    /// (input port, sensor time, payload address, tag)
    pub items: Vec<(usize, i64, usize, String)>,
    pub finished: bool,
}

pub static SEEN: Mutex<Option<HashMap<String, Seen>>> = Mutex::new(None);

pub fn seen(key: &str) -> Seen {
    SEEN.lock()
        .unwrap()
        .as_ref()
        .and_then(|m| m.get(key).cloned())
        .unwrap_or_default()
}

pub fn record(key: &str, f: impl FnOnce(&mut Seen)) {
    let mut g = SEEN.lock().unwrap();
    f(g.get_or_insert_with(HashMap::new)
        .entry(key.to_string())
        .or_default());
}

/// A stamped value from a test source.
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
pub struct Item {
    pub source: String,
    pub n: u64,
}
impl Message for Item {
    const TYPE_NAME: &'static str = "Item";
}

/// `test.record`: stores what it receives; optionally slow.
#[derive(Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RecordConfig {
    key: String,
    #[serde(default)]
    delay_us: u64,
}
pub struct Recorder {
    key: String,
    delay: Duration,
}
impl Operator for Recorder {
    const NAME: &'static str = "test.record";
    const SUMMARY: &'static str = "records what it receives";
    const KIND: Kind = Kind::Sink;
    type Config = RecordConfig;
    fn inputs() -> Vec<PortSpec> {
        vec![ANY_IN.many().spec()]
    }
    fn build(c: RecordConfig, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Process(Box::new(Recorder {
            key: c.key,
            delay: Duration::from_micros(c.delay_us),
        })))
    }
}
#[async_trait]
impl Process for Recorder {
    async fn on_message(&mut self, msg: Received, _: &mut Outputs) -> Result<(), OpError> {
        let (input, p) = (0, msg.packet); // the one input port
        if !self.delay.is_zero() {
            tokio::time::sleep(self.delay).await;
        }
        let tag = p
            .as_ref::<Item>()
            .map(|i| format!("{}{}", i.source, i.n))
            .unwrap_or_default();
        let addr = Arc::as_ptr(&p.data) as *const () as usize;
        record(&self.key, |s| s.items.push((input, p.time.0, addr, tag)));
        Ok(())
    }
    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        record(&self.key, |s| s.finished = true);
        Ok(())
    }
}

/// `test.jitter`: emits `count` items at times `offset + k * step` with random wall delays.
#[derive(Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JitterConfig {
    name: String,
    count: u64,
    offset: i64,
    step: i64,
    max_delay_us: u64,
}
pub struct Jitter(JitterConfig);
impl Operator for Jitter {
    const NAME: &'static str = "test.jitter";
    const SUMMARY: &'static str = "items with random delays";
    const KIND: Kind = Kind::Source;
    type Config = JitterConfig;
    fn outputs() -> Vec<PortSpec> {
        vec![ITEMS.spec()]
    }
    fn build(c: JitterConfig, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Source(Box::new(Jitter(c))))
    }
}
#[async_trait]
impl Source for Jitter {
    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        for n in 0..self.0.count {
            let us = rand::random_range(0..=self.0.max_delay_us);
            tokio::time::sleep(Duration::from_micros(us)).await;
            let t = Timestamp(self.0.offset + n as i64 * self.0.step);
            let item = Item {
                source: self.0.name.clone(),
                n,
            };
            ctx.out.send(&ITEMS, t, item).await;
        }
        Ok(())
    }
}

/// `test.fail`: forwards ticks, then errors or panics at message `at`.
#[derive(Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FailConfig {
    at: u64,
    panic: bool,
}
pub struct Fail {
    at: u64,
    panic: bool,
    seen: u64,
}
impl Operator for Fail {
    const NAME: &'static str = "test.fail";
    const SUMMARY: &'static str = "fails on purpose";
    const KIND: Kind = Kind::Transform;
    type Config = FailConfig;
    fn inputs() -> Vec<PortSpec> {
        vec![TICKS_IN.spec()]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![TICKS.spec()]
    }
    fn build(c: FailConfig, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Process(Box::new(Fail {
            at: c.at,
            panic: c.panic,
            seen: 0,
        })))
    }
}
#[async_trait]
impl Process for Fail {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        if self.seen == self.at {
            if self.panic {
                panic!("sensor exploded at message {}", self.seen);
            }
            return Err(OpError::new(format!(
                "sensor fault at message {}",
                self.seen
            )));
        }
        self.seen += 1;
        out.forward(&TICKS, msg.packet).await;
        Ok(())
    }
}

/// `test.sparse`: one item on `quiet` at time 0, then `count` items on `busy`, 1 ms apart.
#[derive(Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SparseConfig {
    count: u64,
}
pub struct Sparse(u64);
impl Operator for Sparse {
    const NAME: &'static str = "test.sparse";
    const SUMMARY: &'static str = "a busy and a quiet output";
    const KIND: Kind = Kind::Source;
    type Config = SparseConfig;
    fn outputs() -> Vec<PortSpec> {
        vec![QUIET.spec(), BUSY.spec()]
    }
    fn build(c: SparseConfig, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Source(Box::new(Sparse(c.count))))
    }
}
#[async_trait]
impl Source for Sparse {
    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        let item = |n| Item {
            source: "s".into(),
            n,
        };
        ctx.out.send(&QUIET, Timestamp(0), item(0)).await;
        for n in 1..=self.0 {
            tokio::time::sleep(Duration::from_millis(1)).await;
            ctx.out.send(&BUSY, Timestamp(n as i64 * 10), item(n)).await;
        }
        Ok(())
    }
}

/// `test.marks`: records the watermarks it is told of (as items tagged "mark").
pub struct Marks {
    key: String,
}
impl Operator for Marks {
    const NAME: &'static str = "test.marks";
    const SUMMARY: &'static str = "records watermarks";
    const KIND: Kind = Kind::Sink;
    type Config = RecordConfig;
    fn inputs() -> Vec<PortSpec> {
        vec![ANY_IN.spec()]
    }
    fn build(c: RecordConfig, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Process(Box::new(Marks { key: c.key })))
    }
}
#[async_trait]
impl Process for Marks {
    async fn on_message(&mut self, msg: Received, _: &mut Outputs) -> Result<(), OpError> {
        let p = msg.packet;
        record(&self.key, |s| {
            s.items.push((0, p.time.0, 0, "message".into()))
        });
        Ok(())
    }
    fn watermark_interval(&self) -> Option<Duration> {
        Some(Duration::from_millis(2))
    }
    async fn on_watermark(&mut self, t: Timestamp, _: &mut Outputs) -> Result<(), OpError> {
        record(&self.key, |s| s.items.push((0, t.0, 0, "mark".into())));
        Ok(())
    }
}

/// `test.gather`: holds what it receives and records it only when told its input is empty
/// (`on_idle`), as a publisher that packs queued messages does; each message takes 50 µs.
pub struct Gather {
    key: String,
    held: Vec<i64>,
}
impl Operator for Gather {
    const NAME: &'static str = "test.gather";
    const SUMMARY: &'static str = "records held messages when idle";
    const KIND: Kind = Kind::Sink;
    type Config = RecordConfig;
    fn inputs() -> Vec<PortSpec> {
        vec![ANY_IN.spec()]
    }
    fn build(c: RecordConfig, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Process(Box::new(Gather {
            key: c.key,
            held: Vec::new(),
        })))
    }
}
#[async_trait]
impl Process for Gather {
    async fn on_message(&mut self, msg: Received, _: &mut Outputs) -> Result<(), OpError> {
        let p = msg.packet;
        std::thread::sleep(Duration::from_micros(50));
        self.held.push(p.time.0);
        Ok(())
    }
    fn wants_idle(&self) -> bool {
        true
    }
    async fn on_idle(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        let held = std::mem::take(&mut self.held);
        let n = held.len();
        record(&self.key, |s| {
            for t in held {
                s.items.push((n, t, 0, "flushed".into()));
            }
        });
        Ok(())
    }
    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        let left = self.held.len();
        record(&self.key, |s| s.finished = left == 0);
        Ok(())
    }
}

/// `test.batch`: holds `n` messages, then sends them all (a mapper's batches, a smoother's
/// window): its output's time lags its input's by up to `n` messages.
#[derive(Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BatchConfig {
    n: usize,
}
pub struct Batch {
    n: usize,
    held: Vec<rt::Packet>,
}
impl Operator for Batch {
    const NAME: &'static str = "test.batch";
    const SUMMARY: &'static str = "holds n messages, then sends them";
    const KIND: Kind = Kind::Transform;
    const HOLDS_BACK: Option<&'static str> = Some("`n` messages");
    type Config = BatchConfig;
    fn inputs() -> Vec<PortSpec> {
        vec![TICKS_IN.spec()]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![TICKS.spec()]
    }
    fn build(c: BatchConfig, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Process(Box::new(Batch {
            n: c.n,
            held: Vec::new(),
        })))
    }
}
#[async_trait]
impl Process for Batch {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        self.held.push(msg.packet);
        if self.held.len() >= self.n {
            for p in std::mem::take(&mut self.held) {
                out.forward(&TICKS, p).await;
            }
        }
        Ok(())
    }
    async fn on_finish(&mut self, out: &mut Outputs) -> Result<(), OpError> {
        for p in std::mem::take(&mut self.held) {
            out.forward(&TICKS, p).await;
        }
        Ok(())
    }
}

/// `test.stuck`: takes its first message and never returns from it (a node that cannot
/// drain).
pub struct Stuck;
impl Operator for Stuck {
    const NAME: &'static str = "test.stuck";
    const SUMMARY: &'static str = "never finishes its first message";
    const KIND: Kind = Kind::Sink;
    type Config = BatchConfig;
    fn inputs() -> Vec<PortSpec> {
        vec![ANY_IN.spec()]
    }
    fn build(_: BatchConfig, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Process(Box::new(Stuck)))
    }
}
#[async_trait]
impl Process for Stuck {
    async fn on_message(&mut self, _: Received, _: &mut Outputs) -> Result<(), OpError> {
        tokio::time::sleep(Duration::from_secs(3600)).await;
        Ok(())
    }
}

pub fn registry() -> Registry {
    let mut reg = sonarflow::registry();
    reg.register::<Recorder>()
        .register::<Gather>()
        .register::<Jitter>()
        .register::<Fail>()
        .register::<Sparse>()
        .register::<Marks>()
        .register::<Batch>()
        .register::<Stuck>();
    reg
}

pub fn run_text(text: &str) -> RunReport {
    run_with(text, rt::RunOptions::default())
}

pub fn run_with(text: &str, opts: rt::RunOptions) -> RunReport {
    let mut sources = SourceMap::new();
    let plan = match graph::plan_text(Path::new("test.toml"), text, &[], &registry(), &mut sources)
    {
        Ok(p) => p,
        Err(d) => panic!(
            "{}",
            d.iter().map(|d| d.render(&sources)).collect::<String>()
        ),
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(rt::run(plan, opts))
}

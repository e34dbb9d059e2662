//! `sink.foxglove`: a Foxglove WebSocket server (the SDK's `WebSocketServer`) showing its
//! inputs live, as the well-known schemas of [`super`], plus the graph's own counters on
//! `/sonarflow/metrics` (JSON) for the Plot panel.
//!
//! The server never holds the graph back: a message is converted only when a client is
//! subscribed to its channel, and the SDK queues at most `backlog` messages per client,
//! dropping the oldest when a client stops reading (a slow viewer loses frames, the vehicle
//! does not slow down). The SDK does not count what it drops for a client; what this node
//! sent is counted per input edge and logged at the end.

use super::{Publisher, ViewConfig};
use async_trait::async_trait;
use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, WebSocketServerHandle};
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, Dynamic, In, Kind, NodeImpl, NodeInfo, OpError, Operator,
    Outputs, PortSpec, Process, Received, StopSignal,
};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Parameters of `sink.foxglove`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Address to listen on. Default "127.0.0.1" (this machine only); "0.0.0.0" for every
    /// interface.
    #[serde(default = "default_address")]
    pub address: String,
    /// TCP port. Default 8765 (Foxglove's default); 0 takes a free one (see `port_file`).
    #[serde(default = "default_port")]
    pub port: u16,
    /// A file to write the port listened on into, relative to the graph file (for scripts
    /// that start the graph with `port = 0`). Default none.
    #[serde(default)]
    pub port_file: Option<String>,
    /// Messages queued per client before the oldest are dropped. Default 1024 (the SDK's).
    #[serde(default = "default_backlog")]
    pub backlog: usize,
    /// Wait at the start, at most this long, seconds, for a client subscribed to every
    /// channel (the graph waits too, held by its queues), so a viewer sees the run from its
    /// first message. Default 0: no wait.
    #[serde(default)]
    pub wait_for_client_s: f64,
    /// Keep serving this long after the last message, seconds, so what the clients' queues
    /// hold reaches them before the server closes. Default 1.
    #[serde(default = "default_linger")]
    pub linger_s: f64,
    /// How often the graph's counters go to `/sonarflow/metrics`, seconds (wall clock); 0
    /// never. Default 1.
    #[serde(default = "default_metrics")]
    pub metrics_period_s: f64,
    /// How the inputs are drawn (waterfall size, image rate, fan width).
    #[serde(default)]
    pub view: ViewConfig,
}

fn default_address() -> String {
    "127.0.0.1".into()
}
fn default_port() -> u16 {
    8765
}
fn default_backlog() -> usize {
    1024
}
fn default_linger() -> f64 {
    1.0
}
fn default_metrics() -> f64 {
    1.0
}

pub struct FoxgloveSink {
    config: Config,
    port_file: Option<std::path::PathBuf>,
    node: String,
    ctx: Arc<Context>,
    server: Option<WebSocketServerHandle>,
    publisher: Option<Publisher>,
    metrics_channel: Option<Arc<RawChannel>>,
    info: Option<NodeInfo>,
    started: Instant,
    last_metrics: Option<Instant>,
    /// The latest sensor time seen: the metrics' log time, so they sit on the data's timeline.
    latest: i64,
    received: u64,
}

const IN: In<Dynamic> = In::new("in", "the outputs to show, any number").many();

impl Operator for FoxgloveSink {
    const NAME: &'static str = "sink.foxglove";
    const SUMMARY: &'static str =
        "Serves its inputs live to Foxglove / Lichtblick (WebSocket, well-known schemas)";
    const KIND: Kind = Kind::Sink;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![IN.spec()]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        if c.address.parse::<std::net::IpAddr>().is_err() {
            return Err(ConfigError::key(
                "address",
                format!(
                    "`{}` is not an IP address (\"127.0.0.1\", \"0.0.0.0\")",
                    c.address
                ),
            ));
        }
        check::count_in("backlog", c.backlog as u64, 1, 1 << 20)?;
        check::in_range("wait_for_client_s", c.wait_for_client_s, 0.0, 86_400.0)?;
        check::in_range("linger_s", c.linger_s, 0.0, 3600.0)?;
        check::in_range("metrics_period_s", c.metrics_period_s, 0.0, 3600.0)?;
        c.view.check()?;
        Ok(NodeImpl::Process(Box::new(FoxgloveSink {
            port_file: c.port_file.as_deref().map(|p| ctx.resolve_path(p)),
            config: c,
            node: ctx.node.clone(),
            ctx: Context::new(),
            server: None,
            publisher: None,
            metrics_channel: None,
            info: None,
            started: Instant::now(),
            last_metrics: None,
            latest: 0,
            received: 0,
        })))
    }
}

impl FoxgloveSink {
    /// Sends the graph's counters now if `metrics_period_s` has passed since the last time.
    fn maybe_metrics(&mut self, force: bool) {
        let period = Duration::from_secs_f64(self.config.metrics_period_s);
        let (Some(ch), Some(info)) = (&self.metrics_channel, &self.info) else {
            return;
        };
        if !force && self.last_metrics.is_some_and(|t| t.elapsed() < period) {
            return;
        }
        self.last_metrics = Some(Instant::now());
        if !ch.has_sinks() {
            return;
        }
        let Some((nodes, edges)) = info.metrics.snapshot() else {
            return;
        };
        let link_lost: u64 = nodes.iter().map(|n| n.link_lost).sum();
        let dropped: u64 = edges.iter().map(|e| e.dropped).sum();
        let published = self.publisher.as_ref().map(|p| {
            (p.report().into_iter())
                .map(|(edge, sent, skipped)| {
                    serde_json::json!({"edge": edge, "sent": sent, "skipped": skipped})
                })
                .collect::<Vec<_>>()
        });
        let body = serde_json::json!({
            "wall_s": self.started.elapsed().as_secs_f64(),
            "clients": self.server.as_ref().map_or(0, |s| s.client_count()),
            "received": self.received,
            "link_lost": link_lost,
            "dropped": dropped,
            "published": published,
            "nodes": nodes,
            "edges": edges,
        });
        let bytes = body.to_string();
        ch.log_with_meta(
            bytes.as_bytes(),
            PartialMetadata::with_log_time(self.latest.max(0) as u64),
        );
    }
}

#[async_trait]
impl Process for FoxgloveSink {
    async fn prepare(&mut self, _stop: &StopSignal) -> Result<(), OpError> {
        // Listening before the graph starts: a port in use stops the run before the survey.
        let server = foxglove::WebSocketServer::new()
            .name(format!("sonarflow {}", self.node))
            .context(&self.ctx)
            .bind(self.config.address.clone(), self.config.port)
            .message_backlog_size(self.config.backlog)
            .start()
            .await
            .map_err(|e| {
                OpError::new(format!(
                    "cannot listen on {}:{}: {e}",
                    self.config.address, self.config.port
                ))
            })?;
        let port = server.port();
        tracing::info!(
            "{}: Foxglove WebSocket server at ws://{}:{port}",
            self.node,
            self.config.address
        );
        if let Some(path) = &self.port_file {
            super::super::write_file(path, format!("{port}\n"))?;
        }
        self.server = Some(server);
        Ok(())
    }

    async fn on_start(&mut self, info: &NodeInfo) -> Result<(), OpError> {
        self.publisher = Some(Publisher::new(
            &self.ctx,
            &info.inputs,
            self.config.view.clone(),
            false,
        )?);
        if self.config.metrics_period_s > 0.0 {
            let schema = br#"{"type":"object","description":"sonarflow run counters (NodeReport, EdgeReport)"}"#;
            self.metrics_channel = Some(
                ChannelBuilder::new("/sonarflow/metrics")
                    .context(&self.ctx)
                    .message_encoding("json")
                    .schema(foxglove::Schema::new(
                        "sonarflow.Metrics",
                        "jsonschema",
                        schema.as_slice(),
                    ))
                    .build_raw()
                    .map_err(|e| OpError::new(format!("/sonarflow/metrics: {e}")))?,
            );
        }
        self.info = Some(info.clone());
        if self.config.wait_for_client_s > 0.0 {
            let deadline = Instant::now() + Duration::from_secs_f64(self.config.wait_for_client_s);
            let subscribed = |s: &Self| s.publisher.as_ref().is_some_and(Publisher::all_subscribed);
            while !subscribed(self) && Instant::now() < deadline {
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
            if subscribed(self) {
                tracing::info!("{}: a client subscribed to every channel", self.node);
            } else {
                tracing::warn!(
                    "{}: no client subscribed to every channel within {} s; going on",
                    self.node,
                    self.config.wait_for_client_s
                );
            }
        }
        Ok(())
    }

    fn wants_idle(&self) -> bool {
        self.config.metrics_period_s > 0.0
    }

    async fn on_idle(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        self.maybe_metrics(false);
        Ok(())
    }

    async fn on_message(&mut self, msg: Received, _: &mut Outputs) -> Result<(), OpError> {
        let Some(publisher) = self.publisher.as_mut() else {
            return Err(OpError::new(
                "sink.foxglove received a message before it started",
            ));
        };
        self.latest = self.latest.max(msg.time().0);
        self.received += 1;
        publisher.publish(msg.edge(), &msg.packet)?;
        self.maybe_metrics(false);
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        self.maybe_metrics(true);
        if let Some(p) = &self.publisher {
            p.log_report(&self.node);
        }
        if self.config.linger_s > 0.0 {
            tokio::time::sleep(Duration::from_secs_f64(self.config.linger_s)).await;
        }
        if let Some(server) = self.server.take() {
            server.stop().wait().await;
        }
        Ok(())
    }
}

//! `source.oculus_live`: an Oculus M-series sonar on the network.
//!
//! Finds the sonar by its status broadcast (UDP, `status_port`) unless `address` names it,
//! connects to its data port (TCP), sends a simple fire message with the parameters below and
//! turns each SimplePingResult into an `FlsImage` (the same decoding as `source.oculus`). The
//! fire message is sent again every second (a keep-alive; the sonar ignores a repeat).
//!
//! Time: each image is stamped with the host's UTC clock when its last byte arrived; the
//! sonar's own time stamp is kept as `device_time` (and its ping counter as
//! `device_ping_id`). Run such graphs with `[graph] clock = "live"`.
//!
//! Faults: a lost connection is reconnected (backoff 0.2 s to 2 s), and the pings the sonar
//! counted meanwhile are reported as lost; garbage between messages and bad pings are
//! skipped and counted; a sonar that sends nothing for `timeout_s` (connected or not) ends the
//! run with an error that says so. Every count is in the warning at the end of the run.

use super::oculus::fls_image;
use crate::formats::oculus::{parse_simple_ping, parse_status, Fire, Splitter};
use crate::msg::FlsImage;
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, Kind, NodeImpl, OpError, Operator, Out, PortSpec, Source,
    SourceContext, Timestamp,
};
use std::net::SocketAddr;
use std::time::Duration;
use tokio::io::{AsyncReadExt, AsyncWriteExt};

/// Parameters of `source.oculus_live`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The sonar's IP address, or "discover" to take it from its status broadcast. Default
    /// "discover".
    #[serde(default = "default_address")]
    pub address: String,
    /// The sonar's TCP data port. Default 52100 (the Oculus's).
    #[serde(default = "default_data_port")]
    pub data_port: u16,
    /// The UDP port the status broadcasts come to. Default 52102 (the Oculus's).
    #[serde(default = "default_status_port")]
    pub status_port: u16,
    /// Range demand, metres. Default 10.
    #[serde(default = "default_range")]
    pub range_m: f64,
    /// Gain demand, percent (0-100). Default 50.
    #[serde(default = "default_gain")]
    pub gain_percent: f64,
    /// "low" (wide aperture, navigation) or "high" (narrow aperture, identification)
    /// frequency. Default "high".
    #[serde(default = "default_frequency")]
    pub frequency_mode: String,
    /// "lowest" (2 Hz), "low" (5), "normal" (10), "high" (15), "highest" (40) or "standby".
    /// Default "normal".
    #[serde(default = "default_rate")]
    pub ping_rate: String,
    /// Image samples: 8 or 16 bits. Default 8.
    #[serde(default = "default_bits")]
    pub data_bits: u8,
    /// Ask for a gain word per row. Default false.
    #[serde(default)]
    pub gain_words: bool,
    /// Speed of sound, m/s; 0 lets the sonar compute it from `salinity_ppt`. Default 0.
    #[serde(default)]
    pub speed_of_sound_m_s: f64,
    /// Salinity, ppt (0 fresh water, 35 sea water). Default 35.
    #[serde(default = "default_salinity")]
    pub salinity_ppt: f64,
    /// Fire message version: 2 asks for version 2 pings (with the sonar's clock and attitude),
    /// 1 for version 1. Default 2.
    #[serde(default = "default_version")]
    pub message_version: u8,
    /// Seconds without a ping (connected or not) before the run ends with an error. Default 10.
    #[serde(default = "default_timeout")]
    pub timeout_s: f64,
    /// Stop after this many images. Default: run until stopped.
    #[serde(default)]
    pub max_pings: Option<u64>,
    /// Stop after this many seconds. Default: run until stopped.
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// Largest message accepted, bytes (larger headers are garbage). Default 8 388 608.
    #[serde(default = "default_max_message")]
    pub max_message_bytes: usize,
    /// Vertical opening of the beams, degrees, passed on with the images. Default: not set.
    #[serde(default)]
    pub vertical_aperture_deg: Option<f64>,
    /// Tilt of the sonar's axis below the horizontal, degrees. Default: not set.
    #[serde(default)]
    pub tilt_deg: Option<f64>,
}

fn default_address() -> String {
    "discover".into()
}
fn default_data_port() -> u16 {
    52100
}
fn default_status_port() -> u16 {
    52102
}
fn default_range() -> f64 {
    10.0
}
fn default_gain() -> f64 {
    50.0
}
fn default_frequency() -> String {
    "high".into()
}
fn default_rate() -> String {
    "normal".into()
}
fn default_bits() -> u8 {
    8
}
fn default_salinity() -> f64 {
    35.0
}
fn default_version() -> u8 {
    2
}
fn default_timeout() -> f64 {
    10.0
}
fn default_max_message() -> usize {
    8 << 20
}

const IMAGES: Out<FlsImage> = Out::new("images", "one polar image per ping received");

pub struct OculusLive {
    cfg: Config,
    fire: Fire,
}

impl Operator for OculusLive {
    const NAME: &'static str = "source.oculus_live";
    const SUMMARY: &'static str =
        "Forward-looking sonar images from an Oculus sonar on the network";
    const KIND: Kind = Kind::Source;
    type Config = Config;

    fn outputs() -> Vec<PortSpec> {
        vec![IMAGES.spec()]
    }

    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        if c.address != "discover" && c.address.parse::<std::net::IpAddr>().is_err() {
            let why = format!("`{}` is neither an IP address nor \"discover\"", c.address);
            return Err(ConfigError::key("address", why));
        }
        check::in_range("range_m", c.range_m, 0.1, 300.0)?;
        check::in_range("gain_percent", c.gain_percent, 0.0, 100.0)?;
        check::in_range("speed_of_sound_m_s", c.speed_of_sound_m_s, 0.0, 2000.0)?;
        check::in_range("salinity_ppt", c.salinity_ppt, 0.0, 50.0)?;
        check::positive("timeout_s", c.timeout_s)?;
        check::in_range(
            "max_message_bytes",
            c.max_message_bytes as f64,
            1024.0,
            64.0 * 1048576.0,
        )?;
        if let Some(d) = c.duration_s {
            check::positive("duration_s", d)?;
        }
        let master_mode = match c.frequency_mode.as_str() {
            "low" => 1,
            "high" => 2,
            other => {
                return Err(ConfigError::key(
                    "frequency_mode",
                    format!("is \"low\" or \"high\", got `{other}`"),
                ))
            }
        };
        let rates = ["normal", "high", "highest", "low", "lowest", "standby"];
        let Some(ping_rate) = rates.iter().position(|r| *r == c.ping_rate) else {
            let why = format!("is one of {}, got `{}`", rates.join(", "), c.ping_rate);
            return Err(ConfigError::key("ping_rate", why));
        };
        if !matches!(c.data_bits, 8 | 16) {
            return Err(ConfigError::key(
                "data_bits",
                format!("is 8 or 16, got {}", c.data_bits),
            ));
        }
        if !matches!(c.message_version, 1 | 2) {
            let why = format!("is 1 or 2, got {}", c.message_version);
            return Err(ConfigError::key("message_version", why));
        }
        // Flags: range in metres, 16-bit data, gain words, simple return.
        let flags = 0x01
            | if c.data_bits == 16 { 0x02 } else { 0 }
            | if c.gain_words { 0x04 } else { 0 }
            | 0x08;
        let fire = Fire {
            version: c.message_version,
            master_mode,
            ping_rate: ping_rate as u8,
            gamma: 127,
            flags,
            range: c.range_m,
            gain_percent: c.gain_percent,
            speed_of_sound_m_s: c.speed_of_sound_m_s,
            salinity_ppt: c.salinity_ppt,
        };
        Ok(NodeImpl::Source(Box::new(OculusLive { cfg: c, fire })))
    }
}

/// What the source counted.
#[derive(Debug, Default)]
struct Counts {
    images: u64,
    connections: u64,
    lost_connections: u64,
    bad_pings: u64,
    garbage_bytes: u64,
    other_messages: u64,
    /// Pings the sonar counted that never arrived (gaps in its ping ids).
    missed_pings: u64,
}

enum Ended {
    /// Stopped, or a limit reached.
    Done,
    /// The connection went: reconnect.
    Lost(String),
}

impl OculusLive {
    /// The sonar's address: given, or from the first status message on the status port.
    async fn find(
        &self,
        ctx: &SourceContext,
        deadline: tokio::time::Instant,
    ) -> Result<Option<SocketAddr>, OpError> {
        if self.cfg.address != "discover" {
            let ip: std::net::IpAddr = self.cfg.address.parse().expect("checked when built");
            return Ok(Some(SocketAddr::new(ip, self.cfg.data_port)));
        }
        let sock = tokio::net::UdpSocket::bind(("0.0.0.0", self.cfg.status_port))
            .await
            .map_err(|e| {
                OpError::new(format!(
                    "cannot listen for Oculus status messages on UDP port {}: {e}",
                    self.cfg.status_port
                ))
            })?;
        let mut buf = vec![0u8; 2048];
        let mut ignored = 0u64;
        loop {
            let recv = tokio::time::timeout_at(deadline, sock.recv_from(&mut buf));
            let got = tokio::select! {
                r = recv => r,
                _ = ctx.stop.wait() => return Ok(None),
            };
            match got {
                Err(_) => {
                    return Err(OpError::new(format!(
                        "no Oculus status message on UDP port {} in {} s ({ignored} other datagram(s) ignored): is the sonar on and on this network?",
                        self.cfg.status_port, self.cfg.timeout_s
                    )))
                }
                Ok(Err(e)) => return Err(OpError::new(format!("status port {}: {e}", self.cfg.status_port))),
                Ok(Ok((n, from))) => match parse_status(&buf[..n]) {
                    Some((ip, part)) => {
                        // A sonar announcing 0.0.0.0 is reached at the address it sent from.
                        let ip = if ip.is_unspecified() { from.ip() } else { ip.into() };
                        tracing::info!(node = %ctx.node, "Oculus (part {part}) at {ip}, from its status message");
                        return Ok(Some(SocketAddr::new(ip, self.cfg.data_port)));
                    }
                    None => ignored += 1,
                },
            }
        }
    }

    /// One connection: fire, then images until it ends.
    async fn session(
        &self,
        ctx: &mut SourceContext,
        stream: &mut tokio::net::TcpStream,
        counts: &mut Counts,
        last_ping: &mut tokio::time::Instant,
        last_id: &mut Option<u32>,
        until: Option<tokio::time::Instant>,
    ) -> Ended {
        let fire = self.fire.encode();
        if let Err(e) = stream.write_all(&fire).await {
            return Ended::Lost(format!("sending the fire message: {e}"));
        }
        let mut split = Splitter::new(self.cfg.max_message_bytes);
        let mut buf = vec![0u8; 1 << 16];
        let mut keepalive = tokio::time::interval(Duration::from_secs(1));
        keepalive.tick().await;
        let timeout = Duration::from_secs_f64(self.cfg.timeout_s);
        loop {
            let idle = tokio::time::sleep_until(*last_ping + timeout);
            let end = async {
                match until {
                    Some(u) => tokio::time::sleep_until(u).await,
                    None => std::future::pending().await,
                }
            };
            let n = tokio::select! {
                r = stream.read(&mut buf) => match r {
                    Ok(0) => return Ended::Lost("the sonar closed the connection".into()),
                    Ok(n) => n,
                    Err(e) => return Ended::Lost(e.to_string()),
                },
                _ = keepalive.tick() => {
                    if let Err(e) = stream.write_all(&fire).await {
                        return Ended::Lost(format!("sending the fire message: {e}"));
                    }
                    continue;
                }
                _ = idle => return Ended::Lost(format!("no ping for {} s", self.cfg.timeout_s)),
                _ = end => return Ended::Done,
                _ = ctx.stop.wait() => return Ended::Done,
            };
            split.push(&buf[..n]);
            while let Some(msg) = split.pop() {
                let id = u16::from_le_bytes([msg[6], msg[7]]);
                if id != crate::formats::oculus::SIMPLE_PING_RESULT {
                    counts.other_messages += 1;
                    continue;
                }
                let p = match parse_simple_ping(&msg) {
                    Ok(p) => p,
                    Err((at, why)) => {
                        counts.bad_pings += 1;
                        if counts.bad_pings <= 10 {
                            tracing::warn!(node = %ctx.node, "bad SimplePingResult skipped (byte {at} of the message): {why}");
                        }
                        continue;
                    }
                };
                let t = Timestamp::now_utc();
                *last_ping = tokio::time::Instant::now();
                if let Some(prev) = *last_id {
                    counts.missed_pings +=
                        p.ping_id.wrapping_sub(prev).saturating_sub(1).min(1 << 20) as u64;
                }
                *last_id = Some(p.ping_id);
                let mut img = fls_image(&p, counts.images, t);
                img.vertical_aperture_deg = self.cfg.vertical_aperture_deg;
                img.tilt_deg = self.cfg.tilt_deg;
                ctx.out.send(&IMAGES, t, img).await;
                ctx.advance(1);
                counts.images += 1;
                if self.cfg.max_pings.is_some_and(|m| counts.images >= m) {
                    counts.garbage_bytes += split.garbage_bytes;
                    return Ended::Done;
                }
            }
            // Garbage is counted as the splitter finds it.
            counts.garbage_bytes += std::mem::take(&mut split.garbage_bytes);
        }
    }
}

#[async_trait]
impl Source for OculusLive {
    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        if ctx.clock.mode() != sonarflow_runtime::ClockMode::Live {
            tracing::warn!(node = %ctx.node, "a live source in a replay graph: its images carry the host's UTC time (set `[graph] clock = \"live\"`)");
        }
        if let Some(m) = self.cfg.max_pings {
            ctx.set_length(m);
        }
        let timeout = Duration::from_secs_f64(self.cfg.timeout_s);
        let until = self
            .cfg
            .duration_s
            .map(|d| tokio::time::Instant::now() + Duration::from_secs_f64(d));
        let mut last_ping = tokio::time::Instant::now();
        let Some(addr) = self.find(ctx, last_ping + timeout).await? else {
            return Ok(());
        };
        let mut counts = Counts::default();
        let mut last_id = None;
        let mut backoff = Duration::from_millis(200);
        let result = loop {
            if ctx.stop.is_stopped() || until.is_some_and(|u| tokio::time::Instant::now() >= u) {
                break Ok(());
            }
            if last_ping.elapsed() >= timeout {
                break Err(OpError::new(format!(
                    "no ping from the Oculus at {addr} for {} s ({} connection(s), {} lost): the sonar stopped answering",
                    self.cfg.timeout_s, counts.connections, counts.lost_connections
                )));
            }
            let connect = tokio::time::timeout(
                timeout.min(Duration::from_secs(2)),
                tokio::net::TcpStream::connect(addr),
            );
            let mut stream = match connect.await {
                Ok(Ok(s)) => s,
                Ok(Err(e)) => {
                    tracing::debug!(node = %ctx.node, "connecting to {addr}: {e}; retrying in {:?}", backoff);
                    tokio::select! {
                        _ = tokio::time::sleep(backoff) => {}
                        _ = ctx.stop.wait() => {}
                    }
                    backoff = (backoff * 2).min(Duration::from_secs(2));
                    continue;
                }
                Err(_) => continue,
            };
            let _ = stream.set_nodelay(true);
            counts.connections += 1;
            if counts.connections > 1 {
                tracing::warn!(node = %ctx.node, "reconnected to the Oculus at {addr} (connection {})", counts.connections);
            }
            match self
                .session(
                    ctx,
                    &mut stream,
                    &mut counts,
                    &mut last_ping,
                    &mut last_id,
                    until,
                )
                .await
            {
                Ended::Done => break Ok(()),
                Ended::Lost(why) => {
                    counts.lost_connections += 1;
                    tracing::warn!(node = %ctx.node, "lost the Oculus at {addr}: {why}; reconnecting");
                    backoff = Duration::from_millis(200);
                }
            }
        };
        let c = &counts;
        let summary = format!(
            "Oculus at {addr}: {} image(s) over {} connection(s), {} lost; {} ping(s) missed (gaps in the sonar's ping ids), {} bad ping(s), {} byte(s) of garbage, {} other message(s) skipped",
            c.images, c.connections, c.lost_connections, c.missed_pings, c.bad_pings, c.garbage_bytes, c.other_messages
        );
        if c.lost_connections + c.missed_pings + c.bad_pings + c.garbage_bytes > 0 {
            tracing::warn!(node = %ctx.node, "{summary}");
        } else {
            tracing::info!(node = %ctx.node, "{summary}");
        }
        result
    }
}

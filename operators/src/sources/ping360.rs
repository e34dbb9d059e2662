//! `source.ping360`: a Blue Robotics Ping360 scanning sonar over UDP (the BlueROV2 companion's
//! bridge, port 9092), by the ping protocol (`formats::ping`).
//!
//! The source steers the head itself: for each angle of the sector in turn it sends a
//! `transducer` command with `transmit` set and waits for the `device_data` beam at that
//! angle, which it sends on as a `SonarBeam` (bearing from the angle, 0 gradians ahead,
//! clockwise; bins the 8-bit samples; bin size sample period × sound speed / 2). Each beam is
//! stamped with the host's UTC clock when it arrived (run with `clock = "live"`).
//!
//! Faults: a reply that does not come within `reply_timeout_s` is asked for again (a device
//! restarting, a lost datagram) and counted; garbage, bad checksums and malformed replies are
//! skipped and counted; no reply at all for `timeout_s` ends the run with an error that says
//! so. The same over a serial line (`serial`, `baud`), read without blocking a runtime thread.
//! With `auto`, the device sweeps by itself (`auto_transmit`) and each `auto_device_data` beam
//! is taken as it comes; a silence of `reply_timeout_s` asks for the sweep again, and the
//! motor is turned off at the end.

use crate::formats::ping::{self, id, HeadSettings, Splitter};
use crate::msg::SonarBeam;
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, Kind, NodeImpl, OpError, Operator, Out, PortSpec, Source,
    SourceContext, Timestamp,
};
use std::net::SocketAddr;
use std::time::Duration;

/// Parameters of `source.ping360`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The device's UDP address, `host:port`. Default "192.168.2.2:9092" (the BlueROV2
    /// companion computer's bridge).
    #[serde(default = "default_address")]
    pub address: String,
    /// A serial device (`/dev/ttyUSB0`) to use instead of UDP. Default: not set (UDP).
    #[serde(default)]
    pub serial: Option<String>,
    /// The serial line's baud rate (9600-921600). Default 115200 (the Ping360's).
    #[serde(default = "default_baud")]
    pub baud: u32,
    /// Range, metres (sets the sample period for `samples`). Default 50.
    #[serde(default = "default_range")]
    pub range_m: f64,
    /// Samples per beam (200-1200). Default 250.
    #[serde(default = "default_samples")]
    pub samples: u16,
    /// Head step between beams, gradians (400 a turn). Default 6 (5.4°).
    #[serde(default = "default_step")]
    pub step_grad: u16,
    /// First angle of the sector, gradians (0 ahead, clockwise). Default 0.
    #[serde(default)]
    pub start_grad: u16,
    /// Last angle of the sector, gradians; with `start_grad` 0, 399 scans the whole circle.
    /// Default 399.
    #[serde(default = "default_stop")]
    pub stop_grad: u16,
    /// Analog gain: 0 low, 1 normal, 2 high. Default 0.
    #[serde(default)]
    pub gain_setting: u8,
    /// Transmit frequency, kHz (500-1000). Default 750.
    #[serde(default = "default_frequency")]
    pub transmit_frequency_khz: u16,
    /// Transmit duration, µs (1-1000). Default: 8000 × range / sound speed, within 5-500 (the
    /// rule of Blue Robotics' viewer, approximately).
    #[serde(default)]
    pub transmit_duration_us: Option<u16>,
    /// Speed of sound, m/s. Default 1500.
    #[serde(default = "default_sound")]
    pub sound_speed_m_s: f64,
    /// Seconds to wait for a beam before asking again. Default 4 (the protocol's worst case).
    #[serde(default = "default_reply_timeout")]
    pub reply_timeout_s: f64,
    /// Seconds without any beam before the run ends with an error. Default 15.
    #[serde(default = "default_timeout")]
    pub timeout_s: f64,
    /// Stop after this many beams. Default: run until stopped.
    #[serde(default)]
    pub max_beams: Option<u64>,
    /// Let the device sweep by itself (`auto_transmit`, beams as `auto_device_data`) instead
    /// of steering it beam by beam (`transducer`). Needs firmware that has it. Default false.
    #[serde(default)]
    pub auto: bool,
}

fn default_address() -> String {
    "192.168.2.2:9092".into()
}
fn default_baud() -> u32 {
    115_200
}
fn default_range() -> f64 {
    50.0
}
fn default_samples() -> u16 {
    250
}
fn default_step() -> u16 {
    6
}
fn default_stop() -> u16 {
    399
}
fn default_frequency() -> u16 {
    750
}
fn default_sound() -> f64 {
    1500.0
}
fn default_reply_timeout() -> f64 {
    4.0
}
fn default_timeout() -> f64 {
    15.0
}

const BEAMS: Out<SonarBeam> = Out::new("beams", "one beam per head step, 8-bit samples");

pub struct Ping360Source {
    cfg: Config,
    addr: SocketAddr,
    head: HeadSettings,
}

impl Operator for Ping360Source {
    const NAME: &'static str = "source.ping360";
    const SUMMARY: &'static str = "Scanning-sonar beams from a Ping360 over UDP";
    const KIND: Kind = Kind::Source;
    type Config = Config;

    fn outputs() -> Vec<PortSpec> {
        vec![BEAMS.spec()]
    }

    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        let addr: SocketAddr = c.address.parse().map_err(|_| {
            ConfigError::key(
                "address",
                format!(
                    "`{}` is not `host:port` (an IP address and a port)",
                    c.address
                ),
            )
        })?;
        let bauds = [
            9600, 19200, 38400, 57600, 115_200, 230_400, 460_800, 921_600,
        ];
        if !bauds.contains(&c.baud) {
            let why = format!(
                "is one of 9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600; got {}",
                c.baud
            );
            return Err(ConfigError::key("baud", why));
        }
        check::in_range("range_m", c.range_m, 0.5, 100.0)?;
        check::in_range("samples", c.samples as f64, 200.0, 1200.0)?;
        check::in_range("step_grad", c.step_grad as f64, 1.0, 200.0)?;
        check::in_range("start_grad", c.start_grad as f64, 0.0, 399.0)?;
        check::in_range("stop_grad", c.stop_grad as f64, 0.0, 399.0)?;
        check::in_range("gain_setting", c.gain_setting as f64, 0.0, 2.0)?;
        check::in_range(
            "transmit_frequency_khz",
            c.transmit_frequency_khz as f64,
            500.0,
            1000.0,
        )?;
        check::in_range("sound_speed_m_s", c.sound_speed_m_s, 1300.0, 1700.0)?;
        check::positive("reply_timeout_s", c.reply_timeout_s)?;
        check::positive("timeout_s", c.timeout_s)?;
        // Sample period (25 ns units) for `samples` samples over the range: the two-way
        // travel time of the range over the samples.
        let period = (2.0 * c.range_m / (c.samples as f64 * c.sound_speed_m_s) / 25e-9).round();
        let sample_period_25ns = period.clamp(80.0, 40_000.0) as u16;
        let duration = c.transmit_duration_us.unwrap_or_else(|| {
            ((8000.0 * c.range_m / c.sound_speed_m_s).round() as u16).clamp(5, 500)
        });
        check::in_range("transmit_duration_us", duration as f64, 1.0, 1000.0)?;
        let head = HeadSettings {
            mode: 1,
            gain_setting: c.gain_setting,
            angle_grad: c.start_grad,
            transmit_duration_us: duration,
            sample_period_25ns,
            transmit_frequency_khz: c.transmit_frequency_khz,
            number_of_samples: c.samples,
        };
        Ok(NodeImpl::Source(Box::new(Ping360Source {
            cfg: c,
            addr,
            head,
        })))
    }
}

/// Where the frames go and come from.
enum Link {
    Udp(tokio::net::UdpSocket),
    Serial(super::serial::Serial),
}

impl Link {
    async fn send(&self, bytes: &[u8]) -> std::io::Result<()> {
        match self {
            Link::Udp(s) => s.send(bytes).await.map(|_| ()),
            Link::Serial(s) => s.write_all(bytes).await,
        }
    }

    async fn recv(&self, buf: &mut [u8]) -> std::io::Result<usize> {
        match self {
            Link::Udp(s) => s.recv(buf).await,
            Link::Serial(s) => s.read(buf).await,
        }
    }
}

#[derive(Debug, Default)]
struct Counts {
    beams: u64,
    retries: u64,
    garbage_bytes: u64,
    bad_checksums: u64,
    bad_replies: u64,
    other_messages: u64,
}

/// The beam at angle `want` (any angle, from an automatic sweep, for None) from the frames
/// received so far, if one has come; garbage, bad checksums, bad replies and other messages
/// on the way are counted.
fn take_beam(
    split: &mut Splitter,
    c: &mut Counts,
    want: Option<u16>,
    node: &str,
) -> Option<ping::DeviceData> {
    while let Some(r) = split.pop() {
        let frame = match r {
            Ok(f) => f,
            Err(ping::Fault::Garbage(n)) => {
                c.garbage_bytes += n as u64;
                continue;
            }
            Err(ping::Fault::Checksum { .. }) => {
                c.bad_checksums += 1;
                continue;
            }
        };
        let parsed = match (frame.message_id, want) {
            (id::DEVICE_DATA, Some(_)) => ping::parse_device_data(&frame),
            (id::AUTO_DEVICE_DATA, None) => ping::parse_auto_device_data(&frame),
            _ => {
                c.other_messages += 1;
                continue;
            }
        };
        match parsed {
            Ok(d) if want.is_none_or(|a| d.head.angle_grad == a) => return Some(d),
            // A late answer to an earlier request.
            Ok(_) => c.other_messages += 1,
            Err(why) => {
                c.bad_replies += 1;
                if c.bad_replies <= 10 {
                    tracing::warn!(node = %node, "bad device_data skipped: {why}");
                }
            }
        }
    }
    None
}

impl Ping360Source {
    /// The `auto_transmit` of this source's sector and head settings.
    fn auto_transmit(&self) -> ping::AutoTransmit {
        ping::AutoTransmit {
            head: self.head,
            start_grad: self.cfg.start_grad,
            stop_grad: self.cfg.stop_grad,
            num_steps: self.cfg.step_grad.min(255) as u8,
            delay_ms: 0,
        }
    }

    /// The angles of one sweep of the sector.
    fn sweep(&self) -> Vec<u16> {
        let (a, b, s) = (self.cfg.start_grad, self.cfg.stop_grad, self.cfg.step_grad);
        let span = (b + 400 - a) % 400;
        (0..=span / s).map(|i| (a + i * s) % 400).collect()
    }
}

#[async_trait]
impl Source for Ping360Source {
    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        if ctx.clock.mode() != sonarflow_runtime::ClockMode::Live {
            tracing::warn!(node = %ctx.node, "a live source in a replay graph: its beams carry the host's UTC time (set `[graph] clock = \"live\"`)");
        }
        if let Some(m) = self.cfg.max_beams {
            ctx.set_length(m);
        }
        let (sock, at) = match &self.cfg.serial {
            Some(path) => {
                let line = super::serial::Serial::open(path, self.cfg.baud).map_err(|e| {
                    OpError::new(format!("cannot open the Ping360's serial line {path}: {e}"))
                })?;
                (
                    Link::Serial(line),
                    format!("{path} ({} baud)", self.cfg.baud),
                )
            }
            None => {
                let sock = tokio::net::UdpSocket::bind("0.0.0.0:0")
                    .await
                    .map_err(|e| OpError::new(format!("cannot open a UDP socket: {e}")))?;
                sock.connect(self.addr).await.map_err(|e| {
                    OpError::new(format!("cannot reach the Ping360 at {}: {e}", self.addr))
                })?;
                (Link::Udp(sock), self.addr.to_string())
            }
        };
        let bin_m = self.head.sample_m(self.cfg.sound_speed_m_s);
        let sweep = self.sweep();
        let reply_timeout = Duration::from_secs_f64(self.cfg.reply_timeout_s);
        let timeout = Duration::from_secs_f64(self.cfg.timeout_s);
        let mut last_beam = tokio::time::Instant::now();
        let mut split = Splitter::new(4096);
        let mut buf = vec![0u8; 65_536];
        let mut c = Counts::default();
        let mut k = 0usize;
        let mut asked_at_retries = u64::MAX;
        let result = 'run: loop {
            if ctx.stop.is_stopped() || self.cfg.max_beams.is_some_and(|m| c.beams >= m) {
                break Ok(());
            }
            let angle = sweep[k % sweep.len()];
            let head = HeadSettings {
                angle_grad: angle,
                ..self.head
            };
            // Beam by beam, or (auto) the sweep asked for once, and again after a silence.
            let ask = match self.cfg.auto {
                false => ping::transducer(&head, true),
                true => ping::encode_auto_transmit(&self.auto_transmit()),
            };
            if !self.cfg.auto || k == 0 || c.retries > asked_at_retries {
                asked_at_retries = c.retries;
                let _ = sock.send(&ask.encode()).await;
            }
            let asked = tokio::time::Instant::now();
            // Wait for the beam at this angle.
            loop {
                if last_beam.elapsed() >= timeout {
                    break 'run Err(OpError::new(format!(
                        "no beam from the Ping360 at {at} for {} s ({} beams, {} requests repeated): the device stopped answering",
                        self.cfg.timeout_s, c.beams, c.retries
                    )));
                }
                let wait = tokio::time::timeout_at(asked + reply_timeout, sock.recv(&mut buf));
                let got = tokio::select! {
                    r = wait => r,
                    _ = ctx.stop.wait() => break 'run Ok(()),
                };
                let n = match got {
                    Err(_) => {
                        c.retries += 1;
                        continue 'run;
                    }
                    // Nothing listening yet (ICMP port unreachable): wait and ask again.
                    Ok(Err(_)) => {
                        tokio::time::sleep(Duration::from_millis(100).min(reply_timeout)).await;
                        c.retries += 1;
                        continue 'run;
                    }
                    Ok(Ok(n)) => n,
                };
                split.push(&buf[..n]);
                let want = (!self.cfg.auto).then_some(angle);
                if let Some(d) = take_beam(&mut split, &mut c, want, &ctx.node) {
                    let angle = d.head.angle_grad;
                    let t = Timestamp::now_utc();
                    last_beam = tokio::time::Instant::now();
                    let beam = SonarBeam {
                        time: t,
                        bearing_rad: ping::grad_to_rad(angle),
                        bins: d.data.iter().map(|&v| v as f32).collect(),
                        bin_size_m: bin_m,
                        snr: false,
                        truth: None,
                    };
                    ctx.out.send(&BEAMS, t, beam).await;
                    ctx.advance(1);
                    c.beams += 1;
                    k += 1;
                    continue 'run;
                }
            }
        };
        if self.cfg.auto {
            let _ = sock
                .send(&ping::Frame::new(id::MOTOR_OFF, Vec::new()).encode())
                .await;
        }
        let summary = format!(
            "Ping360 at {at}: {} beam(s); {} request(s) repeated, {} bad checksum(s), {} byte(s) of garbage, {} bad reply(ies), {} other message(s) skipped",
            c.beams, c.retries, c.bad_checksums, c.garbage_bytes, c.bad_replies, c.other_messages
        );
        if c.retries + c.bad_checksums + c.garbage_bytes + c.bad_replies > 0 {
            tracing::warn!(node = %ctx.node, "{summary}");
        } else {
            tracing::info!(node = %ctx.node, "{summary}");
        }
        result
    }
}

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
use std::fmt::Write as _;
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
    /// Each beam's sensor time: "reception" (default), the host's UTC clock when the beam
    /// arrived; or "head", the first beam's reception time plus `beam_period_s` per beam since
    /// (a head whose step takes a known, steady time, as the emulator's simulated head does:
    /// the ping protocol carries no time stamp). With "head" the largest difference between
    /// the two clocks is reported at the end, and warned about past one second.
    #[serde(default = "default_time")]
    pub time: String,
    /// Seconds per beam of the head, for `time = "head"` (required then). The emulator's head
    /// takes 0.12 s (8 s a revolution in 6-gradian steps).
    #[serde(default)]
    pub beam_period_s: Option<f64>,
}

fn default_time() -> String {
    "reception".into()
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
    /// Seconds per beam when beams are stamped by the head's clock (`time = "head"`).
    head_period_s: Option<f64>,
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
        Ok(NodeImpl::Source(Box::new(Ping360Source::new(c)?)))
    }
}

impl Ping360Source {
    /// The source of checked parameters.
    fn new(c: Config) -> Result<Ping360Source, ConfigError> {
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
        let sample_period_25ns = ping::sample_period_25ns(c.range_m, c.samples, c.sound_speed_m_s);
        let duration = c.transmit_duration_us.unwrap_or_else(|| {
            ((8000.0 * c.range_m / c.sound_speed_m_s).round() as u16).clamp(5, 500)
        });
        check::in_range("transmit_duration_us", duration as f64, 1.0, 1000.0)?;
        let head_period_s = match (c.time.as_str(), c.beam_period_s) {
            ("reception", _) => None,
            ("head", Some(p)) => {
                check::in_range("beam_period_s", p, 1e-3, 60.0)?;
                Some(p)
            }
            ("head", None) => {
                let why = "is required with `time = \"head\"`: the head's seconds per beam";
                return Err(ConfigError::key("beam_period_s", why));
            }
            (other, _) => {
                let why = format!("is \"reception\" or \"head\", got \"{other}\"");
                return Err(ConfigError::key("time", why));
            }
        };
        let head = HeadSettings {
            mode: 1,
            gain_setting: c.gain_setting,
            angle_grad: c.start_grad,
            transmit_duration_us: duration,
            sample_period_25ns,
            transmit_frequency_khz: c.transmit_frequency_khz,
            number_of_samples: c.samples,
        };
        Ok(Ping360Source {
            cfg: c,
            addr,
            head,
            head_period_s,
        })
    }

    /// The link to the device, and how to name it in messages.
    async fn open(&self) -> Result<(Link, String), OpError> {
        Ok(match &self.cfg.serial {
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
        })
    }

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

    /// The angle of the k-th beam. A sector is swept from its start angle to its stop angle,
    /// and again from the start. The whole circle (the stop angle just before the start) is
    /// stepped round and round, as the head turns: with a step that does not divide 400, each
    /// turn starts where the last one's step took it.
    fn angle(&self, k: u64) -> u16 {
        let (a, b) = (self.cfg.start_grad as u64, self.cfg.stop_grad as u64);
        let s = self.cfg.step_grad as u64;
        let span = (b + 400 - a) % 400;
        let i = match span {
            399 => (k % 400) * s % 400,
            _ => k % (span / s + 1) * s,
        };
        ((a + i) % 400) as u16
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

/// The beams' sensor times: their reception, or the head's own clock (`time = "head"`: the
/// first beam's reception plus `period_s` a beam), with the largest difference between the
/// two, ns.
struct HeadClock {
    period_s: Option<f64>,
    first: Option<Timestamp>,
    drift_ns: i64,
}

impl HeadClock {
    /// The time of beam `n` (0 the first), received at `received`.
    fn stamp(&mut self, n: u64, received: Timestamp) -> Timestamp {
        let t0 = *self.first.get_or_insert(received);
        let Some(p) = self.period_s else {
            return received;
        };
        let t = Timestamp(t0.0 + (n as f64 * p * 1e9).round() as i64);
        if (t.0 - received.0).abs() > self.drift_ns.abs() {
            self.drift_ns = t.0 - received.0;
        }
        t
    }

    /// Adds the clocks' difference to `summary`, and warns past a second.
    fn report(&self, summary: &mut String, node: &str) {
        let Some(p) = self.period_s else {
            return;
        };
        let drift_s = self.drift_ns as f64 * 1e-9;
        let _ = write!(
            summary,
            "; beams stamped by the head's clock, at most {drift_s:+.3} s from their reception"
        );
        if drift_s.abs() > 1.0 {
            tracing::warn!(node = %node, "the head's clock (`beam_period_s` {p} s a beam) ran {drift_s:+.1} s from the beams' reception: the head does not take that long a beam");
        }
    }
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

#[async_trait]
impl Source for Ping360Source {
    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        if ctx.clock.mode() != sonarflow_runtime::ClockMode::Live {
            tracing::warn!(node = %ctx.node, "a live source in a replay graph: its beams carry the host's UTC time (set `[graph] clock = \"live\"`)");
        }
        if let Some(m) = self.cfg.max_beams {
            ctx.set_length(m);
        }
        let (sock, at) = self.open().await?;
        let bin_m = self.head.sample_m(self.cfg.sound_speed_m_s);
        let reply_timeout = Duration::from_secs_f64(self.cfg.reply_timeout_s);
        let timeout = Duration::from_secs_f64(self.cfg.timeout_s);
        let mut last_beam = tokio::time::Instant::now();
        let mut split = Splitter::new(4096);
        let mut buf = vec![0u8; 65_536];
        let mut c = Counts::default();
        let mut k = 0u64;
        let mut clock = HeadClock {
            period_s: self.head_period_s,
            first: None,
            drift_ns: 0,
        };
        let mut asked_at_retries = u64::MAX;
        let result = 'run: loop {
            if ctx.stop.is_stopped() || self.cfg.max_beams.is_some_and(|m| c.beams >= m) {
                break Ok(());
            }
            let angle = self.angle(k);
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
                    let t = clock.stamp(c.beams, Timestamp::now_utc());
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
        let mut summary = format!(
            "Ping360 at {at}: {} beam(s); {} request(s) repeated, {} bad checksum(s), {} byte(s) of garbage, {} bad reply(ies), {} other message(s) skipped",
            c.beams, c.retries, c.bad_checksums, c.garbage_bytes, c.bad_replies, c.other_messages
        );
        clock.report(&mut summary, &ctx.node);
        if c.retries + c.bad_checksums + c.garbage_bytes + c.bad_replies > 0 {
            tracing::warn!(node = %ctx.node, "{summary}");
        } else {
            tracing::info!(node = %ctx.node, "{summary}");
        }
        result
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn build(params: &str) -> Result<Ping360Source, ConfigError> {
        let c: Config = serde_json::from_str(params).expect("the parameters parse");
        Ping360Source::new(c)
    }

    fn angles(params: &str, n: u64) -> Vec<u16> {
        let s = build(params).unwrap();
        (0..n).map(|k| s.angle(k)).collect()
    }

    /// The whole circle is stepped round and round; a sector from its start again.
    #[test]
    fn the_head_turns_on_round_the_circle_and_sweeps_a_sector_again() {
        let full = angles(r#"{"step_grad": 6}"#, 70);
        assert_eq!(&full[64..70], &[384, 390, 396, 2, 8, 14]);
        assert_eq!(angles(r#"{"step_grad": 100}"#, 5), [0, 100, 200, 300, 0]);
        let sector = angles(
            r#"{"step_grad": 10, "start_grad": 380, "stop_grad": 20}"#,
            7,
        );
        assert_eq!(sector, [380, 390, 0, 10, 20, 380, 390]);
    }

    /// The head's clock counts periods from the first beam's reception and keeps the largest
    /// difference from the receptions; without a period the reception is the time.
    #[test]
    fn the_head_clock_counts_periods_from_the_first_reception() {
        let mut head = HeadClock {
            period_s: Some(0.12),
            first: None,
            drift_ns: 0,
        };
        let received = [1_000_000_000i64, 1_070_000_000, 1_300_000_000];
        let t: Vec<i64> = (0..3)
            .map(|n| head.stamp(n, Timestamp(received[n as usize])).0)
            .collect();
        assert_eq!(t, [1_000_000_000, 1_120_000_000, 1_240_000_000]);
        assert_eq!(head.drift_ns, -60_000_000);
        let mut summary = String::new();
        head.report(&mut summary, "sonar");
        assert!(
            summary.contains("at most -0.060 s from their reception"),
            "{summary}"
        );
        let mut host = HeadClock {
            period_s: None,
            ..head
        };
        assert_eq!(host.stamp(7, Timestamp(5)), Timestamp(5));
    }

    #[test]
    fn the_head_clock_needs_its_period_and_the_time_mode_is_checked() {
        let key = |p: &str| build(p).err().and_then(|e| e.key);
        assert_eq!(key(r#"{"time": "head"}"#).as_deref(), Some("beam_period_s"));
        assert_eq!(key(r#"{"time": "gps"}"#).as_deref(), Some("time"));
        let bad_period = r#"{"time": "head", "beam_period_s": 0.0}"#;
        assert_eq!(key(bad_period).as_deref(), Some("beam_period_s"));
        let s = build(r#"{"time": "head", "beam_period_s": 0.12}"#).unwrap();
        assert_eq!(s.head_period_s, Some(0.12));
        assert_eq!(
            build(r#"{"beam_period_s": 0.12}"#).unwrap().head_period_s,
            None
        );
    }
}

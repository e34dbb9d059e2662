//! A Blue Robotics Ping360 on UDP (as the BlueROV2 companion bridges it, port 9092), behind
//! the scanning-sonar simulator: each `transducer` command with `transmit` set is answered
//! with a `device_data` beam of the simulator's next beam, the head at the commanded angle,
//! resampled to the commanded samples (range of sample i: (i + 0.5) × sample period × 1500 m/s
//! / 2) and stored as 8-bit samples (the simulator's values clipped at 255, as the device's
//! are; no rescaling, so the known noise levels of `msis.snr` still hold). It also answers
//! `general_request` for the protocol version and device information, and acks `motor_off`.
//! On UDP it also takes `auto_transmit` and sweeps by itself, sending `auto_device_data`
//! beam after beam (back to the start angle past the stop angle) until any other command.
//! A beam is answered after its listening time (samples × sample period) plus 2 ms, as the
//! device takes at least that, and no sooner than the simulated head's period (0.12 s a
//! 6-gradian step) after the beam before, so the beams come at the simulator's pace whatever
//! step is asked for; or at once (`Faults::instant`).
//! Faults can be injected for tests.
//!
//! The simulator behind it is [`simulator`]'s: the scenario with a Ping360's head
//! ([`MsisSonar::ping360`]: whole-gradian steps, 8-bit samples, the device's sample size), so
//! beam k is the one a simulator graph with `head = "ping360"` makes at the same step.

use crate::formats::ping::{self, id, DeviceData, Frame, Splitter};
use crate::sim::msis::{ping360_sample, MsisSim, MsisSonar};
use std::net::SocketAddr;
use tokio::net::UdpSocket;

/// Sound speed the emulator maps sample periods to ranges with, m/s.
pub const SOUND_SPEED_M_S: f64 = 1500.0;

/// Faults to inject (0: never).
#[derive(Clone, Copy, Debug, Default)]
pub struct Faults {
    /// Send 23 bytes of garbage before every n-th reply.
    pub garbage_every: u64,
    /// Send every n-th reply with a wrong checksum (and then the reply again, correct).
    pub bad_checksum_every: u64,
    /// Answer nothing after n beams (a device that stops answering).
    pub silent_after: u64,
    /// Not a fault: answer each beam at once instead of after its listening time (a device
    /// faster than life, for tests and quick runs).
    pub instant: bool,
}

/// The simulator an emulator serves: the named scenario ("harbour" or "one_wall") with a
/// Ping360's head.
pub fn simulator(scenario: &str, seed: u64) -> Option<MsisSim> {
    let mut sim = MsisSim::named(scenario, seed)?;
    sim.sonar = MsisSonar::ping360();
    Some(sim)
}

pub struct Emulator {
    pub addr: SocketAddr,
    task: tokio::task::JoinHandle<()>,
}

impl Drop for Emulator {
    fn drop(&mut self) {
        self.task.abort();
    }
}

impl Emulator {
    /// Binds `addr` (port 0: any) and serves on the current tokio runtime.
    pub async fn start(
        sim: MsisSim,
        addr: SocketAddr,
        faults: Faults,
    ) -> std::io::Result<Emulator> {
        let sock = UdpSocket::bind(addr).await?;
        let addr = sock.local_addr()?;
        let task = tokio::spawn(serve(sim, sock, faults));
        Ok(Emulator { addr, task })
    }

    pub async fn wait(mut self) {
        let _ = (&mut self.task).await;
    }
}

/// The simulator's beam `k` with the head at `angle_grad`, as the samples `head` asks for.
pub fn device_data(sim: &MsisSim, k: u64, head: &ping::HeadSettings) -> DeviceData {
    let beam = sim.beam_at(k, ping::grad_to_rad(head.angle_grad));
    let bin = sim.sonar.bin_m;
    let data = (0..head.number_of_samples as usize)
        .map(|i| {
            let r = head.sample_range_m(i, SOUND_SPEED_M_S);
            let j = (r / bin) as usize;
            beam.bins.get(j).map_or(0, |&v| ping360_sample(v))
        })
        .collect();
    DeviceData { head: *head, data }
}

/// The device's state between commands: beams taken, replies sent, when the last beam was.
struct Device {
    sim: MsisSim,
    faults: Faults,
    beams: u64,
    replies: u64,
    last: Option<tokio::time::Instant>,
}

impl Device {
    fn new(sim: MsisSim, faults: Faults) -> Device {
        Device {
            sim,
            faults,
            beams: 0,
            replies: 0,
            last: None,
        }
    }

    /// When a beam asked for now with `head` (and `delay_s` between beams) is ready: after its
    /// listening time (the echo's two-way travel time over the range) plus 2 ms, and a head's
    /// period after the beam before.
    fn due(&self, head: &ping::HeadSettings, delay_s: f64) -> tokio::time::Instant {
        let listen = head.number_of_samples as f64 * head.sample_period_25ns as f64 * 25e-9;
        let now = tokio::time::Instant::now();
        let after_listen = now + std::time::Duration::from_secs_f64(listen + 0.002 + delay_s);
        let period = std::time::Duration::from_secs_f64(self.sim.beam_period_s() + delay_s);
        self.last
            .map_or(after_listen, |l| (l + period).max(after_listen))
    }

    /// The bytes to answer `frame` with (after the beam's listening time), if any.
    async fn answer(&mut self, frame: &Frame) -> Option<Vec<u8>> {
        let reply = match frame.message_id {
            id::GENERAL_REQUEST if frame.payload == id::PROTOCOL_VERSION.to_le_bytes() => {
                Frame::new(id::PROTOCOL_VERSION, vec![1, 0, 0, 0])
            }
            id::GENERAL_REQUEST if frame.payload == id::DEVICE_INFORMATION.to_le_bytes() => {
                // Device type 2 (Ping360), revision 1, firmware 3.3.0.
                Frame::new(id::DEVICE_INFORMATION, vec![2, 1, 3, 3, 0, 0])
            }
            id::TRANSDUCER => match ping::parse_transducer(frame) {
                Some((head, true)) => {
                    if self.faults.silent_after > 0 && self.beams >= self.faults.silent_after {
                        return None;
                    }
                    if !self.faults.instant {
                        let due = self.due(&head, 0.0);
                        tokio::time::sleep_until(due).await;
                        self.last = Some(due);
                    }
                    let d = device_data(&self.sim, self.beams, &head);
                    self.beams += 1;
                    ping::encode_device_data(&d)
                }
                Some((_, false)) => return None,
                None => nack(frame.message_id, "bad transducer payload"),
            },
            id::MOTOR_OFF => Frame::new(id::ACK, id::MOTOR_OFF.to_le_bytes().to_vec()),
            other => nack(other, "not supported by the emulator"),
        };
        self.replies += 1;
        let f = &self.faults;
        let mut out = Vec::new();
        if f.garbage_every > 0 && self.replies.is_multiple_of(f.garbage_every) {
            out.extend_from_slice(&[0x5A; 23]);
        }
        let bytes = reply.encode();
        if f.bad_checksum_every > 0 && self.replies.is_multiple_of(f.bad_checksum_every) {
            let mut bad = bytes.clone();
            let last = bad.len() - 1;
            bad[last] ^= 0x55;
            out.extend_from_slice(&bad);
        }
        out.extend_from_slice(&bytes);
        Some(out)
    }
}

/// An automatic sweep in progress: its settings, the next angle, who asked.
struct Sweep {
    auto: ping::AutoTransmit,
    angle: u16,
    peer: SocketAddr,
}

impl Device {
    /// The next beam of an automatic sweep, as bytes (None once silent), and the angle after.
    fn auto_beam(&mut self, sweep: &mut Sweep) -> Option<Vec<u8>> {
        if self.faults.silent_after > 0 && self.beams >= self.faults.silent_after {
            return None;
        }
        let head = ping::HeadSettings {
            angle_grad: sweep.angle,
            ..sweep.auto.head
        };
        let d = device_data(&self.sim, self.beams, &head);
        self.beams += 1;
        // Past the stop angle the sweep starts again at the start angle.
        let a = &sweep.auto;
        let span = (a.stop_grad + 400 - a.start_grad) % 400;
        let next = (sweep.angle + 400 - a.start_grad) % 400 + a.num_steps.max(1) as u16;
        sweep.angle = (a.start_grad + if next > span { 0 } else { next }) % 400;
        Some(ping::encode_auto_device_data(a, head.angle_grad, &d.data).encode())
    }
}

async fn serve(sim: MsisSim, sock: UdpSocket, faults: Faults) {
    let mut device = Device::new(sim, faults);
    let mut buf = vec![0u8; 65_536];
    let mut split = Splitter::new(4096);
    let mut sweep: Option<Sweep> = None;
    let mut next_auto = tokio::time::Instant::now();
    loop {
        let auto_due = tokio::time::sleep_until(next_auto);
        tokio::select! {
            r = sock.recv_from(&mut buf) => {
                let Ok((n, peer)) = r else { continue };
                split.push(&buf[..n]);
                while let Some(r) = split.pop() {
                    let Ok(frame) = r else { continue };
                    // An automatic sweep runs until any other command.
                    if let Some(auto) = ping::parse_auto_transmit(&frame) {
                        sweep = Some(Sweep { auto, angle: auto.start_grad, peer });
                        next_auto = tokio::time::Instant::now();
                        continue;
                    }
                    sweep = None;
                    if let Some(out) = device.answer(&frame).await {
                        let _ = sock.send_to(&out, peer).await;
                    }
                }
            }
            _ = auto_due, if sweep.is_some() => {
                let s = sweep.as_mut().expect("a sweep is on");
                // The next beam after this one's listening time, the sweep's delay and 2 ms,
                // and a head's period after the last.
                if device.faults.instant {
                    next_auto = tokio::time::Instant::now();
                } else {
                    device.last = Some(next_auto);
                    next_auto = device.due(&s.auto.head, s.auto.delay_ms as f64 * 1e-3);
                }
                if let Some(out) = device.auto_beam(s) {
                    let _ = sock.send_to(&out, s.peer).await;
                }
            }
        }
    }
}

/// The same device on a serial line: the controlling side of a pseudo-terminal, whose other
/// side (`path`) a host opens as the Ping360's serial port.
pub struct SerialEmulator {
    pub path: String,
    task: tokio::task::JoinHandle<()>,
}

impl Drop for SerialEmulator {
    fn drop(&mut self) {
        self.task.abort();
    }
}

impl SerialEmulator {
    pub fn start(sim: MsisSim, faults: Faults) -> std::io::Result<SerialEmulator> {
        let (line, path) = crate::sources::serial::pty()?;
        let task = tokio::spawn(async move {
            let mut device = Device::new(sim, faults);
            let mut buf = vec![0u8; 4096];
            let mut split = Splitter::new(4096);
            loop {
                match line.read(&mut buf).await {
                    Ok(0) => {}
                    Ok(n) => {
                        split.push(&buf[..n]);
                        while let Some(r) = split.pop() {
                            let Ok(frame) = r else { continue };
                            if let Some(out) = device.answer(&frame).await {
                                let _ = line.write_all(&out).await;
                            }
                        }
                        continue;
                    }
                    // No host has the other side open (EIO): wait for one.
                    Err(_) => {}
                }
                tokio::time::sleep(std::time::Duration::from_millis(20)).await;
            }
        });
        Ok(SerialEmulator { path, task })
    }

    pub async fn wait(mut self) {
        let _ = (&mut self.task).await;
    }
}

fn nack(nacked: u16, why: &str) -> Frame {
    let mut p = nacked.to_le_bytes().to_vec();
    p.extend_from_slice(why.as_bytes());
    Frame::new(id::NACK, p)
}

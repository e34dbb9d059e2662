//! An Oculus M-series sonar on the network: a status message on UDP every second (the
//! sonar's address in it), a TCP data port that takes simple fire messages and, once it has
//! one, sends SimplePingResults at the demanded ping rate, in the demanded message version,
//! with ping ids that count on while no host is connected (a host that reconnects sees the
//! gap). The images are the frames it was given, in turn: a capture's, or the FLS tank
//! simulator's ([`simulated_frames`]). Faults can be injected for tests.

use crate::formats::oculus::{
    encode_simple_ping, encode_status, Fire, Header, SimplePing, Splitter, SIMPLE_PING_RESULT,
};
use crate::msg::FlsImage;
use crate::sim::fls_ps::FlsPsSim;
use crate::sources::sim_fls_ps::SimFlsPs;
use std::net::{Ipv4Addr, SocketAddr};
use std::time::Duration;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream, UdpSocket};

/// Faults to inject (0: never).
#[derive(Clone, Copy, Debug, Default)]
pub struct Faults {
    /// Write 37 bytes of garbage before every n-th ping.
    pub garbage_every: u64,
    /// Send every n-th ping with an impossible data size (a bad ping of the right length).
    pub corrupt_every: u64,
    /// Close the connection after n pings on it and take no new host for 250 ms (a sonar
    /// restarting its data port): the host must reconnect, and the ping ids count on.
    pub drop_after: u64,
    /// Stop sending after n pings in all, keeping the connection open (a hung device).
    pub stall_after: u64,
}

/// The emulator's settings.
#[derive(Clone, Debug)]
pub struct Config {
    pub frames: Vec<SimplePing>,
    /// Where to listen for the host (port 0: any free port).
    pub data: SocketAddr,
    /// Where to send the status messages (the host's status port), if anywhere.
    pub status_to: Option<SocketAddr>,
    /// The address the status messages announce.
    pub announce: Ipv4Addr,
    pub src_id: u16,
    pub faults: Faults,
}

/// `count` frames of the FLS tank simulator (`source.sim.fls_ps`'s experiment and seed),
/// spread evenly over its run, as an Oculus sends them: 8-bit samples, rows from the sonar
/// (the simulator's window starts at 0.42 m; the rows before it are sent empty). None for an
/// experiment that is not 1, 2 or 3.
pub fn simulated_frames(experiment: u32, seed: u64, count: usize) -> Option<Vec<SimplePing>> {
    let sim = FlsPsSim::tank(experiment, seed)?;
    let n = sim.pings();
    let src = SimFlsPs::on(sim);
    let count = count.clamp(1, n);
    Some(
        (0..count)
            .map(|i| as_oculus(&src.fls_ping(i * n / count)))
            .collect(),
    )
}

/// An FLS image as a version 2 SimplePingResult (no gain rows, range in metres).
pub fn as_oculus(img: &FlsImage) -> SimplePing {
    let pad = (img.start_range_m / img.range_resolution_m).round() as usize;
    let mut image = vec![0.0f32; pad * img.n_beams()];
    image.extend(img.intensity.iter().map(|v| v.clamp(0.0, 255.0).round()));
    SimplePing {
        header: Header {
            src_id: 7892,
            dst_id: 0,
            msg_id: SIMPLE_PING_RESULT,
            msg_version: 2,
            payload_size: 0,
        },
        version: 2,
        master_mode: 2,
        ping_rate: 0,
        gamma: 127,
        flags: 0x19,
        range_demand: img.range_m(),
        gain_percent: img.gain_percent.unwrap_or(50.0),
        ping_id: img.ping_number as u32,
        status: 0,
        frequency_hz: img.frequency_hz,
        temperature_c: 15.0,
        pressure_bar: 1.0,
        heading_deg: Some(0.0),
        pitch_deg: Some(0.0),
        roll_deg: Some(0.0),
        speed_of_sound_m_s: img.sound_speed_m_s,
        ping_start_time: img.time.0 as f64 * 1e-9,
        sample_bytes: 1,
        range_resolution_m: img.range_resolution_m,
        n_ranges: pad + img.n_ranges,
        n_beams: img.n_beams(),
        bearings_deg: img.bearings_deg.clone(),
        gains: None,
        image,
    }
}

/// A running emulator.
pub struct Emulator {
    pub data_addr: SocketAddr,
    task: tokio::task::JoinHandle<()>,
}

impl Drop for Emulator {
    fn drop(&mut self) {
        self.task.abort();
    }
}

impl Emulator {
    /// Binds the data port and starts serving (on the current tokio runtime).
    pub async fn start(cfg: Config) -> std::io::Result<Emulator> {
        if cfg.frames.is_empty() {
            return Err(std::io::Error::other("no frames to serve"));
        }
        let listener = TcpListener::bind(cfg.data).await?;
        let data_addr = listener.local_addr()?;
        let task = tokio::spawn(serve(cfg, listener));
        Ok(Emulator { data_addr, task })
    }

    /// Runs until the task ends (it does not, unless aborted).
    pub async fn wait(mut self) {
        let _ = (&mut self.task).await;
    }
}

async fn serve(cfg: Config, listener: TcpListener) {
    let start = tokio::time::Instant::now();
    if let Some(to) = cfg.status_to {
        let (src, ip) = (cfg.src_id, cfg.announce);
        tokio::spawn(async move {
            let Ok(sock) = UdpSocket::bind("0.0.0.0:0").await else {
                return;
            };
            let _ = sock.set_broadcast(true);
            let msg = encode_status(src, ip);
            loop {
                let _ = sock.send_to(&msg, to).await;
                tokio::time::sleep(Duration::from_millis(500)).await;
            }
        });
    }
    let mut sent_total = 0u64;
    let mut last_id: Option<u32> = None;
    loop {
        let Ok((stream, peer)) = listener.accept().await else {
            continue;
        };
        tracing::info!("oculus emulator: host {peer} connected");
        let _ = stream.set_nodelay(true);
        match connection(&cfg, stream, start, &mut sent_total, &mut last_id).await {
            Ok(()) => {
                tracing::info!("oculus emulator: closed {peer} (as told to)");
                tokio::time::sleep(Duration::from_millis(250)).await;
            }
            Err(e) => tracing::info!("oculus emulator: {peer} gone: {e}"),
        }
    }
}

/// One host: waits for a fire message, then sends pings until the host goes or a fault says.
async fn connection(
    cfg: &Config,
    mut stream: TcpStream,
    start: tokio::time::Instant,
    sent_total: &mut u64,
    last_id: &mut Option<u32>,
) -> std::io::Result<()> {
    let mut split = Splitter::new(1 << 16);
    let mut buf = vec![0u8; 4096];
    let mut fire: Option<Fire> = None;
    let mut on_this = 0u64;
    let mut next_at = tokio::time::Instant::now();
    loop {
        let rate = fire.map_or(0.0, |f| f.rate_hz());
        let sleep = tokio::time::sleep_until(next_at);
        tokio::select! {
            n = stream.read(&mut buf) => {
                let n = n?;
                if n == 0 {
                    return Err(std::io::Error::other("the host closed the connection"));
                }
                split.push(&buf[..n]);
                while let Some(m) = split.pop() {
                    if let Some(f) = Fire::parse(&m) {
                        if fire.is_none() {
                            next_at = tokio::time::Instant::now();
                        }
                        fire = Some(f);
                    }
                }
            }
            _ = sleep, if rate > 0.0 => {
                let f = fire.expect("a rate means a fire message");
                next_at += Duration::from_secs_f64(1.0 / rate);
                if cfg.faults.stall_after > 0 && *sent_total >= cfg.faults.stall_after {
                    continue;
                }
                let elapsed = start.elapsed().as_secs_f64();
                // Ids count at the ping rate from the emulator's start, connected or not
                // (and never repeat).
                let id = ((elapsed * rate) as u32).max(last_id.map_or(0, |l| l + 1));
                *last_id = Some(id);
                let mut p = cfg.frames[(*sent_total % cfg.frames.len() as u64) as usize].clone();
                p.version = f.version;
                p.ping_id = id;
                p.ping_start_time = if f.version == 2 { elapsed } else { id as f64 };
                p.master_mode = f.master_mode;
                p.gain_percent = f.gain_percent;
                p.range_demand = f.range;
                p.header.src_id = cfg.src_id;
                let mut msg = encode_simple_ping(&p);
                *sent_total += 1;
                on_this += 1;
                let k = *sent_total;
                if cfg.faults.corrupt_every > 0 && k.is_multiple_of(cfg.faults.corrupt_every) {
                    let at = if f.version == 2 { 161 } else { 97 };
                    msg[at] = 9;
                }
                if cfg.faults.garbage_every > 0 && k.is_multiple_of(cfg.faults.garbage_every) {
                    stream.write_all(&[0xA5; 37]).await?;
                }
                stream.write_all(&msg).await?;
                if cfg.faults.drop_after > 0 && on_this >= cfg.faults.drop_after {
                    stream.shutdown().await?;
                    return Ok(());
                }
            }
        }
    }
}

//! The Blue Robotics ping protocol (Ping360, Ping2), from its published specification
//! (`ping-protocol`: the message format and the message definitions `common.json`,
//! `ping360.json`). Little-endian.
//!
//! A frame: `B` `R`, payload length u16, message id u16, source device id u8, destination
//! device id u8, the payload, and a u16 checksum: the sum of every byte before it, modulo
//! 65 536. Vectors in payloads carry their own u16 length first.

use super::bytes::Bytes;

pub const HEADER_LEN: usize = 8;
pub const CHECKSUM_LEN: usize = 2;

/// Message ids used here.
pub mod id {
    pub const ACK: u16 = 1;
    pub const NACK: u16 = 2;
    pub const ASCII_TEXT: u16 = 3;
    pub const DEVICE_INFORMATION: u16 = 4;
    pub const PROTOCOL_VERSION: u16 = 5;
    pub const GENERAL_REQUEST: u16 = 6;
    pub const DEVICE_DATA: u16 = 2300;
    pub const AUTO_DEVICE_DATA: u16 = 2301;
    pub const RESET: u16 = 2600;
    pub const TRANSDUCER: u16 = 2601;
    pub const AUTO_TRANSMIT: u16 = 2602;
    pub const MOTOR_OFF: u16 = 2903;
}

/// One frame.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Frame {
    pub message_id: u16,
    pub src: u8,
    pub dst: u8,
    pub payload: Vec<u8>,
}

/// The checksum of `bytes`: their sum modulo 65 536.
pub fn checksum(bytes: &[u8]) -> u16 {
    bytes.iter().fold(0u16, |s, &b| s.wrapping_add(b as u16))
}

impl Frame {
    pub fn new(message_id: u16, payload: Vec<u8>) -> Frame {
        Frame {
            message_id,
            src: 0,
            dst: 0,
            payload,
        }
    }

    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(HEADER_LEN + self.payload.len() + CHECKSUM_LEN);
        out.extend_from_slice(b"BR");
        out.extend_from_slice(&(self.payload.len() as u16).to_le_bytes());
        out.extend_from_slice(&self.message_id.to_le_bytes());
        out.extend_from_slice(&[self.src, self.dst]);
        out.extend_from_slice(&self.payload);
        let sum = checksum(&out);
        out.extend_from_slice(&sum.to_le_bytes());
        out
    }
}

/// Why bytes were not a frame.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Fault {
    /// Bytes that did not start a frame, dropped.
    Garbage(usize),
    /// A whole frame whose checksum is wrong (its bytes dropped but the first two: the next
    /// frame may start inside it).
    Checksum {
        message_id: u16,
        got: u16,
        want: u16,
    },
}

/// Splits a byte stream into frames: push what arrives, pop frames and faults. A payload
/// longer than `max_payload` is a false start (garbage), so a peer cannot make it hold more.
pub struct Splitter {
    buf: Vec<u8>,
    max_payload: usize,
}

impl Splitter {
    pub fn new(max_payload: usize) -> Self {
        Splitter {
            buf: Vec::new(),
            max_payload,
        }
    }

    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// The next frame or fault, if the bytes held decide one.
    pub fn pop(&mut self) -> Option<Result<Frame, Fault>> {
        let start = (0..self.buf.len())
            .find(|&i| self.buf[i] == b'B' && self.buf.get(i + 1).is_none_or(|&b| b == b'R'))
            .unwrap_or(self.buf.len());
        if start > 0 {
            self.buf.drain(..start);
            return Some(Err(Fault::Garbage(start)));
        }
        if self.buf.len() < HEADER_LEN {
            return None;
        }
        let b = Bytes::new(&self.buf);
        let len = b.u16_le(2)? as usize;
        if len > self.max_payload {
            self.buf.drain(..2);
            return Some(Err(Fault::Garbage(2)));
        }
        let total = HEADER_LEN + len + CHECKSUM_LEN;
        if self.buf.len() < total {
            return None;
        }
        let message_id = b.u16_le(4)?;
        let want = checksum(&self.buf[..total - CHECKSUM_LEN]);
        let got = b.u16_le(total - CHECKSUM_LEN)?;
        if got != want {
            self.buf.drain(..2);
            return Some(Err(Fault::Checksum {
                message_id,
                got,
                want,
            }));
        }
        let frame = Frame {
            message_id,
            src: self.buf[6],
            dst: self.buf[7],
            payload: self.buf[HEADER_LEN..HEADER_LEN + len].to_vec(),
        };
        self.buf.drain(..total);
        Some(Ok(frame))
    }
}

/// `general_request`: asks the device for the message `requested_id`.
pub fn general_request(requested_id: u16) -> Frame {
    Frame::new(id::GENERAL_REQUEST, requested_id.to_le_bytes().to_vec())
}

/// The Ping360's head settings, as in `transducer`, `device_data` and `auto_transmit`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HeadSettings {
    /// 1 for the Ping360.
    pub mode: u8,
    /// 0 low, 1 normal, 2 high.
    pub gain_setting: u8,
    /// Head angle, gradians (0-399).
    pub angle_grad: u16,
    /// Transmit duration, µs (1-1000).
    pub transmit_duration_us: u16,
    /// Time between samples in units of 25 ns (80-40 000).
    pub sample_period_25ns: u16,
    /// kHz (500-1000).
    pub transmit_frequency_khz: u16,
    /// Samples per beam (200-1200).
    pub number_of_samples: u16,
}

impl HeadSettings {
    /// The range of sample `i`'s centre, metres: the two-way travel time × the sound speed / 2.
    pub fn sample_range_m(&self, i: usize, sound_speed_m_s: f64) -> f64 {
        (i as f64 + 0.5) * self.sample_m(sound_speed_m_s)
    }

    /// Range per sample, metres: sample period × sound speed / 2.
    pub fn sample_m(&self, sound_speed_m_s: f64) -> f64 {
        sample_m(self.sample_period_25ns, sound_speed_m_s)
    }

    fn put(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&[self.mode, self.gain_setting]);
        for v in [
            self.angle_grad,
            self.transmit_duration_us,
            self.sample_period_25ns,
            self.transmit_frequency_khz,
            self.number_of_samples,
        ] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }

    fn get(b: &Bytes) -> Option<HeadSettings> {
        Some(HeadSettings {
            mode: b.u8(0)?,
            gain_setting: b.u8(1)?,
            angle_grad: b.u16_le(2)?,
            transmit_duration_us: b.u16_le(4)?,
            sample_period_25ns: b.u16_le(6)?,
            transmit_frequency_khz: b.u16_le(8)?,
            number_of_samples: b.u16_le(10)?,
        })
    }
}

/// `transducer` (2601): move the head to the angle and, with `transmit`, ping there.
pub fn transducer(h: &HeadSettings, transmit: bool) -> Frame {
    let mut p = Vec::with_capacity(14);
    h.put(&mut p);
    p.extend_from_slice(&[transmit as u8, 0]);
    Frame::new(id::TRANSDUCER, p)
}

/// The settings and transmit flag of a `transducer` frame.
pub fn parse_transducer(f: &Frame) -> Option<(HeadSettings, bool)> {
    (f.message_id == id::TRANSDUCER && f.payload.len() == 14).then_some(())?;
    let b = Bytes::new(&f.payload);
    Some((HeadSettings::get(&b)?, b.u8(12)? != 0))
}

/// `device_data` (2300): the settings a beam was taken with, and its samples.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DeviceData {
    pub head: HeadSettings,
    pub data: Vec<u8>,
}

pub fn encode_device_data(d: &DeviceData) -> Frame {
    let mut p = Vec::with_capacity(14 + d.data.len());
    d.head.put(&mut p);
    p.extend_from_slice(&(d.data.len() as u16).to_le_bytes());
    p.extend_from_slice(&d.data);
    Frame::new(id::DEVICE_DATA, p)
}

/// A `device_data` frame's contents; None (with the reason) when its payload does not hold
/// together.
pub fn parse_device_data(f: &Frame) -> Result<DeviceData, String> {
    if f.message_id != id::DEVICE_DATA {
        return Err(format!(
            "message {} is not device_data (2300)",
            f.message_id
        ));
    }
    let b = Bytes::new(&f.payload);
    let head = HeadSettings::get(&b).ok_or("device_data shorter than its settings")?;
    let n = b.u16_le(12).ok_or("device_data without its data length")? as usize;
    let data = b.slice(14, n).ok_or_else(|| {
        format!(
            "device_data says {n} samples, has {}",
            f.payload.len().saturating_sub(14)
        )
    })?;
    if 14 + n != f.payload.len() {
        return Err(format!(
            "device_data of {} bytes holds {n} samples and {} more bytes",
            f.payload.len(),
            f.payload.len() - 14 - n
        ));
    }
    Ok(DeviceData {
        head,
        data: data.to_vec(),
    })
}

/// `auto_transmit` (2602): the device sweeps the sector by itself, `num_steps` gradians a
/// beam, `delay_ms` between beams, sending `auto_device_data` for each, until told otherwise.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AutoTransmit {
    /// The head settings; `angle_grad` is not part of the message (the sweep sets it).
    pub head: HeadSettings,
    pub start_grad: u16,
    pub stop_grad: u16,
    pub num_steps: u8,
    pub delay_ms: u8,
}

pub fn encode_auto_transmit(a: &AutoTransmit) -> Frame {
    let h = &a.head;
    let mut p = vec![h.mode, h.gain_setting];
    for v in [
        h.transmit_duration_us,
        h.sample_period_25ns,
        h.transmit_frequency_khz,
        h.number_of_samples,
        a.start_grad,
        a.stop_grad,
    ] {
        p.extend_from_slice(&v.to_le_bytes());
    }
    p.extend_from_slice(&[a.num_steps, a.delay_ms]);
    Frame::new(id::AUTO_TRANSMIT, p)
}

pub fn parse_auto_transmit(f: &Frame) -> Option<AutoTransmit> {
    (f.message_id == id::AUTO_TRANSMIT && f.payload.len() == 16).then_some(())?;
    let b = Bytes::new(&f.payload);
    Some(AutoTransmit {
        head: HeadSettings {
            mode: b.u8(0)?,
            gain_setting: b.u8(1)?,
            angle_grad: 0,
            transmit_duration_us: b.u16_le(2)?,
            sample_period_25ns: b.u16_le(4)?,
            transmit_frequency_khz: b.u16_le(6)?,
            number_of_samples: b.u16_le(8)?,
        },
        start_grad: b.u16_le(10)?,
        stop_grad: b.u16_le(12)?,
        num_steps: b.u8(14)?,
        delay_ms: b.u8(15)?,
    })
}

/// `auto_device_data` (2301): one beam of an automatic sweep.
pub fn encode_auto_device_data(a: &AutoTransmit, angle_grad: u16, data: &[u8]) -> Frame {
    let h = &a.head;
    let mut p = vec![h.mode, h.gain_setting];
    for v in [
        angle_grad,
        h.transmit_duration_us,
        h.sample_period_25ns,
        h.transmit_frequency_khz,
        a.start_grad,
        a.stop_grad,
    ] {
        p.extend_from_slice(&v.to_le_bytes());
    }
    p.extend_from_slice(&[a.num_steps, a.delay_ms]);
    p.extend_from_slice(&h.number_of_samples.to_le_bytes());
    p.extend_from_slice(&(data.len() as u16).to_le_bytes());
    p.extend_from_slice(data);
    Frame::new(id::AUTO_DEVICE_DATA, p)
}

/// An `auto_device_data` frame as device data (its angle and samples), or why not.
pub fn parse_auto_device_data(f: &Frame) -> Result<DeviceData, String> {
    if f.message_id != id::AUTO_DEVICE_DATA {
        return Err(format!(
            "message {} is not auto_device_data (2301)",
            f.message_id
        ));
    }
    let b = Bytes::new(&f.payload);
    let short = || "auto_device_data shorter than its settings".to_string();
    let head = HeadSettings {
        mode: b.u8(0).ok_or_else(short)?,
        gain_setting: b.u8(1).ok_or_else(short)?,
        angle_grad: b.u16_le(2).ok_or_else(short)?,
        transmit_duration_us: b.u16_le(4).ok_or_else(short)?,
        sample_period_25ns: b.u16_le(6).ok_or_else(short)?,
        transmit_frequency_khz: b.u16_le(8).ok_or_else(short)?,
        number_of_samples: b.u16_le(16).ok_or_else(short)?,
    };
    let n = b.u16_le(18).ok_or_else(short)? as usize;
    if 20 + n != f.payload.len() {
        return Err(format!(
            "auto_device_data of {} bytes says {n} samples",
            f.payload.len()
        ));
    }
    Ok(DeviceData {
        head,
        data: f.payload[20..].to_vec(),
    })
}

/// The sample period (25 ns units, within the device's 80-40 000) at which `samples` samples
/// span `range_m`: the two-way travel time of the range over the samples.
pub fn sample_period_25ns(range_m: f64, samples: u16, sound_speed_m_s: f64) -> u16 {
    let period = (2.0 * range_m / (samples as f64 * sound_speed_m_s) / 25e-9).round();
    period.clamp(80.0, 40_000.0) as u16
}

/// Range per sample at a sample period (25 ns units), metres: period × sound speed / 2.
pub fn sample_m(sample_period_25ns: u16, sound_speed_m_s: f64) -> f64 {
    sample_period_25ns as f64 * 25e-9 * sound_speed_m_s / 2.0
}

/// Gradians (400 a turn) to radians in (−π, π].
pub fn grad_to_rad(g: u16) -> f64 {
    let r = (g % 400) as f64 * std::f64::consts::TAU / 400.0;
    if r > std::f64::consts::PI {
        r - std::f64::consts::TAU
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The specification's negotiation example: a general_request for protocol_version.
    #[test]
    fn the_specifications_examples_encode_byte_for_byte() {
        assert_eq!(
            general_request(id::PROTOCOL_VERSION).encode(),
            [0x42, 0x52, 0x02, 0x00, 0x06, 0x00, 0x00, 0x00, 0x05, 0x00, 0xa1, 0x00]
        );
        let reply = Frame::new(id::PROTOCOL_VERSION, vec![1, 2, 3, 0]);
        let bytes = [
            0x42, 0x52, 0x04, 0x00, 0x05, 0x00, 0x00, 0x00, 0x01, 0x02, 0x03, 0x00, 0xa3, 0x00,
        ];
        assert_eq!(reply.encode(), bytes);
        let mut s = Splitter::new(1024);
        s.push(&bytes);
        assert_eq!(s.pop(), Some(Ok(reply)));
        assert_eq!(s.pop(), None);
    }

    fn head() -> HeadSettings {
        HeadSettings {
            mode: 1,
            gain_setting: 0,
            angle_grad: 123,
            transmit_duration_us: 32,
            sample_period_25ns: 80,
            transmit_frequency_khz: 740,
            number_of_samples: 5,
        }
    }

    #[test]
    fn messages_round_trip() {
        let (h, t) = parse_transducer(&transducer(&head(), true)).unwrap();
        assert_eq!((h, t), (head(), true));
        let d = DeviceData {
            head: head(),
            data: vec![1, 2, 3, 4, 5],
        };
        assert_eq!(parse_device_data(&encode_device_data(&d)), Ok(d.clone()));
        let a = AutoTransmit {
            head: head(),
            start_grad: 0,
            stop_grad: 399,
            num_steps: 2,
            delay_ms: 0,
        };
        assert_eq!(
            parse_auto_transmit(&encode_auto_transmit(&a)),
            Some(AutoTransmit {
                head: HeadSettings {
                    angle_grad: 0,
                    ..head()
                },
                ..a
            })
        );
        let got =
            parse_auto_device_data(&encode_auto_device_data(&a, 123, &[1, 2, 3, 4, 5])).unwrap();
        assert_eq!(got, d);
        let mut f = encode_device_data(&d);
        f.payload.pop();
        assert!(parse_device_data(&f)
            .unwrap_err()
            .contains("says 5 samples"));
        // 80 × 25 ns at 1500 m/s: 1.5 mm a sample.
        assert!((head().sample_m(1500.0) - 0.0015).abs() < 1e-12);
        assert!((grad_to_rad(100) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((grad_to_rad(300) + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn garbage_and_bad_checksums_are_faults_and_the_stream_goes_on() {
        let good = transducer(&head(), true).encode();
        let mut bad = good.clone();
        let n = bad.len();
        bad[n - 1] ^= 0xff;
        let mut stream = b"xxB".to_vec();
        stream.extend_from_slice(&bad);
        stream.extend_from_slice(&good);
        for chunk in [1, 3, stream.len()] {
            let mut s = Splitter::new(1024);
            let mut got = Vec::new();
            for part in stream.chunks(chunk) {
                s.push(part);
                while let Some(r) = s.pop() {
                    got.push(r);
                }
            }
            let frames: Vec<_> = got.iter().filter_map(|r| r.as_ref().ok()).collect();
            assert_eq!(frames.len(), 1, "chunks of {chunk}: {got:?}");
            assert!(got.iter().any(|r| matches!(
                r,
                Err(Fault::Checksum {
                    message_id: id::TRANSDUCER,
                    ..
                })
            )));
            let garbage: usize = got
                .iter()
                .map(|r| match r {
                    Err(Fault::Garbage(n)) => *n,
                    _ => 0,
                })
                .sum();
            assert!(garbage >= 3, "chunks of {chunk}: {got:?}");
        }
        // A frame claiming a payload over the limit is not waited for.
        let mut s = Splitter::new(4);
        s.push(&good);
        assert_eq!(s.pop(), Some(Err(Fault::Garbage(2))));
    }
}

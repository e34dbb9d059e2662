//! The Oculus messages of a live link: the simple fire message the host sends, the status
//! message the sonar broadcasts, and the splitter that cuts a TCP byte stream into messages.
//! Layouts as in the module above ([`super`]).

use super::{Header, HEADER_LEN, SIMPLE_FIRE, STATUS};
use crate::formats::bytes::Bytes;

/// The simple fire message: what the host asks the sonar for. Version 1 is 53 bytes, version
/// 2 (the sonar answers with version 2 pings) 89.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fire {
    pub version: u8,
    /// 1: low frequency (wide aperture), 2: high frequency (narrow aperture).
    pub master_mode: u8,
    /// 0 normal (10 Hz), 1 high (15 Hz), 2 highest (40 Hz), 3 low (5 Hz), 4 lowest (2 Hz),
    /// 5 standby.
    pub ping_rate: u8,
    pub gamma: u8,
    /// Bit 0 range in metres, bit 1 16-bit data, bit 2 gain words, bit 3 simple return.
    pub flags: u8,
    pub range: f64,
    pub gain_percent: f64,
    /// 0: the sonar computes it from the salinity.
    pub speed_of_sound_m_s: f64,
    pub salinity_ppt: f64,
}

pub const FIRE_V1_LEN: usize = 53;
pub const FIRE_V2_LEN: usize = 89;

impl Fire {
    pub fn encode(&self) -> Vec<u8> {
        let len = if self.version == 2 {
            FIRE_V2_LEN
        } else {
            FIRE_V1_LEN
        };
        let mut out = Vec::with_capacity(len);
        let header = Header {
            src_id: 0,
            dst_id: 0,
            msg_id: SIMPLE_FIRE,
            msg_version: if self.version == 2 { 2 } else { 1 },
            payload_size: (len - HEADER_LEN) as u32,
        };
        header.write(&mut out);
        out.extend_from_slice(&[
            self.master_mode,
            self.ping_rate,
            0xff,
            self.gamma,
            self.flags,
        ]);
        for v in [
            self.range,
            self.gain_percent,
            self.speed_of_sound_m_s,
            self.salinity_ppt,
        ] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.resize(len, 0);
        out
    }

    /// The fire message `msg` (header included).
    pub fn parse(msg: &[u8]) -> Option<Fire> {
        let h = Header::parse(msg)?;
        let b = Bytes::new(msg.get(..h.message_len())?);
        (h.msg_id == SIMPLE_FIRE && h.message_len() >= FIRE_V1_LEN).then_some(())?;
        Some(Fire {
            version: if h.msg_version == 2 && h.message_len() >= FIRE_V2_LEN {
                2
            } else {
                1
            },
            master_mode: b.u8(16)?,
            ping_rate: b.u8(17)?,
            gamma: b.u8(19)?,
            flags: b.u8(20)?,
            range: b.f64_le(21)?,
            gain_percent: b.f64_le(29)?,
            speed_of_sound_m_s: b.f64_le(37)?,
            salinity_ppt: b.f64_le(45)?,
        })
    }

    /// Pings a second at this ping rate (0 in standby).
    pub fn rate_hz(&self) -> f64 {
        match self.ping_rate {
            0 => 10.0,
            1 => 15.0,
            2 => 40.0,
            3 => 5.0,
            4 => 2.0,
            _ => 0.0,
        }
    }
}

/// The status message the sonar broadcasts over UDP about once a second (142 bytes); the
/// sonar's IPv4 address is at byte 52, in network order.
pub const STATUS_LEN: usize = 142;

/// The sonar address and part number of a status message, if `msg` is one.
pub fn parse_status(msg: &[u8]) -> Option<(std::net::Ipv4Addr, u16)> {
    let h = Header::parse(msg)?;
    (msg.len() == STATUS_LEN && h.message_len() == STATUS_LEN).then_some(())?;
    let b = Bytes::new(msg);
    let ip = b.slice(52, 4)?;
    Some((
        std::net::Ipv4Addr::new(ip[0], ip[1], ip[2], ip[3]),
        b.u16_le(22)?,
    ))
}

/// A status message for sonar `ip` (part number 1042: an M1200d).
pub fn encode_status(src_id: u16, ip: std::net::Ipv4Addr) -> Vec<u8> {
    let mut out = Vec::with_capacity(STATUS_LEN);
    let header = Header {
        src_id,
        dst_id: 0xffff,
        msg_id: STATUS,
        msg_version: 0,
        payload_size: (STATUS_LEN - HEADER_LEN) as u32,
    };
    header.write(&mut out);
    out.extend_from_slice(&(src_id as u32).to_le_bytes()); // device id
    out.extend_from_slice(&1u16.to_le_bytes()); // imaging sonar
    out.extend_from_slice(&1042u16.to_le_bytes()); // part number
    out.extend_from_slice(&3u32.to_le_bytes()); // status: main run
    out.resize(52, 0); // version info
    out.extend_from_slice(&ip.octets());
    out.resize(STATUS_LEN, 0);
    out
}

/// Splits a byte stream (TCP) into messages: bytes are pushed as they come, whole messages
/// popped. Garbage before a header is dropped and counted; a header announcing more than
/// `max_len` bytes is garbage too, so a hostile peer cannot make it hold more than that.
pub struct Splitter {
    buf: Vec<u8>,
    max_len: usize,
    pub garbage_bytes: u64,
}

impl Splitter {
    pub fn new(max_len: usize) -> Self {
        Splitter {
            buf: Vec::new(),
            max_len: max_len.max(HEADER_LEN),
            garbage_bytes: 0,
        }
    }

    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// Bytes held (at most `max_len` plus what the last read brought).
    pub fn held(&self) -> usize {
        self.buf.len()
    }

    /// The next whole message, if one has arrived.
    pub fn pop(&mut self) -> Option<Vec<u8>> {
        loop {
            // Drop bytes up to the next magic number (keeping a lone first byte of one).
            let start = (0..self.buf.len())
                .find(|&i| self.buf[i] == 0x53 && self.buf.get(i + 1).is_none_or(|&b| b == 0x4F))
                .unwrap_or(self.buf.len());
            if start > 0 {
                self.garbage_bytes += start as u64;
                self.buf.drain(..start);
            }
            if self.buf.len() < HEADER_LEN {
                return None;
            }
            let h = Header::parse(&self.buf).expect("starts with the magic number");
            let len = h.message_len();
            if len > self.max_len || h.msg_id >= 256 {
                // Not a header after all (or one we refuse): skip its magic number.
                self.garbage_bytes += 2;
                self.buf.drain(..2);
                continue;
            }
            if self.buf.len() < len {
                return None;
            }
            let rest = self.buf.split_off(len);
            return Some(std::mem::replace(&mut self.buf, rest));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{encode_simple_ping, tests::ping};
    use super::*;

    #[test]
    fn a_stream_split_at_any_point_gives_the_same_messages() {
        let good = encode_simple_ping(&ping(2, 1, false));
        let fire = Fire {
            version: 2,
            master_mode: 2,
            ping_rate: 0,
            gamma: 127,
            flags: 0x19,
            range: 5.0,
            gain_percent: 40.0,
            speed_of_sound_m_s: 0.0,
            salinity_ppt: 35.0,
        };
        let mut stream = good.clone();
        stream.extend_from_slice(b"S\x01junkSO");
        stream.extend_from_slice(&fire.encode());
        stream.extend_from_slice(&good);
        for chunk in [1, 7, 100, stream.len()] {
            let mut s = Splitter::new(1 << 20);
            let mut got = Vec::new();
            for part in stream.chunks(chunk) {
                s.push(part);
                while let Some(m) = s.pop() {
                    got.push(m);
                }
            }
            assert_eq!(got.len(), 3, "chunks of {chunk}");
            assert_eq!(got[0], good);
            assert_eq!(Fire::parse(&got[1]), Some(fire));
            assert_eq!(got[2], good);
            assert_eq!(s.garbage_bytes, 8, "chunks of {chunk}");
        }
        // A header announcing more than the limit is skipped, not waited for.
        let mut s = Splitter::new(100);
        s.push(&good);
        assert!(s.pop().is_none());
        assert!(s.held() < good.len(), "{}", s.held());
    }

    #[test]
    fn status_messages_round_trip() {
        let m = encode_status(7892, std::net::Ipv4Addr::new(192, 168, 2, 4));
        assert_eq!(m.len(), STATUS_LEN);
        assert_eq!(
            parse_status(&m),
            Some((std::net::Ipv4Addr::new(192, 168, 2, 4), 1042))
        );
        assert_eq!(parse_status(&m[..100]), None);
    }
}

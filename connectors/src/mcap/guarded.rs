//! The messages of a recording, read as the `mcap` crate's streaming `MessageReader` reads them,
//! with one step more: before a record is parsed, every length it declares (strings, maps) is
//! checked against the record's own length. The crate's parser reserves a string's claimed
//! length before reading it, so a 237-byte file claiming a 4 GiB profile string allocated
//! 4 GiB (found by the `mcap` fuzz target, `fuzz/`). Checked, a string can claim at most what
//! its record holds, and a record at most [`super::source`]'s record limit.

use std::io::Read;

use mcap::read::ChannelAccumulator;
use mcap::records::{op, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::{McapError, Message};

/// Why a recording could not be read on.
#[derive(Debug)]
pub enum ReadError {
    Mcap(McapError),
    /// A length field claims more bytes than its record holds.
    BadLength {
        record: &'static str,
        field: &'static str,
        claimed: u64,
        available: usize,
    },
}

impl std::fmt::Display for ReadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReadError::Mcap(e) => write!(f, "{e}"),
            ReadError::BadLength {
                record,
                field,
                claimed,
                available,
            } => write!(
                f,
                "{record} record: `{field}` claims {claimed} bytes, {available} left in the record"
            ),
        }
    }
}

impl std::error::Error for ReadError {}

impl From<McapError> for ReadError {
    fn from(e: McapError) -> Self {
        ReadError::Mcap(e)
    }
}

/// One field of a record's layout, as far as the checks need it.
#[derive(Clone, Copy)]
enum Field {
    Fixed(usize),
    /// `u32` length, then that many bytes.
    Str(&'static str),
    /// `u32` byte length, then strings in pairs.
    StrMap(&'static str),
    /// `u32` byte length, then fixed-size entries (parsed without reserving: only skipped).
    IntMap,
    /// At least this many bytes must follow (the crate slices them without checking).
    Need(&'static str, usize),
}

use Field::{Fixed, IntMap, Need, Str, StrMap};

/// The fields up to a record's last length-prefixed one (the MCAP specification's layouts);
/// records without strings are not checked (their parse reserves nothing from a length).
fn layout(opcode: u8) -> Option<(&'static str, &'static [Field])> {
    Some(match opcode {
        op::HEADER => ("header", &[Str("profile"), Str("library")]),
        op::SCHEMA => ("schema", &[Fixed(2), Str("name"), Str("encoding")]),
        op::CHANNEL => (
            "channel",
            &[
                Fixed(4),
                Str("topic"),
                Str("message_encoding"),
                StrMap("metadata"),
            ],
        ),
        op::CHUNK_INDEX => (
            "chunk index",
            &[Fixed(32), IntMap, Fixed(8), Str("compression")],
        ),
        // The crate slices the data between the data length and the 4-byte CRC at the end
        // before it checks that both are there: a short body panicked it (fuzzing).
        op::ATTACHMENT => (
            "attachment",
            &[
                Fixed(16),
                Str("name"),
                Str("media_type"),
                Need("data_len and crc", 12),
            ],
        ),
        op::ATTACHMENT_INDEX => (
            "attachment index",
            &[Fixed(40), Str("name"), Str("media_type")],
        ),
        op::METADATA => ("metadata", &[Str("name"), StrMap("metadata")]),
        op::METADATA_INDEX => ("metadata index", &[Fixed(16), Str("name")]),
        _ => return None,
    })
}

/// Checks the length fields of one record's body. A body too short for its fixed fields or
/// strings is left to the parser, which reports it without allocating, except where the parser
/// would slice past the end (`Need`).
pub fn check_lengths(opcode: u8, body: &[u8]) -> Result<(), ReadError> {
    let Some((record, fields)) = layout(opcode) else {
        return Ok(());
    };
    let mut at = 0usize;
    let len_at = |at: usize| -> Option<u32> {
        let b = body.get(at..at.checked_add(4)?)?;
        Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let bad = |field, claimed: u32, available| ReadError::BadLength {
        record,
        field,
        claimed: claimed.into(),
        available,
    };
    for &f in fields {
        match f {
            Fixed(n) => at += n,
            Str(field) | StrMap(field) => {
                let Some(n) = len_at(at) else { return Ok(()) };
                at += 4;
                let left = body.len().saturating_sub(at);
                if n as usize > left {
                    return Err(bad(field, n, left));
                }
                if let StrMap(_) = f {
                    // Every key and value inside the map's bytes.
                    let map = &body[at..at + n as usize];
                    let mut i = 0usize;
                    while i < map.len() {
                        let Some(b) = map.get(i..i + 4) else {
                            return Err(bad(field, n, map.len() - i));
                        };
                        let s = u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
                        i += 4;
                        if s as usize > map.len() - i {
                            return Err(bad(field, s, map.len() - i));
                        }
                        i += s as usize;
                    }
                }
                at += n as usize;
            }
            IntMap => {
                let Some(n) = len_at(at) else { return Ok(()) };
                at = at.saturating_add(4).saturating_add(n as usize);
            }
            Need(field, n) => {
                let left = body.len().saturating_sub(at);
                if left < n {
                    return Err(ReadError::BadLength {
                        record,
                        field,
                        claimed: n as u64,
                        available: left,
                    });
                }
            }
        }
        if at > body.len() {
            // The parser fails on the short read before it could slice.
            return Ok(());
        }
    }
    Ok(())
}

/// The messages of a recording, streamed from `source` (memory flat in the file's size).
pub struct Messages<R> {
    source: R,
    reader: LinearReader,
    channels: ChannelAccumulator<'static>,
    done: bool,
}

impl<R: Read> Messages<R> {
    /// `options` as for the crate's reader; the stream ends at the data-end record (the summary
    /// after it repeats what was read).
    pub fn new(source: R, options: LinearReaderOptions) -> Self {
        Messages {
            source,
            reader: LinearReader::new_with_options(options),
            channels: ChannelAccumulator::default(),
            done: false,
        }
    }

    fn step(&mut self) -> Result<Option<Message<'static>>, ReadError> {
        loop {
            let Some(event) = self.reader.next_event() else {
                return Ok(None);
            };
            match event? {
                LinearReadEvent::ReadRequest(need) => {
                    let read = loop {
                        match self.source.read(self.reader.insert(need)) {
                            Ok(n) => break n,
                            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                            Err(e) => return Err(McapError::from(e).into()),
                        }
                    };
                    self.reader.notify_read(read);
                }
                // A data-end record inside a chunk (never written there) ends the stream too.
                LinearReadEvent::Record {
                    opcode: op::DATA_END,
                    ..
                } => return Ok(None),
                LinearReadEvent::Record { opcode, data } => {
                    check_lengths(opcode, data)?;
                    match mcap::parse_record(opcode, data)? {
                        Record::Schema { header, data } => {
                            self.channels.add_schema_from_slice(header, &data)?
                        }
                        Record::Channel(c) => self.channels.add_channel(c)?,
                        Record::Message { header, data } => {
                            let channel = self.channels.get(header.channel_id).ok_or(
                                McapError::UnknownChannel(header.sequence, header.channel_id),
                            )?;
                            return Ok(Some(Message {
                                channel,
                                sequence: header.sequence,
                                log_time: header.log_time,
                                publish_time: header.publish_time,
                                data: data.into_owned().into(),
                            }));
                        }
                        _ => {}
                    }
                }
            }
        }
    }
}

impl<R: Read> Iterator for Messages<R> {
    type Item = Result<Message<'static>, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let r = self.step().transpose();
        if !matches!(r, Some(Ok(_))) {
            self.done = true;
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn string(s: &[u8]) -> Vec<u8> {
        let mut v = (s.len() as u32).to_le_bytes().to_vec();
        v.extend_from_slice(s);
        v
    }

    #[test]
    fn a_string_claiming_more_than_its_record_is_refused_before_parsing() {
        let mut body = string(b"ros1");
        body.extend_from_slice(&0xFFFF_0000u32.to_le_bytes());
        body.extend_from_slice(&[0; 170]);
        let e = check_lengths(op::HEADER, &body).unwrap_err().to_string();
        assert!(
            e.contains("`library` claims 4294901760 bytes, 170 left"),
            "{e}"
        );
        let mut ok = string(b"ros1");
        ok.extend(string(b"sonarflow"));
        assert!(check_lengths(op::HEADER, &ok).is_ok());
    }

    #[test]
    fn an_attachment_too_short_for_its_crc_is_refused() {
        // The fuzzer's find: name and media type empty, the data length, no CRC.
        let mut body = vec![0u8; 16];
        body.extend(string(b""));
        body.extend(string(b""));
        body.extend_from_slice(&0u64.to_le_bytes());
        let e = check_lengths(op::ATTACHMENT, &body)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`data_len and crc` claims 12 bytes, 8 left"),
            "{e}"
        );
        body.extend_from_slice(&0u32.to_le_bytes());
        assert!(check_lengths(op::ATTACHMENT, &body).is_ok());
        assert!(mcap::parse_record(op::ATTACHMENT, &body).is_ok());
    }

    #[test]
    fn a_channel_metadata_key_past_its_map_is_refused() {
        let mut body = vec![1, 0, 0, 0];
        body.extend(string(b"/pings"));
        body.extend(string(b"cbor"));
        let mut map = string(b"fingerprint");
        map.extend_from_slice(&1000u32.to_le_bytes());
        map.extend_from_slice(b"abcd");
        body.extend(string(&map));
        let e = check_lengths(op::CHANNEL, &body).unwrap_err().to_string();
        assert!(e.contains("`metadata` claims 1000 bytes, 4 left"), "{e}");
        // The same map with the value's true length passes.
        let mut map = string(b"fingerprint");
        map.extend(string(b"abcd"));
        let mut good = vec![1, 0, 0, 0];
        good.extend(string(b"/pings"));
        good.extend(string(b"cbor"));
        good.extend(string(&map));
        assert!(check_lengths(op::CHANNEL, &good).is_ok());
    }
}

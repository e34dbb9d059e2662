//! Decoding CBOR (RFC 8949) into serde types, straight from a byte slice.
//!
//! Messages are written with ciborium, which stores every float in the shortest width that
//! keeps its value (f16, f32 or f64). Of the serde CBOR decoders tried, none reads a half
//! float into an `f64`, and ciborium's own decoder, which does, takes about three times as
//! long as a slice decoder (see `benches/cbor.rs`). This one reads what ciborium writes and
//! the rest of RFC 8949 that a serde type can take: every integer width, f16/f32/f64, definite
//! and indefinite lengths, tags (skipped: the value inside is decoded), `undefined` as null.
//!
//! Errors give the byte offset where decoding stopped. Input is never trusted: lengths are
//! checked against the bytes left before anything is allocated, and nesting deeper than
//! [`MAX_DEPTH`] is refused rather than overflowing the stack.

use serde::de::{self, DeserializeOwned, DeserializeSeed, IntoDeserializer, Visitor};
use std::fmt;

/// Arrays, maps and tags nested deeper than this are refused (ciborium's limit too).
pub const MAX_DEPTH: u32 = 256;

/// Why decoding failed, and at which byte of the input.
#[derive(Debug, Clone, PartialEq)]
pub struct Error {
    pub offset: usize,
    pub message: String,
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "CBOR at byte {}: {}", self.offset, self.message)
    }
}

impl std::error::Error for Error {}

/// Errors raised inside serde (by visitors) before the offset is known. (Boxed: a small
/// error keeps the hot `Result`s small and their fields aligned.)
#[derive(Debug)]
pub struct Failure(Box<str>);

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Failure {}

impl de::Error for Failure {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        Failure(msg.to_string().into_boxed_str())
    }
}

type Result<T> = std::result::Result<T, Failure>;

/// Decodes one value that fills `bytes` exactly.
pub fn from_slice<T: DeserializeOwned>(bytes: &[u8]) -> std::result::Result<T, Error> {
    let mut d = Decoder {
        buf: bytes,
        pos: 0,
        depth: 0,
    };
    let value = T::deserialize(&mut d).map_err(|Failure(message)| Error {
        offset: d.pos,
        message: message.into_string(),
    })?;
    if d.pos != bytes.len() {
        return Err(Error {
            offset: d.pos,
            message: format!("{} byte(s) after the value", bytes.len() - d.pos),
        });
    }
    Ok(value)
}

/// The length in bytes of the one data item that starts `bytes` (more may follow it): where a
/// CBOR sequence (RFC 8742) puts the next item.
pub fn item_len(bytes: &[u8]) -> std::result::Result<usize, Error> {
    let mut d = Decoder {
        buf: bytes,
        pos: 0,
        depth: 0,
    };
    d.skip().map_err(|Failure(message)| Error {
        offset: d.pos,
        message: message.into_string(),
    })?;
    Ok(d.pos)
}

const BREAK: u8 = 0xff;

/// The head of a data item: its first byte (major type and additional information) and its
/// argument. (One byte rather than two fields: two byte stores read back as one word stall
/// the load, and this is the decoder's hottest value.)
#[derive(Clone, Copy)]
struct Head {
    first: u8,
    arg: u64,
}

impl Head {
    #[inline(always)]
    fn major(&self) -> u8 {
        self.first >> 5
    }

    #[inline(always)]
    fn info(&self) -> u8 {
        self.first & 0x1f
    }

    fn indefinite(&self) -> bool {
        self.info() == 31
    }
}

struct Decoder<'a> {
    buf: &'a [u8],
    pos: usize,
    depth: u32,
}

impl<'a> Decoder<'a> {
    #[cold]
    #[inline(never)]
    fn fail<T>(&self, msg: impl fmt::Display) -> Result<T> {
        Err(Failure(msg.to_string().into_boxed_str()))
    }

    #[inline(always)]
    fn peek(&self) -> Result<u8> {
        match self.buf.get(self.pos) {
            Some(&b) => Ok(b),
            None => self.fail("the input ends where a value should start"),
        }
    }

    #[inline(always)]
    fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        if self.buf.len() - self.pos < n {
            return self.fail(format!(
                "{n} byte(s) wanted, {} left",
                self.buf.len() - self.pos
            ));
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    #[inline(always)]
    fn head(&mut self) -> Result<Head> {
        let first = self.peek()?;
        self.pos += 1;
        let (major, info) = (first >> 5, first & 0x1f);
        let arg = match info {
            0..=23 => info as u64,
            24 => self.take(1)?[0] as u64,
            25 => u16::from_be_bytes(self.take(2)?.try_into().unwrap_or_default()) as u64,
            26 => u32::from_be_bytes(self.take(4)?.try_into().unwrap_or_default()) as u64,
            27 => u64::from_be_bytes(self.take(8)?.try_into().unwrap_or_default()),
            31 if matches!(major, 2..=5) => 0,
            31 if major == 7 => return self.fail("a break (0xff) outside an indefinite item"),
            _ => {
                self.pos -= 1;
                return self.fail(format!("byte 0x{first:02x} is not a valid item head"));
            }
        };
        Ok(Head { first, arg })
    }

    /// A definite length, no longer than the bytes left (each element needs at least one).
    #[inline(always)]
    fn length(&self, h: Head) -> Result<usize> {
        match usize::try_from(h.arg) {
            Ok(n) if n <= self.buf.len() - self.pos => Ok(n),
            _ => self.fail(format!(
                "a length of {} with {} byte(s) left",
                h.arg,
                self.buf.len() - self.pos
            )),
        }
    }

    fn enter(&mut self) -> Result<()> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return self.fail(format!("nested deeper than {MAX_DEPTH}"));
        }
        Ok(())
    }

    /// Whether the next byte ends an indefinite item (and takes it if so).
    #[inline(always)]
    fn at_break(&mut self) -> Result<bool> {
        if self.peek()? == BREAK {
            self.pos += 1;
            return Ok(true);
        }
        Ok(false)
    }

    /// The chunks of an indefinite byte or text string, joined.
    fn chunks(&mut self, major: u8) -> Result<Vec<u8>> {
        let mut out = Vec::new();
        while !self.at_break()? {
            let h = self.head()?;
            if h.major() != major || h.indefinite() {
                return self.fail("an indefinite string holds a chunk of another kind");
            }
            let n = self.length(h)?;
            out.extend_from_slice(self.take(n)?);
        }
        Ok(out)
    }

    fn text(&mut self, h: Head) -> Result<TextRef<'a>> {
        if h.indefinite() {
            let bytes = self.chunks(3)?;
            return match String::from_utf8(bytes) {
                Ok(s) => Ok(TextRef::Owned(s)),
                Err(_) => self.fail("a text string that is not UTF-8"),
            };
        }
        let n = self.length(h)?;
        let start = self.pos;
        let bytes = self.take(n)?;
        match std::str::from_utf8(bytes) {
            Ok(s) => Ok(TextRef::Borrowed(s)),
            Err(_) => {
                self.pos = start;
                self.fail("a text string that is not UTF-8")
            }
        }
    }

    /// Skips tags, returning the head of the value inside.
    #[inline(always)]
    fn untagged_head(&mut self) -> Result<Head> {
        let mut h = self.head()?;
        let mut tags = 0;
        while h.major() == 6 {
            tags += 1;
            if tags > MAX_DEPTH {
                return self.fail(format!("more than {MAX_DEPTH} tags on one value"));
            }
            h = self.head()?;
        }
        Ok(h)
    }

    fn value<V: Visitor<'a>>(&mut self, h: Head, visitor: V) -> Result<V::Value> {
        match h.major() {
            0 => visitor.visit_u64(h.arg),
            1 => match i64::try_from(h.arg) {
                Ok(n) => visitor.visit_i64(-1 - n),
                Err(_) => visitor.visit_i128(-1 - h.arg as i128),
            },
            2 if h.indefinite() => visitor.visit_byte_buf(self.chunks(2)?),
            2 => {
                let n = self.length(h)?;
                visitor.visit_borrowed_bytes(self.take(n)?)
            }
            3 => match self.text(h)? {
                TextRef::Borrowed(s) => visitor.visit_borrowed_str(s),
                TextRef::Owned(s) => visitor.visit_string(s),
            },
            4 | 5 => {
                self.enter()?;
                let array = h.major() == 4;
                // A map entry is a key and a value: at least two bytes.
                let per: u64 = if array { 1 } else { 2 };
                let left = if h.indefinite() {
                    None
                } else {
                    let arg = h.arg.saturating_mul(per);
                    Some(self.length(Head { arg, ..h })? / per as usize)
                };
                let mut items = Items {
                    d: self,
                    left,
                    surplus: if array {
                        "an array with more items than the type takes"
                    } else {
                        "a map with more entries than the type takes"
                    },
                };
                let v = if array {
                    visitor.visit_seq(&mut items)?
                } else {
                    visitor.visit_map(&mut items)?
                };
                items.finish()?;
                self.depth -= 1;
                Ok(v)
            }
            6 => self.fail("a tag where its value should be"),
            _ => match h.info() {
                20 => visitor.visit_bool(false),
                21 => visitor.visit_bool(true),
                22 | 23 => visitor.visit_unit(),
                25 => visitor.visit_f64(f16_to_f64(h.arg as u16)),
                26 => visitor.visit_f32(f32::from_bits(h.arg as u32)),
                27 => visitor.visit_f64(f64::from_bits(h.arg)),
                n => self.fail(format!("simple value {n} has no serde meaning")),
            },
        }
    }

    /// Skips one item without building anything.
    fn skip(&mut self) -> Result<()> {
        let h = self.untagged_head()?;
        match h.major() {
            2 | 3 if h.indefinite() => {
                self.chunks(h.major())?;
            }
            2 | 3 => {
                let n = self.length(h)?;
                self.take(n)?;
            }
            4 | 5 => {
                self.enter()?;
                let per = if h.major() == 5 { 2 } else { 1 };
                if h.indefinite() {
                    while !self.at_break()? {
                        for _ in 0..per {
                            self.skip()?;
                        }
                    }
                } else {
                    let n = self.length(Head {
                        arg: h.arg.saturating_mul(per),
                        ..h
                    })?;
                    for _ in 0..n {
                        self.skip()?;
                    }
                }
                self.depth -= 1;
            }
            _ => {}
        }
        Ok(())
    }
}

enum TextRef<'a> {
    Borrowed(&'a str),
    Owned(String),
}

/// Half precision (IEEE 754 binary16) to f64, exactly (bit by bit: the sign, the exponent
/// rebiased from 15 to 1023, the fraction moved up; subnormals scaled by 2^-24).
pub fn f16_to_f64(bits: u16) -> f64 {
    let sign = ((bits >> 15) as u64) << 63;
    let exp = ((bits >> 10) & 0x1f) as u64;
    let frac = (bits & 0x3ff) as u64;
    match exp {
        0 => {
            let v = frac as f64 * (1.0 / 16_777_216.0);
            if sign != 0 {
                -v
            } else {
                v
            }
        }
        31 => f64::from_bits(sign | (0x7ff << 52) | (frac << 42)),
        e => f64::from_bits(sign | ((e + 1008) << 52) | (frac << 42)),
    }
}

/// The items of an array (a value each) or of a map (a key and a value each) being read.
struct Items<'d, 'a> {
    d: &'d mut Decoder<'a>,
    /// Items left; None for an indefinite array or map.
    left: Option<usize>,
    /// What is wrong when the type takes fewer items than there are.
    surplus: &'static str,
}

impl Items<'_, '_> {
    /// Whether another item follows (it is then counted).
    fn next(&mut self) -> Result<bool> {
        match &mut self.left {
            Some(0) => Ok(false),
            Some(n) => {
                *n -= 1;
                Ok(true)
            }
            None => Ok(self.d.peek()? != BREAK),
        }
    }

    /// Refuses items the visitor did not take (a tuple shorter than the array).
    fn finish(&mut self) -> Result<()> {
        match self.left {
            Some(0) => Ok(()),
            None if self.d.at_break()? => Ok(()),
            _ => self.d.fail(self.surplus),
        }
    }
}

impl<'de> de::SeqAccess<'de> for Items<'_, 'de> {
    type Error = Failure;

    fn next_element_seed<T: DeserializeSeed<'de>>(&mut self, seed: T) -> Result<Option<T::Value>> {
        if !self.next()? {
            return Ok(None);
        }
        seed.deserialize(&mut *self.d).map(Some)
    }

    fn size_hint(&self) -> Option<usize> {
        self.left
    }
}

impl<'de> de::MapAccess<'de> for Items<'_, 'de> {
    type Error = Failure;

    fn next_key_seed<K: DeserializeSeed<'de>>(&mut self, seed: K) -> Result<Option<K::Value>> {
        if !self.next()? {
            return Ok(None);
        }
        seed.deserialize(&mut *self.d).map(Some)
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value> {
        seed.deserialize(&mut *self.d)
    }

    fn size_hint(&self) -> Option<usize> {
        self.left
    }
}

/// An enum: a text string (unit variant) or a map of one entry, variant name to content.
struct Enum<'d, 'a> {
    d: &'d mut Decoder<'a>,
    /// Whether the variant is inside a map whose break must follow (indefinite map).
    indefinite: bool,
}

impl<'de, 'd> de::EnumAccess<'de> for Enum<'d, 'de> {
    type Error = Failure;
    type Variant = Self;

    fn variant_seed<V: DeserializeSeed<'de>>(self, seed: V) -> Result<(V::Value, Self)> {
        let v = seed.deserialize(&mut *self.d)?;
        Ok((v, self))
    }
}

impl<'de> de::VariantAccess<'de> for Enum<'_, 'de> {
    type Error = Failure;

    fn unit_variant(self) -> Result<()> {
        // `{"Variant": null}`: ciborium writes a bare text string, other writers may not.
        <() as de::Deserialize>::deserialize(&mut *self.d)?;
        self.end()
    }

    fn newtype_variant_seed<T: DeserializeSeed<'de>>(self, seed: T) -> Result<T::Value> {
        let v = seed.deserialize(&mut *self.d)?;
        self.end()?;
        Ok(v)
    }

    fn tuple_variant<V: Visitor<'de>>(self, _len: usize, visitor: V) -> Result<V::Value> {
        let v = de::Deserializer::deserialize_any(&mut *self.d, visitor)?;
        self.end()?;
        Ok(v)
    }

    fn struct_variant<V: Visitor<'de>>(
        self,
        _fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value> {
        let v = de::Deserializer::deserialize_any(&mut *self.d, visitor)?;
        self.end()?;
        Ok(v)
    }
}

impl Enum<'_, '_> {
    fn end(self) -> Result<()> {
        self.d.depth -= 1;
        if self.indefinite && !self.d.at_break()? {
            return self.d.fail("an enum's map with more than one entry");
        }
        Ok(())
    }
}

impl<'de> de::Deserializer<'de> for &mut Decoder<'de> {
    type Error = Failure;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value> {
        let h = self.untagged_head()?;
        self.value(h, visitor)
    }

    // Floats first, without the general dispatch: pings are long runs of them.
    fn deserialize_f32<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value> {
        let h = self.untagged_head()?;
        match h.first {
            0xf9 => visitor.visit_f32(f16_to_f64(h.arg as u16) as f32),
            0xfa => visitor.visit_f32(f32::from_bits(h.arg as u32)),
            _ => self.value(h, visitor),
        }
    }

    fn deserialize_f64<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value> {
        let h = self.untagged_head()?;
        match h.first {
            0xf9 => visitor.visit_f64(f16_to_f64(h.arg as u16)),
            0xfa => visitor.visit_f64(f32::from_bits(h.arg as u32) as f64),
            0xfb => visitor.visit_f64(f64::from_bits(h.arg)),
            _ => self.value(h, visitor),
        }
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value> {
        // null (0xf6) or undefined (0xf7), possibly tagged, is None.
        let start = self.pos;
        let h = self.untagged_head()?;
        if h.major() == 7 && matches!(h.info(), 22 | 23) {
            return visitor.visit_none();
        }
        self.pos = start;
        visitor.visit_some(self)
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        visitor: V,
    ) -> Result<V::Value> {
        visitor.visit_newtype_struct(self)
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value> {
        let start = self.pos;
        let h = self.untagged_head()?;
        match h.major() {
            3 => match self.text(h)? {
                TextRef::Borrowed(s) => {
                    visitor.visit_enum(de::value::BorrowedStrDeserializer::new(s))
                }
                TextRef::Owned(s) => visitor.visit_enum(s.into_deserializer()),
            },
            5 if h.indefinite() || h.arg == 1 => {
                self.enter()?;
                if h.indefinite() && self.peek()? == BREAK {
                    return self.fail("an enum given as an empty map");
                }
                visitor.visit_enum(Enum {
                    d: self,
                    indefinite: h.indefinite(),
                })
            }
            _ => {
                self.pos = start;
                self.fail("an enum is a text string or a map of one entry")
            }
        }
    }

    fn deserialize_ignored_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value> {
        self.skip()?;
        visitor.visit_unit()
    }

    fn is_human_readable(&self) -> bool {
        // As ciborium, which wrote the bytes.
        false
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 char str string
        bytes byte_buf unit unit_struct seq tuple tuple_struct map struct identifier
    }
}

/// Decodes a message type's CBOR (what [`crate::MsgType::from_cbor`] uses).
pub(crate) fn decode<T: DeserializeOwned>(bytes: &[u8]) -> std::result::Result<T, String> {
    from_slice(bytes).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests;

/// How a recording names a message's encoding and schema, so every writer of recordings
/// (`sink.mcap`, `sink.mcap_view`) and their reader (`source.mcap`) agree: CBOR messages, the
/// type's JSON Schema, and two channel metadata keys.
pub mod recording {
    pub const MESSAGE_ENCODING: &str = "cbor";
    pub const SCHEMA_ENCODING: &str = "jsonschema";
    /// The sonarflow type name of a channel's messages.
    pub const META_TYPE: &str = "sonarflow.type";
    /// [`crate::MsgType::fingerprint`] in hex.
    pub const META_FINGERPRINT: &str = "sonarflow.fingerprint";
}

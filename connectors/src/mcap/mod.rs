//! MCAP recording and replay.
//!
//! A recording has one MCAP channel per recorded edge, named after the output (`node.port`).
//! Messages are CBOR (RFC 8949) of the message's serde form (message encoding `cbor`); each
//! channel's schema is the type's JSON Schema (schema encoding `jsonschema`, schema name = the
//! sonarflow type name), and the channel metadata carries `sonarflow.type` and
//! `sonarflow.fingerprint` (hex FNV-1a of name and schema). Log and publish times are the
//! message's sensor time in nanoseconds. Chunks are written uncompressed, each at most
//! `chunk_size_bytes`, so a recording cut short (a killed process) keeps every complete chunk.

pub mod guarded;
pub mod inspect;
pub mod sink;
pub mod source;

pub use sonarflow_runtime::cbor::recording::{
    MESSAGE_ENCODING, META_FINGERPRINT, META_TYPE, SCHEMA_ENCODING,
};

//! Messages and their types.
//!
//! Inside a graph a message travels as an `Arc` of its value: one output feeding three inputs
//! hands the same allocation to all three, whatever its size. A message is serialised only where it
//! leaves the process (connectors), through the type-erased serde functions kept in [`MsgType`].

use crate::time::Timestamp;
use schemars::JsonSchema;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::any::{Any, TypeId};
use std::fmt;
use std::sync::Arc;

/// A type that can travel on a port.
pub trait Message: Any + Send + Sync + Serialize + DeserializeOwned + JsonSchema {
    /// The name graph files, diagnostics and recordings use for this type (`"SidescanPing"`).
    const TYPE_NAME: &'static str;
}

/// The shared payload of a message.
pub type Payload = Arc<dyn Any + Send + Sync>;

type SerializeFn = fn(&Payload, &mut dyn FnMut(&dyn erased_serde::Serialize)) -> bool;

/// Everything the runtime and connectors need to know about a message type, without knowing the
/// type statically.
#[derive(Clone, Copy)]
pub struct MsgType {
    pub name: &'static str,
    type_id: fn() -> TypeId,
    schema: fn() -> schemars::Schema,
    serialize: SerializeFn,
    deserialize:
        fn(&mut dyn erased_serde::Deserializer<'_>) -> Result<Payload, erased_serde::Error>,
    to_cbor: fn(&Payload, &mut Vec<u8>) -> Result<(), String>,
    from_cbor: fn(&[u8]) -> Result<Payload, String>,
}

impl MsgType {
    pub fn of<T: Message>() -> Self {
        MsgType {
            name: T::TYPE_NAME,
            type_id: TypeId::of::<T>,
            schema: || schemars::schema_for!(T),
            serialize: |payload, f| match payload.downcast_ref::<T>() {
                Some(value) => {
                    f(value);
                    true
                }
                None => false,
            },
            deserialize: |de| {
                let value: T = erased_serde::deserialize(de)?;
                Ok(Arc::new(value) as Payload)
            },
            to_cbor: |payload, buf| {
                let value = payload
                    .downcast_ref::<T>()
                    .ok_or_else(|| format!("payload is not a `{}`", T::TYPE_NAME))?;
                ciborium::into_writer(value, buf).map_err(|e| e.to_string())
            },
            from_cbor: |bytes| {
                let value: T = crate::cbor::decode(bytes)?;
                Ok(Arc::new(value) as Payload)
            },
        }
    }

    pub fn type_id(&self) -> TypeId {
        (self.type_id)()
    }

    /// The JSON schema of the type (documentation, recordings, fingerprints).
    pub fn schema(&self) -> schemars::Schema {
        (self.schema)()
    }

    /// A stable 64-bit fingerprint of the type name and its schema (FNV-1a). Two programs that
    /// agree on it agree on the layout of the serialised type.
    pub fn fingerprint(&self) -> u64 {
        let text = format!("{}:{}", self.name, self.schema().as_value());
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in text.bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        h
    }

    /// Hands the payload to `f` as a serde `Serialize`. Returns false when the payload is not of
    /// this type.
    pub fn with_serialize(
        &self,
        payload: &Payload,
        f: &mut dyn FnMut(&dyn erased_serde::Serialize),
    ) -> bool {
        (self.serialize)(payload, f)
    }

    /// The wire encoding of connectors and recordings: CBOR (RFC 8949) of the serde form.
    pub fn to_cbor(&self, payload: &Payload, buf: &mut Vec<u8>) -> Result<(), String> {
        (self.to_cbor)(payload, buf)
    }

    /// Decodes CBOR written by [`MsgType::to_cbor`].
    pub fn from_cbor(&self, bytes: &[u8]) -> Result<Payload, String> {
        (self.from_cbor)(bytes)
    }

    /// Decodes a payload of this type from any serde deserializer.
    pub fn deserialize(
        &self,
        de: &mut dyn erased_serde::Deserializer<'_>,
    ) -> Result<Payload, erased_serde::Error> {
        (self.deserialize)(de)
    }
}

impl PartialEq for MsgType {
    fn eq(&self, other: &Self) -> bool {
        self.type_id() == other.type_id()
    }
}

impl fmt::Debug for MsgType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name)
    }
}

/// One message in flight: sensor time, the shared value, and its type name.
#[derive(Clone)]
pub struct Packet {
    pub time: Timestamp,
    pub data: Payload,
    pub type_name: &'static str,
}

impl Packet {
    pub fn new<T: Message>(time: Timestamp, value: T) -> Self {
        Packet::from_arc(time, Arc::new(value))
    }

    pub fn from_arc<T: Message>(time: Timestamp, value: Arc<T>) -> Self {
        Packet {
            time,
            data: value,
            type_name: T::TYPE_NAME,
        }
    }

    /// The value as `T`. Port types are checked when the graph is validated, so a mismatch here
    /// is a bug in an operator's port declaration; it is reported, not panicked on.
    pub fn get<T: Message>(&self) -> Result<Arc<T>, crate::OpError> {
        self.data.clone().downcast::<T>().map_err(|_| {
            crate::OpError::new(format!(
                "expected a `{}` message, received `{}`",
                T::TYPE_NAME,
                self.type_name
            ))
        })
    }

    /// Borrows the value as `T` (see [`Packet::get`]).
    pub fn as_ref<T: Message>(&self) -> Result<&T, crate::OpError> {
        self.data.downcast_ref::<T>().ok_or_else(|| {
            crate::OpError::new(format!(
                "expected a `{}` message, received `{}`",
                T::TYPE_NAME,
                self.type_name
            ))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Short and long text, and floats ciborium writes in all three widths.
    #[derive(Serialize, serde::Deserialize, JsonSchema, PartialEq, Debug)]
    struct Note {
        short: String,
        long: String,
        numbers: Vec<f32>,
    }
    impl Message for Note {
        const TYPE_NAME: &'static str = "Note";
    }

    #[test]
    fn cbor_round_trips_short_long_and_huge_strings() {
        let ty = MsgType::of::<Note>();
        for len in [10usize, 50_000, 1_500_000] {
            let note = Note {
                short: "ping".into(),
                long: "ab".repeat(len / 2),
                numbers: vec![1.5; 300],
            };
            let mut buf = Vec::new();
            ty.to_cbor(&(Arc::new(note) as Payload), &mut buf).unwrap();
            let back = ty.from_cbor(&buf).unwrap();
            let back = back.downcast_ref::<Note>().unwrap();
            assert_eq!(back.long.len(), len);
            assert_eq!(back.short, "ping");
            assert_eq!(back.numbers, vec![1.5; 300]);
        }
        // Bad input is an error that says where, not a panic.
        let e = ty.from_cbor(&[0xa3, 0x65]).unwrap_err();
        assert!(e.contains("at byte"), "{e}");
    }
}

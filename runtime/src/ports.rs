//! Typed port handles: an operator declares each port once, as a constant, and uses the same
//! constant to declare it to the registry, to recognise a message that arrived on it and to
//! send on it. Nothing outside the runtime addresses a port by its position.
//!
//! ```
//! use sonarflow_runtime::ports::{In, Out};
//! # #[derive(serde::Serialize, serde::Deserialize, schemars::JsonSchema)] struct Ping;
//! # impl sonarflow_runtime::Message for Ping { const TYPE_NAME: &'static str = "Ping"; }
//! const PINGS: In<Ping> = In::new("pings", "side-scan pings");
//! const OUT: Out<Ping> = Out::new("pings", "the same pings, corrected");
//! ```

use crate::error::OpError;
use crate::message::{Message, MsgType, Packet};
use crate::time::Timestamp;
use std::marker::PhantomData;
use std::sync::Arc;

/// What a port carries.
#[derive(Clone, Copy, Debug)]
pub enum PortType {
    /// Exactly this type.
    Is(MsgType),
    /// Any type (inputs of generic sinks).
    Any,
    /// The type of whatever feeds the named input of the same node (generic transforms).
    SameAs(&'static str),
    /// Chosen by the node's configuration, answered by [`Process::output_type`] after build.
    FromConfig,
}

impl PortType {
    pub fn describe(&self) -> String {
        match self {
            PortType::Is(t) => t.name.to_string(),
            PortType::Any => "any".to_string(),
            PortType::SameAs(p) => format!("same as input `{p}`"),
            PortType::FromConfig => "set by configuration".to_string(),
        }
    }
}

/// A named port of an operator.
#[derive(Clone, Debug)]
pub struct PortSpec {
    pub name: &'static str,
    pub ty: PortType,
    /// An input that may be fed by several outputs (fan-in on one port), one queue each.
    pub many: bool,
    /// An input that may be left unconnected.
    pub optional: bool,
    pub doc: &'static str,
}

impl PortSpec {
    pub fn new(name: &'static str, ty: PortType, doc: &'static str) -> Self {
        PortSpec {
            name,
            ty,
            many: false,
            optional: false,
            doc,
        }
    }

    pub fn of<T: Message>(name: &'static str, doc: &'static str) -> Self {
        PortSpec::new(name, PortType::Is(MsgType::of::<T>()), doc)
    }

    pub fn many(mut self) -> Self {
        self.many = true;
        self
    }

    pub fn optional(mut self) -> Self {
        self.optional = true;
        self
    }
}

/// The payload of a port that carries any type (generic sinks, bridges, recorders): the
/// message reaches the operator as a [`Packet`].
pub struct Dynamic;

/// What a port's type parameter says about the type it carries.
pub trait PortData: 'static {
    /// The port type when the declaration does not say otherwise.
    fn port_type() -> PortType;
}

impl<T: Message> PortData for T {
    fn port_type() -> PortType {
        PortType::Is(MsgType::of::<T>())
    }
}

impl PortData for Dynamic {
    fn port_type() -> PortType {
        PortType::Any
    }
}

/// How a port's type is decided, when not by its type parameter.
#[derive(Clone, Copy, Debug)]
enum Declared {
    ByParameter,
    SameAs(&'static str),
    FromConfig,
}

/// An input port carrying `T`.
pub struct In<T> {
    pub name: &'static str,
    pub doc: &'static str,
    many: bool,
    optional: bool,
    _t: PhantomData<fn() -> T>,
}

impl<T: PortData> In<T> {
    pub const fn new(name: &'static str, doc: &'static str) -> Self {
        In {
            name,
            doc,
            many: false,
            optional: false,
            _t: PhantomData,
        }
    }

    /// The port may be fed by several outputs (one queue each).
    pub const fn many(mut self) -> Self {
        self.many = true;
        self
    }

    /// The port may be left unconnected.
    pub const fn optional(mut self) -> Self {
        self.optional = true;
        self
    }

    /// The declaration the registry keeps.
    pub fn spec(&self) -> PortSpec {
        PortSpec {
            name: self.name,
            ty: T::port_type(),
            many: self.many,
            optional: self.optional,
            doc: self.doc,
        }
    }
}

/// An output port carrying `T`.
pub struct Out<T> {
    pub name: &'static str,
    pub doc: &'static str,
    declared: Declared,
    _t: PhantomData<fn() -> T>,
}

impl<T: PortData> Out<T> {
    pub const fn new(name: &'static str, doc: &'static str) -> Self {
        Out {
            name,
            doc,
            declared: Declared::ByParameter,
            _t: PhantomData,
        }
    }

    pub fn spec(&self) -> PortSpec {
        let ty = match self.declared {
            Declared::ByParameter => T::port_type(),
            Declared::SameAs(input) => PortType::SameAs(input),
            Declared::FromConfig => PortType::FromConfig,
        };
        PortSpec::new(self.name, ty, self.doc)
    }
}

impl Out<Dynamic> {
    /// The output carries whatever type feeds the named input of the same node.
    pub const fn same_as(mut self, input: &'static str) -> Self {
        self.declared = Declared::SameAs(input);
        self
    }

    /// The output's type is chosen by the node's configuration
    /// ([`crate::Process::output_type`] answers it).
    pub const fn from_config(mut self) -> Self {
        self.declared = Declared::FromConfig;
        self
    }
}

/// One message delivered to a node: the packet, the input port it arrived on and the edge.
pub struct Received {
    pub packet: Packet,
    port: &'static str,
    edge: usize,
}

impl Received {
    pub(crate) fn new(packet: Packet, port: &'static str, edge: usize) -> Self {
        Received { packet, port, edge }
    }

    /// The message's sensor time.
    pub fn time(&self) -> Timestamp {
        self.packet.time
    }

    /// The name of the input port it arrived on.
    pub fn port(&self) -> &'static str {
        self.port
    }

    /// The index of the edge it arrived on, in [`crate::NodeInfo::inputs`] (recorders tell
    /// their edges apart by it).
    pub fn edge(&self) -> usize {
        self.edge
    }

    /// Whether it arrived on `port`.
    pub fn is<T>(&self, port: &In<T>) -> bool {
        same_name(self.port, port.name)
    }

    /// The value, when it arrived on `port`; `Ok(None)` when it arrived on another port.
    pub fn on<T: Message>(&self, port: &In<T>) -> Result<Option<Arc<T>>, OpError> {
        if self.is(port) {
            self.packet.get::<T>().map(Some)
        } else {
            Ok(None)
        }
    }

    /// The value of a message that can only have arrived on `port` (the node's one input).
    pub fn get<T: Message>(&self, port: &In<T>) -> Result<Arc<T>, OpError> {
        if self.is(port) {
            self.packet.get::<T>()
        } else {
            Err(OpError::new(format!(
                "a message arrived on input `{}`, expected `{}`",
                self.port, port.name
            )))
        }
    }

    /// A borrowed view of the value on `port` (no reference count taken).
    pub fn as_ref<T: Message>(&self, port: &In<T>) -> Result<&T, OpError> {
        if self.is(port) {
            self.packet.as_ref::<T>()
        } else {
            Err(OpError::new(format!(
                "a message arrived on input `{}`, expected `{}`",
                self.port, port.name
            )))
        }
    }
}

/// Port names are `&'static str` constants: most comparisons are of the same pointer.
pub(crate) fn same_name(a: &str, b: &str) -> bool {
    std::ptr::eq(a, b) || a == b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
    struct Note(u32);
    impl Message for Note {
        const TYPE_NAME: &'static str = "Note";
    }

    const A: In<Note> = In::new("a", "first");
    const B: In<Note> = In::new("b", "second");

    #[test]
    fn a_message_is_recognised_by_its_port_handle() {
        let r = Received::new(Packet::new(Timestamp(5), Note(7)), "b", 3);
        assert!(!r.is(&A) && r.is(&B));
        assert!(r.on(&A).unwrap().is_none());
        assert_eq!(r.on(&B).unwrap().unwrap().0, 7);
        assert!(r.get(&A).is_err());
        assert_eq!((r.time(), r.edge(), r.port()), (Timestamp(5), 3, "b"));
    }

    #[test]
    fn specs_carry_the_declared_type() {
        let s = A.many().optional().spec();
        assert!(s.many && s.optional);
        assert!(matches!(s.ty, PortType::Is(t) if t.name == "Note"));
        let o = Out::<Dynamic>::new("out", "").same_as("in").spec();
        assert!(matches!(o.ty, PortType::SameAs("in")));
    }
}

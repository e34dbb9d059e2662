//! The sonarflow engine: graph files, validation, typed ports, bounded channels, the clock and
//! metrics. It knows nothing about sonar; operators live in other crates and register here.
//!
//! The modules depend on each other one way, from the bottom up:
//! `time`, `message`, `cbor`, `clock`, `check`, `error` → `ports` → `channel` → `metrics` →
//! `io` (what a running operator sees) → `operator` (the traits and the registry) → `map` and
//! `ops` (operators built on them) → `graph` (files to a plan) → `exec` (running a plan).

pub mod cbor;
pub mod channel;
pub mod check;
pub mod clock;
pub mod error;
pub mod exec;
pub mod graph;
pub mod io;
pub mod map;
pub mod message;
pub mod metrics;
pub mod operator;
pub mod ops;
pub mod ports;
pub mod time;
pub mod watchdog;

pub use channel::{Merge, Policy};
pub use check::ConfigError;
pub use clock::{Clock, ClockMode, Rate};
pub use error::OpError;
pub use exec::{run, RunOptions};
pub use graph::{Diagnostic, Plan, SourceMap};
pub use io::{Outputs, PortId, Progress, ProgressItem, SourceContext, StopSignal};
pub use map::{Map, MapNode};
pub use message::{Message, MsgType, Packet, Payload};
pub use metrics::{NodeFailure, RunReport};
pub use operator::{
    BuildContext, InputEdge, Kind, NodeImpl, NodeInfo, Operator, Process, Registry, Source,
};
pub use ports::{Dynamic, In, Out, PortSpec, PortType, Received};
pub use time::Timestamp;

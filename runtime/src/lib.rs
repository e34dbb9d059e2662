//! The sonarflow engine: graph files, validation, typed ports, bounded channels, the clock and
//! metrics. It knows nothing about sonar; operators live in other crates and register here.

pub mod cbor;
pub mod channel;
pub mod clock;
pub mod exec;
pub mod graph;
pub mod message;
pub mod metrics;
pub mod operator;
pub mod ops;
pub mod time;

pub use clock::{Clock, ClockMode, Rate};
pub use exec::{run, Merge, Outputs, Policy, RunOptions, StopSignal};
pub use graph::{Diagnostic, Plan, SourceMap};
pub use message::{Message, MsgType, Packet, Payload};
pub use metrics::RunReport;
pub use operator::{
    BuildContext, InputEdge, Kind, NodeImpl, NodeInfo, OpError, Operator, PortSpec, PortType,
    Process, Registry, Source, SourceContext,
};
pub use time::Timestamp;

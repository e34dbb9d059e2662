//! Generic operators for tests, tools and plumbing: they know nothing about sonar.

mod log;
mod meter;
mod null;
mod passthrough;
mod sample;
mod throttle;
mod tick;

pub use log::Log;
pub use meter::{Meter, MeterOp};
pub use null::Null;
pub use passthrough::Passthrough;
pub use sample::Sample;
pub use throttle::Throttle;
pub use tick::{Tick, TickSource};

use crate::operator::Registry;

/// Registers every `util.*` operator.
pub fn register(reg: &mut Registry) {
    reg.register::<TickSource>()
        .register::<Passthrough>()
        .register::<Throttle>()
        .register::<MeterOp>()
        .register::<Sample>()
        .register::<Log>()
        .register::<Null>();
}

//! Generic operators for tests, tools and plumbing: they know nothing about sonar.

mod log;
mod null;
mod passthrough;
mod throttle;
mod tick;

pub use log::Log;
pub use null::Null;
pub use passthrough::Passthrough;
pub use throttle::Throttle;
pub use tick::{Tick, TickSource};

use crate::operator::Registry;

/// Registers every `util.*` operator.
pub fn register(reg: &mut Registry) {
    reg.register::<TickSource>()
        .register::<Passthrough>()
        .register::<Throttle>()
        .register::<Log>()
        .register::<Null>();
}

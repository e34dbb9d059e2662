//! The sonar domain of sonarflow: message types, log readers and operators, grouped by sensor
//! and stage.

pub mod cascade;
pub mod classify;
pub mod emulate;
pub mod eval;
pub mod fls;
pub mod font;
pub mod formats;
pub mod geo;
pub mod msg;
pub mod msis;
pub mod nav;
pub mod rng;
pub mod sim;
pub mod simd;
pub mod sinks;
pub mod slam;
pub mod sources;
pub mod sss;

use sonarflow_runtime::Registry;

/// Registers the sonar operators of this crate.
pub fn register(reg: &mut Registry) {
    sources::register(reg);
    sinks::register(reg);
    sss::register(reg);
    cascade::register(reg);
    eval::register(reg);
    msis::register(reg);
    classify::register(reg);
    slam::register(reg);
    fls::register(reg);
    nav::register(reg);
}

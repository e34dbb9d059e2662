//! Simulators: deterministic for a seed, with ground truth.

pub mod msis;
pub mod path;
pub mod seabed;
pub mod sidescan;

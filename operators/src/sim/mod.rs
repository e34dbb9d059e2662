//! Simulators: deterministic for a seed, with ground truth.

pub mod fls_ps;
pub mod msis;
pub mod path;
pub mod pier;
pub mod seabed;
pub mod shapes;
pub mod sidescan;

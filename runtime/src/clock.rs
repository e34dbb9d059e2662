//! The graph clock: live or replay.
//!
//! Sources pace themselves by sensor time through [`Clock::wait_until`]. In replay, the first
//! message any source paces becomes the anchor that maps sensor time to wall time, so two sources
//! reading the same log stay in step; `rate` then scales the mapping (`"recorded"` is 1×, a number
//! is a speed factor, `"max"` does not wait at all). In live mode sensor time is wall-clock UTC.

use crate::time::Timestamp;
use serde::{Deserialize, Serialize};
use std::sync::{Arc, Mutex};
use tokio::time::Instant;

/// How fast a source emits relative to the sensor time it carries.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub enum Rate {
    /// As recorded: one sensor second per wall second.
    #[default]
    Recorded,
    /// A speed factor: 2.0 plays twice as fast as recorded.
    Factor(f64),
    /// As fast as the graph can take it.
    Max,
}

impl Rate {
    /// Parses `"recorded"`, `"max"` or a positive speed factor.
    pub fn parse_value(v: &toml::de::DeValue<'_>) -> Result<Rate, String> {
        use toml::de::DeValue;
        match v {
            DeValue::String(s) if s == "recorded" => Ok(Rate::Recorded),
            DeValue::String(s) if s == "max" => Ok(Rate::Max),
            DeValue::Float(f) => Self::factor(f.as_str().replace('_', "").parse().ok()),
            DeValue::Integer(i) => Self::factor(i.as_str().replace('_', "").parse().ok()),
            _ => Err(
                "`rate` takes \"recorded\", \"max\" or a positive speed factor such as 2.0".into(),
            ),
        }
    }

    fn factor(f: Option<f64>) -> Result<Rate, String> {
        match f {
            Some(f) if f > 0.0 && f.is_finite() => Ok(Rate::Factor(f)),
            _ => Err("a `rate` speed factor must be a positive number".into()),
        }
    }
}

/// Live or replay.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ClockMode {
    /// Sensor time is a recorded or synthetic time line, paced by each source's rate.
    #[default]
    Replay,
    /// Sensor time is wall-clock UTC; sources stamp messages with [`Clock::now`].
    Live,
}

/// The shared clock of one graph run.
#[derive(Clone, Debug)]
pub struct Clock {
    mode: ClockMode,
    anchor: Arc<Mutex<Option<(Timestamp, Instant)>>>,
}

impl Clock {
    pub fn new(mode: ClockMode) -> Self {
        Clock {
            mode,
            anchor: Arc::new(Mutex::new(None)),
        }
    }

    pub fn mode(&self) -> ClockMode {
        self.mode
    }

    /// Current sensor time: UTC when live; in replay, the anchored sensor time plus elapsed wall
    /// time (zero before the first source paced).
    pub fn now(&self) -> Timestamp {
        match self.mode {
            ClockMode::Live => Timestamp::now_utc(),
            ClockMode::Replay => match *self.anchor.lock().unwrap_or_else(|e| e.into_inner()) {
                Some((t0, w0)) => Timestamp(t0.0 + w0.elapsed().as_nanos() as i64),
                None => Timestamp::ZERO,
            },
        }
    }

    /// Sleeps until sensor time `t` is due at `rate`.
    pub async fn wait_until(&self, t: Timestamp, rate: Rate) {
        let factor = match rate {
            Rate::Max => return,
            Rate::Recorded => 1.0,
            Rate::Factor(f) => f,
        };
        let due = match self.mode {
            ClockMode::Live => {
                let ahead_ns = (t.0 - Timestamp::now_utc().0) as f64 / factor;
                if ahead_ns <= 0.0 {
                    return;
                }
                Instant::now() + std::time::Duration::from_nanos(ahead_ns as u64)
            }
            ClockMode::Replay => {
                let (t0, w0) = {
                    let mut a = self.anchor.lock().unwrap_or_else(|e| e.into_inner());
                    *a.get_or_insert((t, Instant::now()))
                };
                let offset_ns = (t.0 - t0.0) as f64 / factor;
                if offset_ns <= 0.0 {
                    return;
                }
                w0 + std::time::Duration::from_nanos(offset_ns as u64)
            }
        };
        tokio::time::sleep_until(due).await;
    }
}

//! `sss.spurious`: adds false detections to landmark lists at a rate, to measure what a
//! data association does with them (the cascade paper, Section IV: "there is a chance of
//! detecting a false object every hundred observations, which could be a real issue for
//! SLAM").
//!
//! For every detection, with probability `rate_per_detection`, a false one is added at a
//! random bearing and a distance uniform in [`min_offset_m`, `max_offset_m`] from it: where a
//! detector's false alarm would lie, on seabed the sonar sees at the same time. It is
//! elevated, of the detection's size, with an id above every real one (`id_offset` + count).
//! Seeded: the same seed gives the same false detections.

use crate::msg::{Landmark, LandmarkList};
use crate::rng::Rng;
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, In, Kind, NodeImpl, OpError, Operator, Out, Outputs,
    PortSpec, Process, Received,
};

/// Parameters of `sss.spurious`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Probability of a false detection beside each real one. Default 0.01 (the paper's "every
    /// hundred observations").
    pub rate_per_detection: f64,
    /// Distance of a false detection from the real one it comes with, metres. Default 5.
    pub min_offset_m: f64,
    /// Default 25.
    pub max_offset_m: f64,
    /// Random seed. Default 0.
    pub seed: u64,
    /// False detections are numbered from this id. Default 1000000.
    pub id_offset: u64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            rate_per_detection: 0.01,
            min_offset_m: 5.0,
            max_offset_m: 25.0,
            seed: 0,
            id_offset: 1_000_000,
        }
    }
}

/// Adds false detections to `list` (see the module docs); returns how many.
pub fn add_false(list: &mut LandmarkList, c: &Config, rng: &mut Rng, next: &mut u64) -> usize {
    let mut added = Vec::new();
    for l in &list.landmarks {
        if rng.uniform() >= c.rate_per_detection {
            continue;
        }
        let bearing = rng.range(0.0, std::f64::consts::TAU);
        let d = rng.range(c.min_offset_m, c.max_offset_m);
        let (dn, de) = (d * bearing.cos(), d * bearing.sin());
        // Degrees per metre at the detection's latitude (local, small offsets).
        let m_per_deg_lat = 111_320.0;
        let m_per_deg_lon = m_per_deg_lat * l.lat_deg.to_radians().cos().max(1e-6);
        added.push(Landmark {
            id: c.id_offset + *next,
            north_m: l.north_m + dn,
            east_m: l.east_m + de,
            lat_deg: l.lat_deg + dn / m_per_deg_lat,
            lon_deg: l.lon_deg + de / m_per_deg_lon,
            class: crate::msg::LandmarkClass::Elevated,
            score: None,
            ..l.clone()
        });
        *next += 1;
    }
    let n = added.len();
    list.landmarks.extend(added);
    n
}

pub struct Spurious {
    c: Config,
    rng: Rng,
    next: u64,
}

const IN: In<LandmarkList> = In::new("landmarks", "detections");
const OUT: Out<LandmarkList> = Out::new("landmarks", "the same, with false detections added");

impl Operator for Spurious {
    const NAME: &'static str = "sss.spurious";
    const SUMMARY: &'static str =
        "Adds false detections to landmark lists at a rate (to test data association)";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![IN.spec()]
    }

    fn outputs() -> Vec<PortSpec> {
        vec![OUT.spec()]
    }

    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::in_range("rate_per_detection", c.rate_per_detection, 0.0, 1.0)?;
        check::in_range("min_offset_m", c.min_offset_m, 0.0, 10_000.0)?;
        check::in_range("max_offset_m", c.max_offset_m, c.min_offset_m, 10_000.0)?;
        Ok(NodeImpl::Process(Box::new(Spurious {
            rng: Rng::new(c.seed),
            c,
            next: 0,
        })))
    }
}

#[async_trait]
impl Process for Spurious {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        let mut list = (*msg.get(&IN)?).clone();
        add_false(&mut list, &self.c, &mut self.rng, &mut self.next);
        out.send(&OUT, msg.time(), list).await;
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        tracing::info!("{}: {} false detections added", Self::NAME, self.next);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn false_detections_come_at_the_rate_and_the_distance_asked() {
        let l = Landmark {
            id: 3,
            north_m: 10.0,
            east_m: 20.0,
            lat_deg: 60.0,
            lon_deg: 10.0,
            class: crate::msg::LandmarkClass::Lowered,
            height_m: 0.5,
            extent_m: 1.0,
            area_m2: 1.0,
            observing_swaths: 4,
            score: None,
        };
        let c = Config {
            rate_per_detection: 0.1,
            ..Config::default()
        };
        let (mut rng, mut next, mut added) = (Rng::new(7), 0, 0);
        for _ in 0..2000 {
            let mut list = LandmarkList {
                time: sonarflow_runtime::Timestamp(0),
                landmarks: vec![l.clone()],
                stages: None,
            };
            added += add_false(&mut list, &c, &mut rng, &mut next);
            for f in &list.landmarks[1..] {
                let d = (f.north_m - 10.0).hypot(f.east_m - 20.0);
                assert!((5.0..=25.0).contains(&d), "{d}");
                assert!(f.id >= 1_000_000);
            }
        }
        // 200 expected; 4 σ is 54.
        assert!((146..=254).contains(&added), "{added}");
    }
}

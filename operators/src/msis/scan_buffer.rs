//! `msis.scan_buffer`: the buffer propagation of *Underwater feature extraction and pillar
//! mapping*, Section III-B. Each beam's hits are placed in the odometry frame with the pose
//! estimate at the beam's time (the latest at or before it: the inputs are merged in time
//! order), so the vehicle's motion during the seconds of a revolution does not bend the scan.
//! Once the head has turned a full 360°, the revolution's hits are sent as one [`Scan`] and
//! thrown away (each hit lives for one revolution, as the paper says).

use crate::msg::{BeamHits, NavState, Scan, ScanPoint};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    BuildContext, ConfigError, In, Kind, NodeImpl, OpError, Operator, Out, Outputs, PortSpec,
    Process, Received,
};
use std::f64::consts::{PI, TAU};

/// Parameters of `msis.scan_buffer` (none yet: a revolution is 360° of the head).
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {}

const HITS: In<BeamHits> = In::new("hits", "segmented beams");
const POSE: In<NavState> = In::new("pose", "the position estimate (odometry frame)");
const SCANS: Out<Scan> = Out::new("scans", "one buffer per revolution of the head");

#[derive(Default)]
pub struct ScanBuffer {
    pose: Option<[f64; 3]>,
    var: Option<f64>,
    points: Vec<ScanPoint>,
    last_bearing: Option<f64>,
    turned: f64,
    /// Beams before the first pose, and beams with a bearing or hit that is not finite.
    early: u64,
    malformed: u64,
    scans: u64,
}

impl Operator for ScanBuffer {
    const NAME: &'static str = "msis.scan_buffer";
    const SUMMARY: &'static str =
        "Motion-compensated 360° buffer of segmented hits in the odometry frame";
    const KIND: Kind = Kind::Transform;
    const HOLDS_BACK: Option<&'static str> = Some("one revolution of the head");
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![HITS.spec(), POSE.spec()]
    }

    fn outputs() -> Vec<PortSpec> {
        vec![SCANS.spec()]
    }

    fn build(_: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Process(Box::<ScanBuffer>::default()))
    }
}

/// A beam's hits in the odometry frame, the vehicle at `pose` (north, east, heading rad); hits
/// that are not finite are left out and counted in the second value.
pub fn place(b: &BeamHits, pose: [f64; 3]) -> (Vec<ScanPoint>, u64) {
    let [n, e, psi] = pose;
    let world = psi + b.bearing_rad;
    let mut bad = 0;
    let mut points = Vec::with_capacity(b.hits.len());
    for h in &b.hits {
        if !(h.range_m.is_finite() && h.intensity.is_finite()) {
            bad += 1;
            continue;
        }
        points.push(ScanPoint {
            north_m: n + h.range_m * world.cos(),
            east_m: e + h.range_m * world.sin(),
            intensity: h.intensity,
            range_m: h.range_m,
            time: b.time,
            from: pose,
            truth: h.truth,
            truth_pillar: h.truth_pillar,
        });
    }
    (points, bad)
}

impl ScanBuffer {
    /// Adds a beam's hits; true when the head has completed a revolution with this beam.
    fn add(&mut self, b: &BeamHits) -> bool {
        let Some(pose) = self.pose else {
            self.early += 1;
            return false;
        };
        if !b.bearing_rad.is_finite() {
            self.malformed += 1;
            return false;
        }
        let (points, bad) = place(b, pose);
        self.points.extend(points);
        self.malformed += bad;
        if let Some(last) = self.last_bearing {
            let step = (b.bearing_rad - last + PI).rem_euclid(TAU) - PI;
            self.turned += step.abs();
        }
        self.last_bearing = Some(b.bearing_rad);
        // A little short of 2π: the last step of a revolution ends where the first began.
        self.turned >= TAU - 1e-6
    }
}

#[async_trait]
impl Process for ScanBuffer {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        if let Some(p) = msg.on(&POSE)? {
            let heading = p.heading_deg.map(f64::to_radians);
            match heading {
                Some(h) if h.is_finite() && p.north_m.is_finite() && p.east_m.is_finite() => {
                    self.pose = Some([p.north_m, p.east_m, h]);
                    self.var = p.position_cov_m2.map(|c| 0.5 * (c[0] + c[3]));
                }
                _ => self.malformed += 1,
            }
            return Ok(());
        }
        let b = msg.as_ref(&HITS)?;
        if self.add(b) {
            let scan = Scan {
                time: b.time,
                pose: self.pose.unwrap_or([0.0; 3]),
                position_var_m2: self.var,
                points: std::mem::take(&mut self.points),
                candidates: Vec::new(),
            };
            // The next revolution turns from this beam's bearing.
            self.turned = 0.0;
            self.scans += 1;
            out.send(&SCANS, b.time, scan).await;
        }
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        if self.early + self.malformed > 0 || !self.points.is_empty() {
            tracing::warn!(
                "msis.scan_buffer: {} beam(s) before the first pose, {} malformed value(s) skipped; {} hit(s) of an unfinished revolution left at the end",
                self.early,
                self.malformed,
                self.points.len()
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::BeamHit;
    use sonarflow_runtime::Timestamp;

    #[test]
    fn hits_are_placed_with_the_pose_of_their_beam_and_a_revolution_closes() {
        let mut b = ScanBuffer {
            pose: Some([10.0, 0.0, PI / 2.0]),
            ..ScanBuffer::default()
        };
        let hit = |r: f64| BeamHit {
            range_m: r,
            intensity: 5.0,
            sigma_m: 0.1,
            truth: None,
            truth_pillar: None,
        };
        let mut done = false;
        for k in 0..200 {
            let beam = BeamHits {
                time: Timestamp(k),
                bearing_rad: ((k as f64 * 1.8).to_radians() + PI).rem_euclid(TAU) - PI,
                hits: if k == 0 { vec![hit(2.0)] } else { Vec::new() },
            };
            done = b.add(&beam);
            assert!(!done, "closed at beam {k}");
        }
        // 199 steps of 1.8° are 358.2°: the 201st beam closes the revolution.
        assert!(!done);
        let beam = BeamHits {
            time: Timestamp(200),
            bearing_rad: 0.0,
            hits: Vec::new(),
        };
        assert!(b.add(&beam));
        // Heading east, bearing 0: the hit lies 2 m east of the vehicle.
        let p = &b.points[0];
        assert!((p.north_m - 10.0).abs() < 1e-9 && (p.east_m - 2.0).abs() < 1e-9);
    }
}

//! `slam.ssj`: the Selective Submap Joining EKF-SLAM of [`super::ssj`] in a graph, on the
//! side-scan detector's point landmarks and the dead-reckoned navigation.
//!
//! Inputs: `nav`, the dead reckoning (DVL and IMU: the simulator's `nav_dr`, or a log's
//! navigation), which drives the prediction (the increment between consecutive messages);
//! `landmarks`, detections placed by the mapping pipeline with that same navigation (the
//! simulator with `ping_nav = "dead_reckoning"`); `truth` (optional), for the map's error.
//! A detection becomes an observation in the vehicle frame: its dead-reckoned position seen
//! from the current dead-reckoned pose, with the detector's noise plus the odometry's over the
//! distance since it was abeam (see [`super::ssj::Ssj::observation_noise`]).

use super::ssj::{PointObservation, Ssj, SsjConfig};
use crate::geo::LocalFrame;
use crate::msg::{AssociationLog, LandmarkList, MapPoint, NavState, PointMap, SubmapList};
use async_trait::async_trait;
use nalgebra::{Vector2, Vector3};
use serde::Serialize;
use sonarflow_runtime::{
    BuildContext, ConfigError, In, Kind, NodeImpl, OpError, Operator, Out, Outputs, PortSpec,
    Process, Received, Timestamp,
};
use std::path::PathBuf;

pub type Config = SsjConfig;

const NAV: In<NavState> = In::new("nav", "dead-reckoned navigation (drives the prediction)");
const LANDMARKS: In<LandmarkList> = In::new(
    "landmarks",
    "detections, placed with the same dead-reckoned navigation",
);
const TRUTH: In<LandmarkList> = In::new("truth", "true landmarks, for the map's error");
const POSE: Out<NavState> = Out::new(
    "pose",
    "the estimate at every navigation message, with its position covariance",
);
const MAP: Out<PointMap> = Out::new(
    "map",
    "the landmark map, when a submap closes and at the end",
);
const SUBMAPS: Out<SubmapList> = Out::new("submaps", "the submaps, when one closes");
const ASSOCIATIONS: Out<AssociationLog> = Out::new(
    "associations",
    "the pairings of every batch and loop (for inspection)",
);

pub struct SsjNode {
    config: SsjConfig,
    json: Option<PathBuf>,
    slam: Option<Ssj>,
    /// The first navigation message (the local frame's anchor) and the latest.
    first: Option<NavState>,
    last: Option<NavState>,
    frame: Option<LocalFrame>,
    truth: Vec<crate::msg::Landmark>,
    observations: u64,
    submaps_sent: usize,
    skipped_nav: u64,
}

fn pose_of(n: &NavState) -> Option<Vector3<f64>> {
    let h = n.heading_deg?;
    (n.north_m.is_finite() && n.east_m.is_finite() && h.is_finite())
        .then(|| Vector3::new(n.north_m, n.east_m, h.to_radians()))
}

impl Operator for SsjNode {
    const NAME: &'static str = "slam.ssj";
    const SUMMARY: &'static str =
        "Selective Submap Joining EKF-SLAM on point landmarks, associated by JCBB";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![NAV.spec(), LANDMARKS.spec(), TRUTH.spec().optional()]
    }

    fn outputs() -> Vec<PortSpec> {
        vec![POSE.spec(), MAP.spec(), SUBMAPS.spec(), ASSOCIATIONS.spec()]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        c.check()?;
        Ok(NodeImpl::Process(Box::new(SsjNode {
            json: c.json_path.as_deref().map(|p| ctx.resolve_path(p)),
            config: c,
            slam: None,
            first: None,
            last: None,
            frame: None,
            truth: Vec::new(),
            observations: 0,
            submaps_sent: 0,
            skipped_nav: 0,
        })))
    }
}

/// The run's summary, written at the end.
#[derive(Serialize)]
struct Summary {
    association: super::ssj::Association,
    submaps: usize,
    observations: u64,
    loops_tried: usize,
    loops_accepted: usize,
    loops_fused: usize,
    interpretation_tree_nodes: u64,
    landmarks: usize,
    /// Map landmarks within `gate_m` of a true one (nearest first, one to one).
    map_matched: usize,
    /// Map landmarks with no true one within the gate (spurious, or duplicates).
    map_unmatched: usize,
    true_landmarks: usize,
    map_error_mean_m: f64,
    map_error_max_m: f64,
    map_gate_m: f64,
    skipped_navigation: u64,
}

impl SsjNode {
    async fn send_map(&mut self, time: Timestamp, out: &mut Outputs) {
        let Some(slam) = &self.slam else { return };
        let landmarks = (slam.world_map().into_iter())
            .map(|l| MapPoint {
                north_m: l.north_m,
                east_m: l.east_m,
                cov_m2: l.cov_m2,
                hits: l.submaps,
            })
            .collect();
        out.send(&MAP, time, PointMap { time, landmarks }).await;
        let submaps = slam.submaps();
        self.submaps_sent = submaps.len();
        out.send(&SUBMAPS, time, SubmapList { time, submaps }).await;
    }

    async fn send_records(&mut self, time: Timestamp, out: &mut Outputs) {
        let Some(slam) = &mut self.slam else { return };
        let records = slam.take_records();
        if !records.is_empty() {
            out.send(&ASSOCIATIONS, time, AssociationLog { time, records })
                .await;
        }
    }
}

#[async_trait]
impl Process for SsjNode {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        if let Some(t) = msg.on(&TRUTH)? {
            self.truth.extend(t.landmarks.iter().cloned());
            return Ok(());
        }
        if let Some(n) = msg.on(&NAV)? {
            let Some(p) = pose_of(&n) else {
                if self.skipped_nav == 0 {
                    tracing::warn!(
                        "{}: navigation at {} without a finite position and heading; skipped, counted",
                        Self::NAME,
                        n.time
                    );
                }
                self.skipped_nav += 1;
                return Ok(());
            };
            match (&mut self.slam, &self.last) {
                (None, _) => {
                    self.slam = Some(Ssj::new(self.config.clone(), p, n.time.0));
                    self.frame = Some(LocalFrame::new(n.lat_deg, n.lon_deg));
                    self.first = Some((*n).clone());
                }
                (Some(slam), Some(last)) => {
                    if let Some(q) = pose_of(last) {
                        let (u, _, _) = super::ssj::between(q, p);
                        slam.predict(u);
                        slam.tick(n.time.0);
                    }
                }
                (Some(_), None) => {}
            }
            self.last = Some((*n).clone());
            let before = self.submaps_sent;
            if let (Some(slam), Some(frame), Some(first)) = (&self.slam, &self.frame, &self.first) {
                let (w, c) = slam.pose();
                let (lat, lon, _) =
                    frame.to_geodetic([w.x - first.north_m, w.y - first.east_m, 0.0]);
                let mut est = NavState::at(n.time, lat, lon, w.x, w.y);
                est.heading_deg = Some(w.z.to_degrees().rem_euclid(360.0));
                est.depth_m = n.depth_m;
                est.altitude_m = n.altitude_m;
                est.position_cov_m2 = Some([c[(0, 0)], c[(0, 1)], c[(1, 0)], c[(1, 1)]]);
                out.send(&POSE, n.time, est).await;
                if slam.submaps().len() != before && before > 0 {
                    self.send_map(n.time, out).await;
                }
            }
            self.send_records(n.time, out).await;
            return Ok(());
        }
        let list = msg.get(&LANDMARKS)?;
        let (Some(slam), Some(last)) = (&mut self.slam, &self.last) else {
            tracing::warn!(
                "{}: {} detections before any navigation; skipped",
                Self::NAME,
                list.landmarks.len()
            );
            return Ok(());
        };
        let Some(p) = pose_of(last) else {
            return Ok(());
        };
        let batch: Vec<PointObservation> = (list.landmarks.iter())
            .filter(|l| l.north_m.is_finite() && l.east_m.is_finite())
            .map(|l| {
                let (z, _, _) = super::ssj::observe(p, Vector2::new(l.north_m, l.east_m));
                PointObservation {
                    z,
                    r: slam.observation_noise(z.x),
                    id: l.id,
                }
            })
            .collect();
        self.observations += batch.len() as u64;
        let closed_before = slam.submaps().len();
        slam.observe(&batch, list.time.0);
        let closed = slam.submaps().len() != closed_before;
        self.send_records(list.time, out).await;
        if closed {
            self.send_map(list.time, out).await;
        }
        Ok(())
    }

    async fn on_finish(&mut self, out: &mut Outputs) -> Result<(), OpError> {
        let Some(time) = self.last.as_ref().map(|n| n.time) else {
            return Ok(());
        };
        self.send_map(time, out).await;
        self.send_records(time, out).await;
        if let Some(path) = &self.json {
            let summary = self.summary();
            let text =
                serde_json::to_string_pretty(&summary).map_err(|e| OpError::new(e.to_string()))?;
            crate::sinks::write_file(path, text)?;
        }
        Ok(())
    }
}

impl SsjNode {
    fn summary(&self) -> Summary {
        let slam = self.slam.as_ref();
        let map = slam.map_or_else(Vec::new, |s| s.world_map());
        let gate = 5.0;
        // Nearest pairs first, one to one, within the gate.
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (i, l) in map.iter().enumerate() {
            for (j, t) in self.truth.iter().enumerate() {
                let d = (l.north_m - t.north_m).hypot(l.east_m - t.east_m);
                if d <= gate {
                    pairs.push((d, i, j));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (mut mu, mut tu) = (vec![false; map.len()], vec![false; self.truth.len()]);
        let mut errors = Vec::new();
        for (d, i, j) in pairs {
            if !mu[i] && !tu[j] {
                mu[i] = true;
                tu[j] = true;
                errors.push(d);
            }
        }
        let stats = slam.map(|s| s.loop_stats()).unwrap_or_default();
        Summary {
            association: self.config.association,
            submaps: slam.map_or(0, |s| s.submaps().len()),
            observations: self.observations,
            loops_tried: stats.0,
            loops_accepted: stats.1,
            loops_fused: stats.2,
            interpretation_tree_nodes: slam.map_or(0, |s| s.nodes_total),
            landmarks: map.len(),
            map_matched: errors.len(),
            map_unmatched: map.len() - errors.len(),
            true_landmarks: self.truth.len(),
            map_error_mean_m: if errors.is_empty() {
                f64::NAN
            } else {
                errors.iter().sum::<f64>() / errors.len() as f64
            },
            map_error_max_m: errors.iter().copied().fold(f64::NAN, f64::max),
            map_gate_m: gate,
            skipped_navigation: self.skipped_nav,
        }
    }
}

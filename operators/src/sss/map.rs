//! `sss.map`: probabilistic maps of batches of swaths (see [`super::mapper`]).
//!
//! Swaths are mapped in batches of `batch_swaths` (Section V: 100) with `overlap` between
//! consecutive batches (50 %), so landmarks at a batch edge are seen whole in the next one.
//! A last, partial batch is mapped at end of stream.

use super::blind_zone::Config as BlindZoneConfig;
use super::mapper::{map_batch_in, MapParams, Method, Workspace};
use crate::msg::{SidescanPing, SonarMap};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    BuildContext, Kind, NodeImpl, OpError, Operator, Outputs, Packet, PortSpec, Process,
};
use std::collections::VecDeque;
use std::sync::Arc;

/// Parameters of `sss.map` (defaults from Table I and the authors' sonar set-up).
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Map resolution δ_m, metres. Table I: 0.1.
    pub resolution_m: f64,
    /// Observation probability threshold ε. Table I: 0.1.
    pub probability_threshold: f64,
    /// Horizontal opening α_h, degrees (σ = α_h / 2). Default 1.
    pub horizontal_opening_deg: f64,
    /// Mounting angle β, degrees. Default 25.
    pub mounting_angle_deg: f64,
    /// Vertical opening α_v, degrees. Default 60.
    pub vertical_opening_deg: f64,
    /// Transducer lever arm (forward, starboard, down), metres. Default 0.
    pub lever_arm_x_m: f64,
    pub lever_arm_y_m: f64,
    pub lever_arm_z_m: f64,
    /// Swaths per map. Section V: 100.
    pub batch_swaths: usize,
    /// Fraction of a batch shared with the next one. Section V: 0.5.
    pub overlap: f64,
    /// kNN gap fill (or, for `method = "knn"`, the map itself): neighbours, and the largest
    /// distance to them (metres). Default 2, 0.2.
    pub knn_k: usize,
    pub knn_max_distance_m: f64,
    /// "proposed" (the paper's, default), "original" (every cell against every swath, its
    /// reference [11]) or "knn" (k nearest bins, its reference [20]).
    pub method: Method,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            resolution_m: 0.1,
            probability_threshold: 0.1,
            horizontal_opening_deg: 1.0,
            mounting_angle_deg: 25.0,
            vertical_opening_deg: 60.0,
            lever_arm_x_m: 0.0,
            lever_arm_y_m: 0.0,
            lever_arm_z_m: 0.0,
            batch_swaths: 100,
            overlap: 0.5,
            knn_k: 2,
            knn_max_distance_m: 0.2,
            method: Method::Proposed,
        }
    }
}

impl Config {
    pub fn params(&self) -> MapParams {
        MapParams {
            resolution_m: self.resolution_m,
            probability_threshold: self.probability_threshold,
            horizontal_opening_rad: self.horizontal_opening_deg.to_radians(),
            geometry: BlindZoneConfig {
                mounting_angle_deg: self.mounting_angle_deg,
                vertical_opening_deg: self.vertical_opening_deg,
                lever_arm_x_m: self.lever_arm_x_m,
                lever_arm_y_m: self.lever_arm_y_m,
                lever_arm_z_m: self.lever_arm_z_m,
            },
            knn_k: self.knn_k,
            knn_max_distance_m: self.knn_max_distance_m,
        }
    }
}

pub struct MapOp {
    params: MapParams,
    method: Method,
    batch: usize,
    step: usize,
    buffer: VecDeque<Arc<SidescanPing>>,
    fresh: usize,
    batches: u64,
    without_nav: u64,
    /// The mapper's arrays, reused from batch to batch.
    workspace: Workspace,
}

impl Operator for MapOp {
    const NAME: &'static str = "sss.map";
    const SUMMARY: &'static str =
        "Probabilistic seabed maps (eq. 2-8, Algorithm 1) of overlapping batches of swaths";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::of::<SidescanPing>(
            "pings",
            "normalised pings with navigation",
        )]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::of::<SonarMap>("maps", "one map per batch")]
    }
    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, String> {
        if !crate::sources::common::positive(c.resolution_m)
            || !(0.0..1.0).contains(&c.probability_threshold)
            || c.batch_swaths < 2
        {
            return Err(
                "need resolution_m > 0, 0 <= probability_threshold < 1, batch_swaths >= 2".into(),
            );
        }
        if !(0.0..1.0).contains(&c.overlap) {
            return Err(format!("`overlap` must lie in [0, 1), got {}", c.overlap));
        }
        let step = ((c.batch_swaths as f64 * (1.0 - c.overlap)).round() as usize).max(1);
        Ok(NodeImpl::Process(Box::new(MapOp {
            params: c.params(),
            method: c.method,
            batch: c.batch_swaths,
            step,
            buffer: VecDeque::new(),
            fresh: 0,
            batches: 0,
            without_nav: 0,
            workspace: Workspace::default(),
        })))
    }
}

impl MapOp {
    async fn emit(&mut self, out: &mut Outputs) {
        let pings: Vec<&SidescanPing> = self.buffer.iter().map(|p| p.as_ref()).collect();
        let mapped = map_batch_in(
            &pings,
            &self.params,
            self.batches,
            self.method,
            &mut self.workspace,
        );
        if let Some((map, _)) = mapped {
            let t = map.time;
            out.send_msg(0, t, map).await;
            self.batches += 1;
        }
        self.fresh = 0;
    }
}

#[async_trait]
impl Process for MapOp {
    async fn on_message(&mut self, _: usize, p: Packet, out: &mut Outputs) -> Result<(), OpError> {
        let ping = p.get::<SidescanPing>()?;
        if !super::mapper::mappable(&ping) {
            self.without_nav += 1;
            out.discard(1);
            return Ok(());
        }
        self.buffer.push_back(ping);
        self.fresh += 1;
        if self.buffer.len() >= self.batch && self.fresh >= self.step.min(self.batch) {
            while self.buffer.len() > self.batch {
                self.buffer.pop_front();
            }
            self.emit(out).await;
            for _ in 0..self.step.min(self.buffer.len()) {
                self.buffer.pop_front();
            }
        }
        Ok(())
    }

    async fn on_finish(&mut self, out: &mut Outputs) -> Result<(), OpError> {
        if self.fresh > 0 && !self.buffer.is_empty() {
            self.emit(out).await;
        }
        if self.without_nav > 0 {
            tracing::warn!(
                "{} ping(s) without usable navigation (a finite position, altitude and attitude) were not mapped",
                self.without_nav
            );
        }
        Ok(())
    }
}

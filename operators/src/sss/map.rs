//! `sss.map`: probabilistic maps of batches of swaths (see [`super::mapper`]).
//!
//! Swaths are mapped in batches of `batch_swaths` (Section V: 100) with `overlap` between
//! consecutive batches (50 %), so landmarks at a batch edge are seen whole in the next one.
//! A last, partial batch is mapped at end of stream.

use super::mapper::{batch_grid, map_batch_on, MapParams, Method, Unmapped, Workspace};
use crate::msg::{SidescanPing, SonarMap};
use async_trait::async_trait;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, In, Kind, NodeImpl, OpError, Operator, Out, Outputs,
    PortSpec, Process, Received,
};
use std::collections::VecDeque;
use std::sync::Arc;

/// Parameters of `sss.map`: the mapper's (Table I, Section V).
pub type Config = MapParams;

pub struct MapOp {
    params: MapParams,
    method: Method,
    batch: usize,
    step: usize,
    buffer: VecDeque<Arc<SidescanPing>>,
    fresh: usize,
    batches: u64,
    without_nav: u64,
    /// Batches not mapped because their map would exceed `max_map_cells`.
    too_large: u64,
    /// The mapper's arrays, reused from batch to batch.
    workspace: Workspace,
}

const PINGS: In<SidescanPing> = In::new("pings", "normalised pings with navigation");
const MAPS: Out<SonarMap> = Out::new("maps", "one map per batch");

impl Operator for MapOp {
    const NAME: &'static str = "sss.map";
    const SUMMARY: &'static str =
        "Probabilistic seabed maps (eq. 2-8, Algorithm 1) of overlapping batches of swaths";
    const KIND: Kind = Kind::Transform;
    const HOLDS_BACK: Option<&'static str> = Some("a batch of swaths (`batch_size`)");
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![PINGS.spec()]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![MAPS.spec()]
    }
    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::in_left_open_range("resolution_m", c.resolution_m, 0.0, 10.0)?;
        check_unit_interval("probability_threshold", c.probability_threshold)?;
        check::count_in("batch_swaths", c.batch_swaths, 2, 100_000)?;
        check_unit_interval("overlap", c.overlap)?;
        check::count_in("knn_k", c.knn_k, 1, 64)?;
        check::positive("knn_max_distance_m", c.knn_max_distance_m)?;
        check::count_in("max_map_cells", c.max_map_cells, 1, 1_000_000_000)?;
        let step = ((c.batch_swaths as f64 * (1.0 - c.overlap)).round() as usize).max(1);
        Ok(NodeImpl::Process(Box::new(MapOp {
            method: c.method,
            batch: c.batch_swaths,
            step,
            params: c,
            buffer: VecDeque::new(),
            fresh: 0,
            batches: 0,
            without_nav: 0,
            too_large: 0,
            workspace: Workspace::default(),
        })))
    }
}

/// `0 <= x < 1`.
fn check_unit_interval(key: &str, x: f64) -> Result<(), ConfigError> {
    if (0.0..1.0).contains(&x) {
        Ok(())
    } else {
        Err(ConfigError::key(
            key,
            format!("must lie in [0, 1), got {x}"),
        ))
    }
}

impl MapOp {
    async fn emit(&mut self, out: &mut Outputs) {
        let pings: Vec<&SidescanPing> = self.buffer.iter().map(|p| p.as_ref()).collect();
        let grid = match batch_grid(&pings, &self.params) {
            Ok(grid) => grid,
            Err(Unmapped::TooLarge(why)) => {
                self.too_large += 1;
                tracing::warn!("{}: not mapped: {why}", Self::NAME);
                self.fresh = 0;
                return;
            }
            Err(Unmapped::NoPosition) => {
                self.fresh = 0;
                return;
            }
        };
        let mapped = map_batch_on(
            &pings,
            grid,
            &self.params,
            self.batches,
            self.method,
            &mut self.workspace,
        );
        if let Some((map, _)) = mapped {
            let t = map.time;
            out.send(&MAPS, t, map).await;
            self.batches += 1;
        }
        self.fresh = 0;
    }
}

#[async_trait]
impl Process for MapOp {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        let ping = msg.get(&PINGS)?;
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
        if self.too_large > 0 {
            tracing::warn!(
                "{}: {} batch(es) not mapped: their maps would exceed max_map_cells = {}",
                Self::NAME,
                self.too_large,
                self.params.max_map_cells
            );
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

//! `sss.landmarks`: semantic shadow landmarks of each map (see [`super::detector`]).

use super::detector::{detect, DetectorParams};
use crate::msg::{LandmarkList, SonarMap};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    BuildContext, Kind, NodeImpl, OpError, Operator, Outputs, Packet, PortSpec, Process,
};

/// Parameters of `sss.landmarks` (Table I).
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Low intensity threshold t_i,l. Table I: 0.96.
    pub low_threshold: f64,
    /// High intensity threshold t_i,h. Table I: 0.98.
    pub high_threshold: f64,
    /// Area bounds t_A,l and t_A,h, m². Table I: 0.4 and 10.
    pub min_area_m2: f64,
    pub max_area_m2: f64,
    /// Smallest bounding-box fill ratio t_ρbb. Table I: 0.15.
    pub min_fill_ratio: f64,
    /// Profile smoothing σ_lc, samples. Table I: 10.
    pub sigma_lc: f64,
    /// Smallest height t_h, metres. Table I: 0.15.
    pub min_height_m: f64,
    /// Darkness of a shadow (ours, not the paper's): the darkest tenth of a candidate's
    /// cells must lie below this normalised intensity. Default 0.5; 1 or more turns it off.
    pub max_shadow_intensity: f64,
    /// Spacing of the profile samples of the class fit, metres: the swath's ground-range
    /// resolution, so that σ_lc counts samples as the paper's fit on the raw swath does.
    /// Default 0.03 (30 m in 1000 bins).
    pub profile_step_m: f64,
}

impl Default for Config {
    fn default() -> Self {
        let d = DetectorParams::default();
        Config {
            low_threshold: d.low_threshold,
            high_threshold: d.high_threshold,
            min_area_m2: d.min_area_m2,
            max_area_m2: d.max_area_m2,
            min_fill_ratio: d.min_fill_ratio,
            sigma_lc: d.sigma_lc,
            min_height_m: d.min_height_m,
            max_shadow_intensity: d.max_shadow_intensity,
            profile_step_m: d.profile_step_m,
        }
    }
}

pub struct Landmarks {
    params: DetectorParams,
    next_id: u64,
}

impl Operator for Landmarks {
    const NAME: &'static str = "sss.landmarks";
    const SUMMARY: &'static str =
        "Shadow landmarks of each map: thresholds, geometry, echo/shadow class (eq. 9), height";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::of::<SonarMap>("maps", "probabilistic maps")]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::of::<LandmarkList>(
            "landmarks",
            "the landmarks found in each map",
        )]
    }
    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, String> {
        if c.low_threshold > c.high_threshold || c.min_area_m2 > c.max_area_m2 {
            return Err(
                "need low_threshold <= high_threshold and min_area_m2 <= max_area_m2".into(),
            );
        }
        Ok(NodeImpl::Process(Box::new(Landmarks {
            params: DetectorParams {
                low_threshold: c.low_threshold,
                high_threshold: c.high_threshold,
                min_area_m2: c.min_area_m2,
                max_area_m2: c.max_area_m2,
                min_fill_ratio: c.min_fill_ratio,
                sigma_lc: c.sigma_lc,
                min_height_m: c.min_height_m,
                max_shadow_intensity: c.max_shadow_intensity,
                profile_step_m: c.profile_step_m,
            },
            next_id: 0,
        })))
    }
}

#[async_trait]
impl Process for Landmarks {
    async fn on_message(&mut self, _: usize, p: Packet, out: &mut Outputs) -> Result<(), OpError> {
        let map = p.get::<SonarMap>()?;
        let landmarks = detect(&map, &self.params, &mut self.next_id);
        out.send_msg(
            0,
            p.time,
            LandmarkList {
                time: map.time,
                landmarks,
            },
        )
        .await;
        Ok(())
    }
}

//! `sss.landmarks`: semantic shadow landmarks of each map (see [`super::detector`]).

use super::detector::{detect, DetectorParams};
use crate::msg::{LandmarkList, SonarMap};
use async_trait::async_trait;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, In, Kind, NodeImpl, OpError, Operator, Out, Outputs,
    PortSpec, Process, Received,
};

/// Parameters of `sss.landmarks`: the detector's (Table I).
pub type Config = DetectorParams;

pub struct Landmarks {
    params: DetectorParams,
    next_id: u64,
}

const MAPS: In<SonarMap> = In::new("maps", "probabilistic maps");
const LANDMARKS: Out<LandmarkList> = Out::new("landmarks", "the landmarks found in each map");

impl Operator for Landmarks {
    const NAME: &'static str = "sss.landmarks";
    const SUMMARY: &'static str =
        "Shadow landmarks of each map: thresholds, geometry, echo/shadow class (eq. 9), height";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![MAPS.spec()]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![LANDMARKS.spec()]
    }
    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::not_above(
            "low_threshold",
            c.low_threshold,
            "high_threshold",
            c.high_threshold,
        )?;
        check::non_negative("min_area_m2", c.min_area_m2)?;
        check::not_above("min_area_m2", c.min_area_m2, "max_area_m2", c.max_area_m2)?;
        check::in_range("min_fill_ratio", c.min_fill_ratio, 0.0, 1.0)?;
        check::positive("sigma_lc", c.sigma_lc)?;
        check::finite("min_height_m", c.min_height_m)?;
        check::finite("max_shadow_intensity", c.max_shadow_intensity)?;
        // 0 turns the split off; a step too fine would cut a component hundreds of times.
        if c.split_step != 0.0 {
            check::in_range("split_step", c.split_step, 0.01, 1.0)?;
        }
        check::in_range("split_floor", c.split_floor, 0.0, 1.0)?;
        check::positive("profile_step_m", c.profile_step_m)?;
        // The ray is sampled every profile_step_m over the window: bound the samples.
        check::in_range("texture_window_m", c.texture_window_m, 0.0, 50.0)?;
        check::in_left_open_range("texture_run_ratio", c.texture_run_ratio, 0.0, 10.0)?;
        check::count_in("texture_runs", c.texture_runs, 0, 1000)?;
        Ok(NodeImpl::Process(Box::new(Landmarks {
            params: c,
            next_id: 0,
        })))
    }
}

#[async_trait]
impl Process for Landmarks {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        let map = msg.get(&MAPS)?;
        let (landmarks, stages) = detect(&map, &self.params, &mut self.next_id);
        let list = LandmarkList {
            time: map.time,
            landmarks,
            stages: Some(stages),
        };
        out.send(&LANDMARKS, msg.time(), list).await;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_split_step_too_fine_is_refused_and_zero_turns_it_off() {
        let ctx = BuildContext::new("test", ".");
        let with = |split_step| {
            Landmarks::build(
                DetectorParams {
                    split_step,
                    ..DetectorParams::default()
                },
                &ctx,
            )
        };
        let Err(e) = with(1e-9) else {
            panic!("a split step of 1e-9 was accepted")
        };
        assert!(e.to_string().contains("split_step"), "{e}");
        assert!(with(0.0).is_ok() && with(0.1).is_ok());
    }
}

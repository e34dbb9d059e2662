//! What the log sources share: path and origin parameters, navigation states in the local frame.

use crate::geo::LocalFrame;
use crate::msg::NavState;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{check, ConfigError, Timestamp};

/// Where the local NED frame is anchored.
#[derive(Debug, Default, Clone, Copy, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Origin {
    /// Latitude of the local frame's origin, degrees. Default: the first fix of the log.
    pub lat_deg: Option<f64>,
    /// Longitude of the local frame's origin, degrees. Default: the first fix of the log.
    pub lon_deg: Option<f64>,
}

/// Builds navigation states in one local frame.
pub struct NavFrame {
    frame: Option<LocalFrame>,
}

impl NavFrame {
    pub fn new(origin: Origin) -> Result<Self, ConfigError> {
        match (origin.lat_deg, origin.lon_deg) {
            (Some(lat), Some(lon)) => {
                check::in_range("origin.lat_deg", lat, -90.0, 90.0)?;
                check::in_range("origin.lon_deg", lon, -180.0, 360.0)?;
                Ok(NavFrame {
                    frame: Some(LocalFrame::new(lat, lon)),
                })
            }
            (None, None) => Ok(NavFrame { frame: None }),
            _ => Err(ConfigError::key(
                "origin",
                "give both `origin.lat_deg` and `origin.lon_deg`, or neither",
            )),
        }
    }

    pub fn frame(&self) -> Option<LocalFrame> {
        self.frame
    }

    /// A state at `lat, lon` (the first one anchors the frame unless an origin was given).
    pub fn state(&mut self, time: Timestamp, lat_deg: f64, lon_deg: f64) -> NavState {
        let frame = *self.frame.get_or_insert(LocalFrame::new(lat_deg, lon_deg));
        let [n, e, _] = frame.to_local(lat_deg, lon_deg, 0.0);
        NavState::at(time, lat_deg, lon_deg, n, e)
    }
}

/// Linear interpolation of `(time, value)` samples sorted by time; None outside their span.
pub fn interpolate(series: &[(Timestamp, f64)], t: Timestamp) -> Option<f64> {
    let i = series.partition_point(|(ts, _)| *ts <= t);
    if i == 0 || i > series.len() {
        return None;
    }
    let (t0, v0) = series[i - 1];
    if t0 == t || i == series.len() {
        return (t0 == t).then_some(v0);
    }
    let (t1, v1) = series[i];
    let w = (t.0 - t0.0) as f64 / (t1.0 - t0.0) as f64;
    Some(v0 + w * (v1 - v0))
}

/// Interpolates an angle in degrees across the 0/360 wrap.
pub fn interpolate_angle(series: &[(Timestamp, f64)], t: Timestamp) -> Option<f64> {
    let i = series.partition_point(|(ts, _)| *ts <= t);
    if i == 0 || i > series.len() {
        return None;
    }
    let (t0, v0) = series[i - 1];
    if t0 == t {
        return Some(v0);
    }
    let (t1, v1) = *series.get(i)?;
    let d = (v1 - v0 + 540.0).rem_euclid(360.0) - 180.0;
    let w = (t.0 - t0.0) as f64 / (t1.0 - t0.0) as f64;
    Some((v0 + w * d).rem_euclid(360.0))
}

pub const KNOTS_TO_M_S: f64 = 1852.0 / 3600.0;
pub const FEET_TO_M: f64 = 0.3048;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_is_linear_and_bounded() {
        let s = [
            (Timestamp(0), 0.0),
            (Timestamp(10), 10.0),
            (Timestamp(20), 0.0),
        ];
        assert_eq!(interpolate(&s, Timestamp(5)), Some(5.0));
        assert_eq!(interpolate(&s, Timestamp(15)), Some(5.0));
        assert_eq!(interpolate(&s, Timestamp(20)), Some(0.0));
        assert_eq!(interpolate(&s, Timestamp(-1)), None);
        assert_eq!(interpolate(&s, Timestamp(21)), None);
        let h = [(Timestamp(0), 350.0), (Timestamp(10), 10.0)];
        assert!((interpolate_angle(&h, Timestamp(5)).unwrap() - 0.0).abs() < 1e-9);
    }
}

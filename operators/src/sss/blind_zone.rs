//! `sss.blind_zone`: geometric blind-zone removal with roll correction (000_d5d68a332894a7fd.txt,
//! Section III, eq. (1)).
//!
//! The first bottom return of the starboard transducer is at slant range
//! `r_fbr = h_stb / sin(φ + β + α_v / 2)` (eq. 1), with `h_stb` the transducer's altitude, `φ`
//! the roll, `β` the mounting angle below the body y-axis and `α_v` the vertical opening; for
//! port the sign of `φ` is flipped. Bins nearer than `r_fbr` are set to NaN (invalid), not
//! removed, so every bin keeps its slant range.

use crate::msg::SidescanPing;
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    BuildContext, Kind, NodeImpl, OpError, Operator, Outputs, Packet, PortSpec, Process,
};

/// Parameters of `sss.blind_zone`.
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Mounting angle β of the transducers below the body y-axis, degrees. Default 25.
    pub mounting_angle_deg: f64,
    /// Vertical opening α_v, degrees. Default 60.
    pub vertical_opening_deg: f64,
    /// Transducer lever arm from the navigation reference, metres (forward, starboard, down).
    /// Default 0, 0, 0.
    pub lever_arm_x_m: f64,
    pub lever_arm_y_m: f64,
    pub lever_arm_z_m: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            mounting_angle_deg: 25.0,
            vertical_opening_deg: 60.0,
            lever_arm_x_m: 0.0,
            lever_arm_y_m: 0.0,
            lever_arm_z_m: 0.0,
        }
    }
}

/// eq. (1): slant range of the first bottom return, metres. `roll_rad` is the vehicle's roll
/// as seen by this transducer (flip its sign for port).
pub fn first_bottom_return(
    altitude_m: f64,
    roll_rad: f64,
    mounting_rad: f64,
    opening_rad: f64,
) -> f64 {
    altitude_m / (roll_rad + mounting_rad + opening_rad / 2.0).sin() // eq. (1)
}

/// Altitude of each transducer (port, starboard) from the navigation altitude, attitude and the
/// lever arm (x forward, y starboard, z down; the two transducers sit at ±y).
pub fn transducer_altitudes(
    c: &Config,
    altitude_m: f64,
    roll_rad: f64,
    pitch_rad: f64,
) -> (f64, f64) {
    let base = altitude_m - c.lever_arm_z_m * roll_rad.cos() * pitch_rad.cos()
        + c.lever_arm_x_m * pitch_rad.sin();
    let side = c.lever_arm_y_m * roll_rad.sin();
    (base + side, base - side)
}

/// Marks the blind zone of one ping as NaN. Returns false (ping unchanged) without altitude.
pub fn remove_blind_zone(c: &Config, ping: &mut SidescanPing) -> bool {
    let Some(nav) = &ping.nav else { return false };
    let Some(alt) = nav.altitude_m else {
        return false;
    };
    let roll = nav.roll_deg.unwrap_or(0.0).to_radians();
    let pitch = nav.pitch_deg.unwrap_or(0.0).to_radians();
    let (h_port, h_stb) = transducer_altitudes(c, alt, roll, pitch);
    let (beta, alpha) = (
        c.mounting_angle_deg.to_radians(),
        c.vertical_opening_deg.to_radians(),
    );
    let r_stb = first_bottom_return(h_stb, roll, beta, alpha);
    let r_port = first_bottom_return(h_port, -roll, beta, alpha); // sign of roll flipped for port
    let bin = ping.bin_size_m;
    for (side, r) in [(&mut ping.port, r_port), (&mut ping.starboard, r_stb)] {
        for (i, v) in side.iter_mut().enumerate() {
            if (i as f64 + 0.5) * bin < r {
                *v = f32::NAN;
            } else {
                break;
            }
        }
    }
    true
}

pub struct BlindZone {
    cfg: Config,
    without_altitude: u64,
}

impl Operator for BlindZone {
    const NAME: &'static str = "sss.blind_zone";
    const SUMMARY: &'static str =
        "Marks the blind zone before the first bottom return (eq. 1, roll-corrected) as NaN";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::of::<SidescanPing>(
            "pings",
            "side-scan pings with navigation (altitude, roll)",
        )]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::of::<SidescanPing>(
            "pings",
            "the same pings, blind-zone bins NaN",
        )]
    }
    fn build(cfg: Config, _: &BuildContext) -> Result<NodeImpl, String> {
        if !(cfg.vertical_opening_deg > 0.0 && cfg.vertical_opening_deg < 180.0) {
            return Err("`vertical_opening_deg` must lie in (0, 180)".into());
        }
        Ok(NodeImpl::Process(Box::new(BlindZone {
            cfg,
            without_altitude: 0,
        })))
    }
}

#[async_trait]
impl Process for BlindZone {
    async fn on_message(&mut self, _: usize, p: Packet, out: &mut Outputs) -> Result<(), OpError> {
        let mut ping = (*p.get::<SidescanPing>()?).clone();
        if !remove_blind_zone(&self.cfg, &mut ping) {
            self.without_altitude += 1;
        }
        out.send_msg(0, p.time, ping).await;
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        if self.without_altitude > 0 {
            tracing::warn!(
                "{} ping(s) had no altitude: passed on without blind-zone removal",
                self.without_altitude
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq_1_worked_examples() {
        let (b, a) = (25f64.to_radians(), 60f64.to_radians());
        // Level: h / sin(55°) = 10 / 0.819152 = 12.2077 m.
        assert!((first_bottom_return(10.0, 0.0, b, a) - 12.207_746).abs() < 1e-5);
        // 5° roll: starboard looks steeper (sin 60° = 0.866025), port shallower (sin 50°).
        let r = 5f64.to_radians();
        assert!((first_bottom_return(10.0, r, b, a) - 11.547_005).abs() < 1e-5);
        assert!((first_bottom_return(10.0, -r, b, a) - 13.054_073).abs() < 1e-5);
    }

    #[test]
    fn blind_zone_bins_become_nan_and_keep_their_index() {
        use crate::msg::{NavState, SampleFormat};
        let mut nav = NavState::at(sonarflow_runtime::Timestamp(0), 0.0, 0.0, 0.0, 0.0);
        nav.altitude_m = Some(10.0);
        nav.roll_deg = Some(0.0);
        let mut ping = SidescanPing {
            time: sonarflow_runtime::Timestamp(0),
            ping_number: 0,
            port: vec![1.0; 1000],
            starboard: vec![1.0; 1000],
            bin_size_m: 0.03,
            range_m: 30.0,
            sample_format: SampleFormat::U16,
            frequency_hz: 640e3,
            sound_speed_m_s: 1500.0,
            nav: Some(nav),
        };
        assert!(remove_blind_zone(&Config::default(), &mut ping));
        assert_eq!(ping.starboard.len(), 1000);
        // 12.2077 m / 0.03 m: bins 0..=406 have centres nearer than r_fbr.
        assert!(ping.starboard[..406].iter().all(|v| v.is_nan()));
        assert!(ping.starboard[407..].iter().all(|v| *v == 1.0));
        assert_eq!(ping.port.iter().filter(|v| v.is_nan()).count(), 407);
    }
}

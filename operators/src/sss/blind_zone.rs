//! `sss.blind_zone`: geometric blind-zone removal with roll correction (*Side-scan sonar based
//! landmark detection for underwater vehicles*, Section III, eq. (1), in [`super::geometry`]).
//! Bins nearer than the first bottom return are set to NaN (invalid), not removed, so every bin
//! keeps its slant range. The geometry is the one the ping carries, declared by its source.

pub use super::geometry::remove_blind_zone;
use crate::msg::SidescanPing;
use sonarflow_runtime::{BuildContext, ConfigError, In, Map, OpError, Out};

/// `sss.blind_zone` takes no parameters: the sonar geometry comes with the pings.
#[derive(Debug, Default, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BlindZone {
    #[serde(skip)]
    without_altitude: u64,
}

impl Map for BlindZone {
    const NAME: &'static str = "sss.blind_zone";
    const SUMMARY: &'static str = "Marks bins before the first bottom return (eq. 1) as NaN";
    type Config = Self;
    type In = SidescanPing;
    type Out = SidescanPing;
    const INPUT: In<SidescanPing> = In::new("pings", "pings with navigation (altitude, roll)");
    const OUTPUT: Out<SidescanPing> = Out::new("pings", "the same pings, blind-zone bins NaN");

    fn new(c: Self, _: &BuildContext) -> Result<Self, ConfigError> {
        Ok(c)
    }

    fn map(&mut self, ping: &SidescanPing) -> Result<Option<SidescanPing>, OpError> {
        let mut ping = ping.clone();
        self.without_altitude += u64::from(!remove_blind_zone(&mut ping));
        Ok(Some(ping))
    }

    fn finish(&mut self) -> Result<(), OpError> {
        if self.without_altitude > 0 {
            tracing::warn!(
                "{} ping(s) had no altitude: passed on as they were",
                self.without_altitude
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{NavState, SampleFormat, SidescanGeometry};

    fn ping(bins: usize, nav: Option<NavState>) -> SidescanPing {
        SidescanPing {
            time: sonarflow_runtime::Timestamp(0),
            ping_number: 0,
            port: vec![1.0; bins],
            starboard: vec![1.0; bins],
            bin_size_m: 0.03,
            range_m: 0.03 * bins as f64,
            sample_format: SampleFormat::U16,
            frequency_hz: 640e3,
            sound_speed_m_s: 1500.0,
            nav,
            sensor: std::sync::Arc::new(SidescanGeometry::default()),
        }
    }

    #[test]
    fn blind_zone_bins_become_nan_and_keep_their_index() {
        let mut nav = NavState::at(sonarflow_runtime::Timestamp(0), 0.0, 0.0, 0.0, 0.0);
        nav.altitude_m = Some(10.0);
        nav.roll_deg = Some(0.0);
        let mut ping = ping(1000, Some(nav));
        assert!(remove_blind_zone(&mut ping));
        assert_eq!(ping.starboard.len(), 1000);
        // 12.2077 m / 0.03 m: bins 0..=406 have centres nearer than r_fbr.
        assert!(ping.starboard[..406].iter().all(|v| v.is_nan()));
        assert!(ping.starboard[407..].iter().all(|v| *v == 1.0));
        assert_eq!(ping.port.iter().filter(|v| v.is_nan()).count(), 407);
    }

    #[test]
    fn a_ping_without_altitude_passes_unchanged_and_is_counted() {
        let mut ping = ping(10, None);
        assert!(!remove_blind_zone(&mut ping));
        let mut op = BlindZone::default();
        assert_eq!(op.map(&ping).unwrap().unwrap(), ping);
        assert_eq!(op.without_altitude, 1);
    }
}

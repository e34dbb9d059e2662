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

/// The fastest a survey platform is taken to move, m/s (about 100 knots): a fix that implies
/// more, from the last fix accepted, is a bad one.
pub const MAX_SPEED_M_S: f64 = 50.0;

/// Fixes in a row that agree with each other but not with the track before them, after which
/// they are taken as the track (the earlier fixes were the bad ones).
const NEW_TRACK_FIXES: u32 = 3;

/// Builds navigation states in one local frame, dropping impossible fixes: not finite,
/// |latitude| > 90°, longitude outside [−180°, 360°], or a jump faster than
/// [`MAX_SPEED_M_S`] from the last fix accepted (over at least a second). Dropped fixes are
/// counted in [`NavFrame::rejected`].
pub struct NavFrame {
    frame: Option<LocalFrame>,
    /// The last fix accepted: time, north and east.
    last: Option<(Timestamp, [f64; 2])>,
    /// Fixes rejected as jumps since then, the latest and how many agree in a row.
    jumped: Option<((Timestamp, [f64; 2]), u32)>,
    pub rejected: u64,
}

/// Whether `b` can follow `a` at [`MAX_SPEED_M_S`] (over at least a second).
fn reachable((ta, pa): (Timestamp, [f64; 2]), (tb, pb): (Timestamp, [f64; 2])) -> bool {
    let dt = ((tb.0 as f64 - ta.0 as f64) * 1e-9).abs().max(1.0);
    (pb[0] - pa[0]).hypot(pb[1] - pa[1]) <= MAX_SPEED_M_S * dt
}

impl NavFrame {
    pub fn new(origin: Origin) -> Result<Self, ConfigError> {
        let frame = match (origin.lat_deg, origin.lon_deg) {
            (Some(lat), Some(lon)) => {
                check::in_range("origin.lat_deg", lat, -90.0, 90.0)?;
                check::in_range("origin.lon_deg", lon, -180.0, 360.0)?;
                Some(LocalFrame::new(lat, lon))
            }
            (None, None) => None,
            _ => {
                return Err(ConfigError::key(
                    "origin",
                    "give both `origin.lat_deg` and `origin.lon_deg`, or neither",
                ))
            }
        };
        Ok(NavFrame {
            frame,
            last: None,
            jumped: None,
            rejected: 0,
        })
    }

    pub fn frame(&self) -> Option<LocalFrame> {
        self.frame
    }

    /// A state at `lat, lon` (the first accepted one anchors the frame unless an origin was
    /// given), or None for an impossible fix (counted).
    pub fn state(&mut self, time: Timestamp, lat_deg: f64, lon_deg: f64) -> Option<NavState> {
        let possible = lat_deg.is_finite()
            && lon_deg.is_finite()
            && lat_deg.abs() <= 90.0
            && (-180.0..=360.0).contains(&lon_deg);
        if !possible {
            self.rejected += 1;
            return None;
        }
        let frame = *self.frame.get_or_insert(LocalFrame::new(lat_deg, lon_deg));
        let [n, e, _] = frame.to_local(lat_deg, lon_deg, 0.0);
        let fix = (time, [n, e]);
        if self.last.is_some_and(|last| !reachable(last, fix)) {
            let run = match self.jumped {
                Some((prev, k)) if reachable(prev, fix) => k + 1,
                _ => 1,
            };
            self.jumped = Some((fix, run));
            if run < NEW_TRACK_FIXES {
                self.rejected += 1;
                return None;
            }
        }
        self.jumped = None;
        self.last = Some(fix);
        Some(NavState::at(time, lat_deg, lon_deg, n, e))
    }

    /// A warning for the fixes dropped, if any.
    pub fn warn_rejected(&self, node: &str, name: &str) {
        if self.rejected > 0 {
            tracing::warn!(
                node,
                "{name}: dropped {} impossible position fix(es) (not finite, |lat| > 90, lon outside [-180, 360], or a jump faster than {MAX_SPEED_M_S} m/s); those pings have no navigation",
                self.rejected
            );
        }
    }
}

/// How far from a log's median time a record may lie, s: a survey log covers hours or days,
/// so a time further off (an XTF year of 2100, an SL2 time of 0xFFFFFFFF ms) is a corrupt
/// field. Merging two outputs of the source would otherwise wait on it.
pub const MAX_FROM_MEDIAN_S: i64 = 30 * 86_400;

/// Drops the items whose time lies more than [`MAX_FROM_MEDIAN_S`] from the items' median
/// time (the order of the others is kept); returns how many were dropped.
pub fn drop_implausible_times<T>(items: &mut Vec<T>, time: impl Fn(&T) -> Timestamp) -> u64 {
    let Some(span) = PlausibleTimes::of(items.iter().map(&time).collect()) else {
        return 0;
    };
    let before = items.len();
    items.retain(|x| span.holds(time(x)));
    (before - items.len()) as u64
}

/// The times a log's records may have: within [`MAX_FROM_MEDIAN_S`] of the median of all of
/// them (for sources that read a file twice: the times first, then the records).
#[derive(Clone, Copy, Debug)]
pub struct PlausibleTimes {
    median: i64,
}

impl PlausibleTimes {
    /// The span of these times; None for none.
    pub fn of(mut times: Vec<Timestamp>) -> Option<Self> {
        if times.is_empty() {
            return None;
        }
        let mid = times.len() / 2;
        let median = times.select_nth_unstable(mid).1 .0;
        Some(PlausibleTimes { median })
    }

    pub fn holds(&self, t: Timestamp) -> bool {
        t.0.abs_diff(self.median) <= MAX_FROM_MEDIAN_S as u64 * 1_000_000_000
    }

    /// How many of `times` lie outside.
    pub fn outside(&self, times: &[Timestamp]) -> u64 {
        times.iter().filter(|&&t| !self.holds(t)).count() as u64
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

    /// A record whose time jumps far from the log's (a corrupt year or counter) is dropped,
    /// the others kept in order.
    #[test]
    fn times_far_from_the_logs_are_dropped() {
        let day = 86_400_000_000_000i64;
        let mut t: Vec<Timestamp> = (0..10)
            .map(|k| Timestamp(1_700_000_000 * 1_000_000_000 + k))
            .collect();
        t.insert(4, Timestamp(t[0].0 + 40 * day));
        t.insert(7, Timestamp(0));
        t.push(Timestamp(t[0].0 + 29 * day));
        assert_eq!(drop_implausible_times(&mut t, |x| *x), 2);
        assert_eq!(t.len(), 11);
        assert!(t.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(
            drop_implausible_times(&mut Vec::<Timestamp>::new(), |x| *x),
            0
        );
    }

    /// Impossible fixes are dropped and counted: out of range, not finite, or a jump no
    /// vehicle makes; three fixes in a row that agree start a new track.
    #[test]
    fn impossible_fixes_are_dropped_and_counted() {
        let s = |k: i64| Timestamp(k * 1_000_000_000);
        let mut f = NavFrame::new(Origin::default()).unwrap();
        let at = |f: &mut NavFrame, k: i64, lat: f64, lon: f64| f.state(s(k), lat, lon).is_some();
        assert!(at(&mut f, 0, 43.0, 5.0));
        for (lat, lon) in [
            (91.0, 5.0),
            (43.0, 1e300),
            (f64::NAN, 5.0),
            (43.0, -1e6),
            (-90.5, 0.0),
        ] {
            assert!(!at(&mut f, 1, lat, lon), "{lat} {lon}");
        }
        assert_eq!(f.rejected, 5);
        // 1 s later, 0.0001° (11 m) north: fine; then 0.1° (11 km) in a second: a jump.
        assert!(at(&mut f, 1, 43.0001, 5.0));
        assert!(!at(&mut f, 2, 43.1001, 5.0));
        assert_eq!(f.rejected, 6);
        // The old track goes on.
        assert!(at(&mut f, 3, 43.0002, 5.0));
        // Three agreeing fixes far away: the third is taken as the track.
        assert!(!at(&mut f, 4, 44.0, 5.0));
        assert!(!at(&mut f, 5, 44.0001, 5.0));
        assert!(at(&mut f, 6, 44.0002, 5.0));
        assert!(at(&mut f, 7, 44.0003, 5.0));
        assert_eq!(f.rejected, 8);
        // A day later 40 km away is reachable.
        assert!(at(&mut f, 86_400, 44.36, 5.0));
    }
}

//! The detector apart from the navigation, for `eval.landmarks`.
//!
//! Detections are placed with the navigation the
//! pings carry; with dead reckoning that drifts, and scoring against the true positions mixes
//! the two. With `nav_truth` (true navigation) and `nav` (the navigation the pings carried, at
//! the same times) connected, each true landmark is also carried into the navigation's frame:
//! its offset from the true vehicle pose at the closest approach of the true track, along and
//! across the heading, laid off from the carried pose at that time. Detections scored against
//! those positions (`in_navigation_frame`) measure the detector alone; the distance each true
//! landmark moved is the navigation's error where it was seen (`navigation_error_*`). An
//! approximation: an object seen on several passes is carried with one pass's error (the
//! closest), so detections from the other passes may fall outside the gate.

use crate::msg::{Landmark, NavState};
use serde::Serialize;

/// The detector alone: detections against the true landmarks carried into the frame of the
/// navigation the pings carried, and how far that navigation had drifted at each landmark.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct NavigationFrame {
    pub positives: usize,
    pub true_positives: usize,
    pub false_positives: usize,
    pub precision: f64,
    pub recall: f64,
    pub position_error_mean_m: f64,
    /// |carried − true| position of the true landmarks, metres: the navigation's error
    /// at the closest approach.
    pub navigation_error_mean_m: f64,
    pub navigation_error_max_m: f64,
    /// True landmarks left out: no navigation state (with a heading) at their closest
    /// approach's time in both streams.
    pub truth_without_navigation: usize,
}

/// A navigation state as the frame change needs it: time (ns), north, east, heading (rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub time: i64,
    pub north_m: f64,
    pub east_m: f64,
    pub heading_rad: f64,
}

impl Pose {
    fn of(s: &NavState) -> Option<Pose> {
        let h = s.heading_deg?;
        let p = Pose {
            time: s.time.0,
            north_m: s.north_m,
            east_m: s.east_m,
            heading_rad: h.to_radians(),
        };
        (p.north_m.is_finite() && p.east_m.is_finite() && p.heading_rad.is_finite()).then_some(p)
    }
}

/// The true landmarks in the frame of `carried` (see the module documentation), each with
/// how far it moved; `None` for a landmark without a carried pose at its closest approach's
/// time (exactly equal times: both streams come from the same pings). `truth_poses` and
/// `carried` in time order.
pub fn to_navigation_frame(
    truth: &[Landmark],
    truth_poses: &[Pose],
    carried: &[Pose],
) -> Vec<Option<(Landmark, f64)>> {
    truth
        .iter()
        .map(|l| {
            let d2 = |p: &Pose| (p.north_m - l.north_m).powi(2) + (p.east_m - l.east_m).powi(2);
            let t = truth_poses.iter().min_by(|a, b| d2(a).total_cmp(&d2(b)))?;
            let c = &carried[carried.binary_search_by_key(&t.time, |p| p.time).ok()?];
            if c == t {
                return Some((l.clone(), 0.0)); // the pings carried the truth
            }
            // Offset along (forward) and across (starboard) the true heading, clockwise from
            // north: forward (cos ψ, sin ψ), starboard (−sin ψ, cos ψ) in (north, east).
            let (dn, de) = (l.north_m - t.north_m, l.east_m - t.east_m);
            let (s, co) = t.heading_rad.sin_cos();
            let (along, across) = (dn * co + de * s, -dn * s + de * co);
            let (s, co) = c.heading_rad.sin_cos();
            let mut m = l.clone();
            m.north_m = c.north_m + along * co - across * s;
            m.east_m = c.east_m + along * s + across * co;
            let moved = ((m.north_m - l.north_m).powi(2) + (m.east_m - l.east_m).powi(2)).sqrt();
            Some((m, moved))
        })
        .collect()
}

/// Appends a state in time order; one without a finite position and heading, or not later
/// than the last, is counted in `skipped`.
pub fn push_pose(v: &mut Vec<Pose>, s: &NavState, skipped: &mut u64) {
    match Pose::of(s) {
        Some(p) if v.last().is_none_or(|l| l.time < p.time) => v.push(p),
        _ => *skipped += 1,
    }
}

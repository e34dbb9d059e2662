//! `sss.nav_smooth`: smooths the navigation carried by side-scan pings before mapping.
//!
//! Some logs store coarse navigation: the Humminbird recording keeps whole metres of Mercator
//! easting and northing and 0.1° heading steps. The map then places consecutive swaths in
//! jumps, and thin unobserved lines run across it. Each ping's position and heading are
//! replaced by a straight-line least-squares fit over the pings within `window_s` of it (a
//! first-order Savitzky-Golay filter on time), which removes the steps and keeps the
//! track's turns at the scale of the window. Latitude and longitude are fitted the same way.
//! Heading is fitted unwrapped around the centre ping's. Pings without navigation pass
//! unchanged and do not enter any fit.
//!
//! The node holds back the pings of half a window (it needs the ones after each ping). A
//! node that merges its output with other outputs of the same source in time order must let
//! those edges hold that many messages (`capacity`), or the source waits on the merge while
//! the merge waits on this node.

use crate::msg::{NavState, SidescanPing};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, In, Kind, NodeImpl, OpError, Operator, Out, Outputs,
    PortSpec, Process, Received,
};
use std::collections::VecDeque;

/// Parameters of `sss.nav_smooth`.
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Half width of the fit window, seconds. Default 2.
    pub window_s: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config { window_s: 2.0 }
    }
}

/// The value at `t0` of the least-squares line through `(t, y)`.
fn line_at(t: &[f64], y: &[f64], t0: f64) -> f64 {
    let n = t.len() as f64;
    let (mt, my) = (t.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let (mut sty, mut stt) = (0.0, 0.0);
    for (a, b) in t.iter().zip(y) {
        sty += (a - mt) * (b - my);
        stt += (a - mt) * (a - mt);
    }
    let slope = if stt > 0.0 { sty / stt } else { 0.0 };
    my + slope * (t0 - mt)
}

/// The navigation of `pings[i]` fitted over the pings within `window_s` of it.
pub fn smoothed(pings: &[&SidescanPing], i: usize, window_s: f64) -> Option<NavState> {
    let centre = pings[i].nav.as_ref()?;
    let t0 = pings[i].time.0 as f64 * 1e-9;
    let near: Vec<&NavState> = pings
        .iter()
        .filter(|p| (p.time.0 as f64 * 1e-9 - t0).abs() <= window_s)
        .filter_map(|p| p.nav.as_ref())
        .collect();
    let t: Vec<f64> = near.iter().map(|n| n.time.0 as f64 * 1e-9).collect();
    let fit = |f: &dyn Fn(&NavState) -> f64| {
        let y: Vec<f64> = near.iter().map(|n| f(n)).collect();
        line_at(&t, &y, t0)
    };
    let mut out = centre.clone();
    out.north_m = fit(&|n| n.north_m);
    out.east_m = fit(&|n| n.east_m);
    out.lat_deg = fit(&|n| n.lat_deg);
    out.lon_deg = fit(&|n| n.lon_deg);
    if let Some(h0) = centre.heading_deg {
        let headings: Vec<(f64, f64)> = near
            .iter()
            .filter_map(|n| {
                let h = n.heading_deg?;
                Some((
                    n.time.0 as f64 * 1e-9,
                    h0 + (h - h0 + 540.0).rem_euclid(360.0) - 180.0,
                ))
            })
            .collect();
        let (ht, hy): (Vec<f64>, Vec<f64>) = headings.into_iter().unzip();
        out.heading_deg = Some(line_at(&ht, &hy, t0).rem_euclid(360.0));
    }
    Some(out)
}

pub struct NavSmooth {
    window_s: f64,
    /// Pings not yet sent, oldest first; `sent` of them at the front are already out and
    /// kept only as the past half of later windows.
    pings: VecDeque<SidescanPing>,
    sent: usize,
}

const PINGS_IN: In<SidescanPing> = In::new("pings", "side-scan pings with navigation");
const PINGS: Out<SidescanPing> = Out::new("pings", "the same pings, navigation smoothed");

impl Operator for NavSmooth {
    const NAME: &'static str = "sss.nav_smooth";
    const SUMMARY: &'static str =
        "Smooths the pings' coarse navigation (straight-line fit over a time window)";
    const KIND: Kind = Kind::Transform;
    const HOLDS_BACK: Option<&'static str> = Some("the pings of half a window (`window_s`)");
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![PINGS_IN.spec()]
    }

    fn outputs() -> Vec<PortSpec> {
        vec![PINGS.spec()]
    }

    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::positive("window_s", c.window_s)?;
        Ok(NodeImpl::Process(Box::new(NavSmooth {
            window_s: c.window_s,
            pings: VecDeque::new(),
            sent: 0,
        })))
    }
}

impl NavSmooth {
    /// Sends every held ping whose window is complete (all of it `until`, or everything).
    async fn send_ready(&mut self, until: Option<f64>, out: &mut Outputs) {
        while self.sent < self.pings.len() {
            let t = self.pings[self.sent].time.0 as f64 * 1e-9;
            if until.is_some_and(|u| u - t <= self.window_s) {
                break;
            }
            let all: Vec<&SidescanPing> = self.pings.iter().collect();
            let nav = smoothed(&all, self.sent, self.window_s);
            let mut p = self.pings[self.sent].clone();
            if nav.is_some() {
                p.nav = nav;
            }
            out.send(&PINGS, p.time, p).await;
            self.sent += 1;
        }
        // Forget what no later window reaches (everything, once all is sent).
        let horizon = self
            .pings
            .get(self.sent)
            .map(|p| p.time.0 as f64 * 1e-9 - self.window_s);
        while self.sent > 0 {
            let old = self.pings[0].time.0 as f64 * 1e-9;
            if horizon.is_some_and(|h| old >= h) {
                break;
            }
            self.pings.pop_front();
            self.sent -= 1;
        }
    }
}

#[async_trait]
impl Process for NavSmooth {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        let ping = msg.as_ref(&PINGS_IN)?.clone();
        let t = ping.time.0 as f64 * 1e-9;
        self.pings.push_back(ping);
        self.send_ready(Some(t), out).await;
        Ok(())
    }

    async fn on_finish(&mut self, out: &mut Outputs) -> Result<(), OpError> {
        self.send_ready(None, out).await;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sonarflow_runtime::Timestamp;

    fn ping(k: i64, north: f64, heading: f64) -> SidescanPing {
        let t = Timestamp(k * 100_000_000);
        let mut nav = NavState::at(t, 0.0, 0.0, north, 0.0);
        nav.heading_deg = Some(heading);
        SidescanPing {
            time: t,
            ping_number: k as u64,
            port: Vec::new(),
            starboard: Vec::new(),
            bin_size_m: 0.1,
            range_m: 30.0,
            sample_format: crate::msg::SampleFormat::F32,
            frequency_hz: 455e3,
            sound_speed_m_s: 1500.0,
            nav: Some(nav),
            sensor: Default::default(),
        }
    }

    #[test]
    fn whole_metre_steps_become_a_straight_track() {
        // 1 m/s north, positions rounded to whole metres, heading near north in 0.1° steps
        // across the 0/360 wrap.
        let pings: Vec<SidescanPing> = (0..100)
            .map(|k| {
                let north = (k as f64 * 0.1).round();
                let heading = if k % 2 == 0 { 359.9 } else { 0.1 };
                ping(k, north, heading)
            })
            .collect();
        let refs: Vec<&SidescanPing> = pings.iter().collect();
        let mut worst: f64 = 0.0;
        for i in 20..80 {
            let n = smoothed(&refs, i, 2.0).unwrap();
            worst = worst.max((n.north_m - i as f64 * 0.1).abs());
            let h = n.heading_deg.unwrap();
            assert!(!(0.2..=359.8).contains(&h), "heading {h} at {i}");
        }
        // The rounded positions are off by up to 0.5 m; the fit by a few centimetres.
        assert!(worst < 0.1, "largest error {worst:.3} m");
    }
}

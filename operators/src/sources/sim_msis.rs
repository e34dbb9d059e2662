//! `source.sim.msis`: the scanning-sonar simulator (see `sim::msis`) as a source.

use crate::geo::LocalFrame;
use crate::msg::{BeamTruth, NavState, SonarBeam};
use crate::sim::msis::{Basin, MsisSim, MsisSonar, Route, SimBeam};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, Kind, NodeImpl, OpError, Operator, Out, PortSpec, Source,
    SourceContext, Timestamp,
};

/// Parameters of `source.sim.msis`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Seed of the noise. Default 1.
    #[serde(default = "one")]
    pub seed: u64,
    /// "harbour" (default: an 80 × 40 m basin open to the north, a curved quay, corners, two
    /// pillars) or
    /// "one_wall" (a single straight wall along the route).
    #[serde(default = "harbour")]
    pub scenario: String,
    /// Waypoints [north, east], metres. Default: a loop inside the harbour.
    #[serde(default)]
    pub route: Option<Vec<[f64; 2]>>,
    /// Vehicle speed, m/s. Default 0.3.
    #[serde(default = "speed")]
    pub speed_m_s: f64,
    /// Turn rate at the waypoints (the vehicle turns in place), deg/s. Default 3.
    #[serde(default = "turn")]
    pub turn_rate_deg_s: f64,
    /// Seconds of sensor time since the Unix epoch at the first beam. Default 1717243200
    /// (2024-06-01).
    #[serde(default = "epoch")]
    pub start_unix_s: i64,
}

fn one() -> u64 {
    1
}
fn harbour() -> String {
    "harbour".into()
}
fn speed() -> f64 {
    0.3
}
fn turn() -> f64 {
    3.0
}
fn epoch() -> i64 {
    1_717_243_200
}

pub struct SimMsis {
    sim: MsisSim,
    start_ns: i64,
    frame: LocalFrame,
}

/// Where the basin's corner (north 0, east 0) lies.
pub const ORIGIN_DEG: [f64; 2] = [53.8695, 10.7035];

/// A simulated beam as the message the source sends.
pub fn sonar_beam(b: SimBeam, time: Timestamp, bin_size_m: f64) -> SonarBeam {
    SonarBeam {
        time,
        bearing_rad: b.bearing_rad,
        bins: b.bins,
        bin_size_m,
        snr: false,
        truth: Some(BeamTruth {
            wall_range_m: b.wall_range_m,
        }),
    }
}

const BEAMS: Out<SonarBeam> = Out::new("beams", "one beam per 6° step, with the true wall range");
const POSE: Out<NavState> = Out::new("pose", "the true pose at each beam (the GPS stand-in)");

impl Operator for SimMsis {
    const NAME: &'static str = "source.sim.msis";
    const SUMMARY: &'static str =
        "Simulated scanning sonar in a basin with walls and pillars, with the true pose";
    const KIND: Kind = Kind::Source;
    type Config = Config;

    fn outputs() -> Vec<PortSpec> {
        vec![BEAMS.spec(), POSE.spec()]
    }

    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        let Some((basin, default_route)) = Basin::scenario(&c.scenario) else {
            return Err(ConfigError::key(
                "scenario",
                format!(
                    "unknown scenario \"{}\": \"harbour\" or \"one_wall\"",
                    c.scenario
                ),
            ));
        };
        let points = c.route.unwrap_or(default_route);
        check::count_in("route", points.len(), 2, 10_000)?;
        if let Some(p) = points.iter().flatten().find(|v| !v.is_finite()) {
            return Err(ConfigError::key(
                "route",
                format!("waypoints must be finite, got {p}"),
            ));
        }
        check::positive("speed_m_s", c.speed_m_s)?;
        check::positive("turn_rate_deg_s", c.turn_rate_deg_s)?;
        Ok(NodeImpl::Source(Box::new(SimMsis {
            sim: MsisSim {
                basin,
                route: Route {
                    points,
                    speed_m_s: c.speed_m_s,
                    turn_rate_deg_s: c.turn_rate_deg_s,
                },
                sonar: MsisSonar::default(),
                seed: c.seed,
            },
            start_ns: c.start_unix_s * 1_000_000_000,
            // The basin's corner (0, 0) at the paper's test site, the Media docks in Lübeck.
            frame: LocalFrame::new(ORIGIN_DEG[0], ORIGIN_DEG[1]),
        })))
    }
}

#[async_trait]
impl Source for SimMsis {
    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        let n = self.sim.beams();
        ctx.set_length(n);
        let bin = self.sim.sonar.bin_m;
        for k in 0..n {
            let b = self.sim.beam(k);
            let t = Timestamp(self.start_ns + (b.time_s * 1e9).round() as i64);
            if !ctx.pace(t).await {
                break;
            }
            let [north, east, heading] = b.pose;
            let (lat_deg, lon_deg, _) = self.frame.to_geodetic([north, east, 0.0]);
            let pose = NavState {
                time: t,
                lat_deg,
                lon_deg,
                north_m: north,
                east_m: east,
                depth_m: None,
                altitude_m: Some(self.sim.sonar.altitude_m),
                roll_deg: None,
                pitch_deg: None,
                heading_deg: Some(heading.to_degrees().rem_euclid(360.0)),
                speed_m_s: Some(self.sim.route.speed_m_s),
                position_cov_m2: None,
                attitude_var_deg2: None,
            };
            ctx.out.send(&POSE, t, pose).await;
            ctx.out.send(&BEAMS, t, sonar_beam(b, t, bin)).await;
            ctx.advance(1);
        }
        Ok(())
    }
}

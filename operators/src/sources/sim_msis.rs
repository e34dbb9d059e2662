//! `source.sim.msis`: the scanning-sonar simulator (see `sim::msis`) as a source.

use crate::geo::LocalFrame;
use crate::msg::{
    BeamTruth, CompassReading, DvlReading, NavState, PierTruth, PillarTruth, SonarBeam,
    TargetTruth, UsblFix, NOTHING, PILLAR, WALL,
};
use crate::sim::msis::{MsisSim, SimBeam, Target};
use crate::sim::pier::{self, NavModel, PierPillar};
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
    /// pillars), "one_wall" (a single straight wall along the route), or "pier" / "pier_b" (two
    /// rows of pillars under a pier, a quay wall and the USBL pole, a Micron class head with a
    /// 3° lobe, and the ROV's DVL, compass and USBL on the `dvl`, `compass` and `usbl` outputs;
    /// "pier_b" is another layout, for held-out runs).
    #[serde(default = "harbour")]
    pub scenario: String,
    /// Radius of the pier's pillars, metres (the pier scenarios). Default 0.2.
    #[serde(default = "radius")]
    pub pillar_radius_m: f64,
    /// Waypoints [north, east], metres. Default: the scenario's (a loop inside the harbour;
    /// along the pier until its last pair is at most 6 m ahead, 18 m under "pier" and 15 m
    /// under "pier_b", and back).
    #[serde(default)]
    pub route: Option<Vec<[f64; 2]>>,
    /// Vehicle speed, m/s. Default: the scenario's (0.3; 0.2 under the pier).
    #[serde(default)]
    pub speed_m_s: Option<f64>,
    /// Turn rate at the waypoints (the vehicle turns in place), deg/s. Default 3.
    #[serde(default = "turn")]
    pub turn_rate_deg_s: f64,
    /// The sonar head: "imagenex" (default: the paper's Imagenex 852 class, 6° steps, 0.2 m
    /// bins) or "ping360" (a Blue Robotics Ping360 at `source.ping360`'s defaults: 6-gradian
    /// steps of 5.4°, 8-bit samples, 0.20000625 m samples; the beams the Ping360 emulator
    /// serves for the same scenario and seed). The pier scenarios have their Micron head.
    #[serde(default)]
    pub head: Option<String>,
    /// Clutter objects under the pier (the pier scenarios): debris of 0.1-0.3 m that echoes as
    /// a pillar does, placed from the seed; their hits are labelled "nothing". Default 0.
    #[serde(default)]
    pub clutter_objects: usize,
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
fn radius() -> f64 {
    0.2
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
    /// The pier scenarios' navigation sensors and truth.
    pier: Option<(NavModel, Vec<PierPillar>)>,
}

/// Where the basin's corner (north 0, east 0) lies.
pub const ORIGIN_DEG: [f64; 2] = [53.8695, 10.7035];

/// A simulated beam as the message the source sends.
pub fn sonar_beam(b: SimBeam, time: Timestamp, bin_size_m: f64, wide: bool) -> SonarBeam {
    SonarBeam {
        time,
        bearing_rad: b.bearing_rad,
        bins: b.bins,
        bin_size_m,
        snr: false,
        truth: Some(BeamTruth {
            wall_range_m: b.wall_range_m,
            // A thin beam's one ray is `wall_range_m` already.
            targets: if wide {
                b.targets
                    .iter()
                    .map(|&(range_m, what)| match what {
                        Target::Wall => TargetTruth {
                            range_m,
                            label: WALL,
                            pillar: None,
                        },
                        Target::Pillar(i) => TargetTruth {
                            range_m,
                            label: PILLAR,
                            pillar: Some(i),
                        },
                        Target::Clutter(_) => TargetTruth {
                            range_m,
                            label: NOTHING,
                            pillar: None,
                        },
                    })
                    .collect()
            } else {
                Vec::new()
            },
        }),
    }
}

const BEAMS: Out<SonarBeam> = Out::new("beams", "one beam per 6° step, with the true wall range");
const POSE: Out<NavState> = Out::new("pose", "the true pose at each beam (the GPS stand-in)");
const DVL: Out<DvlReading> = Out::new("dvl", "DVL velocity through the water and depth (pier)");
const COMPASS: Out<CompassReading> = Out::new("compass", "heading, roll and pitch (pier)");
const USBL: Out<UsblFix> = Out::new("usbl", "USBL fixes at 1 Hz, some lost (pier)");
const SCENE: Out<PierTruth> = Out::new("scene", "the pillars and walls, once (pier)");

impl Operator for SimMsis {
    const NAME: &'static str = "source.sim.msis";
    const SUMMARY: &'static str =
        "Simulated scanning sonar in a basin with walls and pillars, with the true pose";
    const KIND: Kind = Kind::Source;
    type Config = Config;

    fn outputs() -> Vec<PortSpec> {
        vec![
            BEAMS.spec(),
            POSE.spec(),
            DVL.spec(),
            COMPASS.spec(),
            USBL.spec(),
            SCENE.spec(),
        ]
    }

    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::positive("pillar_radius_m", c.pillar_radius_m)?;
        check::in_range("pillar_radius_m", c.pillar_radius_m, 0.0, 0.7)?;
        let layout = match c.scenario.as_str() {
            "pier" => Some(pier::Layout::a(c.pillar_radius_m)),
            "pier_b" => Some(pier::Layout::b(c.pillar_radius_m)),
            _ => None,
        };
        check::count_in("clutter_objects", c.clutter_objects, 0, 200)?;
        if c.clutter_objects > 0 && layout.is_none() {
            let why =
                "clutter objects are placed under a pier: use the \"pier\" or \"pier_b\" scenario";
            return Err(ConfigError::key("clutter_objects", why));
        }
        let (mut sim, pillars) = match layout {
            Some(l) => {
                let (mut sim, pillars) = pier::sim(&l, c.seed);
                pier::add_clutter(&mut sim.basin, &l, c.clutter_objects, c.seed);
                (sim, Some(pillars))
            }
            None => {
                let Some(sim) = MsisSim::named(&c.scenario, c.seed) else {
                    return Err(ConfigError::key(
                        "scenario",
                        format!(
                            "unknown scenario \"{}\": \"harbour\", \"one_wall\", \"pier\" or \"pier_b\"",
                            c.scenario
                        ),
                    ));
                };
                (sim, None)
            }
        };
        match (c.head.as_deref(), pillars.is_some()) {
            (None, _) | (Some("imagenex"), false) => {}
            (Some("ping360"), false) => sim.sonar = crate::sim::msis::MsisSonar::ping360(),
            (Some(_), true) => {
                let why = "the pier scenarios have their own head (a Micron); leave it unset";
                return Err(ConfigError::key("head", why));
            }
            (Some(h), false) => {
                let why = format!("unknown head \"{h}\": \"imagenex\" or \"ping360\"");
                return Err(ConfigError::key("head", why));
            }
        }
        if let Some(points) = c.route {
            check::count_in("route", points.len(), 2, 10_000)?;
            if let Some(p) = points.iter().flatten().find(|v| !v.is_finite()) {
                return Err(ConfigError::key(
                    "route",
                    format!("waypoints must be finite, got {p}"),
                ));
            }
            sim.route.points = points;
        }
        if let Some(v) = c.speed_m_s {
            check::positive("speed_m_s", v)?;
            sim.route.speed_m_s = v;
        }
        check::positive("turn_rate_deg_s", c.turn_rate_deg_s)?;
        sim.route.turn_rate_deg_s = c.turn_rate_deg_s;
        Ok(NodeImpl::Source(Box::new(SimMsis {
            pier: pillars.map(|p| (NavModel::new(c.seed), p)),
            sim,
            start_ns: c.start_unix_s * 1_000_000_000,
            // The basin's corner (0, 0) at the paper's test site, the Media docks in Lübeck.
            frame: LocalFrame::new(ORIGIN_DEG[0], ORIGIN_DEG[1]),
        })))
    }
}

impl SimMsis {
    fn at(&self, time_s: f64) -> Timestamp {
        Timestamp(self.start_ns + (time_s * 1e9).round() as i64)
    }

    fn truth(&self, pillars: &[PierPillar], time: Timestamp) -> PierTruth {
        PierTruth {
            time,
            pillars: pillars
                .iter()
                .map(|p| PillarTruth {
                    north_m: p.pillar.center[0],
                    east_m: p.pillar.center[1],
                    radius_m: p.pillar.radius_m,
                    grid: p.grid,
                })
                .collect(),
            walls: self.sim.basin.walls.clone(),
        }
    }

    /// The pier's navigation readings due up to `until` seconds, each sensor in its own
    /// time order (`next` counts the readings sent of each).
    async fn send_nav(&self, ctx: &mut SourceContext, until: f64, next: &mut [u64; 3]) {
        let Some((m, _)) = &self.pier else {
            return;
        };
        let route = &self.sim.route;
        while next[0] as f64 / m.dvl_hz <= until {
            let (time_s, velocity_m_s, depth_m) = pier::dvl(m, route, next[0]);
            let time = self.at(time_s);
            let r = DvlReading {
                time,
                velocity_m_s,
                depth_m,
            };
            ctx.out.send(&DVL, time, r).await;
            next[0] += 1;
        }
        while next[1] as f64 / m.compass_hz <= until {
            let (time_s, heading, roll, pitch) = pier::compass(m, route, next[1]);
            let time = self.at(time_s);
            let r = CompassReading {
                time,
                heading_deg: heading,
                roll_deg: Some(roll),
                pitch_deg: Some(pitch),
            };
            ctx.out.send(&COMPASS, time, r).await;
            next[1] += 1;
        }
        while next[2] as f64 / m.usbl_hz <= until {
            if let Some((time_s, north_m, east_m, sigma_m)) = pier::usbl(m, route, next[2]) {
                let time = self.at(time_s);
                let fix = UsblFix {
                    time,
                    north_m,
                    east_m,
                    sigma_m,
                };
                ctx.out.send(&USBL, time, fix).await;
            }
            next[2] += 1;
        }
    }
}

#[async_trait]
impl Source for SimMsis {
    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        let n = self.sim.beams();
        ctx.set_length(n);
        let bin = self.sim.sonar.bin_m;
        let wide = self.sim.sonar.beam_rays > 1;
        let mut next = [0u64; 3];
        if let Some((_, pillars)) = &self.pier {
            let t = Timestamp(self.start_ns);
            ctx.out.send(&SCENE, t, self.truth(pillars, t)).await;
        }
        for k in 0..n {
            let b = self.sim.beam(k);
            let t = Timestamp(self.start_ns + (b.time_s * 1e9).round() as i64);
            if !ctx.pace(t).await {
                break;
            }
            self.send_nav(ctx, b.time_s, &mut next).await;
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
            ctx.out.send(&BEAMS, t, sonar_beam(b, t, bin, wide)).await;
            ctx.advance(1);
        }
        Ok(())
    }
}

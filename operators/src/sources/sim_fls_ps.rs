//! `source.sim.fls_ps`: the FLS + profiling sonar tank (see `sim::fls_ps`) as a source.

use crate::geo::LocalFrame;
use crate::msg::{FlsImage, NavState, ProfileBeam, SampleFormat, SceneTruth};
use crate::sim::fls_ps::FlsPsSim;
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, Kind, NodeImpl, OpError, Operator, Out, PortSpec, Source,
    SourceContext, Timestamp,
};

/// Parameters of `source.sim.fls_ps`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Seed of the speckle and the ray jitter. Default 1.
    #[serde(default = "one")]
    pub seed: u64,
    /// The paper's experiment (Table 3): 1 (FLS tilt 45°, 14°; PS sector 45°; brick, cylinder,
    /// basket), 2 (30°, 14°; 60°; and the tilted panel and the spherical container) or 3 (40°,
    /// 3° with the concentrator; 60°; five objects). Default 2.
    #[serde(default = "two")]
    pub experiment: u32,
    /// Keep only the objects of these names ("brick", "cylinder", "basket", "wood panel",
    /// "spherical container"); all when absent.
    #[serde(default)]
    pub objects: Option<Vec<String>>,
    /// Vehicle speed, m/s (the paper: 0.1-0.2). Default 0.15.
    #[serde(default = "speed")]
    pub speed_m_s: f64,
    /// Altitude of the sonars above the seabed, m. Default 2.61 (the paper's).
    #[serde(default = "altitude")]
    pub altitude_m: f64,
    /// Where the track starts (x, metres); default: 1 m before the first object comes into
    /// the FLS's view.
    #[serde(default)]
    pub x_start_m: Option<f64>,
    /// Where the track ends (x, metres); default: 0.5 m past the last object.
    #[serde(default)]
    pub x_end_m: Option<f64>,
    /// Independent looks averaged in each bin's speckle. Default 4.
    #[serde(default = "looks")]
    pub looks: u32,
    /// Rays per FLS beam over its vertical opening. Default 256.
    #[serde(default = "samples")]
    pub elevation_samples: usize,
    /// Seconds of sensor time since the Unix epoch at the first ping. Default 1717243200.
    #[serde(default = "epoch")]
    pub start_unix_s: i64,
}

fn one() -> u64 {
    1
}
fn two() -> u32 {
    2
}
fn speed() -> f64 {
    0.15
}
fn altitude() -> f64 {
    2.61
}
fn looks() -> u32 {
    4
}
fn samples() -> usize {
    256
}
fn epoch() -> i64 {
    1_717_243_200
}

/// Where the tank's origin lies (the paper's test tank, Pohang).
pub const ORIGIN_DEG: [f64; 2] = [36.0107, 129.3226];

pub struct SimFlsPs {
    sim: FlsPsSim,
    start_ns: i64,
    frame: LocalFrame,
}

const IMAGES: Out<FlsImage> = Out::new("images", "FLS images at 10 Hz, with the navigation");
const PROFILES: Out<ProfileBeam> = Out::new(
    "profiles",
    "profiling-sonar beams at 10 Hz, with the navigation",
);
const POSE: Out<NavState> = Out::new("pose", "the true pose at each FLS image");
const TRUTH: Out<SceneTruth> = Out::new("truth", "the scene's objects, once before the first ping");

impl Operator for SimFlsPs {
    const NAME: &'static str = "source.sim.fls_ps";
    const SUMMARY: &'static str =
        "Simulated tank with a forward-looking and a profiling sonar (the fusion paper's set-ups)";
    const KIND: Kind = Kind::Source;
    type Config = Config;

    fn outputs() -> Vec<PortSpec> {
        vec![IMAGES.spec(), PROFILES.spec(), POSE.spec(), TRUTH.spec()]
    }

    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        let Some(mut sim) = FlsPsSim::tank(c.experiment, c.seed) else {
            return Err(ConfigError::key(
                "experiment",
                format!("experiment {} is not 1, 2 or 3 (Table 3)", c.experiment),
            ));
        };
        if let Some(names) = &c.objects {
            for n in names {
                if !sim.objects.iter().any(|o| &o.truth.name == n) {
                    let known: Vec<&str> =
                        sim.objects.iter().map(|o| o.truth.name.as_str()).collect();
                    return Err(ConfigError::key(
                        "objects",
                        format!(
                            "no object \"{n}\" in experiment {}: {known:?}",
                            c.experiment
                        ),
                    ));
                }
            }
            sim.objects.retain(|o| names.contains(&o.truth.name));
        }
        check::positive("speed_m_s", c.speed_m_s)?;
        check::positive("altitude_m", c.altitude_m)?;
        check::count_in("elevation_samples", c.elevation_samples, 1, 100_000)?;
        check::count_in("looks", c.looks as usize, 1, 10_000)?;
        let bounds = sim.objects.iter().map(|o| o.truth.shape.bounds());
        let (first, last) = bounds.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), o| {
            (a.min(o[0]), b.max(o[1]))
        });
        sim.speed_m_s = c.speed_m_s;
        sim.altitude_m = c.altitude_m;
        sim.looks = c.looks;
        sim.fls.elevation_samples = c.elevation_samples;
        // The upper boundary meets the seabed this far ahead: start a metre before an object
        // comes into view.
        let upper = (sim.setup.tilt_deg - sim.setup.spread_deg / 2.0).to_radians();
        let view = (c.altitude_m / upper.tan()).min(sim.fls.start_m + sim.fls.window_m);
        if first.is_finite() {
            sim.x_start_m = first - view - 1.0;
            sim.x_end_m = last + 0.5;
        }
        sim.x_start_m = c.x_start_m.unwrap_or(sim.x_start_m);
        sim.x_end_m = c.x_end_m.unwrap_or(sim.x_end_m);
        if sim.x_end_m.is_nan() || sim.x_start_m.is_nan() || sim.x_end_m <= sim.x_start_m {
            return Err(ConfigError::key(
                "x_end_m",
                format!(
                    "the track must end after it starts ({} m to {} m)",
                    sim.x_start_m, sim.x_end_m
                ),
            ));
        }
        Ok(NodeImpl::Source(Box::new(SimFlsPs {
            sim,
            start_ns: c.start_unix_s * 1_000_000_000,
            frame: LocalFrame::new(ORIGIN_DEG[0], ORIGIN_DEG[1]),
        })))
    }
}

impl SimFlsPs {
    /// The source on a simulation, its sensor time starting at 0 (benchmarks, tests).
    pub fn on(sim: FlsPsSim) -> Self {
        SimFlsPs {
            sim,
            start_ns: 0,
            frame: LocalFrame::new(ORIGIN_DEG[0], ORIGIN_DEG[1]),
        }
    }

    /// FLS ping k as the source sends it.
    pub fn fls_ping(&self, k: usize) -> FlsImage {
        let t_s = self.sim.time_s(k);
        let t = self.time(t_s);
        self.image(k, t, self.nav(t, t_s))
    }

    /// PS ping k as the source sends it.
    pub fn ps_ping(&self, k: usize) -> ProfileBeam {
        let ps_s = self.sim.time_s(k) + 0.5 / self.sim.rate_hz;
        let ps_t = self.time(ps_s);
        let (angle_deg, bins) = self.sim.ps_beam(k);
        ProfileBeam {
            time: ps_t,
            angle_deg,
            bins,
            bin_m: self.sim.ps.bin_m,
            nav: self.nav(ps_t, ps_s),
        }
    }

    fn nav(&self, t: Timestamp, t_s: f64) -> NavState {
        let [x, y, _] = self.sim.position(t_s);
        let (lat_deg, lon_deg, _) = self.frame.to_geodetic([x, y, 0.0]);
        let mut n = NavState::at(t, lat_deg, lon_deg, x, y);
        n.altitude_m = Some(self.sim.altitude_m);
        n.roll_deg = Some(0.0);
        n.pitch_deg = Some(0.0);
        n.heading_deg = Some(0.0);
        n.speed_m_s = Some(self.sim.speed_m_s);
        n
    }

    fn image(&self, k: usize, t: Timestamp, nav: NavState) -> FlsImage {
        let f = &self.sim.fls;
        FlsImage {
            time: t,
            ping_number: k as u64,
            device_ping_id: None,
            source: "sim fls".into(),
            bearings_deg: (0..f.beams).map(|j| f.bearing_deg(j)).collect(),
            range_resolution_m: f.resolution_m(),
            start_range_m: f.start_m,
            n_ranges: f.rows,
            intensity: self.sim.fls_image(k),
            row_gains: None,
            sample_format: SampleFormat::U8,
            frequency_hz: 1.8e6,
            sound_speed_m_s: 1500.0,
            gain_percent: Some(40.0),
            device_time: None,
            vertical_aperture_deg: Some(self.sim.setup.spread_deg),
            tilt_deg: Some(self.sim.setup.tilt_deg),
            nav: Some(nav),
        }
    }

    fn time(&self, t_s: f64) -> Timestamp {
        Timestamp(self.start_ns + (t_s * 1e9).round() as i64)
    }
}

#[async_trait]
impl Source for SimFlsPs {
    async fn run(&mut self, ctx: &mut SourceContext) -> Result<(), OpError> {
        let n = self.sim.pings();
        ctx.set_length(n as u64);
        let truth = SceneTruth {
            time: self.time(0.0),
            objects: self.sim.objects.iter().map(|o| o.truth.clone()).collect(),
            experiment: self.sim.setup.experiment,
            fls_tilt_deg: self.sim.setup.tilt_deg,
            fls_spread_deg: self.sim.setup.spread_deg,
            altitude_m: self.sim.altitude_m,
        };
        ctx.out.send(&TRUTH, truth.time, truth).await;
        for k in 0..n {
            let t_s = self.sim.time_s(k);
            let t = self.time(t_s);
            if !ctx.pace(t).await {
                break;
            }
            let nav = self.nav(t, t_s);
            ctx.out.send(&POSE, t, nav.clone()).await;
            ctx.out.send(&IMAGES, t, self.image(k, t, nav)).await;
            let beam = self.ps_ping(k);
            ctx.out.send(&PROFILES, beam.time, beam).await;
            ctx.advance(1);
        }
        Ok(())
    }
}

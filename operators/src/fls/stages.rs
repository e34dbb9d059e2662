//! The per-ping stages of the FLS + PS suite as operators: `fls.areas` (eqs. 1-5),
//! `fls.front_slope` (eq. 21), `fls.edges` (eqs. 6-16) and `ps.profile` (the profiling sonar's
//! range per beam). The computations are in [`super::edges`] and [`super::front_slope`].
//!
//! Choices where the paper is silent:
//! - A beam whose front area has no rise of at least `min_rise` gives the seabed's edge
//!   instead (the strongest rise within `seabed_margin_m` of r_emin), so the cloud holds the
//!   seabed the line features label (Section 3.3 clusters "the seabed and objects"); a beam
//!   with neither gives nothing (counted).
//! - Eq. 15 adds the yaw to the azimuth inside its sines, which is the heading's rotation only
//!   for small angles: points are made in the sonar's frame (yaw 0) and turned by the heading.
//! - The profiling sonar's range is its first echo's peak: the first bins, smoothed over three,
//!   at or above `threshold` and half the beam's strongest echo, and the strongest of them.

use super::edges::{critical_row, front_rows, row_range, Geometry};
use super::front_slope::{slope, Reading};
use crate::msg::{Cloud, CloudPoint, FlsAreas, FlsImage, NavState, PointSource, ProfileBeam};
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{check, BuildContext, ConfigError, In, Map, OpError, Out};

/// Parameters of `fls.areas`.
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AreasConfig {
    /// Tilt of the FLS below the horizontal, degrees; default: the image's.
    #[serde(default)]
    pub tilt_deg: Option<f64>,
    /// Vertical opening, degrees; default: the image's.
    #[serde(default)]
    pub spread_deg: Option<f64>,
    /// Altitude, metres; default: the image's navigation.
    #[serde(default)]
    pub altitude_m: Option<f64>,
}

pub struct Areas {
    c: AreasConfig,
    /// Images whose samples do not fill rows × beams, or have no finite range resolution.
    malformed: u64,
}

fn need(v: Option<f64>, what: &str, key: &str) -> Result<f64, OpError> {
    v.ok_or_else(|| {
        OpError::new(format!(
            "fls.areas: the image has no {what}; set the node's `{key}`"
        ))
    })
}

impl Map for Areas {
    const NAME: &'static str = "fls.areas";
    const SUMMARY: &'static str =
        "Front and effective areas of an FLS image from the tilt, opening and altitude (eqs. 1-5)";
    type Config = AreasConfig;
    type In = FlsImage;
    type Out = FlsAreas;
    const INPUT: In<FlsImage> = In::new("images", "FLS images with navigation");
    const OUTPUT: Out<FlsAreas> =
        Out::new("areas", "each image with its r_emin, r_emax, I_min, I_max");

    fn new(c: AreasConfig, _: &BuildContext) -> Result<Self, ConfigError> {
        for (k, v) in [("tilt_deg", c.tilt_deg), ("spread_deg", c.spread_deg)] {
            if let Some(v) = v {
                check::in_open_range(k, v, 0.0, 90.0)?;
            }
        }
        if let Some(a) = c.altitude_m {
            check::positive("altitude_m", a)?;
        }
        Ok(Areas { c, malformed: 0 })
    }

    /// A malformed image (from a peer or a damaged recording) is skipped and counted.
    fn map(&mut self, img: &FlsImage) -> Result<Option<FlsAreas>, OpError> {
        if !img.is_consistent() {
            self.malformed += 1;
            return Ok(None);
        }
        let tilt_deg = need(self.c.tilt_deg.or(img.tilt_deg), "tilt", "tilt_deg")?;
        let spread_deg = need(
            self.c.spread_deg.or(img.vertical_aperture_deg),
            "vertical opening",
            "spread_deg",
        )?;
        let nav = img.nav.as_ref();
        let altitude_m = need(
            self.c.altitude_m.or(nav.and_then(|n| n.altitude_m)),
            "altitude",
            "altitude_m",
        )?;
        let g = Geometry {
            tilt_deg,
            spread_deg,
            altitude_m,
            pitch_deg: nav.and_then(|n| n.pitch_deg).unwrap_or(0.0),
            yaw_deg: 0.0,
        };
        let i_min = front_rows(img, &g);
        let i_max = ((g.r_emax() - img.start_range_m) / img.range_resolution_m)
            .round()
            .clamp(0.0, img.n_ranges as f64) as usize; // eq. 2, corrected (see edges)
        Ok(Some(FlsAreas {
            image: img.clone(),
            tilt_deg,
            spread_deg,
            altitude_m,
            pitch_deg: g.pitch_deg,
            r_emin_m: g.r_emin(),
            r_emax_m: g.r_emax(),
            i_min,
            i_max: i_max.max(i_min),
            predicted_slope_deg: None,
        }))
    }

    fn finish(&mut self) -> Result<(), OpError> {
        if self.malformed > 0 {
            tracing::warn!(
                "fls.areas: {} malformed image(s) skipped (samples not rows × beams, or no range resolution)",
                self.malformed
            );
        }
        Ok(())
    }
}

/// Parameters of `fls.front_slope`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FrontSlopeConfig {
    /// "upper_boundary" (default: Table 1's tilt read as the beam's upper boundary, the
    /// reading that reproduces two of its three rows) or "as_printed" (eq. 21 as printed).
    #[serde(default = "upper")]
    pub reading: String,
}

fn upper() -> String {
    "upper_boundary".into()
}

pub struct FrontSlope(Reading);

impl Map for FrontSlope {
    const NAME: &'static str = "fls.front_slope";
    const SUMMARY: &'static str =
        "The front slope the FLS's geometry predicts (eqs. 17-21), attached to each image";
    type Config = FrontSlopeConfig;
    type In = FlsAreas;
    type Out = FlsAreas;
    const INPUT: In<FlsAreas> = In::new("areas", "images with their areas (fls.areas)");
    const OUTPUT: Out<FlsAreas> = Out::new("areas", "the same, with predicted_slope_deg");

    fn new(c: FrontSlopeConfig, _: &BuildContext) -> Result<Self, ConfigError> {
        Ok(FrontSlope(match c.reading.as_str() {
            "upper_boundary" => Reading::UpperBoundaryTilt,
            "as_printed" => Reading::AsPrinted,
            other => {
                return Err(ConfigError::key(
                    "reading",
                    format!("unknown reading \"{other}\": \"upper_boundary\" or \"as_printed\""),
                ))
            }
        }))
    }

    fn map(&mut self, a: &FlsAreas) -> Result<Option<FlsAreas>, OpError> {
        let mut a = a.clone();
        a.predicted_slope_deg = Some(slope(a.tilt_deg, a.spread_deg, a.pitch_deg, self.0));
        Ok(Some(a))
    }
}

/// Parameters of `fls.edges`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EdgesConfig {
    /// σ of the 5-tap Gaussian along range (eqs. 9-10), rows. Default 1.
    #[serde(default = "sigma")]
    pub sigma_rows: f64,
    /// Smallest rise of S_D (eq. 7) taken as an edge, in the image's levels. Default 15.
    #[serde(default = "rise")]
    pub min_rise: f64,
    /// How far about r_emin a beam without an object looks for the seabed's edge, metres.
    /// Default 0.05.
    #[serde(default = "margin")]
    pub seabed_margin_m: f64,
}

fn sigma() -> f64 {
    1.0
}
fn rise() -> f64 {
    15.0
}
fn margin() -> f64 {
    0.05
}

pub struct Edges {
    c: EdgesConfig,
    no_edge: u64,
}

/// A point relative to the vehicle (forward, starboard, up) placed by the navigation: turned
/// by the heading, raised by the altitude (z is the height above the seabed).
pub fn place(nav: &NavState, altitude_m: f64, rel: [f64; 3]) -> [f64; 3] {
    let (s, c) = nav.heading_deg.unwrap_or(0.0).to_radians().sin_cos();
    [
        nav.north_m + rel[0] * c - rel[1] * s,
        nav.east_m + rel[0] * s + rel[1] * c,
        altitude_m + rel[2],
    ]
}

impl Edges {
    /// Beam j's critical point: an object's edge in the front area (eq. 12), else the
    /// seabed's edge near r_emin; with whether it is the seabed.
    fn critical(&self, a: &FlsAreas, j: usize) -> Option<(usize, bool)> {
        let img = &a.image;
        let margin = (self.c.seabed_margin_m / img.range_resolution_m).ceil() as usize;
        // The front area proper: rows whose filters stay short of the seabed's edge.
        let front = a.i_min.saturating_sub(margin);
        if let Some((row, rise)) = critical_row(img, j, front, self.c.sigma_rows) {
            if rise >= self.c.min_rise {
                return Some((row, false));
            }
        }
        let end = (a.i_min + margin + 3).min(img.n_ranges);
        let (row, rise) = critical_row(img, j, end, self.c.sigma_rows)?;
        (rise >= self.c.min_rise && row + 2 * margin >= a.i_min).then_some((row, true))
    }
}

impl Map for Edges {
    const NAME: &'static str = "fls.edges";
    const SUMMARY: &'static str =
        "Critical point of each FLS beam and its 3-D point (Gaussian, difference filter; eqs. 6-16)";
    type Config = EdgesConfig;
    type In = FlsAreas;
    type Out = Cloud;
    const INPUT: In<FlsAreas> = In::new("areas", "images with their areas");
    const OUTPUT: Out<Cloud> = Out::new("points", "one point per beam with an edge, local frame");

    fn new(c: EdgesConfig, _: &BuildContext) -> Result<Self, ConfigError> {
        check::positive("sigma_rows", c.sigma_rows)?;
        check::non_negative("min_rise", c.min_rise)?;
        check::non_negative("seabed_margin_m", c.seabed_margin_m)?;
        Ok(Edges { c, no_edge: 0 })
    }

    fn map(&mut self, a: &FlsAreas) -> Result<Option<Cloud>, OpError> {
        let Some(nav) = a.image.nav.as_ref() else {
            return Err(OpError::new(
                "fls.edges needs images with navigation (FlsImage::nav) to place the points",
            ));
        };
        let img = &a.image;
        if !img.is_consistent() || a.i_min > img.n_ranges {
            return Err(OpError::new(format!(
                "fls.edges: image {} has {} samples for {} rows × {} beams and I_min {}: put fls.areas before it",
                img.ping_number,
                img.intensity.len(),
                img.n_ranges,
                img.n_beams(),
                a.i_min
            )));
        }
        let g = Geometry {
            tilt_deg: a.tilt_deg,
            spread_deg: a.spread_deg,
            altitude_m: a.altitude_m,
            pitch_deg: a.pitch_deg,
            yaw_deg: 0.0,
        };
        let mut points = Vec::with_capacity(a.image.n_beams());
        for (j, &zeta) in a.image.bearings_deg.iter().enumerate() {
            let Some((row, seabed)) = self.critical(a, j) else {
                self.no_edge += 1;
                continue;
            };
            let r_c = row_range(&a.image, row); // eq. 13
            let rel = g.point(r_c, zeta); // eqs. 14-15
            points.push(CloudPoint {
                p: place(nav, a.altitude_m, rel),
                source: PointSource::Fls,
                object: !seabed,
            });
        }
        Ok(Some(Cloud {
            time: a.image.time,
            points,
            predicted_slope_deg: a.predicted_slope_deg,
            vehicle_x_m: nav.north_m,
        }))
    }

    fn finish(&mut self) -> Result<(), OpError> {
        if self.no_edge > 0 {
            tracing::info!("fls.edges: {} beams had no edge (no point)", self.no_edge);
        }
        Ok(())
    }
}

/// Parameters of `ps.profile`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ProfileConfig {
    /// Least echo level of the leading edge. Default 25.
    #[serde(default = "threshold")]
    pub threshold: f64,
    /// Nearest range taken, metres (the transducer's ring-down). Default 0.3.
    #[serde(default = "near")]
    pub min_range_m: f64,
}

fn threshold() -> f64 {
    25.0
}
fn near() -> f64 {
    0.3
}

pub struct Profile {
    c: ProfileConfig,
}

/// The first echo of a beam: the first bin (from `from`) whose three-bin mean reaches both
/// `threshold` and half the strongest three-bin mean, then the strongest bin of that echo
/// (until the mean falls below the level again): the beam's axis, not its near edge.
pub fn first_echo(bins: &[f32], from: usize, threshold: f64) -> Option<usize> {
    if bins.len() < from + 3 {
        return None;
    }
    let mean: Vec<f64> = bins[from..]
        .windows(3)
        .map(|w| w.iter().map(|&v| v as f64).sum::<f64>() / 3.0)
        .collect();
    let peak = mean.iter().copied().fold(0.0, f64::max);
    let level = threshold.max(peak / 2.0);
    let start = mean.iter().position(|&m| m >= level)?;
    let end = (start..mean.len())
        .find(|&k| mean[k] < level)
        .unwrap_or(mean.len());
    (start..end)
        .max_by(|&a, &b| mean[a].total_cmp(&mean[b]).then(b.cmp(&a)))
        .map(|k| k + 1 + from)
}

impl Map for Profile {
    const NAME: &'static str = "ps.profile";
    const SUMMARY: &'static str =
        "Range of each profiling-sonar beam's echo and its point in the vertical plane";
    type Config = ProfileConfig;
    type In = ProfileBeam;
    type Out = Cloud;
    const INPUT: In<ProfileBeam> = In::new("profiles", "profiling-sonar beams with navigation");
    const OUTPUT: Out<Cloud> = Out::new("points", "one point per beam with an echo");

    fn new(c: ProfileConfig, _: &BuildContext) -> Result<Self, ConfigError> {
        check::non_negative("threshold", c.threshold)?;
        check::non_negative("min_range_m", c.min_range_m)?;
        Ok(Profile { c })
    }

    /// A beam with no echo sends nothing (counted as discarded).
    fn map(&mut self, b: &ProfileBeam) -> Result<Option<Cloud>, OpError> {
        if b.bin_m.is_nan() || b.bin_m <= 0.0 {
            return Err(OpError::new(format!(
                "ps.profile: a beam's bin size is {} m",
                b.bin_m
            )));
        }
        let from = (self.c.min_range_m / b.bin_m).ceil() as usize;
        let Some(k) = first_echo(&b.bins, from, self.c.threshold) else {
            return Ok(None);
        };
        let r = (k as f64 + 0.5) * b.bin_m;
        let (s, c) = b.angle_deg.to_radians().sin_cos();
        let altitude = b.nav.altitude_m.ok_or_else(|| {
            OpError::new("ps.profile needs the altitude in the beams' navigation")
        })?;
        Ok(Some(Cloud {
            time: b.time,
            points: vec![CloudPoint {
                p: place(&b.nav, altitude, [r * c, 0.0, -r * s]),
                source: PointSource::Ps,
                object: false,
            }],
            predicted_slope_deg: None,
            vehicle_x_m: b.nav.north_m,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sonarflow_runtime::BuildContext;

    #[test]
    fn the_first_echo_is_taken_at_its_peak() {
        let mut bins = vec![2.0f32; 100];
        for v in &mut bins[40..45] {
            *v = 80.0;
        }
        for v in &mut bins[60..70] {
            *v = 200.0;
        }
        (bins[63], bins[64], bins[65]) = (230.0, 260.0, 230.0);
        // The first echo reaching half of the strongest (the block at 60), at its peak.
        assert_eq!(first_echo(&bins, 0, 25.0), Some(64));
        assert_eq!(first_echo(&[1.0; 50], 0, 25.0), None);
        assert_eq!(first_echo(&bins, 99, 25.0), None);
    }

    fn map<M: Map>() -> M {
        let c: M::Config = serde_json::from_str("{}").unwrap();
        M::new(c, &BuildContext::new("test", ".")).unwrap()
    }

    /// A simulated frame with no object in view: every beam gives a seabed point, on the
    /// seabed (z ≈ 0) where the beam's lower boundary meets it (r_emin ahead); a frame with
    /// the cylinder's top in the front area gives points at its height.
    #[test]
    fn simulated_frames_give_seabed_and_object_points() {
        use crate::sim::fls_ps::FlsPsSim;
        use crate::sources::sim_fls_ps::SimFlsPs;
        let sim = FlsPsSim::tank(2, 3).unwrap();
        let src = SimFlsPs::on(sim.clone());
        let (mut areas, mut edges) = (map::<Areas>(), map::<Edges>());
        let a = areas.map(&src.fls_ping(0)).unwrap().unwrap();
        assert!((a.r_emin_m - 2.61 / 37f64.to_radians().sin()).abs() < 1e-9);
        let c = edges.map(&a).unwrap().unwrap();
        // Speckle leaves some beams without a rise of `min_rise` at the edge.
        assert!(c.points.len() > 60, "{} points", c.points.len());
        let ahead = a.r_emin_m * 37f64.to_radians().cos();
        for p in &c.points {
            // Within 3 cm near the track; eq. 15's depression (−sin e for every azimuth, where
            // the array's cone has −cos ζ sin e) puts the fan's edges a few cm low.
            let tol = if p.p[1].abs() < 0.3 { 0.03 } else { 0.08 };
            assert!(!p.object && p.p[2].abs() < tol, "{p:?}");
            assert!((p.p[0] - sim.x_start_m - ahead).abs() < 0.15, "{p:?}");
        }
        // The cylinder (0.5 m high at x = 8.5) 3.3 m ahead: its top is nearer than r_emin.
        let k = ((8.35 - 3.3 - sim.x_start_m) / sim.speed_m_s * sim.rate_hz) as usize;
        let c = edges
            .map(&areas.map(&src.fls_ping(k)).unwrap().unwrap())
            .unwrap()
            .unwrap();
        let top = c
            .points
            .iter()
            .filter(|p| p.object)
            .map(|p| p.p[2])
            .fold(0.0, f64::max);
        assert!(top > 0.2 && top < 0.53, "highest object point {top} m");
    }

    #[test]
    fn a_malformed_image_is_skipped_and_counted() {
        use crate::sim::fls_ps::FlsPsSim;
        use crate::sources::sim_fls_ps::SimFlsPs;
        let mut img = SimFlsPs::on(FlsPsSim::tank(1, 1).unwrap()).fls_ping(0);
        img.intensity.truncate(100);
        let mut areas = map::<Areas>();
        assert_eq!(areas.map(&img).unwrap(), None);
        img.intensity.clear();
        img.n_ranges = 0;
        img.range_resolution_m = f64::NAN;
        assert_eq!(areas.map(&img).unwrap(), None);
        assert_eq!(areas.malformed, 2);
    }

    #[test]
    fn points_are_turned_by_the_heading() {
        let mut nav = NavState::at(sonarflow_runtime::Timestamp(0), 0.0, 0.0, 10.0, 5.0);
        nav.heading_deg = Some(90.0);
        let p = place(&nav, 2.0, [1.0, 0.5, -0.5]);
        assert!((p[0] - 9.5).abs() < 1e-12 && (p[1] - 6.0).abs() < 1e-12 && p[2] == 1.5);
    }
}

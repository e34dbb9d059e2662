//! A physically grounded side-scan simulator with ground truth.
//!
//! For each ping and side, the seabed is sampled along the across-track ground line at a
//! fraction of a bin. Each sample is lit only if nothing nearer rises above its line of sight
//! (ray casting: its depression angle from the transducer must not exceed the smallest
//! depression angle met so far, else it lies in a shadow). A lit sample returns Lambertian
//! backscatter `μ cos²(incidence)` with the incidence measured from the local seabed normal (so
//! faces turned to the sonar echo brightly), weighted by the vertical beam pattern around the
//! mounting angle (corrected for roll, sign flipped for port), and attenuated by two-way
//! spherical spreading and absorption, of which the sonar's time-varied gain gives back
//! `tvg_spreading_db` log r and the absorption. Samples add up per slant-range bin; the bin's
//! amplitude carries Rayleigh speckle, plus a Rayleigh noise floor. Bins before the first
//! bottom return see only the water column (noise): the blind zone.
//!
//! Defaults follow the sonar of the side-scan landmark paper (*Side-scan sonar based landmark detection for underwater vehicles*): a
//! Deep Vision class system at 640 kHz, 30 m range in 1000 bins per side, about 12 pings per
//! second, a vertical opening of 60° and a mounting angle of 25° (as in the authors' code),
//! and a 1° horizontal opening.

pub mod reference;

use super::path::{Path, PathConfig};
use super::seabed::{random_objects, Seabed, SeabedConfig, SeabedObject};
use crate::geo::LocalFrame;
use crate::msg::{
    Landmark, LandmarkClass, LandmarkList, NavState, SampleFormat, SidescanGeometry, SidescanPing,
};
use crate::rng::Rng;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{check, ConfigError, Timestamp};
use std::sync::Arc;

/// The sonar.
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SonarConfig {
    /// Nominal frequency, Hz. Default 640000.
    pub frequency_hz: f64,
    /// Slant range, metres. Default 30.
    pub range_m: f64,
    /// Bins per side. Default 1000.
    pub bins: usize,
    /// Pings per second. Default 12.
    pub ping_rate_hz: f64,
    /// Vertical opening α_v, degrees. Default 60.
    pub vertical_opening_deg: f64,
    /// Mounting angle β of the acoustic axis below the body y-axis, degrees. Default 25.
    pub mounting_angle_deg: f64,
    /// Horizontal opening α_h, degrees. Default 1.
    pub horizontal_opening_deg: f64,
    /// Sound speed, m/s. Default 1500.
    pub sound_speed_m_s: f64,
    /// Absorption, dB/km (one way). Default 190 (seawater near 640 kHz).
    pub absorption_db_per_km: f64,
    /// Spreading the time-varied gain compensates, dB per decade of range (two-way spherical
    /// spreading is 40). Default 30.
    pub tvg_spreading_db: f64,
    /// Amplitude scale of the output (16-bit counts). Default 6000.
    pub gain: f64,
    /// Noise floor, as a fraction of `gain`. Default 0.01.
    pub noise: f64,
    /// Independent looks averaged into each bin (pulse samples decimated to one bin): the
    /// speckle contrast of a bin's amplitude falls as 0.52/√looks. Default 16.
    pub looks: u32,
}

impl Default for SonarConfig {
    fn default() -> Self {
        SonarConfig {
            frequency_hz: 640e3,
            range_m: 30.0,
            bins: 1000,
            ping_rate_hz: 12.0,
            vertical_opening_deg: 60.0,
            mounting_angle_deg: 25.0,
            horizontal_opening_deg: 1.0,
            sound_speed_m_s: 1500.0,
            absorption_db_per_km: 190.0,
            tvg_spreading_db: 30.0,
            gain: 6000.0,
            noise: 0.01,
            looks: 16,
        }
    }
}

/// The vehicle and its attitude perturbations (sinusoids plus white noise).
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleConfig {
    /// Speed over ground, m/s. Default 1.5.
    pub speed_m_s: f64,
    /// Altitude above the (object-free) seabed, metres. Default 10.
    pub altitude_m: f64,
    /// Roll amplitude, degrees. Default 2.
    pub roll_amplitude_deg: f64,
    /// Roll period, seconds. Default 7.
    pub roll_period_s: f64,
    /// Pitch amplitude, degrees. Default 1.
    pub pitch_amplitude_deg: f64,
    /// Pitch period, seconds. Default 11.
    pub pitch_period_s: f64,
    /// Yaw amplitude, degrees. Default 1.5.
    pub yaw_amplitude_deg: f64,
    /// Yaw period, seconds. Default 13.
    pub yaw_period_s: f64,
    /// White attitude noise, degrees (1σ). Default 0.05.
    pub attitude_noise_deg: f64,
}

impl Default for VehicleConfig {
    fn default() -> Self {
        VehicleConfig {
            speed_m_s: 1.5,
            altitude_m: 10.0,
            roll_amplitude_deg: 2.0,
            roll_period_s: 7.0,
            pitch_amplitude_deg: 1.0,
            pitch_period_s: 11.0,
            yaw_amplitude_deg: 1.5,
            yaw_period_s: 13.0,
            attitude_noise_deg: 0.05,
        }
    }
}

/// Dead-reckoning errors of the noisy navigation output.
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct DeadReckoningConfig {
    /// Constant heading bias, degrees. Default 1.
    pub heading_bias_deg: f64,
    /// Heading random walk, degrees per √s. Default 0.05.
    pub heading_walk_deg_per_sqrt_s: f64,
    /// Speed scale error (fraction). Default 0.02.
    pub speed_scale_error: f64,
    /// White speed noise, m/s (1σ per ping). Default 0.02.
    pub speed_noise_m_s: f64,
}

impl Default for DeadReckoningConfig {
    fn default() -> Self {
        DeadReckoningConfig {
            heading_bias_deg: 1.0,
            heading_walk_deg_per_sqrt_s: 0.05,
            speed_scale_error: 0.02,
            speed_noise_m_s: 0.02,
        }
    }
}

/// Objects on the seabed: listed, or placed at random.
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ObjectsConfig {
    /// Objects placed at random within the swaths. Default 24.
    pub count: usize,
    /// Instead of `count`: objects per 1000 m² of swept seabed (both swaths along the path).
    pub density_per_1000_m2: Option<f64>,
    /// Fraction of random objects that are lowered (holes). Default 0.25.
    pub lowered_fraction: f64,
    /// Objects at given places (in addition to the random ones).
    pub list: Vec<SeabedObject>,
    /// Random objects lie at least this many times the sum of their radii apart, centre to
    /// centre. Default 4 (shadows of two objects do not merge); 1.5 puts pairs close enough
    /// that their echoes and shadows touch.
    pub gap_factor: f64,
}

impl Default for ObjectsConfig {
    fn default() -> Self {
        ObjectsConfig {
            count: 24,
            density_per_1000_m2: None,
            lowered_fraction: 0.25,
            list: Vec::new(),
            gap_factor: 4.0,
        }
    }
}

/// Everything the simulator takes.
#[derive(Clone, Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Random seed: the same seed gives the same pings, bit for bit. Default 0.
    pub seed: u64,
    /// Sensor time of the first ping, seconds since the Unix epoch. Default 1717243200
    /// (2024-06-01T12:00:00Z).
    pub start_time_s: Option<f64>,
    /// Stop after this much sensor time, seconds. Default: the whole path.
    pub duration_s: Option<f64>,
    /// Latitude of the local frame's origin, degrees north. Default 63.44.
    pub origin_lat_deg: Option<f64>,
    /// Longitude of the local frame's origin, degrees east. Default 10.40.
    pub origin_lon_deg: Option<f64>,
    pub sonar: SonarConfig,
    pub vehicle: VehicleConfig,
    pub seabed: SeabedConfig,
    /// The vehicle's path: `{ kind = "lawnmower", lines, line_length_m, line_spacing_m }` or
    /// `{ kind = "waypoints", points = [[north_m, east_m], ...] }`. Default a lawnmower.
    pub path: PathConfig,
    pub objects: ObjectsConfig,
    pub dead_reckoning: DeadReckoningConfig,
    /// Navigation attached to each ping: "true" (default) or "dead_reckoning".
    pub ping_nav: PingNav,
}

/// Which navigation the pings carry.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PingNav {
    #[default]
    True,
    DeadReckoning,
}

/// One simulated ping with the true and the dead-reckoned navigation.
pub struct SimPing {
    pub ping: SidescanPing,
    pub truth: NavState,
    pub dead_reckoning: NavState,
}

/// Every numeric parameter finite and within its range, each refused by its key.
fn check_config(cfg: &SimConfig) -> Result<(), ConfigError> {
    let s = &cfg.sonar;
    check::positive("sonar.range_m", s.range_m)?;
    check::count_in("sonar.bins", s.bins, 1, 100_000)?;
    check::positive("sonar.ping_rate_hz", s.ping_rate_hz)?;
    check::in_open_range(
        "sonar.vertical_opening_deg",
        s.vertical_opening_deg,
        0.0,
        180.0,
    )?;
    check::positive("vehicle.speed_m_s", cfg.vehicle.speed_m_s)?;
    check::positive("vehicle.altitude_m", cfg.vehicle.altitude_m)?;
    if cfg.vehicle.altitude_m >= s.range_m {
        return Err(ConfigError::key(
            "vehicle.altitude_m",
            format!(
                "altitude {} m leaves no seabed within the {} m range",
                cfg.vehicle.altitude_m, s.range_m
            ),
        ));
    }
    check::count_in("objects.count", cfg.objects.count, 0, 100_000)?;
    if let Some(d) = cfg.objects.density_per_1000_m2 {
        check::in_range("objects.density_per_1000_m2", d, 0.0, 100.0)?;
    }
    check::in_range("objects.gap_factor", cfg.objects.gap_factor, 1.0, 100.0)?;
    check::in_range(
        "objects.lowered_fraction",
        cfg.objects.lowered_fraction,
        0.0,
        1.0,
    )?;
    check::count_in("sonar.looks", cfg.sonar.looks, 1, 1024)?;
    for (key, v) in [
        ("sonar.frequency_hz", s.frequency_hz),
        ("sonar.sound_speed_m_s", s.sound_speed_m_s),
        ("sonar.gain", s.gain),
    ] {
        check::positive(key, v)?;
    }
    for (key, v) in [
        ("sonar.noise", s.noise),
        ("sonar.absorption_db_per_km", s.absorption_db_per_km),
        ("sonar.tvg_spreading_db", s.tvg_spreading_db),
    ] {
        check::non_negative(key, v)?;
    }
    if let Some(d) = cfg.duration_s {
        check::positive("duration_s", d)?;
    }
    let v = &cfg.vehicle;
    for (key, x) in [
        ("vehicle.roll_amplitude_deg", v.roll_amplitude_deg),
        ("vehicle.pitch_amplitude_deg", v.pitch_amplitude_deg),
        ("vehicle.yaw_amplitude_deg", v.yaw_amplitude_deg),
        ("vehicle.attitude_noise_deg", v.attitude_noise_deg),
    ] {
        check::in_range(key, x, 0.0, 45.0)?;
    }
    for (key, x) in [
        ("vehicle.roll_period_s", v.roll_period_s),
        ("vehicle.pitch_period_s", v.pitch_period_s),
        ("vehicle.yaw_period_s", v.yaw_period_s),
    ] {
        check::positive(key, x)?;
    }
    if let Some(lat) = cfg.origin_lat_deg {
        check::in_range("origin_lat_deg", lat, -90.0, 90.0)?;
    }
    if let Some(lon) = cfg.origin_lon_deg {
        check::in_range("origin_lon_deg", lon, -180.0, 360.0)?;
    }
    if let Some(t) = cfg.start_time_s {
        check::in_range("start_time_s", t, 0.0, 4.0e9)?;
    }
    check::in_range("sonar.range_m", s.range_m, 0.0, 1_000.0)?;
    Ok(())
}

/// The simulator: seabed, path and sonar, ready to produce ping `k`.
pub struct SideScanSim {
    cfg: SimConfig,
    seabed: Seabed,
    path: Path,
    frame: LocalFrame,
    start: Timestamp,
    pings: u64,
    truth: Vec<Landmark>,
    dr: DrState,
    /// The geometry every ping carries: the simulated sonar's, with the transducers at the
    /// navigation reference.
    sensor: Arc<SidescanGeometry>,
}

/// Where the transducers are at one ping: position (m), depth (m), roll and heading (rad).
#[derive(Clone, Copy)]
struct Transducer {
    n: f64,
    e: f64,
    z_t: f64,
    roll: f64,
    heading: f64,
}

/// Dead-reckoning integration state.
struct DrState {
    next: u64,
    north: f64,
    east: f64,
    walk: f64,
    rng: Rng,
}

impl SideScanSim {
    pub fn new(cfg: SimConfig) -> Result<Self, ConfigError> {
        check_config(&cfg)?;
        let s = &cfg.sonar;
        let path = Path::new(&cfg.path).map_err(|e| ConfigError::key("path", e))?;
        let frame = LocalFrame::new(
            cfg.origin_lat_deg.unwrap_or(63.44),
            cfg.origin_lon_deg.unwrap_or(10.40),
        );
        let start = Timestamp::from_secs_f64(cfg.start_time_s.unwrap_or(1_717_243_200.0));
        let mut pings = (path.length() / cfg.vehicle.speed_m_s * s.ping_rate_hz).floor() as u64 + 1;
        if let Some(d) = cfg.duration_s {
            pings = pings.min((d * s.ping_rate_hz).floor() as u64 + 1);
        }
        // Ground range of the first bottom return on flat ground, and the usable swath.
        let alt = cfg.vehicle.altitude_m;
        let steepest = (s.mounting_angle_deg + s.vertical_opening_deg / 2.0).to_radians();
        let g_min = alt / steepest.tan();
        let g_max = (s.range_m.powi(2) - alt.powi(2)).sqrt();
        let mut rng = Rng::new(cfg.seed);
        let mut objects = cfg.objects.list.clone();
        let count = match cfg.objects.density_per_1000_m2 {
            // Usable swath on both sides of the whole path.
            Some(d) => {
                (d * path.length() * 2.0 * (g_max - g_min - 7.0).max(0.0) / 1000.0).round() as usize
            }
            None => cfg.objects.count,
        };
        if count > 0 {
            // Draw along the covered part of the path so that every object is seen.
            let candidates = random_objects(
                &mut rng,
                count * 40,
                (-g_max, path_extent(&path).0 + g_max),
                (-g_max, path_extent(&path).1 + g_max),
                cfg.objects.lowered_fraction,
                cfg.objects.gap_factor,
            );
            for o in candidates {
                if objects.len() >= cfg.objects.list.len() + count {
                    break;
                }
                let d = distance_to_path(&path, o.north_m, o.east_m);
                let inside = d > g_min + 3.0 + o.radius_m && d < g_max - 4.0 - o.radius_m;
                let apart = objects.iter().all(|p: &SeabedObject| {
                    ((p.north_m - o.north_m).powi(2) + (p.east_m - o.east_m).powi(2)).sqrt()
                        > cfg.objects.gap_factor * (p.radius_m + o.radius_m)
                });
                if inside && apart {
                    objects.push(o);
                }
            }
        }
        let truth = objects
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let (lat, lon, _) = frame.to_geodetic([o.north_m, o.east_m, 0.0]);
                Landmark {
                    id: i as u64,
                    north_m: o.north_m,
                    east_m: o.east_m,
                    lat_deg: lat,
                    lon_deg: lon,
                    class: o.class,
                    height_m: o.height_m,
                    extent_m: 2.0 * o.radius_m,
                    area_m2: std::f64::consts::PI * o.radius_m * o.radius_m,
                    observing_swaths: 0,
                    score: None,
                }
            })
            .collect();
        let seabed = Seabed::new(cfg.seabed.clone(), objects, cfg.seed);
        let dr = DrState {
            next: 0,
            north: 0.0,
            east: 0.0,
            walk: 0.0,
            rng: Rng::derive(cfg.seed, u64::MAX),
        };
        let sensor = Arc::new(SidescanGeometry {
            mounting_angle_deg: cfg.sonar.mounting_angle_deg,
            vertical_opening_deg: cfg.sonar.vertical_opening_deg,
            horizontal_opening_deg: cfg.sonar.horizontal_opening_deg,
            ..SidescanGeometry::default()
        });
        Ok(SideScanSim {
            seabed,
            path,
            frame,
            start,
            pings,
            truth,
            dr,
            cfg,
            sensor,
        })
    }

    pub fn num_pings(&self) -> u64 {
        self.pings
    }

    pub fn frame(&self) -> LocalFrame {
        self.frame
    }

    pub fn seabed(&self) -> &Seabed {
        &self.seabed
    }

    /// The ground-truth landmarks (every object of the seabed).
    pub fn truth(&self) -> LandmarkList {
        LandmarkList {
            time: self.start,
            landmarks: self.truth.clone(),
            stages: None,
        }
    }

    pub fn ping_time(&self, k: u64) -> Timestamp {
        Timestamp(self.start.0 + (k as f64 * 1e9 / self.cfg.sonar.ping_rate_hz).round() as i64)
    }

    /// True pose at ping `k`: (north, east, depth, roll, pitch, heading) in metres and radians.
    fn pose(&self, k: u64) -> (f64, f64, f64, f64, f64, f64) {
        let v = &self.cfg.vehicle;
        let t = k as f64 / self.cfg.sonar.ping_rate_hz;
        let (n, e, h) = self.path.at(t * v.speed_m_s);
        let mut rng = Rng::derive(self.cfg.seed ^ 0x5EED, k);
        let wave = |amp: f64, period: f64, phase: f64| {
            amp * (std::f64::consts::TAU * t / period.max(1e-3) + phase).sin()
        };
        let noise = v.attitude_noise_deg;
        let roll = wave(v.roll_amplitude_deg, v.roll_period_s, 0.3) + noise * rng.normal();
        let pitch = wave(v.pitch_amplitude_deg, v.pitch_period_s, 1.1) + noise * rng.normal();
        let yaw = wave(v.yaw_amplitude_deg, v.yaw_period_s, 2.0) + noise * rng.normal();
        let depth = self.seabed.base_depth(n, e) - v.altitude_m;
        (
            n,
            e,
            depth,
            roll.to_radians(),
            pitch.to_radians(),
            h + yaw.to_radians(),
        )
    }

    /// One side of a ping: amplitudes of `bins` slant-range bins.
    fn side(&self, pose: &Transducer, starboard: bool, rng: &mut Rng) -> Vec<f32> {
        let energy = self.side_energy(pose, starboard);
        self.speckle(&energy, rng)
    }

    /// The sonar's geometry for one side: (unit vector across track, axis depression, half
    /// opening), all in radians.
    fn side_geometry(&self, pose: &Transducer, starboard: bool) -> ((f64, f64), f64, f64) {
        let s = &self.cfg.sonar;
        let sign = if starboard { 1.0 } else { -1.0 };
        let dir = pose.heading + sign * std::f64::consts::FRAC_PI_2;
        // Axis depression for this side: roll tilts starboard down, port up (eq. 1's sign rule).
        let axis = s.mounting_angle_deg.to_radians() + sign * pose.roll;
        let half = (s.vertical_opening_deg / 2.0).to_radians();
        ((dir.cos(), dir.sin()), axis, half)
    }

    /// The mean backscattered energy of each slant-range bin of one side, before speckle: the
    /// seabed sampled every third of a bin along the ground line, each sample lit only if
    /// nothing nearer rises above its line of sight.
    fn side_energy(&self, pose: &Transducer, starboard: bool) -> Vec<f64> {
        let s = &self.cfg.sonar;
        let (bins, bin) = (s.bins, s.range_m / s.bins as f64);
        let ((un, ue), axis, half) = self.side_geometry(pose, starboard);
        let dg = bin / 3.0;
        let inv_bin = 1.0 / bin;
        // 10^((tvg − loss)/10) with the two-way loss 40 log r + 2αr and the gain
        // T log r + 2αr: the absorption cancels and r^((T − 40)/10) is left (T = 30: 1/r).
        let exponent = (s.tvg_spreading_db - 40.0) / 10.0;
        let mut energy = vec![0.0f64; bins];
        let mut patches = super::seabed::PatchCache::default();
        let mut cell = super::seabed::CellCache::default();
        let mut depression = Depression::default();
        let inv_half = 1.0 / half;
        // The lowest line of sight so far, as the (dz, g) of its sample: none yet.
        let (mut min_dz, mut min_g) = (1.0, 0.0);
        let mut g = dg * 0.5;
        loop {
            let (pn, pe) = (pose.n + g * un, pose.e + g * ue);
            let (z, dzn, dze) = self.seabed.depth_and_slope(pn, pe, &mut cell);
            let dz = z - pose.z_t;
            let r = (g * g + dz * dz).sqrt();
            if r >= s.range_m {
                break;
            }
            // The depression angle atan(dz/g) (g > 0): lit when no nearer sample rose above the
            // line of sight, its tangent dz/g compared by cross-multiplying (atan is
            // monotonic, and g > 0).
            let angle = depression.next(dz, g);
            if dz * min_g <= min_dz * g {
                (min_dz, min_g) = (dz, g);
                // Lambertian backscatter μ cos²(incidence), the incidence from the local normal
                // (north, east, up) of the depth gradient and the unit vector to the sonar
                // (−g·u/r, dz/r).
                let nrm = (dzn * dzn + dze * dze + 1.0).sqrt();
                let inv_rn = 1.0 / (r * nrm);
                let inv_r = inv_rn * nrm;
                let cos_inc = ((dz - g * (dzn * un + dze * ue)) * inv_rn).max(0.0);
                let backscatter =
                    self.seabed.reflectivity_cached(pn, pe, &mut patches) * cos_inc * cos_inc;
                // Two-way vertical beam pattern: half power at the edges of the opening,
                // side lobes about 35 dB down towards nadir.
                let off = (angle - axis) * inv_half;
                let beam = 1.0 / (1.0 + off.powi(12)) + 3e-4;
                let gain = if exponent == -1.0 {
                    inv_r
                } else {
                    r.powf(exponent)
                };
                let k = ((r * inv_bin) as usize).min(bins - 1);
                energy[k] += backscatter * beam * dg * gain;
            }
            g += dg;
        }
        energy
    }

    /// Amplitudes from energies: multi-look speckle (the mean of `looks` exponential
    /// intensities) and a Rayleigh noise floor, in 16-bit counts.
    fn speckle(&self, energy: &[f64], rng: &mut Rng) -> Vec<f32> {
        let s = &self.cfg.sonar;
        let bin = s.range_m / s.bins as f64;
        // Reference level: a flat, unit-reflectivity seabed at 10 m gives about `gain`.
        let norm = 10f64.powf(s.tvg_spreading_db.mul_add(1.0, -40.0) / 10.0);
        let looks = s.looks.max(1);
        let (inv_looks, inv_level) = (1.0 / looks as f64, 1.0 / (bin * norm));
        energy
            .iter()
            .map(|&en| {
                // The sum of the looks' intensities −ln(1 − u) as the logarithm of their
                // product, one logarithm per 16 looks (a product of 16 factors in (0, 1] stays
                // above 2⁻⁸⁴⁸, far from underflow), in four partial products that multiply
                // side by side. The same uniforms as one logarithm each.
                let (mut sum, mut left) = (0.0, looks);
                while left > 0 {
                    let m = left.min(16);
                    let (mut p0, mut p1, mut p2, mut p3) = (1.0f64, 1.0f64, 1.0f64, 1.0f64);
                    for _ in 0..m / 4 {
                        p0 *= 1.0 - rng.uniform();
                        p1 *= 1.0 - rng.uniform();
                        p2 *= 1.0 - rng.uniform();
                        p3 *= 1.0 - rng.uniform();
                    }
                    for _ in 0..m % 4 {
                        p0 *= 1.0 - rng.uniform();
                    }
                    sum -= (p0 * p1 * (p2 * p3)).ln();
                    left -= m;
                }
                let speckle = (sum * inv_looks).sqrt();
                let a = (en * inv_level).sqrt() * speckle + s.noise * rng.rayleigh();
                round_count(s.gain * a)
            })
            .collect()
    }

    /// Ping `k` (pings must be asked for in order for the dead reckoning to integrate).
    pub fn ping(&mut self, k: u64) -> SimPing {
        self.ping_with(k, |sim, pose, starboard, rng| {
            sim.side(pose, starboard, rng)
        })
    }

    /// Where the transducers are at ping `k`: pitch moves the swath along track.
    fn transducer(&self, k: u64) -> Transducer {
        let (n, e, z_t, roll, pitch, heading) = self.pose(k);
        let shift = self.cfg.vehicle.altitude_m * pitch.tan();
        Transducer {
            n: n + shift * heading.cos(),
            e: e + shift * heading.sin(),
            z_t,
            roll,
            heading,
        }
    }

    /// Ping `k` with `side` making each side's amplitudes (port first, then starboard, from one
    /// generator).
    fn ping_with(
        &mut self,
        k: u64,
        side: impl Fn(&Self, &Transducer, bool, &mut Rng) -> Vec<f32>,
    ) -> SimPing {
        let (n, e, z_t, roll, pitch, heading) = self.pose(k);
        let alt = self.cfg.vehicle.altitude_m;
        let mut rng = Rng::derive(self.cfg.seed, k);
        let pose = self.transducer(k);
        let port = side(self, &pose, false, &mut rng);
        let starboard = side(self, &pose, true, &mut rng);
        let time = self.ping_time(k);
        let speed = self.cfg.vehicle.speed_m_s;
        let frame = self.frame;
        let mk = move |north: f64, east: f64, heading: f64| {
            let (lat, lon, _) = frame.to_geodetic([north, east, 0.0]);
            let mut s = NavState::at(time, lat, lon, north, east);
            s.depth_m = Some(z_t);
            s.altitude_m = Some(alt);
            s.roll_deg = Some(roll.to_degrees());
            s.pitch_deg = Some(pitch.to_degrees());
            s.heading_deg = Some(heading.to_degrees().rem_euclid(360.0));
            s.speed_m_s = Some(speed);
            s
        };
        let truth = mk(n, e, heading);
        let dead_reckoning = self.dead_reckon(k, n, e, heading, &mk);
        let attached = match self.cfg.ping_nav {
            PingNav::True => truth.clone(),
            PingNav::DeadReckoning => dead_reckoning.clone(),
        };
        let s = &self.cfg.sonar;
        let ping = SidescanPing {
            time,
            ping_number: k,
            port,
            starboard,
            bin_size_m: s.range_m / s.bins as f64,
            range_m: s.range_m,
            sample_format: SampleFormat::U16,
            frequency_hz: s.frequency_hz,
            sound_speed_m_s: s.sound_speed_m_s,
            nav: Some(attached),
            sensor: self.sensor.clone(),
        };
        SimPing {
            ping,
            truth,
            dead_reckoning,
        }
    }

    fn dead_reckon(
        &mut self,
        k: u64,
        n: f64,
        e: f64,
        heading: f64,
        mk: &dyn Fn(f64, f64, f64) -> NavState,
    ) -> NavState {
        let d = &self.cfg.dead_reckoning;
        let dt = 1.0 / self.cfg.sonar.ping_rate_hz;
        if k == 0 || self.dr.next != k {
            // Start (or restart) at the true position.
            self.dr.north = n;
            self.dr.east = e;
            self.dr.walk = 0.0;
        } else {
            self.dr.walk +=
                d.heading_walk_deg_per_sqrt_s.to_radians() * dt.sqrt() * self.dr.rng.normal();
            let h = heading + d.heading_bias_deg.to_radians() + self.dr.walk;
            let v = self.cfg.vehicle.speed_m_s * (1.0 + d.speed_scale_error)
                + d.speed_noise_m_s * self.dr.rng.normal();
            self.dr.north += v * dt * h.cos();
            self.dr.east += v * dt * h.sin();
        }
        self.dr.next = k + 1;
        let h = heading + d.heading_bias_deg.to_radians() + self.dr.walk;
        mk(self.dr.north, self.dr.east, h)
    }
}

/// The depression angles atan(dz/g) of consecutive samples along a swath, without an arctangent
/// per sample: from the previous sample's (dz′, g′, a′) by tan(a − a′) = (dz g′ − dz′ g) /
/// (g g′ + dz dz′), whose arctangent is taken by its series u − u³/3 + u⁵/5 while |u| < 10⁻³
/// (the next term, u⁷/7, is below 10⁻²¹); exactly (`atan2`) after a jump (an object's face)
/// and every 64th sample, so rounding does not accumulate.
#[derive(Default)]
struct Depression {
    last: Option<(f64, f64, f64)>,
    since_exact: u32,
}

impl Depression {
    #[inline]
    fn next(&mut self, dz: f64, g: f64) -> f64 {
        if let Some((dz0, g0, a0)) = self.last {
            let u = (dz * g0 - dz0 * g) / (g * g0 + dz * dz0);
            if u.abs() < 1e-3 && self.since_exact < 64 {
                let u2 = u * u;
                let a = a0 + u * (1.0 - u2 * (1.0 / 3.0 - u2 * 0.2));
                self.last = Some((dz, g, a));
                self.since_exact += 1;
                return a;
            }
        }
        let a = dz.atan2(g);
        self.last = Some((dz, g, a));
        self.since_exact = 0;
        a
    }
}

/// `x.round().clamp(0, 65535)` (round half away from zero) without the library call of
/// `f64::round`: the same count for every x.
#[inline]
fn round_count(x: f64) -> f32 {
    let x = x.clamp(0.0, 65535.0);
    let t = (x as u32) as f64;
    (if x - t >= 0.5 { t + 1.0 } else { t }) as f32
}

fn path_extent(path: &Path) -> (f64, f64) {
    let mut max = (0.0f64, 0.0f64);
    let mut s = 0.0;
    while s <= path.length() {
        let (n, e, _) = path.at(s);
        max = (max.0.max(n), max.1.max(e));
        s += 1.0;
    }
    max
}

/// Across-track distance from a point to the straight parts of the path: only where a swath
/// (perpendicular to the track) passes through the point, so objects beyond the ends of the
/// lines, which no swath sees, are out (sampled every 0.25 m).
fn distance_to_path(path: &Path, n: f64, e: f64) -> f64 {
    let mut best = f64::INFINITY;
    let mut s = 0.0;
    let mut prev_h = None;
    while s <= path.length() {
        let (pn, pe, h) = path.at(s);
        // Skip turns: swaths recorded while turning are not used to place objects.
        let straight = prev_h.is_none_or(|p: f64| ((h - p).abs() % std::f64::consts::TAU) < 1e-6);
        prev_h = Some(h);
        let (dn, de) = (n - pn, e - pe);
        let along = dn * h.cos() + de * h.sin();
        if straight && along.abs() < 0.25 {
            best = best.min((dn * h.sin() - de * h.cos()).abs());
        }
        s += 0.25;
    }
    best
}

/// Class names for messages and files.
pub fn class_name(c: LandmarkClass) -> &'static str {
    match c {
        LandmarkClass::Elevated => "elevated",
        LandmarkClass::Lowered => "lowered",
    }
}

//! The FLS + profiling sonar tank (after the indoor tank test of *Sensor fusion of two sonar
//! devices for underwater 3D mapping with an AUV*, Section 4): a flat seabed with the paper's
//! objects, an AUV on a straight line at constant altitude, a DIDSON-class forward-looking
//! sonar and a profiling sonar on its side, both at 10 Hz, with the three sonar set-ups of
//! Table 3. Deterministic for a seed.
//!
//! How the echoes are made (and what is left out):
//! - Each FLS beam is a fan of rays: `elevation_samples` depressions spread (stratified, with
//!   a seeded jitter) over the vertical opening s about the tilt t, at the beam's azimuth ζ.
//!   A ray of a linear array steered by ζ lies on a cone about the array's axis, so its
//!   direction is (cos ζ cos e, sin ζ, −cos ζ sin e); eq. 15 of the paper approximates the
//!   depression component as −sin e, which is what `fls.edges` uses (a 3 % height difference
//!   at the fan's edges, nothing on the track line where the objects are).
//! - A ray's first hit (seabed or object, [`Shape::hit`]) adds ρ cos² θ to its range bin (θ:
//!   the incidence angle, ρ: the material's backscatter). The elevation beam pattern is flat
//!   inside the opening and zero outside; spreading and absorption are taken as compensated
//!   by the sonar's time-varied gain. No multipath, no tank walls.
//! - Speckle: each bin's intensity is multiplied by the mean of `looks` unit exponential
//!   draws; a noise floor is added; the result is quantised to 8 bits as the DIDSON's images.
//! - The profiling sonar: per step, rays over its 1.8° opening in the scanning plane (a
//!   Gaussian pattern of that -3 dB width) and its 20° across it, binned in range the same way. It steps 1.2° at 10 Hz back and forth over
//!   its sector, centred on the FLS's tilt (the paper gives the sector, not its centre).
//! - Navigation is exact (the paper's short tank runs with DVL and gyroscope; drift is not
//!   the subject here), the vehicle keeps its altitude and a level attitude.
//!
//! Object sizes: the paper's Fig. 17 prints them in the image, not the text; the sizes here
//! are ours and stated in [`tank`]. The objects stand on the track line, 2.5 m apart.

use crate::msg::{ObjectTruth, Shape};
use crate::rng::Rng;

/// One of the paper's three experiments (Table 3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setup {
    pub experiment: u32,
    /// FLS tilt, degrees below the horizontal.
    pub tilt_deg: f64,
    /// FLS vertical opening, degrees (14°, 3° with the concentrator).
    pub spread_deg: f64,
    /// PS sector, degrees.
    pub ps_sector_deg: f64,
}

impl Setup {
    /// Table 3's experiments 1-3; None for another number.
    pub fn table_3(experiment: u32) -> Option<Setup> {
        let (tilt_deg, spread_deg, ps_sector_deg) = match experiment {
            1 => (45.0, 14.0, 45.0),
            2 => (30.0, 14.0, 60.0),
            3 => (40.0, 3.0, 60.0),
            _ => return None,
        };
        Some(Setup {
            experiment,
            tilt_deg,
            spread_deg,
            ps_sector_deg,
        })
    }
}

/// An object with its backscatter.
#[derive(Clone, Debug)]
pub struct Object {
    pub truth: ObjectTruth,
    pub reflectivity: f64,
}

/// The tank's objects for an experiment: 1 has the brick, the cylinder and the basket; 2 and 3
/// add the tilted panel and the spherical container. Our sizes (the paper's Fig. 17 is not
/// readable in the text): a concrete block 0.19 × 0.39 × 0.19 m (along, across, high), an
/// aluminium cylinder 0.3 m across and 0.5 m high, a plastic basket 0.35 × 0.5 × 0.3 m (as a
/// closed box), a wood panel 0.6 m long up its slope, 0.6 m wide at the foot and 0.3 m at the
/// top, leaning at 35° on a vertical back, and a spherical container 0.4 m across.
pub fn tank(experiment: u32) -> Vec<Object> {
    let x = |k: usize| 6.0 + 2.5 * k as f64;
    let mut objects = vec![
        object(
            "brick",
            Shape::Block {
                centre: [x(0), 0.0],
                size_m: [0.19, 0.39, 0.19],
            },
            0.6,
        ),
        object(
            "cylinder",
            Shape::Cylinder {
                centre: [x(1), 0.0],
                radius_m: 0.15,
                height_m: 0.5,
            },
            0.9,
        ),
        object(
            "basket",
            Shape::Block {
                centre: [x(2), 0.0],
                size_m: [0.35, 0.5, 0.3],
            },
            0.5,
        ),
    ];
    if experiment >= 2 {
        objects.push(object(
            "wood panel",
            Shape::Ramp {
                front_x: x(3) - 0.25,
                centre_y: 0.0,
                bottom_width_m: 0.6,
                top_width_m: 0.3,
                length_m: 0.6,
                tilt_deg: 35.0,
            },
            0.5,
        ));
        objects.push(object(
            "spherical container",
            Shape::Sphere {
                centre: [x(4), 0.0],
                radius_m: 0.2,
            },
            0.6,
        ));
    }
    objects
}

/// An object with the sizes the errors are measured against. The depth d of eq. 37 is the
/// flat top's length along the track behind the front face (none for the panel, whose slope
/// is its top); the cylinder's and the sphere's front is taken as upright (their profile's
/// chord from the foot to the top is vertical).
fn object(name: &str, shape: Shape, reflectivity: f64) -> Object {
    let b = shape.bounds();
    let (depth_m, slope_deg) = match shape {
        Shape::Ramp { tilt_deg, .. } => (0.0, tilt_deg),
        _ => (b[1] - b[0], 90.0),
    };
    Object {
        truth: ObjectTruth {
            name: name.into(),
            shape,
            height_m: b[4],
            width_m: b[3] - b[2],
            depth_m,
            slope_deg,
        },
        reflectivity,
    }
}

/// The forward-looking sonar: DIDSON-class, 96 beams over 29°, 512 rows.
#[derive(Clone, Debug)]
pub struct Fls {
    pub beams: usize,
    pub fov_deg: f64,
    pub rows: usize,
    /// Window start and length, metres (Table 3: 0.42 and 5).
    pub start_m: f64,
    pub window_m: f64,
    pub elevation_samples: usize,
}

impl Default for Fls {
    fn default() -> Self {
        Fls {
            beams: 96,
            fov_deg: 29.0,
            rows: 512,
            start_m: 0.42,
            window_m: 5.0,
            elevation_samples: 256,
        }
    }
}

impl Fls {
    /// Beam j's azimuth, degrees (negative to port).
    pub fn bearing_deg(&self, j: usize) -> f64 {
        -self.fov_deg / 2.0 + (j as f64 + 0.5) * self.fov_deg / self.beams as f64
    }

    pub fn resolution_m(&self) -> f64 {
        self.window_m / self.rows as f64
    }
}

/// The profiling sonar: 1.8° × 20°, 10 m, 1.2° steps.
#[derive(Clone, Debug)]
pub struct Ps {
    pub range_m: f64,
    pub bin_m: f64,
    pub step_deg: f64,
    pub beam_deg: f64,
    pub across_deg: f64,
}

impl Default for Ps {
    fn default() -> Self {
        Ps {
            range_m: 10.0,
            bin_m: 0.02,
            step_deg: 1.2,
            beam_deg: 1.8,
            across_deg: 20.0,
        }
    }
}

/// The whole simulation: scene, track, sonars.
#[derive(Clone, Debug)]
pub struct FlsPsSim {
    pub setup: Setup,
    pub objects: Vec<Object>,
    pub fls: Fls,
    pub ps: Ps,
    pub altitude_m: f64,
    pub speed_m_s: f64,
    pub x_start_m: f64,
    pub x_end_m: f64,
    pub rate_hz: f64,
    pub seabed_reflectivity: f64,
    pub looks: u32,
    /// Mean of the additive noise floor, 8-bit levels.
    pub noise: f64,
    /// The 8-bit level of the flat seabed.
    pub seabed_level: f64,
    pub seed: u64,
}

impl FlsPsSim {
    /// The tank of an experiment (1-3) with the paper's 2.61 m altitude and 0.15 m/s.
    pub fn tank(experiment: u32, seed: u64) -> Option<FlsPsSim> {
        let setup = Setup::table_3(experiment)?;
        let objects = tank(experiment);
        let last = objects
            .iter()
            .map(|o| o.truth.shape.bounds()[1])
            .fold(0.0, f64::max);
        Some(FlsPsSim {
            setup,
            objects,
            fls: Fls::default(),
            ps: Ps::default(),
            altitude_m: 2.61,
            speed_m_s: 0.15,
            x_start_m: -1.0,
            x_end_m: last + 0.5,
            rate_hz: 10.0,
            seabed_reflectivity: 0.3,
            looks: 4,
            noise: 3.0,
            seabed_level: 60.0,
            seed,
        })
    }

    /// Pings of each sonar over the track.
    pub fn pings(&self) -> usize {
        (((self.x_end_m - self.x_start_m) / self.speed_m_s) * self.rate_hz).floor() as usize + 1
    }

    /// Time of FLS ping k, seconds from the start (the PS pings half a period later).
    pub fn time_s(&self, k: usize) -> f64 {
        k as f64 / self.rate_hz
    }

    /// The sonars' position at time `t_s`: (x, y, z above the seabed).
    pub fn position(&self, t_s: f64) -> [f64; 3] {
        [self.x_start_m + self.speed_m_s * t_s, 0.0, self.altitude_m]
    }

    /// The first hit of a ray: (range, backscatter × cos² of the incidence angle).
    pub fn cast(&self, o: [f64; 3], u: [f64; 3]) -> Option<(f64, f64)> {
        let mut best: Option<(f64, f64)> = None;
        if u[2] < 0.0 {
            let t = -o[2] / u[2];
            best = Some((t, self.seabed_reflectivity * u[2] * u[2]));
        }
        for ob in &self.objects {
            if let Some(h) = ob.truth.shape.hit(o, u) {
                if best.is_none_or(|b| h.t < b.0) {
                    let c = -(h.normal[0] * u[0] + h.normal[1] * u[1] + h.normal[2] * u[2]);
                    best = Some((h.t, ob.reflectivity * c.max(0.0).powi(2)));
                }
            }
        }
        best
    }

    /// Speckle and noise on an echo level, then 8-bit quantisation.
    fn speckle(&self, level: f64, rng: &mut Rng) -> f32 {
        let looks = self.looks.max(1);
        let m: f64 = (0..looks).map(|_| -(1.0 - rng.uniform()).ln()).sum::<f64>() / looks as f64;
        let noise = -(1.0 - rng.uniform()).ln() * self.noise;
        (level * m + noise).round().clamp(0.0, 255.0) as f32
    }

    /// FLS ping k: the image rows × beams (row-major), 8-bit levels.
    pub fn fls_image(&self, k: usize) -> Vec<f32> {
        let f = &self.fls;
        let o = self.position(self.time_s(k));
        let mut rng = Rng::derive(self.seed, 2 * k as u64);
        let (t, s) = (self.setup.tilt_deg, self.setup.spread_deg);
        let res = f.resolution_m();
        let mut acc = vec![0.0f64; f.rows * f.beams];
        let n = f.elevation_samples.max(1);
        for j in 0..f.beams {
            let (sz, cz) = f.bearing_deg(j).to_radians().sin_cos();
            for i in 0..n {
                let e = (t - s / 2.0 + (i as f64 + rng.uniform()) * s / n as f64).to_radians();
                let u = [cz * e.cos(), sz, -cz * e.sin()];
                if let Some((r, v)) = self.cast(o, u) {
                    let row = ((r - f.start_m) / res).floor();
                    if row >= 0.0 && (row as usize) < f.rows {
                        acc[row as usize * f.beams + j] += v;
                    }
                }
            }
        }
        // The gain that puts the flat seabed at `seabed_level`: a seabed bin gathers about
        // n × res / (r_emax − r_emin) rays of ρ sin² t each.
        let (lo, hi) = ((t + s / 2.0).to_radians(), (t - s / 2.0).to_radians());
        let span = self.altitude_m / hi.sin().max(1e-3) - self.altitude_m / lo.sin();
        let per_bin = n as f64 * res / span.max(res);
        let gain = self.seabed_level
            / (self.seabed_reflectivity * t.to_radians().sin().powi(2) * per_bin.max(1e-9));
        acc.iter()
            .map(|&a| self.speckle(a * gain, &mut rng))
            .collect()
    }

    /// The PS's depression at its step k: back and forth over the sector about the tilt.
    pub fn ps_angle_deg(&self, k: usize) -> f64 {
        let steps = (self.setup.ps_sector_deg / self.ps.step_deg)
            .round()
            .max(1.0) as usize;
        let period = 2 * steps;
        let i = k % period;
        let i = if i <= steps { i } else { period - i };
        self.setup.tilt_deg - self.setup.ps_sector_deg / 2.0 + i as f64 * self.ps.step_deg
    }

    /// PS ping k: its depression and the echo per range bin.
    pub fn ps_beam(&self, k: usize) -> (f64, Vec<f32>) {
        let p = &self.ps;
        let o = self.position(self.time_s(k) + 0.5 / self.rate_hz);
        let a = self.ps_angle_deg(k);
        let mut rng = Rng::derive(self.seed, 2 * k as u64 + 1);
        let bins = (p.range_m / p.bin_m).round() as usize;
        let mut acc = vec![0.0f64; bins];
        // In the scanning plane a Gaussian pattern whose -3 dB width is the 1.8° opening,
        // sampled over twice that; across it, flat over the 20°.
        let (na, nc) = (9, 41);
        let sigma = p.beam_deg / 2.355;
        let mut wsum = 0.0;
        for ia in 0..na {
            let off = 2.0 * p.beam_deg * ((ia as f64 + 0.5) / na as f64 - 0.5);
            let w = (-off * off / (2.0 * sigma * sigma)).exp();
            wsum += w;
            let e = (a + off).to_radians();
            for ic in 0..nc {
                let phi = (p.across_deg * ((ic as f64 + 0.5) / nc as f64 - 0.5)).to_radians();
                let u = [phi.cos() * e.cos(), phi.sin(), -phi.cos() * e.sin()];
                if let Some((r, v)) = self.cast(o, u) {
                    let b = (r / p.bin_m).floor();
                    if b >= 0.0 && (b as usize) < bins {
                        acc[b as usize] += v * w;
                    }
                }
            }
        }
        // The gain that puts a flat seabed's echo, about four bins deep at this depression,
        // near `seabed_level`.
        let sin_a = a.to_radians().sin().max(0.1);
        let gain =
            4.0 * self.seabed_level / (self.seabed_reflectivity * sin_a * sin_a * wsum * nc as f64);
        (
            a,
            acc.iter()
                .map(|&v| self.speckle(v * gain, &mut rng))
                .collect(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quiet(experiment: u32) -> FlsPsSim {
        let mut s = FlsPsSim::tank(experiment, 1).unwrap();
        s.looks = 64;
        s.noise = 0.0;
        s
    }

    #[test]
    fn the_seabed_appears_between_r_emin_and_r_emax() {
        let s = quiet(2);
        // Far from every object (at the start the first is 7 m ahead, past r_emax).
        let img = s.fls_image(0);
        let res = s.fls.resolution_m();
        let beam = s.fls.beams / 2;
        let r_emin = 2.61 / 37f64.to_radians().sin();
        let first = (0..s.fls.rows)
            .find(|&r| img[r * s.fls.beams + beam] > 20.0)
            .unwrap();
        let r = s.fls.start_m + first as f64 * res;
        assert!(
            (r - r_emin).abs() < 0.03,
            "seabed from {r} m, r_emin {r_emin}"
        );
        let mean: f64 = (first + 5..first + 100)
            .map(|r| img[r * s.fls.beams + beam] as f64)
            .sum::<f64>()
            / 95.0;
        // Near r_emin the incidence is steeper than at the tilt the gain is set for: brighter.
        assert!((40.0..120.0).contains(&mean), "{mean}");
        // Nothing nearer than the seabed.
        assert!((0..first - 2).all(|r| img[r * s.fls.beams + beam] == 0.0));
    }

    #[test]
    fn an_object_inside_r_emin_lights_the_front_area() {
        let s = quiet(2);
        // The cylinder (x = 8.5) 3 m ahead: its top is nearer than r_emin = 4.34 m.
        let k = ((8.5 - 3.0 - s.x_start_m) / s.speed_m_s * s.rate_hz) as usize;
        let img = s.fls_image(k);
        let beam = s.fls.beams / 2;
        let r_emin_row = ((4.34 - s.fls.start_m) / s.fls.resolution_m()) as usize;
        let lit = (0..r_emin_row - 5)
            .filter(|&r| img[r * s.fls.beams + beam] > 50.0)
            .count();
        assert!(lit > 5, "{lit} rows of highlight in the front area");
    }

    #[test]
    fn the_profiler_sees_the_seabed_and_steps_over_its_sector() {
        let s = quiet(1);
        assert_eq!(s.ps_angle_deg(0), 45.0 - 22.5);
        assert!((s.ps_angle_deg(1) - (45.0 - 22.5 + 1.2)).abs() < 1e-12);
        let steps = (45.0f64 / 1.2).round() as usize;
        assert!((s.ps_angle_deg(steps) - (45.0 - 22.5 + steps as f64 * 1.2)).abs() < 1e-9);
        assert_eq!(s.ps_angle_deg(steps + 1), s.ps_angle_deg(steps - 1));
        let (a, bins) = s.ps_beam(0);
        let first = bins.iter().position(|&v| v > 20.0).unwrap() as f64 * s.ps.bin_m;
        let want = 2.61 / a.to_radians().sin();
        assert!((first - want).abs() < 0.05, "{first} vs {want}");
        // Deterministic for a seed.
        assert_eq!(s.ps_beam(3), s.ps_beam(3));
        assert_eq!(s.fls_image(3), s.fls_image(3));
    }

    #[test]
    fn the_experiments_follow_table_3() {
        assert_eq!(tank(1).len(), 3);
        assert_eq!(tank(2).len(), 5);
        assert!(Setup::table_3(4).is_none());
        let s = FlsPsSim::tank(3, 1).unwrap();
        assert_eq!((s.setup.tilt_deg, s.setup.spread_deg), (40.0, 3.0));
        assert!(s.pings() > 1000, "{}", s.pings());
    }
}

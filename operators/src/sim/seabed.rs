//! The simulated seabed: a gently sloping plane, a reflectivity texture (sediment patches and
//! optional sand ripples), and objects: elevated (rocks, boulders) and lowered (holes).

use crate::msg::LandmarkClass;
use crate::rng::Rng;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// One object on the seabed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SeabedObject {
    pub north_m: f64,
    pub east_m: f64,
    pub class: LandmarkClass,
    /// Height above (elevated) or depth below (lowered) the seabed, metres.
    pub height_m: f64,
    /// Footprint radius, metres.
    pub radius_m: f64,
}

impl SeabedObject {
    /// Height offset (up positive) at horizontal distance `d` from the centre. A rock is a
    /// spherical cap (steep flanks, a crisp echo and shadow); a hole a parabolic bowl.
    fn relief(&self, d: f64) -> f64 {
        if d >= self.radius_m {
            return 0.0;
        }
        let q = d / self.radius_m;
        match self.class {
            LandmarkClass::Elevated => self.height_m * (1.0 - q * q).sqrt(),
            LandmarkClass::Lowered => -self.height_m * (1.0 - q * q),
        }
    }
}

/// Sand ripples: a sinusoidal relief and reflectivity along one direction.
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Ripples {
    /// Crest-to-crest distance, metres.
    pub wavelength_m: f64,
    /// Relief amplitude, metres.
    pub amplitude_m: f64,
    /// Direction the crests face (wave vector), degrees clockwise from north.
    pub direction_deg: f64,
}

/// Parameters of the seabed.
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SeabedConfig {
    /// Depth of the seabed at the origin, metres. Default 30.
    pub depth_m: f64,
    /// Depth increase per metre north (a gradient, m/m). Default 0.
    pub slope_north: f64,
    /// Depth increase per metre east (a gradient, m/m). Default 0.01.
    pub slope_east: f64,
    /// Size of sediment patches, metres. Default 12.
    pub patch_size_m: f64,
    /// Relative reflectivity variation between patches (0 = uniform). Default 0.3.
    pub patch_contrast: f64,
    /// Optional sand ripples. Default none.
    pub ripples: Option<Ripples>,
}

impl Default for SeabedConfig {
    fn default() -> Self {
        SeabedConfig {
            depth_m: 30.0,
            slope_north: 0.0,
            slope_east: 0.01,
            patch_size_m: 12.0,
            patch_contrast: 0.3,
            ripples: None,
        }
    }
}

/// The seabed, with an index of its objects.
pub struct Seabed {
    cfg: SeabedConfig,
    objects: Vec<SeabedObject>,
    bucket_m: f64,
    buckets: std::collections::HashMap<(i64, i64), Vec<usize>>,
    noise_seed: u64,
}

fn hash01(seed: u64, i: i64, j: i64) -> f64 {
    let mut r = Rng::derive(
        seed,
        (i as u64).wrapping_mul(0x9E37_79B9) ^ (j as u64).rotate_left(32),
    );
    r.uniform()
}

fn smooth(t: f64) -> f64 {
    t * t * (3.0 - 2.0 * t)
}

impl Seabed {
    pub fn new(cfg: SeabedConfig, objects: Vec<SeabedObject>, seed: u64) -> Self {
        let bucket_m = 8.0;
        let mut buckets: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
        for (k, o) in objects.iter().enumerate() {
            let r = o.radius_m;
            let (i0, i1) = (
                ((o.north_m - r) / bucket_m).floor() as i64,
                ((o.north_m + r) / bucket_m).floor() as i64,
            );
            let (j0, j1) = (
                ((o.east_m - r) / bucket_m).floor() as i64,
                ((o.east_m + r) / bucket_m).floor() as i64,
            );
            for i in i0..=i1 {
                for j in j0..=j1 {
                    buckets.entry((i, j)).or_default().push(k);
                }
            }
        }
        Seabed {
            cfg,
            objects,
            bucket_m,
            buckets,
            noise_seed: seed ^ 0xA5A5_5A5A,
        }
    }

    pub fn objects(&self) -> &[SeabedObject] {
        &self.objects
    }

    /// Depth of the plane (no objects, no ripples) at (north, east), metres, positive down.
    pub fn base_depth(&self, n: f64, e: f64) -> f64 {
        self.cfg.depth_m + self.cfg.slope_north * n + self.cfg.slope_east * e
    }

    /// Depth of the seabed surface at (north, east), metres, positive down.
    pub fn depth(&self, n: f64, e: f64) -> f64 {
        let mut z = self.base_depth(n, e);
        if let Some(r) = &self.cfg.ripples {
            let d = r.direction_deg.to_radians();
            let s = n * d.cos() + e * d.sin();
            z -= r.amplitude_m * (std::f64::consts::TAU * s / r.wavelength_m).sin();
        }
        let key = (
            (n / self.bucket_m).floor() as i64,
            (e / self.bucket_m).floor() as i64,
        );
        if let Some(list) = self.buckets.get(&key) {
            for &k in list {
                let o = &self.objects[k];
                let d = ((n - o.north_m).powi(2) + (e - o.east_m).powi(2)).sqrt();
                z -= o.relief(d);
            }
        }
        z
    }

    /// Relative reflectivity (around 1) at (north, east): value noise over sediment patches.
    pub fn reflectivity(&self, n: f64, e: f64) -> f64 {
        if self.cfg.patch_contrast <= 0.0 {
            return 1.0;
        }
        let mut v = 0.0;
        let mut amp = 1.0;
        let mut size = self.cfg.patch_size_m;
        let mut norm = 0.0;
        for octave in 0..2 {
            let (x, y) = (n / size, e / size);
            let (i, j) = (x.floor() as i64, y.floor() as i64);
            let (fx, fy) = (smooth(x - i as f64), smooth(y - j as f64));
            let s = self.noise_seed.wrapping_add(octave);
            let a = hash01(s, i, j);
            let b = hash01(s, i + 1, j);
            let c = hash01(s, i, j + 1);
            let d = hash01(s, i + 1, j + 1);
            let val = a + (b - a) * fx + (c - a) * fy + (a - b - c + d) * fx * fy;
            v += amp * (val - 0.5);
            norm += amp;
            amp *= 0.5;
            size *= 0.35;
        }
        (1.0 + 2.0 * self.cfg.patch_contrast * v / norm).max(0.05)
    }
}

/// Places `count` objects at random inside a rectangle, apart from each other.
pub fn random_objects(
    rng: &mut Rng,
    count: usize,
    north: (f64, f64),
    east: (f64, f64),
    lowered_fraction: f64,
) -> Vec<SeabedObject> {
    let mut out: Vec<SeabedObject> = Vec::with_capacity(count);
    let mut attempts = 0;
    while out.len() < count && attempts < count * 50 {
        attempts += 1;
        let lowered = rng.uniform() < lowered_fraction;
        let (class, height_m, radius_m) = if lowered {
            (
                LandmarkClass::Lowered,
                rng.range(0.4, 0.9),
                rng.range(1.0, 1.8),
            )
        } else {
            (
                LandmarkClass::Elevated,
                rng.range(0.5, 1.2),
                rng.range(0.6, 1.3),
            )
        };
        let o = SeabedObject {
            north_m: rng.range(north.0, north.1),
            east_m: rng.range(east.0, east.1),
            class,
            height_m,
            radius_m,
        };
        // Far enough apart that shadows of two objects do not merge into one.
        let clear = out.iter().all(|p| {
            ((p.north_m - o.north_m).powi(2) + (p.east_m - o.east_m).powi(2)).sqrt()
                > 4.0 * (p.radius_m + o.radius_m)
        });
        if clear {
            out.push(o);
        }
    }
    out
}

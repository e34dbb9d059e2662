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
    pub(crate) fn relief(&self, d: f64) -> f64 {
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

/// The step of the central differences that give the seabed's slope, metres: 5 cm, so a rock's
/// rim (a vertical tangent on the spherical cap) is a steep face rather than an infinite one.
pub const GRADIENT_STEP_M: f64 = 0.05;

/// The side of the cells that index the objects, metres (a power of two: `depth_and_slope`
/// multiplies by its inverse).
const BUCKET_M: f64 = 8.0;

/// The seabed, with an index of its objects.
pub struct Seabed {
    cfg: SeabedConfig,
    objects: Vec<SeabedObject>,
    bucket_m: f64,
    /// Objects by 8 m cell, each listed in every cell its footprint grown by
    /// [`GRADIENT_STEP_M`] touches, so one cell's list holds every object that shapes the five
    /// depths of a slope.
    buckets: std::collections::HashMap<(i64, i64), Vec<usize>, CellHash>,
    noise_seed: u64,
    /// 1 / the patch size of each octave (12 m and 0.35 of it by default).
    patch_inverse: [f64; 2],
    /// 2 · patch contrast / the sum of the octaves' amplitudes.
    contrast_scale: f64,
    /// Ripples' direction (cos, sin), wavenumber k = 2π/λ and the central differences'
    /// factors sin(k h cos)/h and sin(k h sin)/h, computed once.
    ripple: Option<[f64; 5]>,
}

/// A hasher for cell keys: one multiply and a fold, where the standard SipHash (keyed against
/// hash flooding, which a seabed of our own objects cannot do) took a quarter of the
/// simulator's time.
#[derive(Clone, Copy, Default)]
pub struct CellHash;

impl std::hash::BuildHasher for CellHash {
    type Hasher = CellHasher;
    fn build_hasher(&self) -> CellHasher {
        CellHasher(0)
    }
}

#[derive(Default)]
pub struct CellHasher(u64);

impl std::hash::Hasher for CellHasher {
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.write_u64(u64::from(*b));
        }
    }
    fn write_i64(&mut self, v: i64) {
        self.write_u64(v as u64);
    }
    fn write_u64(&mut self, v: u64) {
        let x = (self.0.rotate_left(29) ^ v).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.0 = x ^ (x >> 32);
    }
    fn finish(&self) -> u64 {
        self.0
    }
}

/// The objects of the 8 m cell last looked up: a swath's samples (1 cm apart) stay in one cell
/// for hundreds of samples.
#[derive(Default)]
pub struct CellCache {
    key: Option<(i64, i64)>,
    objects: Vec<usize>,
}

/// A cell of the patch noise and its four corner values.
type PatchCell = ((i64, i64), [f64; 4]);

/// The patch noise's four corner values of the cell last used, per octave: consecutive samples
/// of a swath (1 cm apart) stay in one 12 m (or 4.2 m) cell for hundreds of samples, and the
/// corners are hashed once per cell instead of once per sample. Same values, same bits.
#[derive(Default)]
pub struct PatchCache {
    cells: [Option<PatchCell>; 2],
}

fn hash01(seed: u64, i: i64, j: i64) -> f64 {
    let mut r = Rng::derive(
        seed,
        (i as u64).wrapping_mul(0x9E37_79B9) ^ (j as u64).rotate_left(32),
    );
    r.uniform()
}

/// ⌊x⌋ as an integer without the library call (`f64::floor` is one where the target lacks
/// SSE4.1): the same value for every |x| < 2⁶³.
#[inline]
pub(crate) fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x {
        t - 1
    } else {
        t
    }
}

fn smooth(t: f64) -> f64 {
    t * t * (3.0 - 2.0 * t)
}

impl Seabed {
    pub fn new(cfg: SeabedConfig, objects: Vec<SeabedObject>, seed: u64) -> Self {
        let bucket_m = BUCKET_M;
        let mut buckets: std::collections::HashMap<(i64, i64), Vec<usize>, CellHash> =
            Default::default();
        for (k, o) in objects.iter().enumerate() {
            let r = o.radius_m + GRADIENT_STEP_M;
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
        let ripple = cfg.ripples.as_ref().map(|r| {
            let d = r.direction_deg.to_radians();
            let (c, s, k, h) = (
                d.cos(),
                d.sin(),
                std::f64::consts::TAU / r.wavelength_m,
                GRADIENT_STEP_M,
            );
            [c, s, k, (k * h * c).sin() / h, (k * h * s).sin() / h]
        });
        let patch_inverse = [1.0 / cfg.patch_size_m, 1.0 / (cfg.patch_size_m * 0.35)];
        let contrast_scale = 2.0 * cfg.patch_contrast / 1.5;
        Seabed {
            contrast_scale,
            cfg,
            objects,
            bucket_m,
            buckets,
            noise_seed: seed ^ 0xA5A5_5A5A,
            ripple,
            patch_inverse,
        }
    }

    pub fn config(&self) -> &SeabedConfig {
        &self.cfg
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
        self.reflectivity_cached(n, e, &mut PatchCache::default())
    }

    /// [`Seabed::reflectivity`], with the corner values of the last cell kept in `cache`.
    #[inline]
    pub fn reflectivity_cached(&self, n: f64, e: f64, cache: &mut PatchCache) -> f64 {
        if self.cfg.patch_contrast <= 0.0 {
            return 1.0;
        }
        let mut v = 0.0;
        let mut amp = 1.0;
        for (octave, inv) in self.patch_inverse.iter().enumerate() {
            let (x, y) = (n * inv, e * inv);
            let (i, j) = (floor_i64(x), floor_i64(y));
            let (fx, fy) = (smooth(x - i as f64), smooth(y - j as f64));
            let [a, b, c, d] = match cache.cells[octave] {
                Some((cell, corners)) if cell == (i, j) => corners,
                _ => {
                    let s = self.noise_seed.wrapping_add(octave as u64);
                    let corners = [
                        hash01(s, i, j),
                        hash01(s, i + 1, j),
                        hash01(s, i, j + 1),
                        hash01(s, i + 1, j + 1),
                    ];
                    cache.cells[octave] = Some(((i, j), corners));
                    corners
                }
            };
            let val = a + (b - a) * fx + (c - a) * fy + (a - b - c + d) * fx * fy;
            v += amp * (val - 0.5);
            amp *= 0.5;
        }
        // 2 · contrast · v / (1 + 0.5), the octaves' amplitudes summed.
        (1.0 + self.contrast_scale * v).max(0.05)
    }

    /// Depth at (north, east) and its slope (∂z/∂north, ∂z/∂east) by central differences of
    /// [`GRADIENT_STEP_M`], from one cell lookup: the plane's differences are its slopes, the
    /// ripples' follow from sin(a + b) − sin(a − b) = 2 cos a sin b, and only the objects of the
    /// cell are evaluated at the four offset points. The same numbers as five calls of
    /// [`Seabed::depth`], to rounding.
    #[inline]
    pub fn depth_and_slope(&self, n: f64, e: f64, cell: &mut CellCache) -> (f64, f64, f64) {
        let h = GRADIENT_STEP_M;
        let mut z = self.base_depth(n, e);
        let (mut dzn, mut dze) = (self.cfg.slope_north, self.cfg.slope_east);
        if let (Some(r), Some([c, s, k, gn, ge])) = (&self.cfg.ripples, self.ripple) {
            let phase = k * (n * c + e * s);
            let (sin, cos) = phase.sin_cos();
            z -= r.amplitude_m * sin;
            // (sin(φ + k h c) − sin(φ − k h c)) / 2h = cos φ · sin(k h c) / h.
            dzn -= r.amplitude_m * cos * gn;
            dze -= r.amplitude_m * cos * ge;
        }
        // × 1/8 is ÷ 8 exactly (a power of two), without the division.
        let key = (floor_i64(n * 0.125), floor_i64(e * 0.125));
        if cell.key != Some(key) {
            cell.key = Some(key);
            cell.objects.clear();
            if let Some(list) = self.buckets.get(&key) {
                cell.objects.extend_from_slice(list);
            }
        }
        let relief_at = |o: &SeabedObject, pn: f64, pe: f64| {
            o.relief(((pn - o.north_m).powi(2) + (pe - o.east_m).powi(2)).sqrt())
        };
        for &k in &cell.objects {
            let o = &self.objects[k];
            z -= relief_at(o, n, e);
            dzn -= (relief_at(o, n + h, e) - relief_at(o, n - h, e)) / (2.0 * h);
            dze -= (relief_at(o, n, e + h) - relief_at(o, n, e - h)) / (2.0 * h);
        }
        (z, dzn, dze)
    }
}

/// Places `count` objects at random inside a rectangle, apart from each other.
pub fn random_objects(
    rng: &mut Rng,
    count: usize,
    north: (f64, f64),
    east: (f64, f64),
    lowered_fraction: f64,
    gap_factor: f64,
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
                > gap_factor * (p.radius_m + o.radius_m)
        });
        if clear {
            out.push(o);
        }
    }
    out
}

//! The simulator's per-side loop as it was before its speed-up: five depths per sample (one
//! for the sample, four for the slope), each through a standard (SipHash) map of the objects,
//! the patch noise hashed again at every sample, 10^(x/10) per sample and one logarithm per
//! look. Kept as the baseline of `cargo bench --bench sim` and as the reference the tests hold
//! the fast loop to (the same energies to rounding, the same speckle statistics).

use super::{SideScanSim, SimPing, Transducer};
use crate::rng::Rng;
use crate::sim::seabed::{Seabed, GRADIENT_STEP_M};
use std::collections::HashMap;

/// The objects' index as it was: 8 m cells over each footprint, SipHash keys.
pub struct Reference {
    buckets: HashMap<(i64, i64), Vec<usize>>,
}

const BUCKET_M: f64 = 8.0;

impl Reference {
    pub fn new(seabed: &Seabed) -> Self {
        let mut buckets: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
        for (k, o) in seabed.objects().iter().enumerate() {
            let r = o.radius_m;
            let cells =
                |c: f64| ((c - r) / BUCKET_M).floor() as i64..=((c + r) / BUCKET_M).floor() as i64;
            for i in cells(o.north_m) {
                for j in cells(o.east_m) {
                    buckets.entry((i, j)).or_default().push(k);
                }
            }
        }
        Reference { buckets }
    }

    fn depth(&self, seabed: &Seabed, n: f64, e: f64) -> f64 {
        let mut z = seabed.base_depth(n, e);
        if let Some(r) = &seabed.config().ripples {
            let d = r.direction_deg.to_radians();
            let s = n * d.cos() + e * d.sin();
            z -= r.amplitude_m * (std::f64::consts::TAU * s / r.wavelength_m).sin();
        }
        let key = ((n / BUCKET_M).floor() as i64, (e / BUCKET_M).floor() as i64);
        if let Some(list) = self.buckets.get(&key) {
            for &k in list {
                let o = &seabed.objects()[k];
                z -= o.relief(((n - o.north_m).powi(2) + (e - o.east_m).powi(2)).sqrt());
            }
        }
        z
    }
}

impl SideScanSim {
    /// Ping `k` by the reference loop (see the module).
    pub fn ping_reference(&mut self, k: u64, reference: &Reference) -> SimPing {
        self.ping_with(k, |sim, pose, starboard, rng| {
            let energy = sim.side_energy_reference(pose, starboard, reference);
            sim.speckle_reference(&energy, rng)
        })
    }

    /// [`SideScanSim::side_energy`] as it was.
    pub(super) fn side_energy_reference(
        &self,
        pose: &Transducer,
        starboard: bool,
        reference: &Reference,
    ) -> Vec<f64> {
        let s = &self.cfg.sonar;
        let (bins, bin) = (s.bins, s.range_m / s.bins as f64);
        let ((un, ue), axis, half) = self.side_geometry(pose, starboard);
        let dg = bin / 3.0;
        let alpha = s.absorption_db_per_km / 1000.0;
        let depth = |n: f64, e: f64| reference.depth(&self.seabed, n, e);
        let mut energy = vec![0.0f64; bins];
        let mut min_depression = f64::INFINITY;
        let h = GRADIENT_STEP_M;
        let mut g = dg * 0.5;
        loop {
            let (pn, pe) = (pose.n + g * un, pose.e + g * ue);
            let dz = depth(pn, pe) - pose.z_t;
            let r = (g * g + dz * dz).sqrt();
            if r >= s.range_m {
                break;
            }
            let depression = dz.atan2(g);
            if depression <= min_depression {
                min_depression = depression;
                let dzn = (depth(pn + h, pe) - depth(pn - h, pe)) / (2.0 * h);
                let dze = (depth(pn, pe + h) - depth(pn, pe - h)) / (2.0 * h);
                let nrm = (dzn * dzn + dze * dze + 1.0).sqrt();
                let (vn, ve, vu) = (-g * un / r, -g * ue / r, dz / r);
                let cos_inc = ((dzn * vn + dze * ve + vu) / nrm).max(0.0);
                let backscatter = self.seabed.reflectivity(pn, pe) * cos_inc * cos_inc;
                let off = (depression - axis) / half;
                let beam = 1.0 / (1.0 + off.powi(12)) + 3e-4;
                let loss_db = 40.0 * r.log10() + 2.0 * alpha * r;
                let tvg_db = s.tvg_spreading_db * r.log10() + 2.0 * alpha * r;
                let k = ((r / bin) as usize).min(bins - 1);
                energy[k] += backscatter * beam * dg * 10f64.powf((tvg_db - loss_db) / 10.0);
            }
            g += dg;
        }
        energy
    }

    /// [`SideScanSim::speckle`] as it was: one Rayleigh draw (a logarithm) per look.
    pub(super) fn speckle_reference(&self, energy: &[f64], rng: &mut Rng) -> Vec<f32> {
        let s = &self.cfg.sonar;
        let bin = s.range_m / s.bins as f64;
        let norm = 10f64.powf(s.tvg_spreading_db.mul_add(1.0, -40.0) / 10.0);
        energy
            .iter()
            .map(|&en| {
                let n = s.looks.max(1);
                let speckle =
                    ((0..n).map(|_| rng.rayleigh().powi(2)).sum::<f64>() / n as f64).sqrt();
                let a = (en / bin / norm).sqrt() * speckle + s.noise * rng.rayleigh();
                (s.gain * a).round().clamp(0.0, 65535.0) as f32
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::seabed::Ripples;
    use crate::sim::sidescan::SimConfig;

    fn scenes() -> Vec<SimConfig> {
        let mut rippled = SimConfig::default();
        rippled.seabed.ripples = Some(Ripples {
            wavelength_m: 2.0,
            amplitude_m: 0.05,
            direction_deg: 45.0,
        });
        rippled.seed = 7;
        let mut low = SimConfig::default();
        low.vehicle.altitude_m = 6.0;
        low.sonar.tvg_spreading_db = 20.0;
        vec![SimConfig::default(), rippled, low]
    }

    #[test]
    fn the_fast_loop_gives_the_reference_energies_to_rounding() {
        for cfg in scenes() {
            let sim = SideScanSim::new(cfg).unwrap();
            let reference = Reference::new(sim.seabed());
            let step = (sim.num_pings() / 40).max(1);
            for k in (0..sim.num_pings()).step_by(step as usize) {
                let pose = sim.transducer(k);
                for starboard in [false, true] {
                    let fast = sim.side_energy(&pose, starboard);
                    let slow = sim.side_energy_reference(&pose, starboard, &reference);
                    let total: f64 = slow.iter().sum();
                    for (i, (a, b)) in fast.iter().zip(&slow).enumerate() {
                        assert!(
                            (a - b).abs() <= 1e-9 * total.max(1e-12) + 1e-9 * b.abs(),
                            "ping {k} bin {i}: {a} against {b}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn the_fast_pings_are_the_reference_pings() {
        // Rounding differences reach the 16-bit counts only where a value lies within about
        // 10⁻¹² of a half count: none in these pings (and none in the shipped graphs' outputs,
        // which tests/golden pins).
        for cfg in scenes() {
            let mut fast = SideScanSim::new(cfg.clone()).unwrap();
            let mut slow = SideScanSim::new(cfg).unwrap();
            let reference = Reference::new(slow.seabed());
            let (mut bins, mut differ) = (0usize, 0usize);
            for k in (0..fast.num_pings()).step_by(97) {
                let (a, b) = (fast.ping(k), slow.ping_reference(k, &reference));
                for (x, y) in (a.ping.port.iter().chain(&a.ping.starboard))
                    .zip(b.ping.port.iter().chain(&b.ping.starboard))
                {
                    bins += 1;
                    differ += usize::from(x != y);
                    assert!((x - y).abs() <= 1.0, "ping {k}: {x} against {y}");
                }
            }
            assert!(differ * 100_000 <= bins, "{differ} of {bins} counts differ");
        }
    }

    #[test]
    fn the_fast_speckle_has_the_reference_statistics() {
        // Gamma(L, 1/L) intensities: mean 1, variance 1/L; amplitudes' mean and spread.
        for looks in [1u32, 4, 16, 40] {
            let mut cfg = SimConfig::default();
            cfg.sonar.looks = looks;
            cfg.sonar.noise = 0.0;
            cfg.sonar.gain = 1000.0;
            let sim = SideScanSim::new(cfg).unwrap();
            let energy = vec![sim.cfg.sonar.range_m / sim.cfg.sonar.bins as f64 * 0.1; 20_000];
            let stats = |v: Vec<f32>| {
                let n = v.len() as f64;
                let i: Vec<f64> = v.iter().map(|&a| (a as f64 / 1000.0).powi(2)).collect();
                let m = i.iter().sum::<f64>() / n;
                (m, i.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n)
            };
            let (m_fast, v_fast) = stats(sim.speckle(&energy, &mut Rng::new(1)));
            let (m_ref, v_ref) = stats(sim.speckle_reference(&energy, &mut Rng::new(2)));
            // Intensity scale: energy / bin / norm = 0.1 / norm, norm = 0.1 for T = 30.
            for (m, v) in [(m_fast, v_fast), (m_ref, v_ref)] {
                assert!((m - 1.0).abs() < 0.04, "looks {looks}: mean {m}");
                let want = 1.0 / looks as f64;
                assert!(
                    (v - want).abs() < 0.08 * want + 0.002,
                    "looks {looks}: variance {v} against {want}"
                );
            }
            // The same uniforms give the same sum of intensities to rounding.
            let same_fast = sim.speckle(&energy[..200], &mut Rng::new(3));
            let same_ref = sim.speckle_reference(&energy[..200], &mut Rng::new(3));
            let off = same_fast
                .iter()
                .zip(&same_ref)
                .filter(|(a, b)| (*a - *b).abs() > 1.0)
                .count();
            assert_eq!(off, 0, "looks {looks}: counts more than 1 apart");
        }
    }
}

#[cfg(test)]
mod rounding {
    #[test]
    fn the_inline_floor_and_round_match_the_library() {
        let mut rng = crate::rng::Rng::new(9);
        let mut xs: Vec<f64> = (0..20_000)
            .map(|_| rng.range(-70_000.0, 70_000.0))
            .collect();
        xs.extend([
            0.5,
            1.5,
            2.5,
            -0.5,
            -1.0,
            65535.4,
            65535.5,
            1e12,
            -1e12,
            0.49999999999999994,
        ]);
        xs.extend((0..200).map(|i| i as f64 * 0.5));
        for x in xs {
            assert_eq!(crate::sim::seabed::floor_i64(x), x.floor() as i64, "{x}");
            assert_eq!(
                super::super::round_count(x),
                x.round().clamp(0.0, 65535.0) as f32,
                "{x}"
            );
        }
    }
}

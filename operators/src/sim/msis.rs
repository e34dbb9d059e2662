//! A mechanically scanned imaging sonar in a 2-D basin, for the wall pipeline of *Sonar-based
//! FastSLAM in an Underwater Environment Using Walls as Features*: deterministic for a seed, with
//! ground truth.
//!
//! - **Basin**: walls as polylines (straight, corners, and curved walls as arcs sampled into
//!   segments) and pillars as circles.
//! - **Vehicle**: waypoints at constant speed; the pose is taken at every beam's own time, so
//!   the vehicle's motion during a revolution distorts the scan as it does at sea.
//! - **Sonar** (defaults of the paper's Imagenex 852 class head): 50 m in 0.2 m bins, 6° steps,
//!   8 s per revolution. Each bin holds the background noise of the setting, which rises
//!   with range ([`noise_level`], the "known noise levels" the SNR step divides by), with
//!   Rayleigh speckle; a wall returns a strong echo spread over its range; behind it the
//!   beam is dark (shadow); the wide vertical beam adds returns from the ground beyond the
//!   altitude; side lobes see walls at the neighbouring bearings, weaker; clutter (fish,
//!   debris) adds occasional point echoes in the water.
//!
//! Approximations, stated: 2-D geometry (walls are vertical, the ground is flat), echo
//! strength by the cosine of the incidence angle, no multipath.

use crate::rng::Rng;
use std::f64::consts::{PI, TAU};

/// A circle (pillar): centre (north, east) and radius.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pillar {
    pub center: [f64; 2],
    pub radius_m: f64,
}

/// What a ray hit first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    Wall,
    /// The pillar's index in [`Basin::pillars`].
    Pillar(u32),
    /// A clutter object of [`Basin::clutter`]: it echoes as a pillar does, and is no landmark.
    Clutter(u32),
}

/// The basin: wall polylines, pillars and clutter objects (circles that are no landmark),
/// metres north-east.
#[derive(Clone, Debug, PartialEq)]
pub struct Basin {
    pub walls: Vec<Vec<[f64; 2]>>,
    pub pillars: Vec<Pillar>,
    pub clutter: Vec<Pillar>,
}

impl Basin {
    /// The default scenario: a harbour basin 80 m by 40 m open to the north through a 20 m
    /// entrance, with a quay wall curved as an arc along its east side, corners, and two
    /// pillars. Beams through the entrance and along the basin's length see no wall in range.
    pub fn harbour() -> Basin {
        let mut east: Vec<[f64; 2]> = Vec::new();
        // A quay from (0, 40) to (80, 40) bulging east by 8 m.
        for k in 0..=32 {
            let t = k as f64 / 32.0;
            east.push([80.0 * t, 40.0 + 8.0 * (PI * t).sin()]);
        }
        Basin {
            walls: vec![
                vec![[80.0, 40.0], [80.0, 30.0]],
                vec![[80.0, 10.0], [80.0, 0.0], [0.0, 0.0], [0.0, 40.0]],
                east,
            ],
            pillars: vec![
                Pillar {
                    center: [20.0, 30.0],
                    radius_m: 0.6,
                },
                Pillar {
                    center: [40.0, 30.0],
                    radius_m: 0.6,
                },
            ],
            clutter: Vec::new(),
        }
    }

    /// One straight wall only (the along-wall drift scenario of the paper's discussion).
    pub fn one_wall() -> Basin {
        Basin {
            walls: vec![vec![[-200.0, 20.0], [400.0, 20.0]]],
            pillars: Vec::new(),
            clutter: Vec::new(),
        }
    }

    /// A named scenario with its default route: "harbour" (a loop inside the basin) or
    /// "one_wall" (150 m along the wall, 15 m from it).
    pub fn scenario(name: &str) -> Option<(Basin, Vec<[f64; 2]>)> {
        match name {
            "harbour" => Some((
                Basin::harbour(),
                vec![
                    [10.0, 10.0],
                    [70.0, 10.0],
                    [70.0, 30.0],
                    [10.0, 30.0],
                    [10.0, 10.0],
                ],
            )),
            "one_wall" => Some((Basin::one_wall(), vec![[0.0, 5.0], [150.0, 5.0]])),
            _ => None,
        }
    }

    /// Distance along the ray from `o` in direction `a` (clockwise from north) to the first
    /// wall or pillar, and the cosine of the incidence angle there.
    pub fn cast(&self, o: [f64; 2], a: f64) -> Option<(f64, f64)> {
        self.cast_what(o, a).map(|(t, cos, _)| (t, cos))
    }

    /// [`Basin::cast`] with what was hit.
    pub fn cast_what(&self, o: [f64; 2], a: f64) -> Option<(f64, f64, Target)> {
        let d = [a.cos(), a.sin()];
        let mut best: Option<(f64, f64, Target)> = None;
        let mut take = |t: f64, normal: [f64; 2], what: Target| {
            if t > 1e-6 && best.is_none_or(|b| t < b.0) {
                let nl = (normal[0] * normal[0] + normal[1] * normal[1])
                    .sqrt()
                    .max(1e-12);
                let cos = ((d[0] * normal[0] + d[1] * normal[1]) / nl).abs();
                best = Some((t, cos, what));
            }
        };
        for w in &self.walls {
            for s in w.windows(2) {
                let (p, q) = (s[0], s[1]);
                let e = [q[0] - p[0], q[1] - p[1]];
                let den = d[0] * e[1] - d[1] * e[0];
                if den.abs() < 1e-12 {
                    continue;
                }
                let w0 = [p[0] - o[0], p[1] - o[1]];
                let t = (w0[0] * e[1] - w0[1] * e[0]) / den;
                let u = (w0[0] * d[1] - w0[1] * d[0]) / den;
                if (0.0..=1.0).contains(&u) {
                    take(t, [-e[1], e[0]], Target::Wall);
                }
            }
        }
        let circles = (self.pillars.iter().enumerate())
            .map(|(i, c)| (c, Target::Pillar(i as u32)))
            .chain((self.clutter.iter().enumerate()).map(|(i, c)| (c, Target::Clutter(i as u32))));
        for (c, what) in circles {
            let f = [o[0] - c.center[0], o[1] - c.center[1]];
            let b = f[0] * d[0] + f[1] * d[1];
            let disc = b * b - (f[0] * f[0] + f[1] * f[1] - c.radius_m * c.radius_m);
            if disc >= 0.0 {
                let t = -b - disc.sqrt();
                let hit = [o[0] + t * d[0] - c.center[0], o[1] + t * d[1] - c.center[1]];
                take(t, hit, what);
            }
        }
        best
    }
}

/// Sonar settings.
#[derive(Clone, Debug, PartialEq)]
pub struct MsisSonar {
    pub range_m: f64,
    pub bin_m: f64,
    pub step_deg: f64,
    pub revolution_s: f64,
    /// Noise level at the head and its rise per metre of range (the TVG lifts the noise).
    pub noise_base: f64,
    pub noise_per_m: f64,
    /// Echo of a wall hit square on, as a multiple of the noise level (an SNR).
    pub wall_snr: f64,
    /// Range spread of a wall echo (1σ), metres.
    pub wall_spread_m: f64,
    /// What is left behind a wall, as a fraction of the noise level.
    pub shadow_level: f64,
    /// Height of the head above the ground, metres: ground returns start at this range.
    pub altitude_m: f64,
    /// Ground return just beyond the altitude (SNR) and its decay length.
    pub ground_snr: f64,
    pub ground_decay_m: f64,
    /// Side lobe: a wall seen at ± this angle returns this fraction of the main lobe.
    pub side_lobe_deg: f64,
    pub side_lobe_gain: f64,
    /// Chance of a clutter echo per beam, and its SNR.
    pub clutter_per_beam: f64,
    pub clutter_snr: f64,
    /// Horizontal opening of the main lobe (−3 dB, two-way), degrees, sampled by
    /// `beam_rays` rays weighted by a Gaussian of that width; 1 ray: an infinitely thin beam.
    pub beam_width_deg: f64,
    pub beam_rays: usize,
    /// A pillar's echo as a multiple of a wall's at the same incidence (a cylinder always
    /// returns its specular point to the head).
    pub pillar_gain: f64,
    /// The head steps in whole gradians (400 a turn), as a Ping360's does: beam k looks at
    /// (k × step) mod 400 gradians and `step_deg` is not used. None: `step_deg`.
    pub step_grad: Option<u16>,
    /// Samples as a Ping360 sends them: whole numbers 0-255 ([`ping360_sample`]).
    pub samples_u8: bool,
}

/// A sample as a Ping360 sends it: rounded and clipped to 0-255, not rescaled (so the known
/// noise levels of `msis.snr` still hold for the values under 255).
pub fn ping360_sample(v: f32) -> u8 {
    v.clamp(0.0, 255.0).round() as u8
}

impl MsisSonar {
    /// The default head as a Blue Robotics Ping360 with `source.ping360`'s defaults takes it:
    /// 6-gradian steps (5.4°; 6° is not a whole number of gradians), 8-bit samples, and 250
    /// samples over 50 m at a sample period the device can be set to (a whole number of 25 ns
    /// at 1500 m/s: 0.20000625 m). The same revolution time (8 s), so 0.12 s a beam. The
    /// Ping360 emulator serves this head; a simulator graph with it gives the beams a live
    /// graph gets from the emulator, value for value.
    pub fn ping360() -> MsisSonar {
        let d = MsisSonar::default();
        let samples = (d.range_m / d.bin_m).round() as u16;
        let period = crate::formats::ping::sample_period_25ns(d.range_m, samples, 1500.0);
        MsisSonar {
            bin_m: crate::formats::ping::sample_m(period, 1500.0),
            step_deg: 5.4,
            step_grad: Some(6),
            samples_u8: true,
            ..d
        }
    }
}

impl Default for MsisSonar {
    fn default() -> Self {
        MsisSonar {
            range_m: 50.0,
            bin_m: 0.2,
            step_deg: 6.0,
            revolution_s: 8.0,
            noise_base: crate::msis::NOISE_BASE,
            noise_per_m: crate::msis::NOISE_PER_M,
            wall_snr: 12.0,
            wall_spread_m: 0.3,
            shadow_level: 0.3,
            altitude_m: 3.0,
            ground_snr: 6.0,
            ground_decay_m: 4.0,
            side_lobe_deg: 6.0,
            side_lobe_gain: 0.2,
            clutter_per_beam: 0.2,
            clutter_snr: 10.0,
            beam_width_deg: 0.0,
            beam_rays: 1,
            pillar_gain: 1.0,
            step_grad: None,
            samples_u8: false,
        }
    }
}

/// The known noise level of bin `i` for these settings.
pub fn noise_level(s: &MsisSonar, i: usize) -> f64 {
    s.noise_base + s.noise_per_m * (i as f64 + 0.5) * s.bin_m
}

/// One simulated beam with its truth.
#[derive(Clone, Debug, PartialEq)]
pub struct SimBeam {
    pub time_s: f64,
    /// Bearing of the beam clockwise from the vehicle's heading.
    pub bearing_rad: f64,
    pub bins: Vec<f32>,
    /// The true pose (north, east, heading) at the beam's time.
    pub pose: [f64; 3],
    /// The true range of the wall or pillar the main lobe hits, within the sonar's range.
    pub wall_range_m: Option<f64>,
    /// Range and target of every ray of the main lobe that hit something within range.
    pub targets: Vec<(f64, Target)>,
}

/// A vehicle path: waypoints at constant speed, heading along the leg; at each waypoint the
/// vehicle stops and turns in place at `turn_rate_deg_s` (an instant turn would be beyond any
/// motion model's reach).
#[derive(Clone, Debug, PartialEq)]
pub struct Route {
    pub points: Vec<[f64; 2]>,
    pub speed_m_s: f64,
    pub turn_rate_deg_s: f64,
    /// Time the vehicle holds still at each waypoint between legs (before it turns), s.
    pub dwell_s: f64,
}

impl Route {
    fn legs(&self) -> Vec<([f64; 2], [f64; 2], f64, f64)> {
        self.points
            .windows(2)
            .map(|s| {
                let (dn, de) = (s[1][0] - s[0][0], s[1][1] - s[0][1]);
                (s[0], s[1], (dn * dn + de * de).sqrt(), de.atan2(dn))
            })
            .collect()
    }

    fn turn_s(&self, from: f64, to: f64) -> f64 {
        let d = (to - from + PI).rem_euclid(TAU) - PI;
        d.abs().to_degrees() / self.turn_rate_deg_s.max(1e-9)
    }

    /// Pose at time `t` (it stops at the last waypoint).
    pub fn pose(&self, t: f64) -> [f64; 3] {
        let mut left = t.max(0.0);
        let legs = self.legs();
        for (i, &(a, b, len, heading)) in legs.iter().enumerate() {
            let drive = len / self.speed_m_s;
            if left <= drive {
                let f = if len > 0.0 {
                    left * self.speed_m_s / len
                } else {
                    0.0
                };
                return [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), heading];
            }
            left -= drive;
            if let Some(&(_, _, _, next)) = legs.get(i + 1) {
                if left <= self.dwell_s {
                    return [b[0], b[1], heading];
                }
                left -= self.dwell_s;
                let turn = self.turn_s(heading, next);
                if left <= turn {
                    let d = (next - heading + PI).rem_euclid(TAU) - PI;
                    let h = heading + d * left / turn.max(1e-9);
                    return [b[0], b[1], (h + PI).rem_euclid(TAU) - PI];
                }
                left -= turn;
            }
        }
        let &(_, b, _, heading) = legs.last().expect("a route has a leg");
        [b[0], b[1], heading]
    }

    pub fn duration_s(&self) -> f64 {
        let legs = self.legs();
        let drive: f64 = legs.iter().map(|l| l.2 / self.speed_m_s).sum();
        let turns: f64 = legs.windows(2).map(|w| self.turn_s(w[0].3, w[1].3)).sum();
        drive + turns + self.dwell_s * legs.len().saturating_sub(1) as f64
    }
}

/// The simulator.
#[derive(Clone, Debug)]
pub struct MsisSim {
    pub basin: Basin,
    pub route: Route,
    pub sonar: MsisSonar,
    pub seed: u64,
}

impl MsisSim {
    /// A named scenario ([`Basin::scenario`]) with the default sonar, speed 0.3 m/s and turns
    /// of 3°/s.
    pub fn named(name: &str, seed: u64) -> Option<MsisSim> {
        let (basin, points) = Basin::scenario(name)?;
        Some(MsisSim {
            basin,
            route: Route {
                points,
                speed_m_s: 0.3,
                turn_rate_deg_s: 3.0,
                dwell_s: 0.0,
            },
            sonar: MsisSonar::default(),
            seed,
        })
    }

    /// Seconds between beams.
    pub fn beam_period_s(&self) -> f64 {
        match self.sonar.step_grad {
            Some(g) => self.sonar.revolution_s * g as f64 / 400.0,
            None => self.sonar.revolution_s * self.sonar.step_deg / 360.0,
        }
    }

    /// Number of beams over the route.
    pub fn beams(&self) -> u64 {
        (self.route.duration_s() / self.beam_period_s()).floor() as u64
    }

    /// Beam `k` (deterministic: its own random stream), at the k-th step of the head.
    pub fn beam(&self, k: u64) -> SimBeam {
        let Some(step) = self.sonar.step_grad else {
            let bearing = (k as f64 * self.sonar.step_deg).to_radians();
            return self.beam_at(k, bearing);
        };
        // A Ping360's head: the angle in whole gradians, reported as the device reports it.
        let angle = ((k % 400) * step as u64 % 400) as u16;
        let bearing = crate::formats::ping::grad_to_rad(angle);
        SimBeam {
            bearing_rad: bearing,
            ..self.beam_at(k, bearing)
        }
    }

    /// Beam `k`'s time and random stream, the head at `bearing` (radians clockwise from the
    /// heading) instead of its k-th step: for a head that is told where to look (Ping360).
    pub fn beam_at(&self, k: u64, bearing: f64) -> SimBeam {
        let s = &self.sonar;
        let mut rng = Rng::derive(self.seed, k);
        let time_s = k as f64 * self.beam_period_s();
        let bearing = bearing.rem_euclid(TAU);
        let pose = self.route.pose(time_s);
        let o = [pose[0], pose[1]];
        let world = pose[2] + bearing;
        let main = self.basin.cast(o, world).filter(|h| h.0 < s.range_m);
        let rays = self.main_lobe(o, world);
        let lobe = s.side_lobe_deg.to_radians();
        let sides = [world - lobe, world + lobe].map(|a| self.basin.cast(o, a));
        let n = (s.range_m / s.bin_m).round() as usize;
        let clutter = (rng.uniform() < s.clutter_per_beam)
            .then(|| rng.range(1.0, main.map_or(s.range_m, |h| h.0)));
        let bins = (0..n)
            .map(|i| {
                let r = (i as f64 + 0.5) * s.bin_m;
                let noise = noise_level(s, i);
                // Background: the setting's noise with speckle; dark behind the wall.
                let behind = main.is_some_and(|h| r > h.0 + 2.0 * s.wall_spread_m);
                let mut v = noise * if behind { s.shadow_level } else { 1.0 } * rng.rayleigh();
                let echo = |range: f64, snr: f64| {
                    snr * noise * (-0.5 * ((r - range) / s.wall_spread_m).powi(2)).exp()
                };
                for &(range, cos, w, what) in &rays {
                    let gain = match what {
                        Target::Wall => 1.0,
                        Target::Pillar(_) | Target::Clutter(_) => s.pillar_gain,
                    };
                    v += echo(range, s.wall_snr * gain * w * (0.3 + 0.7 * cos)) * rng.rayleigh();
                }
                for (range, cos) in sides.iter().flatten() {
                    if main.is_none_or(|h| *range <= h.0 + s.wall_spread_m) {
                        v += echo(*range, s.wall_snr * s.side_lobe_gain * cos) * rng.rayleigh();
                    }
                }
                if r > s.altitude_m && !behind {
                    let g = s.ground_snr * noise * (-(r - s.altitude_m) / s.ground_decay_m).exp();
                    v += g * rng.rayleigh();
                }
                if let Some(c) = clutter {
                    v += echo(c, s.clutter_snr) * rng.rayleigh();
                }
                match s.samples_u8 {
                    true => ping360_sample(v as f32) as f32,
                    false => v as f32,
                }
            })
            .collect();
        SimBeam {
            time_s,
            bearing_rad: if bearing > PI { bearing - TAU } else { bearing },
            bins,
            pose,
            wall_range_m: main.map(|h| h.0),
            targets: rays.iter().map(|&(t, _, _, what)| (t, what)).collect(),
        }
    }

    /// The rays of the main lobe that hit within range: (range, incidence cosine, share of the
    /// lobe's energy, target). One ray when the lobe has no width; otherwise `beam_rays`
    /// across ±`beam_width_deg`, weighted by a Gaussian whose −3 dB width is the opening, the
    /// weights normalised over the whole lobe (a pillar filling part of the beam returns that
    /// part of a wall's echo).
    fn main_lobe(&self, o: [f64; 2], world: f64) -> Vec<(f64, f64, f64, Target)> {
        let s = &self.sonar;
        let n = s.beam_rays.max(1);
        let width = s.beam_width_deg.to_radians();
        let sigma = width / 2.355;
        let offsets: Vec<f64> = (0..n)
            .map(|j| {
                if n == 1 {
                    0.0
                } else {
                    -width + 2.0 * width * j as f64 / (n - 1) as f64
                }
            })
            .collect();
        let weights: Vec<f64> = offsets
            .iter()
            .map(|d| {
                if sigma > 0.0 {
                    (-0.5 * (d / sigma).powi(2)).exp()
                } else {
                    1.0
                }
            })
            .collect();
        let total: f64 = weights.iter().sum();
        offsets
            .iter()
            .zip(&weights)
            .filter_map(|(d, w)| {
                let (t, cos, what) = self.basin.cast_what(o, world + d)?;
                (t < s.range_m).then_some((t, cos, w / total, what))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msis::chain::{snr, wall_candidate};

    fn sim() -> MsisSim {
        MsisSim {
            basin: Basin::harbour(),
            route: Route {
                points: vec![[10.0, 10.0], [50.0, 10.0], [50.0, 30.0], [10.0, 30.0]],
                speed_m_s: 0.3,
                turn_rate_deg_s: 3.0,
                dwell_s: 0.0,
            },
            sonar: MsisSonar::default(),
            seed: 5,
        }
    }

    /// A Ping360's head: whole-gradian steps that carry on round the circle (6 does not
    /// divide 400), 0.12 s a beam, 8-bit samples of the device's size, and otherwise the
    /// default head's beams (the echo where it was, at the same time on the route).
    #[test]
    fn a_ping360_head_steps_in_gradians_and_samples_8_bits() {
        let mut p = sim();
        p.sonar = MsisSonar::ping360();
        assert_eq!(p.beam_period_s(), 0.12);
        assert_eq!(p.sonar.bin_m, 10_667.0 * 25e-9 * 750.0);
        for (k, grad) in [(0u64, 0u16), (1, 6), (66, 396), (67, 2), (400, 0), (401, 6)] {
            let b = p.beam(k);
            assert_eq!(
                b.bearing_rad,
                crate::formats::ping::grad_to_rad(grad),
                "beam {k}"
            );
            assert_eq!(b.time_s, k as f64 * 0.12);
        }
        // Beam 17 at 102 gradians: to starboard, across the basin.
        let (b, d) = (p.beam(17), sim().beam_at(17, (102.0f64 * 0.9).to_radians()));
        assert_eq!(b.bins.len(), 250);
        assert!(b
            .bins
            .iter()
            .all(|v| v.fract() == 0.0 && (0.0..=255.0).contains(v)));
        // 0.23 s later on the route at 0.3 m/s, 7 cm further north.
        let (rb, rd) = (b.wall_range_m.unwrap(), d.wall_range_m.unwrap());
        assert!((rb - rd).abs() < 0.07, "{rb} {rd}");
    }

    #[test]
    fn rays_hit_segments_and_pillars_at_the_right_distance() {
        let b = Basin::harbour();
        // Due south from (10, 10): the south wall n = 0, square on.
        let (t, cos) = b.cast([10.0, 10.0], PI).unwrap();
        assert!((t - 10.0).abs() < 1e-9 && (cos - 1.0).abs() < 1e-9);
        // Due east from (20, 20): the pillar at (20, 30), radius 0.6.
        let (t, _) = b.cast([20.0, 20.0], PI / 2.0).unwrap();
        assert!((t - 9.4).abs() < 1e-9, "{t}");
        // Along a wall at 45° the incidence cosine is √½.
        let (_, cos) = b.cast([10.0, 10.0], 1.25 * PI).unwrap();
        assert!((cos - 0.5f64.sqrt()).abs() < 1e-9);
    }

    #[test]
    fn beams_are_deterministic_and_show_the_wall_then_shadow() {
        let s = sim();
        assert_eq!(s.beam(17), s.beam(17));
        assert_ne!(s.beam(17).bins, s.beam(18).bins);
        let noise: Vec<f32> = (0..250).map(|i| noise_level(&s.sonar, i) as f32).collect();
        let (mut found, mut near, mut darker) = (0, 0, 0);
        for k in 0..120 {
            let b = s.beam(k);
            let Some(range) = b.wall_range_m else {
                continue;
            };
            found += 1;
            let v = snr(&b.bins, &noise);
            if let Some(c) = wall_candidate(&v, 2.0, 4.0) {
                if ((c as f64 + 0.5) * 0.2 - range).abs() < 1.0 {
                    near += 1;
                }
            }
            let w = (range / 0.2) as usize;
            if w + 20 <= v.len() {
                let front: f64 = v[w.saturating_sub(20)..w.saturating_sub(5)].iter().sum();
                let back: f64 = v[w + 5..w + 20].iter().sum();
                darker += (back < front) as usize;
            }
        }
        println!(
            "{found} beams hit a wall; candidate within 1 m in {near}, darker behind in {darker}"
        );
        assert!(found > 60, "{found} beams hit a wall");
        assert!(
            near * 10 > found * 8,
            "candidate at the wall in {near} of {found}"
        );
        assert!(
            darker * 10 > found * 8,
            "darker behind in {darker} of {found}"
        );
    }

    #[test]
    fn the_vehicle_turns_in_place_at_its_turn_rate() {
        let r = Route {
            points: vec![[0.0, 0.0], [3.0, 0.0], [3.0, 3.0]],
            speed_m_s: 1.0,
            turn_rate_deg_s: 9.0,
            dwell_s: 0.0,
        };
        // 3 s north, then 10 s turning 90° to the east, then 3 s east.
        assert_eq!(r.duration_s(), 16.0);
        let mid = r.pose(8.0);
        assert_eq!([mid[0], mid[1]], [3.0, 0.0]);
        assert!((mid[2].to_degrees() - 45.0).abs() < 1e-9);
        let end = r.pose(16.0);
        assert!((end[1] - 3.0).abs() < 1e-9 && (end[2].to_degrees() - 90.0).abs() < 1e-9);
    }

    #[test]
    fn the_pose_follows_the_route_and_moves_during_a_revolution() {
        let s = sim();
        let a = s.beam(0).pose;
        let b = s.beam(59).pose; // the last beam of the first revolution
        assert_eq!(a, [10.0, 10.0, 0.0]);
        assert!((b[0] - (10.0 + 0.3 * 59.0 * s.beam_period_s())).abs() < 1e-9);
        assert!(s.beams() > 1000);
    }
}

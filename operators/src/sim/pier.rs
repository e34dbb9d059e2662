//! The pier scene of *Underwater feature extraction and pillar mapping* for the scanning-sonar
//! simulator ([`super::msis`]): two rows of cylindrical pillars under a pier, a quay wall, the
//! USBL transceiver's pole near the start (the paper's ninth "pillar"), a Tritech Micron class
//! head with a finite beam, and the ROV's navigation sensors with their errors.
//!
//! Stated choices where the paper gives no figure:
//! - The Hudson pier's pillars come in pairs "approximately 8-9 m apart" (Section VI-B); the
//!   pair's width (1.6 m) is Table VI's fitted width, the radius 0.2 m its best model. Layout
//!   `b`, for held-out runs, is narrower in spacing, wider across, turned by 12° and driven
//!   further from the pillars.
//! - The ROV drives 15-18 m along the pier (until its last pair is at most 6 m ahead) and
//!   back, stopping at waypoints for two
//!   revolutions of the head at each of three depths (Section VI-B; six revolutions here, the
//!   depth not simulated), at 0.2 m/s, turning in place at 3°/s.
//! - The DVL measures velocity through the water (a water-track DVL; the river's current,
//!   which the ROV's autopilot fights, is invisible to it), with white noise and a constant
//!   bias, so dead reckoning drifts with the current and the bias. The compass has white noise and a slowly varying bias; the USBL fix comes at
//!   1 Hz, with noise growing with the slant range to the transceiver and dropouts.
//! - 2-D geometry: the head scans a horizontal plane; depth is a sensor reading only.

use super::msis::{Basin, MsisSim, MsisSonar, Pillar, Route};
use crate::rng::Rng;
use std::f64::consts::TAU;

/// The pier's geometry (metres, degrees).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layout {
    /// Distance between the two pillars of a pair (across the pier).
    pub width_m: f64,
    /// Distance between pairs along the pier.
    pub spacing_m: f64,
    pub pairs: usize,
    /// Angle of the pier's axis from due east, counter-clockwise (Table VI's "angle of the
    /// pier to due east").
    pub angle_deg: f64,
    /// Distance of the near row from the route.
    pub offset_m: f64,
    pub radius_m: f64,
}

impl Layout {
    /// The paper's pier (Section VI-B, Table VI).
    pub fn a(radius_m: f64) -> Layout {
        Layout {
            width_m: 1.6,
            spacing_m: 8.5,
            pairs: 4,
            angle_deg: 0.0,
            offset_m: 4.0,
            radius_m,
        }
    }

    /// Another pier, for runs held out from training and tuning.
    pub fn b(radius_m: f64) -> Layout {
        Layout {
            width_m: 2.0,
            spacing_m: 7.5,
            pairs: 4,
            angle_deg: 12.0,
            offset_m: 5.0,
            radius_m,
        }
    }

    /// Unit vectors along and across the pier (north, east).
    fn axes(&self) -> ([f64; 2], [f64; 2]) {
        let a = self.angle_deg.to_radians();
        // Along: east turned counter-clockwise by the angle (towards north).
        let along = [a.sin(), a.cos()];
        let across = [a.cos(), -a.sin()];
        (along, across)
    }

    /// Centre of the pillar in pair `i`, row `j` (0 near the route, 1 far).
    pub fn centre(&self, i: usize, j: usize) -> [f64; 2] {
        let (along, across) = self.axes();
        let s = FIRST_PAIR_M + i as f64 * self.spacing_m;
        let c = self.offset_m + j as f64 * self.width_m;
        [along[0] * s + across[0] * c, along[1] * s + across[1] * c]
    }
}

/// A pillar of the truth: where, how thick, and its place in the pier's grid (None for the
/// transceiver's pole).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PierPillar {
    pub pillar: Pillar,
    pub grid: Option<[u32; 2]>,
}

/// The scene: the basin the sonar sees and the pillars' grid places.
pub fn scene(layout: &Layout) -> (Basin, Vec<PierPillar>) {
    let mut pillars = Vec::new();
    for i in 0..layout.pairs {
        for j in 0..2 {
            pillars.push(PierPillar {
                pillar: Pillar {
                    center: layout.centre(i, j),
                    radius_m: layout.radius_m,
                },
                grid: Some([i as u32, j as u32]),
            });
        }
    }
    pillars.push(PierPillar {
        pillar: Pillar {
            center: [-1.0, -1.5],
            radius_m: 0.1,
        },
        grid: None,
    });
    let (along, across) = layout.axes();
    // The quay wall behind the start, across the pier's axis.
    let base = [-6.0 * along[0], -6.0 * along[1]];
    let wall = vec![
        [base[0] - 10.0 * across[0], base[1] - 10.0 * across[1]],
        [base[0] + 14.0 * across[0], base[1] + 14.0 * across[1]],
    ];
    let basin = Basin {
        walls: vec![wall],
        pillars: pillars.iter().map(|p| p.pillar).collect(),
        clutter: Vec::new(),
    };
    (basin, pillars)
}

/// Adds `n` clutter objects to the pier's basin: debris such as drums and tyres, circles of
/// 0.1-0.3 m radius that echo as a pillar does (the simulator has one echo model for circles),
/// at places drawn from `seed` within the surveyed area (along the pier from 3 m before its
/// first pair to 3 m past its last, across from 6 m this side of the route to 4 m beyond the far
/// row), at least 1.5 m from every pillar, the pole and the route's line, into
/// [`Basin::clutter`]: not in the pier's truth, a hit on one is "nothing". Returns the objects
/// placed.
pub fn add_clutter(basin: &mut Basin, layout: &Layout, n: usize, seed: u64) -> Vec<Pillar> {
    let (along, across) = layout.axes();
    let last = FIRST_PAIR_M + (layout.pairs.max(1) - 1) as f64 * layout.spacing_m;
    let far = layout.offset_m + layout.width_m + 4.0;
    let mut rng = crate::rng::Rng::derive(seed, 0xC1u64 << 32);
    let mut placed = Vec::new();
    // Draws until n are placed; the area is large enough that few are refused.
    for _ in 0..1000 * n.max(1) {
        if placed.len() == n {
            break;
        }
        let (a, c) = (
            rng.range(FIRST_PAIR_M - 3.0, last + 3.0),
            rng.range(-6.0, far),
        );
        let centre = [along[0] * a + across[0] * c, along[1] * a + across[1] * c];
        let radius_m = rng.range(0.1, 0.3);
        let clear = basin.pillars.iter().chain(&basin.clutter).all(|p| {
            let d = ((p.center[0] - centre[0]).powi(2) + (p.center[1] - centre[1]).powi(2)).sqrt();
            d - p.radius_m - radius_m >= 1.5
        });
        if clear && c.abs() >= 1.5 + radius_m {
            let object = Pillar {
                center: centre,
                radius_m,
            };
            basin.clutter.push(object);
            placed.push(object);
        }
    }
    placed
}

/// Where the first pair stands along the pier from the route's start, metres.
const FIRST_PAIR_M: f64 = -1.5;

/// The route: along the pier and back, parallel to it, with a stop every 3 m for six
/// revolutions of the head (the paper's two scans at each of three depths; depth is not
/// simulated), on until the last pair is at most 6 m ahead: 18 m under pier "a", 15 m under
/// pier "b" (the paper's ROV went about 15 m and saw all four pairs; a last pair 9 m ahead
/// gives two hits a revolution, too few for a cluster).
pub fn route(layout: &Layout) -> Route {
    let (along, _) = layout.axes();
    let at = |s: f64| [along[0] * s, along[1] * s];
    let last = FIRST_PAIR_M + (layout.pairs.max(1) - 1) as f64 * layout.spacing_m;
    let stops = ((last - 6.0) / 3.0 - 1e-9).ceil().max(1.0) as usize;
    let mut points: Vec<[f64; 2]> = (0..=stops).map(|k| at(3.0 * k as f64)).collect();
    points.extend((0..stops).rev().map(|k| at(3.0 * k as f64)));
    Route {
        points,
        speed_m_s: 0.2,
        turn_rate_deg_s: 3.0,
        dwell_s: 45.0,
    }
}

/// A Tritech Micron class head: 20 m in 0.1 m bins, 1.8° steps, 7.2 s per revolution, a main
/// lobe 3° wide (the Micron's horizontal opening) and side lobes at ±4.5°; the pillars (steel
/// piles) return 2.5 times a wall's echo.
pub fn micron() -> MsisSonar {
    MsisSonar {
        range_m: 20.0,
        bin_m: 0.1,
        step_deg: 1.8,
        revolution_s: 7.2,
        wall_spread_m: 0.15,
        altitude_m: 4.0,
        ground_snr: 3.0,
        side_lobe_deg: 4.5,
        side_lobe_gain: 0.25,
        clutter_per_beam: 0.05,
        beam_width_deg: 3.0,
        beam_rays: 7,
        pillar_gain: 2.5,
        ..MsisSonar::default()
    }
}

/// The pier simulator: layout `a` or `b` with pillars of `radius_m`.
pub fn sim(layout: &Layout, seed: u64) -> (MsisSim, Vec<PierPillar>) {
    let (basin, pillars) = scene(layout);
    (
        MsisSim {
            basin,
            route: route(layout),
            sonar: micron(),
            seed,
        },
        pillars,
    )
}

/// Error models of the navigation sensors.
#[derive(Clone, Debug, PartialEq)]
pub struct NavModel {
    pub seed: u64,
    /// Mean current (north, east), m/s, and the amplitude and period of its slow variation.
    pub current_m_s: [f64; 2],
    pub current_swing_m_s: f64,
    pub current_period_s: f64,
    pub dvl_hz: f64,
    pub dvl_sigma_m_s: f64,
    /// The DVL's constant bias on u, v and w (a miscalibrated or slightly misaligned head),
    /// m/s, and the depth sensor's, m.
    pub dvl_bias_m_s: [f64; 3],
    pub depth_m: f64,
    pub depth_sigma_m: f64,
    pub depth_bias_m: f64,
    pub compass_hz: f64,
    pub compass_sigma_deg: f64,
    /// Constant part and slow swing (amplitude, period) of the compass bias.
    pub compass_bias_deg: f64,
    pub compass_swing_deg: f64,
    pub compass_period_s: f64,
    /// Roll and pitch swing of the ROV in the current, degrees.
    pub sway_deg: f64,
    pub usbl_hz: f64,
    /// USBL noise: a floor and a share of the slant range, and the chance a fix is lost.
    pub usbl_sigma_m: f64,
    pub usbl_sigma_per_m: f64,
    pub usbl_dropout: f64,
    /// Where the transceiver hangs (north, east) and how deep below the ROV.
    pub transceiver: [f64; 2],
    pub transceiver_depth_m: f64,
}

impl NavModel {
    pub fn new(seed: u64) -> NavModel {
        NavModel {
            seed,
            current_m_s: [0.012, 0.016],
            current_swing_m_s: 0.008,
            current_period_s: 300.0,
            dvl_hz: 5.0,
            dvl_sigma_m_s: 0.01,
            dvl_bias_m_s: [0.004, -0.003, 0.001],
            depth_m: 2.5,
            depth_sigma_m: 0.03,
            depth_bias_m: 0.05,
            compass_hz: 10.0,
            compass_sigma_deg: 1.0,
            compass_bias_deg: 2.0,
            compass_swing_deg: 2.0,
            compass_period_s: 400.0,
            sway_deg: 2.0,
            usbl_hz: 1.0,
            usbl_sigma_m: 0.3,
            usbl_sigma_per_m: 0.02,
            usbl_dropout: 0.2,
            transceiver: [-1.0, -1.5],
            transceiver_depth_m: 1.0,
        }
    }

    /// The current at time `t`, m/s (north, east).
    pub fn current(&self, t: f64) -> [f64; 2] {
        let w = TAU * t / self.current_period_s;
        [
            self.current_m_s[0] + self.current_swing_m_s * w.sin(),
            self.current_m_s[1] + self.current_swing_m_s * w.cos(),
        ]
    }

    fn rng(&self, sensor: u64, k: u64) -> Rng {
        Rng::derive(
            self.seed ^ (0x9E37_79B9_7F4A_7C15u64.wrapping_mul(sensor + 1)),
            k,
        )
    }

    /// The compass bias at `t`, degrees.
    pub fn compass_bias(&self, t: f64) -> f64 {
        self.compass_bias_deg + self.compass_swing_deg * (TAU * t / self.compass_period_s).sin()
    }

    /// True roll and pitch at `t`, degrees (a slow sway).
    pub fn sway(&self, t: f64) -> [f64; 2] {
        [
            self.sway_deg * (TAU * t / 11.0).sin(),
            0.5 * self.sway_deg * (TAU * t / 17.0).cos(),
        ]
    }
}

/// Velocity over ground (north, east) and yaw rate of the route at `t`, by central
/// differences.
pub fn ground_velocity(route: &Route, t: f64) -> [f64; 3] {
    let h = 0.05;
    let (a, b) = (route.pose((t - h).max(0.0)), route.pose(t + h));
    let dt = t + h - (t - h).max(0.0);
    let dpsi = (b[2] - a[2] + std::f64::consts::PI).rem_euclid(TAU) - std::f64::consts::PI;
    [(b[0] - a[0]) / dt, (b[1] - a[1]) / dt, dpsi / dt]
}

/// One DVL reading: body velocity through the water (forward, starboard, down) and depth.
pub fn dvl(m: &NavModel, route: &Route, k: u64) -> (f64, [f64; 3], f64) {
    let t = k as f64 / m.dvl_hz;
    let mut rng = m.rng(0, k);
    let g = ground_velocity(route, t);
    let c = m.current(t);
    let (vn, ve) = (g[0] - c[0], g[1] - c[1]);
    let psi = route.pose(t)[2];
    let u = vn * psi.cos() + ve * psi.sin();
    let v = -vn * psi.sin() + ve * psi.cos();
    let (n, b) = (m.dvl_sigma_m_s, m.dvl_bias_m_s);
    (
        t,
        [
            u + b[0] + n * rng.normal(),
            v + b[1] + n * rng.normal(),
            b[2] + n * rng.normal(),
        ],
        m.depth_m + m.depth_bias_m + m.depth_sigma_m * rng.normal(),
    )
}

/// One compass reading: (time, heading, roll, pitch), degrees, heading in [0, 360).
pub fn compass(m: &NavModel, route: &Route, k: u64) -> (f64, f64, f64, f64) {
    let t = k as f64 / m.compass_hz;
    let mut rng = m.rng(1, k);
    let psi = route.pose(t)[2].to_degrees();
    let [roll, pitch] = m.sway(t);
    let s = m.compass_sigma_deg;
    (
        t,
        (psi + m.compass_bias(t) + s * rng.normal()).rem_euclid(360.0),
        roll + 0.5 * s * rng.normal(),
        pitch + 0.5 * s * rng.normal(),
    )
}

/// One USBL fix (time, north, east, its 1σ), or None when it was lost.
pub fn usbl(m: &NavModel, route: &Route, k: u64) -> Option<(f64, f64, f64, f64)> {
    let t = k as f64 / m.usbl_hz;
    let mut rng = m.rng(2, k);
    if rng.uniform() < m.usbl_dropout {
        return None;
    }
    let p = route.pose(t);
    let (dn, de) = (p[0] - m.transceiver[0], p[1] - m.transceiver[1]);
    let slant = (dn * dn + de * de + m.transceiver_depth_m.powi(2)).sqrt();
    let sigma = m.usbl_sigma_m + m.usbl_sigma_per_m * slant;
    Some((
        t,
        p[0] + sigma * rng.normal(),
        p[1] + sigma * rng.normal(),
        sigma,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pier_has_pairs_at_its_width_and_spacing_and_the_pole() {
        let (basin, pillars) = scene(&Layout::a(0.2));
        assert_eq!(pillars.len(), 9);
        let d = |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
        assert!((d(pillars[0].pillar.center, pillars[1].pillar.center) - 1.6).abs() < 1e-9);
        assert!((d(pillars[0].pillar.center, pillars[2].pillar.center) - 8.5).abs() < 1e-9);
        assert_eq!(pillars[8].grid, None);
        // Looking north from the start at the first pair: the near pillar's face, 4 m − r.
        let (t, _, what) = basin.cast_what([0.0, -1.5], 0.0).unwrap();
        assert!((t - 3.8).abs() < 1e-9, "{t}");
        assert_eq!(what, super::super::msis::Target::Pillar(0));
        let b = Layout::b(0.2);
        let (_, pb) = scene(&b);
        assert!((d(pb[0].pillar.center, pb[1].pillar.center) - 2.0).abs() < 1e-9);
    }

    /// Clutter objects: as many as asked, the same for a seed, clear of the pillars, the pole
    /// and the route's line, in the basin's clutter.
    #[test]
    fn clutter_objects_are_placed_clear_of_the_pillars_and_the_route() {
        let layout = Layout::b(0.2);
        let (mut basin, pillars) = scene(&layout);
        let placed = add_clutter(&mut basin, &layout, 6, 7);
        assert_eq!(placed.len(), 6);
        assert_eq!(basin.clutter, placed);
        assert_eq!(add_clutter(&mut scene(&layout).0, &layout, 6, 7), placed);
        assert_ne!(add_clutter(&mut scene(&layout).0, &layout, 6, 8), placed);
        let (_, across) = layout.axes();
        for o in &placed {
            assert!((0.1..=0.3).contains(&o.radius_m));
            for p in &pillars {
                let c = p.pillar.center;
                let d = ((c[0] - o.center[0]).powi(2) + (c[1] - o.center[1]).powi(2)).sqrt();
                assert!(
                    d - p.pillar.radius_m - o.radius_m >= 1.5,
                    "{o:?} near {c:?}"
                );
            }
            let off_route = o.center[0] * across[0] + o.center[1] * across[1];
            assert!(off_route.abs() >= 1.5 + o.radius_m, "{o:?} on the route");
        }
    }

    /// The route goes on in 3 m stops until the last pair is at most 6 m ahead, and back.
    #[test]
    fn the_route_reaches_within_6_m_of_the_last_pair() {
        for (layout, end) in [(Layout::a(0.2), 18.0), (Layout::b(0.2), 15.0)] {
            let r = route(&layout);
            let along = |p: &[f64; 2]| {
                let (a, _) = layout.axes();
                p[0] * a[0] + p[1] * a[1]
            };
            let far = r.points.iter().map(along).fold(0.0, f64::max);
            assert!((far - end).abs() < 1e-9, "{far}");
            assert_eq!(r.points.len(), 2 * (end / 3.0) as usize + 1);
            assert!(along(r.points.last().unwrap()).abs() < 1e-9);
        }
    }

    #[test]
    fn a_pillar_echo_spans_several_beams_with_a_finite_lobe() {
        let (s, _) = sim(&Layout::a(0.2), 3);
        // At the start (heading east) the first near pillar (4 m north, 1.5 m west) lies 110° to
        // port.
        let hits = (0..200)
            .filter(|&k| {
                let b = s.beam_at(0, (k as f64 * 1.8).to_radians());
                b.targets
                    .iter()
                    .any(|t| t.1 == super::super::msis::Target::Pillar(0))
            })
            .count();
        assert!((3..=8).contains(&hits), "the pillar is in {hits} beams");
    }

    #[test]
    fn dead_reckoning_on_the_dvl_drifts_with_the_current() {
        let (s, _) = sim(&Layout::a(0.2), 3);
        let m = NavModel::new(3);
        let n = (s.route.duration_s() * m.dvl_hz) as u64;
        let mut p = [0.0, 0.0];
        let (mut w, mut depth) = (0.0, 0.0);
        for k in 0..n {
            let (t, v, z) = dvl(&m, &s.route, k);
            w += v[2] / n as f64;
            depth += z / n as f64;
            let psi = s.route.pose(t)[2];
            p[0] += (v[0] * psi.cos() - v[1] * psi.sin()) / m.dvl_hz;
            p[1] += (v[0] * psi.sin() + v[1] * psi.cos()) / m.dvl_hz;
        }
        let end = s.route.pose(n as f64 / m.dvl_hz);
        let drift = ((p[0] - end[0]).powi(2) + (p[1] - end[1]).powi(2)).sqrt();
        println!("dead reckoning with the true heading ends {drift:.2} m off");
        assert!(drift > 5.0, "{drift}");
        // The ROV holds its depth: the mean heave and depth are the biases.
        assert!((w - m.dvl_bias_m_s[2]).abs() < 5e-4, "{w}");
        assert!((depth - m.depth_m - m.depth_bias_m).abs() < 3e-3, "{depth}");
        let fixes = (0..100).filter_map(|k| usbl(&m, &s.route, k)).count();
        assert!((60..95).contains(&fixes), "{fixes} of 100 fixes");
    }
}

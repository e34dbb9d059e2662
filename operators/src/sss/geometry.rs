//! Where a side-scan ping first meets the seabed (*Side-scan sonar based landmark detection for
//! underwater vehicles*, Section III, eq. (1)), from the geometry the ping carries: the one
//! computation `sss.blind_zone` and `sss.map` share.
//!
//! The first bottom return of the starboard transducer is at slant range
//! `r_fbr = h_stb / sin(φ + β + α_v / 2)` (eq. 1), with `h_stb` the transducer's altitude, `φ`
//! the roll, `β` the mounting angle below the body y-axis and `α_v` the vertical opening; for
//! port the sign of `φ` is flipped.

use crate::msg::{NavState, SidescanGeometry, SidescanPing};

/// eq. (1): slant range of the first bottom return, metres. `roll_rad` is the vehicle's roll
/// as seen by this transducer (flip its sign for port).
pub fn first_bottom_return(
    altitude_m: f64,
    roll_rad: f64,
    mounting_rad: f64,
    opening_rad: f64,
) -> f64 {
    altitude_m / (roll_rad + mounting_rad + opening_rad / 2.0).sin() // eq. (1)
}

/// Altitude of each transducer (port, starboard) from the navigation altitude, attitude and the
/// lever arm (x forward, y starboard, z down; the two transducers sit at ±y).
pub fn transducer_altitudes(
    g: &SidescanGeometry,
    altitude_m: f64,
    roll_rad: f64,
    pitch_rad: f64,
) -> (f64, f64) {
    let base = altitude_m - g.lever_arm_z_m * roll_rad.cos() * pitch_rad.cos()
        + g.lever_arm_x_m * pitch_rad.sin();
    let side = g.lever_arm_y_m * roll_rad.sin();
    (base + side, base - side)
}

/// The first bottom return of each side, with each transducer's altitude: `([r_port, r_stb],
/// [h_port, h_stb])` in metres. None without an altitude in the navigation.
pub fn first_bottom_returns(g: &SidescanGeometry, nav: &NavState) -> Option<([f64; 2], [f64; 2])> {
    let alt = nav.altitude_m?;
    let roll = nav.roll_deg.unwrap_or(0.0).to_radians();
    let pitch = nav.pitch_deg.unwrap_or(0.0).to_radians();
    let (h_port, h_stb) = transducer_altitudes(g, alt, roll, pitch);
    let (beta, alpha) = (
        g.mounting_angle_deg.to_radians(),
        g.vertical_opening_deg.to_radians(),
    );
    let r_port = first_bottom_return(h_port, -roll, beta, alpha); // sign of roll flipped for port
    let r_stb = first_bottom_return(h_stb, roll, beta, alpha);
    Some(([r_port, r_stb], [h_port, h_stb]))
}

/// Marks the blind zone of one ping as NaN. Returns false (ping unchanged) without altitude.
pub fn remove_blind_zone(ping: &mut SidescanPing) -> bool {
    let Some((r_fbr, _)) = ping
        .nav
        .as_ref()
        .and_then(|n| first_bottom_returns(&ping.sensor, n))
    else {
        return false;
    };
    let bin = ping.bin_size_m;
    for (side, r) in [(&mut ping.port, r_fbr[0]), (&mut ping.starboard, r_fbr[1])] {
        let blind = side
            .iter()
            .enumerate()
            .take_while(|(i, _)| (*i as f64 + 0.5) * bin < r);
        let n = blind.count();
        side[..n].fill(f32::NAN);
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq_1_worked_examples() {
        let (b, a) = (25f64.to_radians(), 60f64.to_radians());
        // Level: h / sin(55°) = 10 / 0.819152 = 12.2077 m.
        assert!((first_bottom_return(10.0, 0.0, b, a) - 12.207_746).abs() < 1e-5);
        // 5° roll: starboard looks steeper (sin 60° = 0.866025), port shallower (sin 50°).
        let r = 5f64.to_radians();
        assert!((first_bottom_return(10.0, r, b, a) - 11.547_005).abs() < 1e-5);
        assert!((first_bottom_return(10.0, -r, b, a) - 13.054_073).abs() < 1e-5);
    }

    #[test]
    fn a_lever_arm_below_the_reference_lowers_both_transducers() {
        let g = SidescanGeometry {
            lever_arm_z_m: 0.5,
            ..SidescanGeometry::default()
        };
        let (p, s) = transducer_altitudes(&g, 10.0, 0.0, 0.0);
        assert_eq!((p, s), (9.5, 9.5));
    }
}

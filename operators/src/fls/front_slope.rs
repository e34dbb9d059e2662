//! The front slope (Section 2.3 of the FLS + PS fusion paper, eqs. 17-21): an FLS that moves
//! towards an object sees its front edge's highlight grow until the beam's lower boundary
//! passes it (the critical point); the heights taken before that moment lie on a slope in
//! front of the object, whose angle the paper predicts from the sonar's tilt t and vertical
//! beam spreading angle s (and the vehicle's pitch θ_r).
//!
//! Eq. 21 as printed, α = atan(cos(t + θ_r) sin(t + s/2 + θ_r) / (1 − cos(t + θ_r) cos(t + s/2 +
//! θ_r))), does not reproduce the paper's Table 1: with θ_r = 0 it gives 59.4°, 50.0° and 44.4°
//! for the three configurations against the printed 52.5°, 46.98° and 37.51°. We tried the
//! readings the derivation allows: which of t − s/2, t, t + s/2, t + s each of the two angles
//! is (the test `no_reading_of_eq_21_reproduces_all_of_table_1` keeps that search), and also
//! swapping sine and cosine in eq. 20, and 90° − (t + s/2). None reproduces all three rows. The
//! one adopted here reads the tilt t of Table 1 as the angle of the beam's *upper* boundary, so
//! the beam's centre is t + s/2 and its lower boundary t + s, and takes eq. 21 with the centre
//! where it prints t and the lower boundary where it prints t + s/2:
//!
//!   α = atan(cos(t + s/2 + θ_r) sin(t + s + θ_r) / (1 − cos(t + s/2 + θ_r) cos(t + s + θ_r))).
//!
//! It gives 52.51° and 37.51° for rows 1 and 3 (printed 52.5° and 37.51°), and 48.48° for row 2
//! (t = 40°, s = 3° with the concentrator; printed 46.98°, which this reading gives for
//! t = 41.5°): row 2's printed value is not reproduced by any reading we found, and is taken
//! to be a misprint or a different tilt in that experiment. The printed form is kept as
//! [`predicted_slope_as_printed`] for comparison.
//!
//! The adopted reading does not agree with the paper's own convention elsewhere: eqs. 1-2 and
//! 16 take t as the beam's centre (r_min = h_r / sin(t + s/2) is the lower boundary's range).
//! Either Table 1 lists the upper boundary's angle as the tilt, or eq. 21's derivation shifted
//! both angles by s/2; the paper does not say which. The simulator (with exact geometry) is to
//! decide: its measured slope will be reported beside both readings.

/// Which reading of eq. 21.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reading {
    /// Eq. 21 as printed: t is the beam's centre.
    AsPrinted,
    /// The adopted reading: t is the beam's upper boundary (see the module docs).
    UpperBoundaryTilt,
}

/// The predicted front slope α, degrees, for tilt `t_deg`, vertical spreading angle `s_deg`
/// and pitch `pitch_deg`, in the adopted reading (eq. 21, see the module docs).
pub fn predicted_slope_deg(t_deg: f64, s_deg: f64, pitch_deg: f64) -> f64 {
    slope(t_deg, s_deg, pitch_deg, Reading::UpperBoundaryTilt)
}

/// Eq. 21 exactly as printed.
pub fn predicted_slope_as_printed(t_deg: f64, s_deg: f64, pitch_deg: f64) -> f64 {
    slope(t_deg, s_deg, pitch_deg, Reading::AsPrinted)
}

/// Eq. 21: α = atan(Δz / Δx) with Δx = Δx_r (1 − cos a cos b) (eq. 19) and
/// Δz = Δx_r cos a sin b (eq. 20), where a is the angle of Δr_c ≈ −Δx_r cos a and b the angle
/// the height is taken at.
pub fn slope(t_deg: f64, s_deg: f64, pitch_deg: f64, reading: Reading) -> f64 {
    let (a, b) = match reading {
        Reading::AsPrinted => (t_deg, t_deg + s_deg / 2.0),
        Reading::UpperBoundaryTilt => (t_deg + s_deg / 2.0, t_deg + s_deg),
    };
    let (a, b) = ((a + pitch_deg).to_radians(), (b + pitch_deg).to_radians());
    let dz = a.cos() * b.sin(); // eq. 20 over Δx_r
    let dx = 1.0 - a.cos() * b.cos(); // eq. 19 over Δx_r
    dz.atan2(dx).to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Table 1: (t, s, printed predicted slope).
    const TABLE_1: [(f64, f64, f64); 3] =
        [(30.0, 14.0, 52.5), (40.0, 3.0, 46.98), (45.19, 14.0, 37.51)];

    #[test]
    fn the_adopted_reading_gives_table_1s_first_and_third_rows() {
        let got: Vec<f64> = TABLE_1
            .iter()
            .map(|&(t, s, _)| predicted_slope_deg(t, s, 0.0))
            .collect();
        assert!((got[0] - 52.5).abs() < 0.05, "{got:?}");
        assert!((got[2] - 37.51).abs() < 0.05, "{got:?}");
        // Row 2 is off by 1.5°: the printed 46.98° is this reading's value for t = 41.5°.
        assert!((got[1] - 48.48).abs() < 0.01, "{got:?}");
        assert!((predicted_slope_deg(41.5, 3.0, 0.0) - 46.98).abs() < 0.01);
    }

    #[test]
    fn eq_21_as_printed_does_not_give_table_1() {
        let got: Vec<f64> = TABLE_1
            .iter()
            .map(|&(t, s, _)| predicted_slope_as_printed(t, s, 0.0))
            .collect();
        for (g, want) in got.iter().zip([59.4, 50.0, 44.4]) {
            assert!((g - want).abs() < 0.05, "{got:?}");
        }
    }

    /// The search behind the choice: every pair of the angles the derivation uses (t − s/2, t,
    /// t + s/2, t + s) in eq. 21's form; none matches all three rows of Table 1 to 0.5°, and
    /// the adopted pair is the only one to match two rows to 0.05°.
    #[test]
    fn no_reading_of_eq_21_reproduces_all_of_table_1() {
        let angles: [fn(f64, f64) -> f64; 4] = [
            |t, s| t - s / 2.0,
            |t, _| t,
            |t, s| t + s / 2.0,
            |t, s| t + s,
        ];
        let mut two_rows = Vec::new();
        for (i, a) in angles.iter().enumerate() {
            for (j, b) in angles.iter().enumerate() {
                let errs: Vec<f64> = TABLE_1
                    .iter()
                    .map(|&(t, s, want)| {
                        let (a, b) = (a(t, s).to_radians(), b(t, s).to_radians());
                        ((a.cos() * b.sin())
                            .atan2(1.0 - a.cos() * b.cos())
                            .to_degrees()
                            - want)
                            .abs()
                    })
                    .collect();
                assert!(
                    errs.iter().any(|&e| e > 0.5),
                    "pair ({i}, {j}) matches: {errs:?}"
                );
                if errs.iter().filter(|&&e| e < 0.05).count() >= 2 {
                    two_rows.push((i, j));
                }
            }
        }
        assert_eq!(two_rows, vec![(2, 3)]);
    }

    #[test]
    fn pitch_adds_to_the_tilt() {
        assert!(
            (predicted_slope_deg(30.0, 14.0, 5.0) - predicted_slope_deg(35.0, 14.0, 0.0)).abs()
                < 1e-12
        );
    }
}

//! Heights from a single FLS image (Section 2.2 of the FLS + PS fusion paper, eqs. 1-16): the
//! front and effective areas of the image, the frontmost edge of each beam's highlight in the
//! front area (Gaussian smoothing and a difference filter along range, then the column
//! maxima), the critical points' ranges, the object points they give, and the height.
//!
//! Misprints resolved here:
//! - Eqs. 1-2 lost their subscripts: as printed `I_min = [n (r_min − r_min) / (r_max − r_min)]`
//!   is always 0. The boundaries of the sonar's field of view are r_emin = h_r / sin(t + s/2)
//!   and r_emax = h_r / sin(t − s/2) (the lower and upper beam edges meeting a flat seabed,
//!   the paper's r_emin and r_emax of Section 2.3), and the image window is [r_min, r_max]
//!   (user-defined): I_min = [n (r_emin − r_min) / (r_max − r_min)], likewise I_max.
//! - Eq. 15's text calls θ_r, ψ_r "the roll, pitch and yaw": two symbols for three names.
//!   Here θ_r is the pitch (it adds to the tilt) and ψ_r the yaw (it adds to the azimuth), as
//!   the matrix uses them; roll does not enter the model.
//! - Eqs. 1, 2, 15 and 16 write the tilt as t(ζ), a function of the azimuth, without saying
//!   which: we take the tilt as the same for every beam (a flat fan), t(ζ) = t.
//! - Eq. 7's difference filter D (eq. 11: −1, 0, 1 down the rows) makes S_D(i) = S_G(i + 1) −
//!   S_G(i − 1): the rise in intensity with range. Its argmax (eq. 12) is the strongest rise: the
//!   near edge of the highlight. Rows within two of the front area's ends, where the filters
//!   would reach outside it, are left out.

use crate::msg::FlsImage;

/// The sonar's mounting and the vehicle's state for one image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    /// Tilt of the beam's centre below the horizontal, degrees (t).
    pub tilt_deg: f64,
    /// Vertical beam spreading angle, degrees (s).
    pub spread_deg: f64,
    /// Altitude of the sonar above the seabed, metres (h_r).
    pub altitude_m: f64,
    /// Vehicle pitch, degrees (θ_r; nose down positive, adding to the tilt).
    pub pitch_deg: f64,
    /// Vehicle yaw, degrees (ψ_r; adding to the azimuth).
    pub yaw_deg: f64,
}

impl Geometry {
    /// r_emin, the range where the beam's lower edge meets a flat seabed (eq. 1).
    pub fn r_emin(&self) -> f64 {
        self.altitude_m / (self.tilt_deg + self.spread_deg / 2.0).to_radians().sin()
    }

    /// r_emax, the range where the beam's upper edge meets it (eq. 2); infinite when the upper
    /// edge does not look down.
    pub fn r_emax(&self) -> f64 {
        let a = (self.tilt_deg - self.spread_deg / 2.0).to_radians();
        if a > 0.0 {
            self.altitude_m / a.sin()
        } else {
            f64::INFINITY
        }
    }

    /// The height above the seabed of a point seen at range `r_c` on the beam's lower edge
    /// (eq. 16: h = h_r − r_c sin(t + s/2)).
    pub fn height(&self, r_c: f64) -> f64 {
        self.altitude_m - r_c * (self.tilt_deg + self.spread_deg / 2.0).to_radians().sin()
    }

    /// The point at range `r_c` on the lower edge of the beam at azimuth `zeta_deg`, relative
    /// to the sonar: (forward, starboard, up), metres (eqs. 14-15 without x_r).
    pub fn point(&self, r_c: f64, zeta_deg: f64) -> [f64; 3] {
        let e = (self.tilt_deg + self.spread_deg / 2.0 + self.pitch_deg).to_radians();
        let z = (zeta_deg + self.yaw_deg).to_radians();
        let forward = (1.0 - e.sin().powi(2) - z.sin().powi(2)).max(0.0).sqrt();
        [r_c * forward, r_c * z.sin(), -r_c * e.sin()]
    }
}

/// The rows of an image in the front area (eq. 3: nearer than r_emin): 0 to I_min, with I_min
/// from eq. 1 in the corrected form, clamped to the image.
pub fn front_rows(img: &FlsImage, g: &Geometry) -> usize {
    let i_min = ((g.r_emin() - img.start_range_m) / img.range_resolution_m).round();
    i_min.clamp(0.0, img.n_ranges as f64) as usize
}

/// The normalised 5-tap Gaussian of eqs. 9-10.
pub fn gaussian(sigma: f64) -> [f64; 5] {
    let mut g = [0.0; 5];
    for (k, v) in g.iter_mut().enumerate() {
        let x = k as f64 - 2.0;
        *v = (-x * x / (2.0 * sigma * sigma)).exp();
    }
    let sum: f64 = g.iter().sum();
    g.map(|v| v / sum)
}

/// One beam's critical point: the row of the strongest rise in intensity within the front
/// area (eqs. 6-12), and that rise; None when the front area is too short for the filters or
/// nothing rises.
pub fn critical_row(img: &FlsImage, beam: usize, front: usize, sigma: f64) -> Option<(usize, f64)> {
    if front < 7 {
        return None;
    }
    let g = gaussian(sigma);
    let v = |i: usize| img.at(i, beam) as f64;
    // S_G (eq. 6) on rows 2 .. front − 2.
    let smooth: Vec<f64> = (2..front - 2)
        .map(|i| (0..5).map(|k| v(i + k - 2) * g[k]).sum())
        .collect();
    // S_D (eq. 7) on the rows with both neighbours smoothed; argmax (eq. 12).
    (1..smooth.len() - 1)
        .map(|k| (k + 2, smooth[k + 1] - smooth[k - 1]))
        .filter(|&(_, d)| d > 0.0)
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

/// The range of a row's centre, metres (eq. 13 for this image's window).
pub fn row_range(img: &FlsImage, row: usize) -> f64 {
    img.start_range_m + (row as f64 + 0.5) * img.range_resolution_m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::SampleFormat;

    /// The fusion paper's second configuration: tilt 30°, spread 14°, altitude 2.61 m.
    fn geometry() -> Geometry {
        Geometry {
            tilt_deg: 30.0,
            spread_deg: 14.0,
            altitude_m: 2.61,
            pitch_deg: 0.0,
            yaw_deg: 0.0,
        }
    }

    /// One beam: dark water, a highlight from `from_m` to `to_m`, then the seabed from r_emin.
    fn image(from_m: f64, to_m: f64) -> FlsImage {
        let g = geometry();
        let (res, start, n) = (0.01, 0.42, 500);
        let intensity = (0..n)
            .map(|i| {
                let r = start + (i as f64 + 0.5) * res;
                if r >= from_m && r < to_m {
                    200.0
                } else if r >= g.r_emin() {
                    80.0
                } else {
                    5.0
                }
            })
            .collect();
        FlsImage {
            time: sonarflow_runtime::Timestamp(0),
            ping_number: 0,
            device_ping_id: None,
            source: "test".into(),
            bearings_deg: vec![0.0],
            range_resolution_m: res,
            start_range_m: start,
            n_ranges: n,
            intensity,
            row_gains: None,
            sample_format: SampleFormat::U8,
            frequency_hz: 1.8e6,
            sound_speed_m_s: 1500.0,
            gain_percent: None,
            device_time: None,
            vertical_aperture_deg: Some(14.0),
            tilt_deg: Some(30.0),
            nav: None,
        }
    }

    #[test]
    fn the_field_of_view_meets_a_flat_seabed_where_eqs_1_and_2_say() {
        let g = geometry();
        assert!((g.r_emin() - 2.61 / 37f64.to_radians().sin()).abs() < 1e-12);
        assert!((g.r_emax() - 2.61 / 23f64.to_radians().sin()).abs() < 1e-12);
        // A point on the seabed at r_emin has height 0 (eq. 16), and lies 2.61 m down.
        assert!(g.height(g.r_emin()).abs() < 1e-12);
        let p = g.point(g.r_emin(), 0.0);
        assert!((p[2] + 2.61).abs() < 1e-12 && p[1].abs() < 1e-12, "{p:?}");
        assert!(
            (p[0] - 2.61 / 37f64.to_radians().tan()).abs() < 1e-9,
            "{p:?}"
        );
    }

    /// A synthetic beam with a highlight starting 0.8 m before r_emin: the critical point is
    /// at the highlight's near edge, and eq. 16 gives the height of a top seen there.
    #[test]
    fn a_known_highlight_gives_its_critical_point_and_height() {
        let g = geometry();
        let from = g.r_emin() - 0.8;
        let img = image(from, g.r_emin() - 0.2);
        let front = front_rows(&img, &g);
        assert_eq!(front, ((g.r_emin() - 0.42) / 0.01).round() as usize);
        let (row, rise) = critical_row(&img, 0, front, 1.0).unwrap();
        assert!(rise > 100.0, "{rise}");
        let r_c = row_range(&img, row);
        assert!(
            (r_c - from).abs() <= 0.015,
            "critical point at {r_c} m, highlight from {from} m"
        );
        // h = h_r − r_c sin(37°): 0.8 m nearer than r_emin is 0.8 sin 37° = 0.48 m up.
        let h = g.height(r_c);
        assert!((h - 0.8 * 37f64.to_radians().sin()).abs() < 0.01, "{h}");
    }

    #[test]
    fn no_highlight_no_critical_point() {
        let g = geometry();
        let img = image(0.0, 0.0);
        assert_eq!(critical_row(&img, 0, front_rows(&img, &g), 1.0), None);
        // A front area too short for the filters.
        assert_eq!(critical_row(&img, 0, 6, 1.0), None);
    }

    #[test]
    fn the_gaussian_is_normalised_and_symmetric() {
        let g = gaussian(1.0);
        assert!((g.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert_eq!(g[0], g[4]);
        assert!(g[2] > g[1] && g[1] > g[0]);
    }
}

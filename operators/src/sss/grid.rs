//! The map area of a batch of swaths (*Side-scan sonar based landmark detection for underwater
//! vehicles*, Section IV): a north-up grid of δ_m cells.

use crate::msg::SidescanPing;

/// The map area.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    pub origin_north_m: f64,
    pub origin_east_m: f64,
    pub resolution_m: f64,
    pub rows: usize,
    pub cols: usize,
}

impl Grid {
    /// A grid covering the given (north, east) points plus `margin_m` on every side.
    pub fn covering(
        points: impl IntoIterator<Item = (f64, f64)>,
        resolution_m: f64,
        margin_m: f64,
    ) -> Option<Grid> {
        let (mut n_min, mut n_max) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut e_min, mut e_max) = (f64::INFINITY, f64::NEG_INFINITY);
        for (n, e) in points {
            n_min = n_min.min(n);
            n_max = n_max.max(n);
            e_min = e_min.min(e);
            e_max = e_max.max(e);
        }
        if !(n_max.is_finite() && e_max.is_finite()) {
            return None;
        }
        let origin_north_m = ((n_max + margin_m) / resolution_m).ceil() * resolution_m;
        let origin_east_m = ((e_min - margin_m) / resolution_m).floor() * resolution_m;
        let rows = ((origin_north_m - (n_min - margin_m)) / resolution_m).ceil() as usize;
        let cols = ((e_max + margin_m - origin_east_m) / resolution_m).ceil() as usize;
        Some(Grid {
            origin_north_m,
            origin_east_m,
            resolution_m,
            rows,
            cols,
        })
    }

    /// A grid covering the swaths' positions plus `margin_m` on every side: with the sonar's
    /// range as the margin, the map of the paper's Table II and III ("617 · 655 cells with many
    /// empty cells" for 100 swaths), where the along-track margins are never observed.
    pub fn around_positions(
        pings: &[&SidescanPing],
        resolution_m: f64,
        margin_m: f64,
    ) -> Option<Grid> {
        let points = pings
            .iter()
            .filter_map(|p| p.nav.as_ref())
            .map(|n| (n.north_m, n.east_m));
        Grid::covering(points, resolution_m, margin_m)
    }

    /// A grid covering the swaths' footprints: each swath's position and the ends of its two
    /// sides at maximum range, plus the beam's spread at that range. Beyond 9σ of the
    /// acoustic axis Φ is saturated and no cell can be observed, so the margin is
    /// R·tan(9σ) + 1 m (R + 1 m for beams wider than 10°, where that stops being small).
    pub fn around_swaths(
        pings: &[&SidescanPing],
        resolution_m: f64,
        horizontal_opening_rad: f64,
    ) -> Option<Grid> {
        let range = pings.iter().map(|p| p.range_m).fold(0.0, f64::max);
        let spread = 4.5 * horizontal_opening_rad; // 9σ, σ = α_h / 2
        let margin = if spread < 45f64.to_radians() {
            range * spread.tan() + 1.0
        } else {
            range + 1.0
        };
        let ends = pings.iter().filter_map(|p| p.nav.as_ref()).flat_map(|nav| {
            let h = nav.heading_deg.unwrap_or(0.0).to_radians();
            let (dn, de) = (-h.sin() * range, h.cos() * range); // to starboard
            [
                (nav.north_m, nav.east_m),
                (nav.north_m + dn, nav.east_m + de),
                (nav.north_m - dn, nav.east_m - de),
            ]
        });
        Grid::covering(ends, resolution_m, margin)
    }

    /// The cell holding a point, if any.
    pub(crate) fn cell_of(&self, n: f64, e: f64) -> Option<(usize, usize)> {
        let r = ((self.origin_north_m - n) / self.resolution_m).floor();
        let c = ((e - self.origin_east_m) / self.resolution_m).floor();
        (r >= 0.0 && c >= 0.0 && (r as usize) < self.rows && (c as usize) < self.cols)
            .then_some((r as usize, c as usize))
    }
}

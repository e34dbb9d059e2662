//! Geodesy: WGS84 latitude/longitude ↔ a local tangent plane.
//!
//! **Local frame convention (used by every sonarflow message): NED.** `north_m`, `east_m` and
//! `down_m` are metres in the plane tangent to the WGS84 ellipsoid at a chosen origin, x north,
//! y east, z down. Heading is degrees clockwise from north; a vehicle's port side is to its left.
//! The conversion is exact (geodetic → ECEF → rotation), not a flat-earth approximation, so it
//! stays within millimetres of the ellipsoid over tens of kilometres.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

const A: f64 = 6_378_137.0;
const F: f64 = 1.0 / 298.257_223_563;
const E2: f64 = F * (2.0 - F);

/// A tangent plane anchored at a geodetic origin.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct LocalFrame {
    pub origin_lat_deg: f64,
    pub origin_lon_deg: f64,
    /// Ellipsoidal height of the origin, metres.
    pub origin_height_m: f64,
}

fn ecef(lat_deg: f64, lon_deg: f64, h: f64) -> [f64; 3] {
    let (lat, lon) = (lat_deg.to_radians(), lon_deg.to_radians());
    let n = A / (1.0 - E2 * lat.sin().powi(2)).sqrt();
    [
        (n + h) * lat.cos() * lon.cos(),
        (n + h) * lat.cos() * lon.sin(),
        (n * (1.0 - E2) + h) * lat.sin(),
    ]
}

/// ECEF to geodetic (Bowring's method refined by iteration to sub-millimetre).
fn geodetic(p: [f64; 3]) -> (f64, f64, f64) {
    let [x, y, z] = p;
    let lon = y.atan2(x);
    let r = (x * x + y * y).sqrt();
    let mut lat = z.atan2(r * (1.0 - E2));
    let mut h = 0.0;
    for _ in 0..6 {
        let n = A / (1.0 - E2 * lat.sin().powi(2)).sqrt();
        h = r / lat.cos() - n;
        lat = z.atan2(r * (1.0 - E2 * n / (n + h)));
    }
    (lat.to_degrees(), lon.to_degrees(), h)
}

impl LocalFrame {
    pub fn new(origin_lat_deg: f64, origin_lon_deg: f64) -> Self {
        LocalFrame {
            origin_lat_deg,
            origin_lon_deg,
            origin_height_m: 0.0,
        }
    }

    /// Geodetic to local (north, east, down), metres.
    pub fn to_local(&self, lat_deg: f64, lon_deg: f64, height_m: f64) -> [f64; 3] {
        let o = ecef(
            self.origin_lat_deg,
            self.origin_lon_deg,
            self.origin_height_m,
        );
        let p = ecef(lat_deg, lon_deg, height_m);
        let d = [p[0] - o[0], p[1] - o[1], p[2] - o[2]];
        let (lat, lon) = (
            self.origin_lat_deg.to_radians(),
            self.origin_lon_deg.to_radians(),
        );
        let (sl, cl, so, co) = (lat.sin(), lat.cos(), lon.sin(), lon.cos());
        let north = -sl * co * d[0] - sl * so * d[1] + cl * d[2];
        let east = -so * d[0] + co * d[1];
        let down = -(cl * co * d[0] + cl * so * d[1] + sl * d[2]);
        [north, east, down]
    }

    /// Local (north, east, down) to geodetic (lat, lon, height).
    pub fn to_geodetic(&self, ned: [f64; 3]) -> (f64, f64, f64) {
        let [n, e, dn] = ned;
        let (lat, lon) = (
            self.origin_lat_deg.to_radians(),
            self.origin_lon_deg.to_radians(),
        );
        let (sl, cl, so, co) = (lat.sin(), lat.cos(), lon.sin(), lon.cos());
        let up = -dn;
        let dx = -sl * co * n - so * e + cl * co * up;
        let dy = -sl * so * n + co * e + cl * so * up;
        let dz = cl * n + sl * up;
        let o = ecef(
            self.origin_lat_deg,
            self.origin_lon_deg,
            self.origin_height_m,
        );
        geodetic([o[0] + dx, o[1] + dy, o[2] + dz])
    }
}

/// Length of the meridian arc from the equator to `lat_deg` on WGS84 (series to e^8), metres.
pub fn meridian_arc_m(lat_deg: f64) -> f64 {
    let phi = lat_deg.to_radians();
    let e4 = E2 * E2;
    let e6 = e4 * E2;
    let e8 = e6 * E2;
    let a0 = 1.0 - E2 / 4.0 - 3.0 * e4 / 64.0 - 5.0 * e6 / 256.0 - 175.0 * e8 / 16384.0;
    let a2 = 3.0 / 8.0 * (E2 + e4 / 4.0 + 15.0 * e6 / 128.0 - 455.0 * e8 / 4096.0);
    let a4 = 15.0 / 256.0 * (e4 + 3.0 * e6 / 4.0 - 77.0 * e8 / 128.0);
    let a6 = 35.0 / 3072.0 * (e6 - 41.0 * e8 / 32.0);
    let a8 = -315.0 / 131072.0 * e8;
    A * (a0 * phi - a2 * (2.0 * phi).sin() + a4 * (4.0 * phi).sin() - a6 * (6.0 * phi).sin()
        + a8 * (8.0 * phi).sin())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn origin_maps_to_zero() {
        let f = LocalFrame::new(48.44545, -68.827935);
        let p = f.to_local(48.44545, -68.827935, 0.0);
        assert!(p.iter().all(|v| v.abs() < 1e-6), "{p:?}");
    }

    #[test]
    fn round_trip_is_sub_millimetre_over_10_km() {
        let f = LocalFrame::new(36.8788, -111.5142);
        for &(n, e) in &[
            (10_000.0, 0.0),
            (0.0, 10_000.0),
            (-7071.0, 7071.0),
            (3.5, -9999.0),
        ] {
            let (lat, lon, h) = f.to_geodetic([n, e, 0.0]);
            let back = f.to_local(lat, lon, h);
            assert!(
                (back[0] - n).abs() < 1e-3 && (back[1] - e).abs() < 1e-3,
                "{back:?}"
            );
        }
    }

    #[test]
    fn north_along_the_meridian_matches_the_arc_length() {
        // A point 10 km of arc north of the origin lies ~10 km north in the tangent plane; the
        // plane is a chord, so it is shorter by the curvature term s³/(24R²) ≈ 1 mm, and lifted
        // by s²/(2R) ≈ 7.8 m below the plane (positive down).
        let lat0 = 48.0;
        let f = LocalFrame::new(lat0, -68.0);
        // Find the latitude 10 km of arc north by bisection on the arc length.
        let target = meridian_arc_m(lat0) + 10_000.0;
        let (mut lo, mut hi) = (lat0, lat0 + 1.0);
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if meridian_arc_m(mid) < target {
                lo = mid
            } else {
                hi = mid
            }
        }
        let p = f.to_local(lo, -68.0, 0.0);
        let chord = (p[0] * p[0] + p[2] * p[2]).sqrt();
        assert!((chord - 10_000.0).abs() < 0.02, "chord {chord}");
        assert!(p[1].abs() < 1e-6);
        assert!(p[2] > 7.0 && p[2] < 8.5, "drop below the plane {}", p[2]);
    }

    #[test]
    fn east_distance_matches_the_parallel_radius() {
        // Along a parallel, 0.01° of longitude spans N cos(lat) * 0.01° (to centimetres).
        let lat = 60.0_f64;
        let f = LocalFrame::new(lat, 10.0);
        let n = A / (1.0 - E2 * lat.to_radians().sin().powi(2)).sqrt();
        let expected = n * lat.to_radians().cos() * 0.01_f64.to_radians();
        let p = f.to_local(lat, 10.01, 0.0);
        let chord = (p[1] * p[1] + p[0] * p[0] + p[2] * p[2]).sqrt();
        assert!((chord - expected).abs() < 0.01, "{chord} vs {expected}");
    }
}

//! The map generator the paper compares against, its reference [20] (Table II).

use super::grid::Grid;
use crate::msg::{SidescanPing, SonarMap, SwathPose};
use std::f64::consts::FRAC_PI_2;

/// The kNN map generation of the paper's reference [20]: every valid bin is placed on the
/// seabed (flat-seabed ground range from slant range and altitude); each cell takes the mean
/// of its `k` nearest bins if the nearest lies within `max_distance_m`. Bins are
/// bucketed by cell for the search.
pub fn map_knn(pings: &[&SidescanPing], grid: Grid, k: usize, max_distance_m: f64) -> SonarMap {
    let cells = grid.rows * grid.cols;
    let mut buckets: Vec<Vec<(f32, f32, f32)>> = vec![Vec::new(); cells];
    let mut swaths = Vec::new();
    for p in pings {
        let Some(nav) = p.nav.as_ref() else { continue };
        let Some(alt) = nav.altitude_m else { continue };
        let h = nav.heading_deg.unwrap_or(0.0).to_radians();
        swaths.push(SwathPose {
            time: p.time,
            ping_number: p.ping_number,
            north_m: nav.north_m,
            east_m: nav.east_m,
            heading_deg: nav.heading_deg.unwrap_or(0.0),
            altitude_m: alt,
            lat_deg: nav.lat_deg,
            lon_deg: nav.lon_deg,
        });
        for (side, bins) in [(-1.0, &p.port), (1.0, &p.starboard)] {
            let dir = h + side * FRAC_PI_2;
            for (i, &v) in bins.iter().enumerate() {
                if !v.is_finite() {
                    continue;
                }
                let r = (i as f64 + 0.5) * p.bin_size_m;
                if r <= alt {
                    continue;
                }
                let g = (r * r - alt * alt).sqrt();
                let (n, e) = (nav.north_m + g * dir.cos(), nav.east_m + g * dir.sin());
                if let Some((rr, cc)) = grid.cell_of(n, e) {
                    buckets[rr * grid.cols + cc].push((n as f32, e as f32, v));
                }
            }
        }
    }
    let reach = (max_distance_m / grid.resolution_m).ceil() as i64;
    let max2 = (max_distance_m * max_distance_m) as f32;
    let mut intensity = vec![f32::NAN; cells];
    let mut near: Vec<(f32, f32)> = Vec::new();
    for r in 0..grid.rows as i64 {
        for c in 0..grid.cols as i64 {
            let (cn, ce) = (
                grid.origin_north_m - (r as f64 + 0.5) * grid.resolution_m,
                grid.origin_east_m + (c as f64 + 0.5) * grid.resolution_m,
            );
            near.clear();
            for dr in -reach..=reach {
                for dc in -reach..=reach {
                    let (nr, nc) = (r + dr, c + dc);
                    if nr < 0 || nc < 0 || nr >= grid.rows as i64 || nc >= grid.cols as i64 {
                        continue;
                    }
                    for &(n, e, v) in &buckets[(nr * grid.cols as i64 + nc) as usize] {
                        let d2 = (n - cn as f32).powi(2) + (e - ce as f32).powi(2);
                        if d2 <= max2 {
                            near.push((d2, v));
                        }
                    }
                }
            }
            if near.is_empty() {
                continue;
            }
            let k = k.max(1).min(near.len());
            near.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0));
            intensity[(r * grid.cols as i64 + c) as usize] =
                near[..k].iter().map(|x| x.1).sum::<f32>() / k as f32;
        }
    }
    SonarMap {
        time: swaths.last().map(|s| s.time).unwrap_or_default(),
        batch: 0,
        origin_north_m: grid.origin_north_m,
        origin_east_m: grid.origin_east_m,
        resolution_m: grid.resolution_m,
        rows: grid.rows,
        cols: grid.cols,
        weight: intensity
            .iter()
            .map(|v| if v.is_finite() { 1.0 } else { 0.0 })
            .collect(),
        intensity,
        observer_offsets: vec![0; cells + 1],
        observers: Vec::new(),
        swaths,
    }
}

//! A particle's landmark map for FastSLAM (see [`super::fastslam`]): point landmarks with
//! their EKF, in square tiles shared copy-on-write.

use nalgebra::Matrix2;
use std::collections::HashMap;
use std::sync::Arc;

/// A 2×2 covariance (north, east), kept exactly symmetric.
pub type Cov2 = Matrix2<f64>;

/// A symmetric 2×2 covariance stored as its upper triangle (a, b, d): a landmark then takes
/// 48 bytes instead of 56 in every particle's map (the filter computes on [`Cov2`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PackedCov([f64; 3]);

impl PackedCov {
    pub fn matrix(&self) -> Cov2 {
        let [a, b, d] = self.0;
        Cov2::new(a, b, b, d)
    }

    /// (a, b, d) of [[a, b], [b, d]].
    pub fn upper(&self) -> [f64; 3] {
        self.0
    }
}

impl From<Cov2> for PackedCov {
    fn from(m: Cov2) -> PackedCov {
        PackedCov([m[(0, 0)], m[(0, 1)], m[(1, 1)]])
    }
}

/// A landmark's EKF: mean (north, east) and covariance; how often it was observed.
#[derive(Clone, Debug, PartialEq)]
pub struct Landmark {
    pub mean: [f64; 2],
    pub cov: PackedCov,
    pub hits: u32,
}

/// A hasher for tile keys: one multiply per word (the default SipHash was a fifth of the
/// filter's time, in the nearest-landmark search's nine tile lookups per point).
#[derive(Clone, Copy, Debug, Default)]
pub struct TileHasher(u64);

impl std::hash::Hasher for TileHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }

    fn write_i32(&mut self, v: i32) {
        self.write_u64(v as u32 as u64);
    }

    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

type Tiles = HashMap<(i32, i32), Arc<Vec<Landmark>>, std::hash::BuildHasherDefault<TileHasher>>;

/// Where a landmark is in a [`Map`]: its tile and its place in the tile.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LandmarkRef {
    tile: (i32, i32),
    index: u32,
}

/// A particle's map: landmarks in square tiles at least as wide as the association gate, each
/// tile shared copy-on-write (`Arc`) on its own. The tiles are the spatial index (the nearest
/// landmark within the gate lies in the point's tile or one of its 8 neighbours), and a
/// particle that changes a few landmarks copies only their tiles: copying a whole map after
/// each resampling would cost every particle O(landmarks) per update.
#[derive(Clone, Debug, Default)]
pub struct Map {
    tile_m: f64,
    tiles: Tiles,
    len: usize,
}

impl Map {
    /// An empty map with tiles `tile_m` wide (at least the association gate).
    pub fn new(tile_m: f64) -> Self {
        Map {
            tile_m,
            tiles: Tiles::default(),
            len: 0,
        }
    }

    fn tile(&self, p: [f64; 2]) -> (i32, i32) {
        let t = |x: f64| (x / self.tile_m).floor().clamp(-1e9, 1e9) as i32;
        (t(p[0]), t(p[1]))
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Every landmark (in no particular order).
    pub fn landmarks(&self) -> impl Iterator<Item = &Landmark> {
        self.tiles.values().flat_map(|t| t.iter())
    }

    pub fn get(&self, r: LandmarkRef) -> &Landmark {
        &self.tiles[&r.tile][r.index as usize]
    }

    /// The landmark nearest `p` within `gate` metres (`gate` at most the tile width).
    pub fn nearest(&self, p: [f64; 2], gate: f64) -> Option<LandmarkRef> {
        let (ci, cj) = self.tile(p);
        let mut best = None;
        let mut best_d2 = gate * gate;
        for di in -1..=1 {
            for dj in -1..=1 {
                let key = (ci + di, cj + dj);
                let Some(tile) = self.tiles.get(&key) else {
                    continue;
                };
                for (k, lm) in tile.iter().enumerate() {
                    let d2 = (lm.mean[0] - p[0]).powi(2) + (lm.mean[1] - p[1]).powi(2);
                    if d2 <= best_d2 {
                        best_d2 = d2;
                        best = Some(LandmarkRef {
                            tile: key,
                            index: k as u32,
                        });
                    }
                }
            }
        }
        best
    }

    /// [`Map::nearest`] by scanning every landmark (the benchmark's baseline).
    pub fn nearest_linear(&self, p: [f64; 2], gate: f64) -> Option<LandmarkRef> {
        let mut best = None;
        let mut best_d2 = gate * gate;
        for (key, tile) in &self.tiles {
            for (k, lm) in tile.iter().enumerate() {
                let d2 = (lm.mean[0] - p[0]).powi(2) + (lm.mean[1] - p[1]).powi(2);
                if d2 <= best_d2 {
                    best_d2 = d2;
                    best = Some(LandmarkRef {
                        tile: *key,
                        index: k as u32,
                    });
                }
            }
        }
        best
    }

    pub fn add(&mut self, lm: Landmark) {
        let key = self.tile(lm.mean);
        Arc::make_mut(self.tiles.entry(key).or_default()).push(lm);
        self.len += 1;
    }

    /// Replaces a landmark (moving it to another tile if its mean left its own).
    pub fn set(&mut self, r: LandmarkRef, lm: Landmark) {
        let key = self.tile(lm.mean);
        let Some(tile) = self.tiles.get_mut(&r.tile) else {
            return;
        };
        let tile = Arc::make_mut(tile);
        if key == r.tile {
            tile[r.index as usize] = lm;
            return;
        }
        tile.swap_remove(r.index as usize);
        if tile.is_empty() {
            self.tiles.remove(&r.tile);
        }
        self.len -= 1;
        self.add(lm);
    }
}

/// The narrowest tile: a few landmarks of a wall each (they lie 1-3 m apart).
pub const TILE_MIN_M: f64 = 4.0;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn the_grid_index_finds_what_a_full_scan_finds() {
        let mut rng = Rng::new(9);
        let mut map = Map::new(4.0);
        for _ in 0..500 {
            map.add(Landmark {
                mean: [rng.range(-20.0, 20.0), rng.range(-20.0, 20.0)],
                cov: Cov2::identity().into(),
                hits: 1,
            });
        }
        // Move some, some of them to other tiles.
        for _ in 0..70 {
            let p = [rng.range(-20.0, 20.0), rng.range(-20.0, 20.0)];
            if let Some(r) = map.nearest(p, 4.0) {
                let lm = map.get(r).clone();
                let mean = [lm.mean[0] + rng.range(-3.0, 3.0), lm.mean[1]];
                map.set(r, Landmark { mean, ..lm });
            }
        }
        assert_eq!((map.len(), map.landmarks().count()), (500, 500));
        let mut found = 0;
        for _ in 0..2000 {
            let p = [rng.range(-22.0, 22.0), rng.range(-22.0, 22.0)];
            let (a, b) = (map.nearest(p, 1.5), map.nearest_linear(p, 1.5));
            let d = |id: Option<LandmarkRef>| {
                id.map(|i| {
                    let m = map.get(i).mean;
                    (m[0] - p[0]).hypot(m[1] - p[1])
                })
            };
            assert_eq!(d(a), d(b), "at {p:?}");
            found += a.is_some() as usize;
        }
        assert!(found > 500, "{found} of 2000 queries near a landmark");
    }
}

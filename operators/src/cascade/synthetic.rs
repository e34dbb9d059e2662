//! Synthetic labelled tiles for the tests of the cascade and of `sss.cascade`: speckled seabed
//! (grey 90, σ 25) with up to three objects each, a bright echo (3 px, 230) and a dark shadow
//! beyond it along range (12 px, 15), 8 px along track. Not sonar: a pattern a working
//! cascade must learn.

use super::image::Gray;
use super::model::Rect;
use crate::formats::labelled::{Side, Tile};
use crate::rng::Rng;

/// `n` tiles of 160 × 120 px, deterministic for `seed`.
pub fn tiles(n: usize, seed: u64) -> Vec<Tile> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|k| {
            let mut img = Gray::new(160, 120);
            for v in &mut img.px {
                *v = (90.0 + 25.0 * rng.normal()).clamp(0.0, 255.0) as f32;
            }
            let mut boxes: Vec<Rect> = Vec::new();
            for _ in 0..3 {
                let x = 10 + (rng.uniform() * 120.0) as usize;
                let y = 5 + (rng.uniform() * 100.0) as usize;
                if boxes.iter().any(|b| (b.y - y as f64).abs() < 14.0) {
                    continue;
                }
                for j in y..y + 8 {
                    for i in x..x + 15 {
                        img.px[j * 160 + i] = if i < x + 3 { 230.0 } else { 15.0 };
                    }
                }
                boxes.push(Rect {
                    x: x as f64,
                    y: y as f64,
                    w: 15.0,
                    h: 8.0,
                });
            }
            Tile {
                name: format!("synthetic {k}"),
                path: format!("synthetic_{k}.png").into(),
                source: "synthetic",
                side: Side::Starboard,
                image: img,
                classes: vec![0; boxes.len()],
                boxes,
                x0: 0,
                mirrored: false,
                labelled: true,
            }
        })
        .collect()
}

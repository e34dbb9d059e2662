//! The cascade's features (Section III-A of the cascade paper).
//!
//! - **Two-region features** (Fig. 5, 7): a rectangle split along the range axis into a
//!   bright part nearer the sonar and a dark part beyond it, in proportions dark:bright of
//!   1:2, 1:1, 2:1, 4:1 and 8:1 (the paper finds 8:1 the most discriminative). The value is
//!   the bright part's mean less the dark part's mean over the window's standard deviation
//!   (Viola-Jones's variance normalisation, from the squared integral image). Ours are means
//!   rather than the paper's plain sums: with a stump the two differ only by the weighting of
//!   the two parts, and means make a feature's value independent of its size.
//! - **Along-track features** (ours, not the paper's; Viola and Jones's vertical two- and
//!   three-rectangle features): an `Edge`, the upper half's mean less the lower half's, and a
//!   `Band`, the mean of two flanks above and below less the mean of the band between them
//!   (positive for a dark band: a shadow that ends along the track). The paper's features all
//!   run along range, so a window of seabed whose echo falls off with range, or the band of
//!   first returns beside the nadir, looks to them like an object; an object's echo and
//!   shadow end along the track and those bands do not. Measured in `docs/pipelines/sss-cascade.md`.
//! - **Boundary-to-centroid distance** (after the paper's [24]): the window is thresholded
//!   into bright (above mean + 1 σ) and dark (below mean − 0.5 σ) pixels; for the largest
//!   4-connected component of each, the distances from its boundary pixels to its centroid,
//!   in window heights, give two features, their mean (the object's size) and their
//!   coefficient of variation (its shape: 0 for a disc). The paper does not give its exact
//!   form; this is ours. An absent component gives −1.
//!
//! Every window is seen with range increasing rightwards: port-side images are mirrored
//! before they are scanned (equivalent to mirroring the features, and done once per image).

use super::image::{Gray, Integral};
use serde::{Deserialize, Serialize};
use std::cell::OnceCell;

/// Dark:bright proportions of the two-region features.
pub const PROPORTIONS: [f64; 5] = [0.5, 1.0, 2.0, 4.0, 8.0];

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Region {
    Bright,
    Dark,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Statistic {
    /// Mean boundary-to-centroid distance, window heights.
    Mean,
    /// Its standard deviation over its mean.
    Spread,
}

/// One feature of a window (coordinates in window pixels, range increasing with x).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Feature {
    /// Bright `[x, x + bright_w)`, dark `[x + bright_w, x + bright_w + dark_w)`, rows `[y, y + h)`.
    TwoRegion {
        x: u8,
        y: u8,
        bright_w: u8,
        dark_w: u8,
        h: u8,
    },
    /// Rows `[y, y + h/2)` less rows `[y + h/2, y + h)`, columns `[x, x + w)`.
    Edge {
        x: u8,
        y: u8,
        w: u8,
        h: u8,
    },
    /// Flanks `[y, y + flank)` and `[y + flank + band, y + 2 flank + band)` less the band
    /// between them, columns `[x, x + w)`.
    Band {
        x: u8,
        y: u8,
        w: u8,
        flank: u8,
        band: u8,
    },
    Centroid {
        region: Region,
        stat: Statistic,
    },
}

impl Feature {
    /// Whether the feature lies inside a `w × h` window and has no empty part.
    pub fn fits(&self, w: usize, h: usize) -> bool {
        let (x, y, fw, fh, parts_ok) = match *self {
            Feature::TwoRegion {
                x,
                y,
                bright_w,
                dark_w,
                h,
            } => (
                x,
                y,
                bright_w as usize + dark_w as usize,
                h as usize,
                bright_w > 0 && dark_w > 0 && h > 0,
            ),
            Feature::Edge { x, y, w, h } => (x, y, w as usize, h as usize, w > 0 && h >= 2),
            Feature::Band {
                x,
                y,
                w,
                flank,
                band,
            } => (
                x,
                y,
                w as usize,
                2 * flank as usize + band as usize,
                w > 0 && flank > 0 && band > 0,
            ),
            Feature::Centroid { .. } => return true,
        };
        parts_ok && x as usize + fw <= w && y as usize + fh <= h
    }
}

/// Which features training may choose from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FeatureSet {
    /// The paper's: two-region features along range and the centroid distances.
    Paper,
    /// The paper's and the along-track `Edge` and `Band` features.
    #[default]
    AlongTrack,
}

/// The features of `set` for a `w × h` window.
pub fn pool_of(set: FeatureSet, w: usize, h: usize) -> Vec<Feature> {
    let all = pool(w, h);
    match set {
        FeatureSet::AlongTrack => all,
        FeatureSet::Paper => all
            .into_iter()
            .filter(|f| !matches!(f, Feature::Edge { .. } | Feature::Band { .. }))
            .collect(),
    }
}

/// Every feature of a `w × h` window: the two-region features at every position and size
/// (heights and rows in steps of 2 pixels), the along-track features (widths and columns in
/// steps of 2 pixels, flanks of 1-4 rows) and the four centroid-distance features.
pub fn pool(w: usize, h: usize) -> Vec<Feature> {
    let mut out = Vec::new();
    for total in 3..=w {
        let mut splits: Vec<(usize, usize)> = PROPORTIONS
            .iter()
            .map(|r| {
                let b = ((total as f64 / (1.0 + r)).round() as usize).clamp(1, total - 1);
                (b, total - b)
            })
            .collect();
        splits.dedup();
        for x in 0..=w - total {
            for &(b, d) in &splits {
                for fh in (2..=h).step_by(2) {
                    for y in (0..=h - fh).step_by(2) {
                        out.push(Feature::TwoRegion {
                            x: x as u8,
                            y: y as u8,
                            bright_w: b as u8,
                            dark_w: d as u8,
                            h: fh as u8,
                        });
                    }
                }
            }
        }
    }
    for fw in (2..=w).step_by(2) {
        for x in (0..=w - fw).step_by(2) {
            for fh in (2..=h).step_by(2) {
                for y in 0..=h - fh {
                    out.push(Feature::Edge {
                        x: x as u8,
                        y: y as u8,
                        w: fw as u8,
                        h: fh as u8,
                    });
                }
            }
            for flank in 1..=4usize {
                for band in (2..=h.saturating_sub(2 * flank)).step_by(2) {
                    for y in 0..=h - 2 * flank - band {
                        out.push(Feature::Band {
                            x: x as u8,
                            y: y as u8,
                            w: fw as u8,
                            flank: flank as u8,
                            band: band as u8,
                        });
                    }
                }
            }
        }
    }
    for region in [Region::Bright, Region::Dark] {
        for stat in [Statistic::Mean, Statistic::Spread] {
            out.push(Feature::Centroid { region, stat });
        }
    }
    out
}

/// A window of an image (a training patch, or a position on a pyramid level), with its mean
/// and standard deviation from the integral images.
pub struct Window<'a> {
    img: &'a Gray,
    ii: &'a Integral,
    x: usize,
    y: usize,
    w: usize,
    h: usize,
    mean: f64,
    inv_sigma: f64,
    shape: OnceCell<[f32; 4]>,
}

impl<'a> Window<'a> {
    /// The `w × h` window at (x, y); the caller keeps it inside the image.
    pub fn new(img: &'a Gray, ii: &'a Integral, x: usize, y: usize, w: usize, h: usize) -> Self {
        let n = (w * h) as f64;
        let mean = ii.rect(x, y, w, h) / n;
        let var = (ii.rect_sq(x, y, w, h) / n - mean * mean).max(0.0);
        // A flat window (σ below one grey level) is normalised by 1, not blown up.
        let inv_sigma = 1.0 / var.sqrt().max(1.0);
        Window {
            img,
            ii,
            x,
            y,
            w,
            h,
            mean,
            inv_sigma,
            shape: OnceCell::new(),
        }
    }

    /// The window's mean and standard deviation (at least 1).
    pub fn mean_sigma(&self) -> (f64, f64) {
        (self.mean, 1.0 / self.inv_sigma)
    }

    /// Sum of the pixels of a rectangle in window coordinates.
    pub fn rect(&self, x: usize, y: usize, w: usize, h: usize) -> f64 {
        self.ii.rect(self.x + x, self.y + y, w, h)
    }

    pub fn value(&self, f: &Feature) -> f32 {
        match *f {
            Feature::TwoRegion {
                x,
                y,
                bright_w,
                dark_w,
                h,
            } => {
                let (x, y, b, d, h) = (
                    self.x + x as usize,
                    self.y + y as usize,
                    bright_w as usize,
                    dark_w as usize,
                    h as usize,
                );
                let bright = self.ii.rect(x, y, b, h) / (b * h) as f64;
                let dark = self.ii.rect(x + b, y, d, h) / (d * h) as f64;
                ((bright - dark) * self.inv_sigma) as f32
            }
            Feature::Edge { x, y, w, h } => {
                let (x, y, w, half) = (x as usize, y as usize, w as usize, h as usize / 2);
                let n = (w * half) as f64;
                let top = self.rect(x, y, w, half) / n;
                let bottom = self.rect(x, y + half, w, half) / n;
                ((top - bottom) * self.inv_sigma) as f32
            }
            Feature::Band {
                x,
                y,
                w,
                flank,
                band,
            } => {
                let (x, y, w, f, b) = (
                    x as usize,
                    y as usize,
                    w as usize,
                    flank as usize,
                    band as usize,
                );
                let flanks =
                    (self.rect(x, y, w, f) + self.rect(x, y + f + b, w, f)) / (2 * w * f) as f64;
                let centre = self.rect(x, y + f, w, b) / (w * b) as f64;
                ((flanks - centre) * self.inv_sigma) as f32
            }
            Feature::Centroid { region, stat } => {
                let s = self.shape.get_or_init(|| self.shape_features());
                let k = match region {
                    Region::Bright => 0,
                    Region::Dark => 2,
                } + match stat {
                    Statistic::Mean => 0,
                    Statistic::Spread => 1,
                };
                s[k]
            }
        }
    }

    /// [bright mean, bright spread, dark mean, dark spread] (see the module docs).
    fn shape_features(&self) -> [f32; 4] {
        let sigma = 1.0 / self.inv_sigma;
        let mut bright = vec![false; self.w * self.h];
        let mut dark = vec![false; self.w * self.h];
        for j in 0..self.h {
            for i in 0..self.w {
                let v = self.img.at(self.x + i, self.y + j) as f64;
                bright[j * self.w + i] = v > self.mean + sigma;
                dark[j * self.w + i] = v < self.mean - 0.5 * sigma;
            }
        }
        let (bm, bs) = boundary_distance(&bright, self.w, self.h);
        let (dm, ds) = boundary_distance(&dark, self.w, self.h);
        [bm, bs, dm, ds]
    }
}

/// Mean and coefficient of variation of the boundary-to-centroid distances of the mask's
/// largest 4-connected component, in units of the mask's height; (−1, −1) when the largest
/// component has fewer than 3 pixels.
pub fn boundary_distance(mask: &[bool], w: usize, h: usize) -> (f32, f32) {
    let mut label = vec![0u32; mask.len()];
    let mut best: Vec<usize> = Vec::new();
    let mut stack = Vec::new();
    let mut next = 0u32;
    for start in 0..mask.len() {
        if !mask[start] || label[start] != 0 {
            continue;
        }
        next += 1;
        let mut comp = Vec::new();
        label[start] = next;
        stack.push(start);
        while let Some(p) = stack.pop() {
            comp.push(p);
            let (x, y) = (p % w, p / w);
            let mut visit = |q: usize| {
                if mask[q] && label[q] == 0 {
                    label[q] = next;
                    stack.push(q);
                }
            };
            if x > 0 {
                visit(p - 1);
            }
            if x + 1 < w {
                visit(p + 1);
            }
            if y > 0 {
                visit(p - w);
            }
            if y + 1 < h {
                visit(p + w);
            }
        }
        if comp.len() > best.len() {
            best = comp;
        }
    }
    if best.len() < 3 {
        return (-1.0, -1.0);
    }
    let n = best.len() as f64;
    let cx = best.iter().map(|p| (p % w) as f64).sum::<f64>() / n;
    let cy = best.iter().map(|p| (p / w) as f64).sum::<f64>() / n;
    let id = label[best[0]];
    let inside = |x: isize, y: isize| {
        x >= 0
            && y >= 0
            && (x as usize) < w
            && (y as usize) < h
            && label[y as usize * w + x as usize] == id
    };
    let d: Vec<f64> = best
        .iter()
        .filter(|&&p| {
            let (x, y) = ((p % w) as isize, (p / w) as isize);
            !(inside(x - 1, y) && inside(x + 1, y) && inside(x, y - 1) && inside(x, y + 1))
        })
        .map(|&p| ((p % w) as f64 - cx).hypot((p / w) as f64 - cy))
        .collect();
    let m = d.iter().sum::<f64>() / d.len() as f64;
    let var = d.iter().map(|v| (v - m).powi(2)).sum::<f64>() / d.len() as f64;
    let spread = if m > 0.0 { var.sqrt() / m } else { 0.0 };
    ((m / h as f64) as f32, spread as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 24 × 12 window: grey 100 with a bright echo (200) in columns 4-5 and a dark shadow (20)
    /// in columns 6-21, rows 2-9.
    fn echo_and_shadow() -> Gray {
        let mut img = Gray::new(24, 12);
        for y in 0..12 {
            for x in 0..24 {
                let v = match (x, (2..10).contains(&y)) {
                    (4..=5, true) => 200.0,
                    (6..=21, true) => 20.0,
                    _ => 100.0,
                };
                img.px[y * 24 + x] = v;
            }
        }
        img
    }

    #[test]
    fn a_two_region_feature_on_a_hand_made_window() {
        let img = echo_and_shadow();
        let ii = Integral::new(&img);
        let win = Window::new(&img, &ii, 0, 0, 24, 12);
        // 8:1 over the echo and shadow: bright mean 200, dark mean 20.
        let f = Feature::TwoRegion {
            x: 4,
            y: 2,
            bright_w: 2,
            dark_w: 16,
            h: 8,
        };
        let n = 288.0;
        let sum: f64 = img.px.iter().map(|&v| v as f64).sum();
        let sq: f64 = img.px.iter().map(|&v| (v as f64).powi(2)).sum();
        let sigma = (sq / n - (sum / n).powi(2)).sqrt();
        let want = (180.0 / sigma) as f32;
        assert!(
            (win.value(&f) - want).abs() < 1e-4,
            "{} vs {want}",
            win.value(&f)
        );
        // The mirrored window has the echo beyond the shadow: a negative value there.
        let m = img.mirrored();
        let mi = Integral::new(&m);
        let mw = Window::new(&m, &mi, 0, 0, 24, 12);
        let g = Feature::TwoRegion {
            x: 2,
            y: 2,
            bright_w: 16,
            dark_w: 2,
            h: 8,
        };
        assert!(mw.value(&g) < -1.0, "{}", mw.value(&g));
    }

    #[test]
    fn the_centroid_distance_of_a_square_and_of_nothing() {
        // A 5 × 5 square centred at (5, 5) in a 11 × 11 mask: boundary pixels at distances 2
        // (edge midpoints) to 2√2 (corners).
        let mut mask = vec![false; 121];
        for y in 3..8 {
            for x in 3..8 {
                mask[y * 11 + x] = true;
            }
        }
        let (m, s) = boundary_distance(&mask, 11, 11);
        let d: Vec<f64> = (3..8)
            .flat_map(|y| (3..8).map(move |x| (x, y)))
            .filter(|&(x, y)| x == 3 || x == 7 || y == 3 || y == 7)
            .map(|(x, y)| (x as f64 - 5.0).hypot(y as f64 - 5.0))
            .collect();
        let want = d.iter().sum::<f64>() / d.len() as f64 / 11.0;
        assert!((m as f64 - want).abs() < 1e-6, "{m} vs {want}");
        assert!(s > 0.0 && s < 0.2, "{s}");
        assert_eq!(boundary_distance(&[false; 121], 11, 11), (-1.0, -1.0));
    }

    #[test]
    fn along_track_features_on_a_hand_made_window() {
        let img = echo_and_shadow();
        let ii = Integral::new(&img);
        let win = Window::new(&img, &ii, 0, 0, 24, 12);
        let (_, sigma) = win.mean_sigma();
        // Flanks rows 0-1 and 10-11 (grey 100) around the shadow's rows 2-9 (20).
        let band = Feature::Band {
            x: 8,
            y: 0,
            w: 12,
            flank: 2,
            band: 8,
        };
        let want = (80.0 / sigma) as f32;
        assert!(
            (win.value(&band) - want).abs() < 1e-4,
            "{}",
            win.value(&band)
        );
        // Rows 0-1 (100) over rows 2-3 (shadow, 20) in the shadow's columns; the echo's
        // columns 4-5 give 100 over 200.
        let edge = Feature::Edge {
            x: 8,
            y: 0,
            w: 12,
            h: 4,
        };
        assert!((win.value(&edge) - want).abs() < 1e-4);
        let echo = Feature::Edge {
            x: 4,
            y: 0,
            w: 2,
            h: 4,
        };
        assert!((win.value(&echo) + (100.0 / sigma) as f32).abs() < 1e-4);
        assert!(band.fits(24, 12) && !band.fits(24, 11));
        let paper = pool_of(FeatureSet::Paper, 24, 12);
        assert!(paper
            .iter()
            .all(|f| !matches!(f, Feature::Edge { .. } | Feature::Band { .. })));
        assert!(pool(24, 12).len() > paper.len() + 5_000);
    }

    #[test]
    fn the_pool_holds_every_proportion_inside_the_window() {
        let p = pool(24, 12);
        assert!(p.iter().all(|f| f.fits(24, 12)));
        assert!(p.len() > 20_000, "{}", p.len());
        for f in &p {
            if let Feature::TwoRegion {
                x,
                y,
                bright_w,
                dark_w,
                h,
            } = *f
            {
                assert!(x as usize + bright_w as usize + dark_w as usize <= 24);
                assert!(y as usize + h as usize <= 12);
                assert!(bright_w >= 1 && dark_w >= 1);
            }
        }
        assert!(p.contains(&Feature::TwoRegion {
            x: 0,
            y: 0,
            bright_w: 2,
            dark_w: 16,
            h: 12
        }));
    }
}

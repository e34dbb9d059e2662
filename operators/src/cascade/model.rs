//! The trained cascade (Fig. 9 of the cascade paper) and its scan over an image: a pyramid of
//! shrunk copies, the base window slid over each, every window run through the layers until
//! one rejects it, and the accepted windows grouped into detections.

use super::boost::Stage;
use super::features::Window;
use super::image::{Gray, Integral};
use serde::{Deserialize, Serialize};

/// The model file's format tag.
pub const FORMAT: &str = "sonarflow-cascade-1";

/// A window's accepted region: the object box plus this margin on every side, fitted to the
/// window's aspect ratio (training windows are cut this way around a labelled box, and
/// detections are reported with the margin taken off again).
pub const MARGIN: f64 = 0.1;

/// A trained cascade (`sonarflow train cascade` writes it as JSON).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Cascade {
    pub format: String,
    /// Base window width (along range, increasing rightwards), pixels.
    pub window_w: usize,
    /// Base window height (along track), pixels.
    pub window_h: usize,
    pub stages: Vec<Stage>,
    /// The fewest accepted windows a detection needs, when tuned (`sonarflow detect
    /// --tune-on` sets it with the last layer's threshold); scans use it unless their
    /// parameters give one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_hits: Option<usize>,
    /// How it was trained (sets, seed, per-layer rates) and tuned: kept for the record.
    #[serde(default)]
    pub training: serde_json::Value,
}

/// A box in image pixels (x along range).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rect {
    pub x: f64,
    pub y: f64,
    pub w: f64,
    pub h: f64,
}

impl Rect {
    pub fn area(&self) -> f64 {
        self.w.max(0.0) * self.h.max(0.0)
    }
    pub fn intersection(&self, o: &Rect) -> f64 {
        let w = (self.x + self.w).min(o.x + o.w) - self.x.max(o.x);
        let h = (self.y + self.h).min(o.y + o.h) - self.y.max(o.y);
        w.max(0.0) * h.max(0.0)
    }
    pub fn iou(&self, o: &Rect) -> f64 {
        let i = self.intersection(o);
        let u = self.area() + o.area() - i;
        if u > 0.0 {
            i / u
        } else {
            0.0
        }
    }
    pub fn centre(&self) -> (f64, f64) {
        (self.x + 0.5 * self.w, self.y + 0.5 * self.h)
    }
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.x && x <= self.x + self.w && y >= self.y && y <= self.y + self.h
    }

    /// The window region around an object box: the box with [`MARGIN`] on every side, grown
    /// in one direction to the aspect ratio `aspect` (w / h), same centre.
    pub fn window_around(&self, aspect: f64) -> Rect {
        let (cx, cy) = self.centre();
        let mut w = self.w * (1.0 + 2.0 * MARGIN);
        let mut h = self.h * (1.0 + 2.0 * MARGIN);
        if w / h > aspect {
            h = w / aspect;
        } else {
            w = h * aspect;
        }
        Rect {
            x: cx - 0.5 * w,
            y: cy - 0.5 * h,
            w,
            h,
        }
    }

    /// The object box a detection window reports: the window less its margin.
    pub fn object_in_window(&self) -> Rect {
        let (cx, cy) = self.centre();
        let (w, h) = (self.w / (1.0 + 2.0 * MARGIN), self.h / (1.0 + 2.0 * MARGIN));
        Rect {
            x: cx - 0.5 * w,
            y: cy - 0.5 * h,
            w,
            h,
        }
    }
}

/// One detection: the object box (window less margin), its score and how many raw windows
/// it groups.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Detection {
    pub rect: Rect,
    /// The last layer's score less its threshold (≥ 0 for an accepted window), the best of
    /// the group.
    pub score: f64,
    pub hits: usize,
}

/// How an image is scanned.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ScanParams {
    /// Smallest window, in multiples of the base window (below 1 the image is enlarged, for
    /// objects smaller than the base window). Default 0.5.
    pub min_scale: f64,
    /// Largest window, in multiples of the base window. Default 16.
    pub max_scale: f64,
    /// Ratio of successive pyramid levels (> 1). Default 1.25 (Viola-Jones's).
    pub scale_step: f64,
    /// Window step on each pyramid level, pixels of that level. Default 2.
    pub step_px: usize,
    /// Accepted windows overlapping by at least this IoU are one detection. Default 0.3.
    pub group_iou: f64,
    /// Fewest accepted windows a detection needs (Viola-Jones's "minimum neighbours").
    /// Default: the model's tuned value, or 2 for a model without one.
    pub min_hits: Option<usize>,
}

impl Default for ScanParams {
    fn default() -> Self {
        ScanParams {
            min_scale: 0.5,
            max_scale: 16.0,
            scale_step: 1.25,
            step_px: 2,
            group_iou: 0.3,
            min_hits: None,
        }
    }
}

/// What a scan did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ScanStats {
    pub windows: u64,
    pub accepted: u64,
}

/// One pyramid level: the image shrunk by `scale` (enlarged when below 1) and its integral.
pub struct Level {
    pub scale: f64,
    pub img: Gray,
    pub ii: Integral,
}

/// The scales of the pyramid of a `img_w × img_h` image for a `w × h` base window.
pub fn scales(img_w: usize, img_h: usize, w: usize, h: usize, p: &ScanParams) -> Vec<f64> {
    let mut out = Vec::new();
    let mut s = p.min_scale;
    while s <= p.max_scale + 1e-9 {
        let lw = (img_w as f64 / s).floor() as usize;
        let lh = (img_h as f64 / s).floor() as usize;
        if lw < w || lh < h {
            break;
        }
        out.push(s);
        s *= p.scale_step;
    }
    out
}

/// The pyramid level of scale `s`.
pub fn level(img: &Gray, s: f64) -> Level {
    let lw = ((img.w as f64 / s).floor() as usize).max(1);
    let lh = ((img.h as f64 / s).floor() as usize).max(1);
    let level = if (s - 1.0).abs() < 1e-9 {
        img.clone()
    } else {
        img.resample(0.0, 0.0, lw as f64 * s, lh as f64 * s, lw, lh)
    };
    let ii = Integral::new(&level);
    Level {
        scale: s,
        img: level,
        ii,
    }
}

/// The pyramid of an image for a `w × h` base window.
pub fn pyramid(img: &Gray, w: usize, h: usize, p: &ScanParams) -> Vec<Level> {
    scales(img.w, img.h, w, h, p)
        .into_iter()
        .map(|s| level(img, s))
        .collect()
}

impl Cascade {
    /// How many layers accept the window (all of them: the window is a detection).
    pub fn depth(&self, w: &Window) -> usize {
        self.stages
            .iter()
            .take_while(|s| s.score(w) >= s.threshold)
            .count()
    }

    /// The last layer's margin when every layer accepts; None when one rejects.
    pub fn accept(&self, w: &Window) -> Option<f64> {
        let mut margin = None;
        for s in &self.stages {
            let m = s.score(w) - s.threshold;
            if m < 0.0 {
                return None;
            }
            margin = Some(m);
        }
        margin
    }

    /// The accepted windows of an image (range increasing rightwards), in image pixels.
    pub fn scan(&self, img: &Gray, p: &ScanParams) -> (Vec<Detection>, ScanStats) {
        let mut hits = Vec::new();
        let mut stats = ScanStats::default();
        let step = p.step_px.max(1);
        for level in pyramid(img, self.window_w, self.window_h, p) {
            let (lw, lh) = (level.img.w, level.img.h);
            for y in (0..=lh - self.window_h).step_by(step) {
                for x in (0..=lw - self.window_w).step_by(step) {
                    stats.windows += 1;
                    let win =
                        Window::new(&level.img, &level.ii, x, y, self.window_w, self.window_h);
                    if let Some(m) = self.accept(&win) {
                        stats.accepted += 1;
                        let s = level.scale;
                        let window = Rect {
                            x: x as f64 * s,
                            y: y as f64 * s,
                            w: self.window_w as f64 * s,
                            h: self.window_h as f64 * s,
                        };
                        hits.push(Detection {
                            rect: window.object_in_window(),
                            score: m,
                            hits: 1,
                        });
                    }
                }
            }
        }
        (hits, stats)
    }

    /// Scan and group.
    pub fn detect(&self, img: &Gray, p: &ScanParams) -> (Vec<Detection>, ScanStats) {
        let (hits, stats) = self.scan(img, p);
        (group(hits, p.group_iou, self.min_hits_for(p)), stats)
    }

    /// The fewest windows a detection needs under `p`: its own, the model's, or 2.
    pub fn min_hits_for(&self, p: &ScanParams) -> usize {
        p.min_hits.or(self.min_hits).unwrap_or(2)
    }

    /// The cascade without its last `drop` layers.
    pub fn truncated(&self, layers: usize) -> Cascade {
        Cascade {
            stages: self.stages[..layers.min(self.stages.len())].to_vec(),
            ..self.clone()
        }
    }
}

/// Groups accepted windows greedily, best score first: the best window not yet grouped
/// takes every ungrouped window overlapping it by `iou` or more. Groups of at least
/// `min_hits` are kept, each reported as the mean of its boxes with its best score, best
/// first. Not transitive (as OpenCV's `groupRectangles` is): on a busy image chains of
/// overlapping windows would otherwise join objects and background into one huge box.
pub fn group(hits: Vec<Detection>, iou: f64, min_hits: usize) -> Vec<Detection> {
    let n = hits.len();
    // Windows overlapping by IoU ≥ `iou` differ in width by less than a factor 1/iou, and
    // their centres lie less than the larger's size apart. Hashed by size class (factor 1.25)
    // and by centre in cells of their class's size, each window looks in the neighbouring
    // cells of every class within reach: the smaller of a pair always finds the larger, and
    // the larger looks in the smaller's cells of its own size, which hold its neighbours.
    let class = |r: &Rect| (r.w.max(1e-9).ln() / 1.25f64.ln()).floor() as i64;
    let cell_of = |r: &Rect, c: i64| {
        let size_w = 1.25f64.powi(c as i32);
        let size_h = size_w * r.h / r.w.max(1e-9);
        let (cx, cy) = r.centre();
        (
            (cx / size_w).floor() as i64,
            (cy / size_h.max(1e-9)).floor() as i64,
        )
    };
    let mut cells: std::collections::HashMap<(i64, i64, i64), Vec<usize>> = Default::default();
    for (i, d) in hits.iter().enumerate() {
        let c = class(&d.rect);
        let (x, y) = cell_of(&d.rect, c);
        cells.entry((c, x, y)).or_default().push(i);
    }
    let reach = ((1.0 / iou.max(0.05)).ln() / 1.25f64.ln()).ceil() as i64;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| hits[b].score.total_cmp(&hits[a].score).then(a.cmp(&b)));
    let mut taken = vec![false; n];
    let mut out = Vec::new();
    for &i in &order {
        if taken[i] {
            continue;
        }
        taken[i] = true;
        let seed = hits[i].rect;
        let mut members = vec![i];
        let c = class(&seed);
        for c2 in c - reach..=c + reach {
            // Cells of class c2 are sized for c2: look far enough to cover the seed's reach.
            let span = (1.25f64.powi((c - c2).max(0) as i32)).ceil() as i64 + 1;
            let (x, y) = cell_of(&seed, c2);
            for dx in -span..=span {
                for dy in -span..=span {
                    let Some(list) = cells.get(&(c2, x + dx, y + dy)) else {
                        continue;
                    };
                    for &j in list {
                        if !taken[j] && seed.iou(&hits[j].rect) >= iou {
                            taken[j] = true;
                            members.push(j);
                        }
                    }
                }
            }
        }
        if members.len() < min_hits.max(1) {
            continue;
        }
        let k = members.len() as f64;
        let mean = |f: fn(&Rect) -> f64| members.iter().map(|&m| f(&hits[m].rect)).sum::<f64>() / k;
        out.push(Detection {
            rect: Rect {
                x: mean(|r| r.x),
                y: mean(|r| r.y),
                w: mean(|r| r.w),
                h: mean(|r| r.h),
            },
            score: hits[i].score,
            hits: members.len(),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlapping_windows_group_and_lone_ones_need_neighbours() {
        let d = |x: f64, s: f64| Detection {
            rect: Rect {
                x,
                y: 0.0,
                w: 10.0,
                h: 10.0,
            },
            score: s,
            hits: 1,
        };
        let g = group(
            vec![d(0.0, 1.0), d(1.0, 3.0), d(2.0, 2.0), d(50.0, 5.0)],
            0.3,
            2,
        );
        assert_eq!(g.len(), 1);
        assert_eq!(g[0].hits, 3);
        assert_eq!(g[0].score, 3.0);
        assert!((g[0].rect.x - 1.0).abs() < 1e-12);
        assert_eq!(group(vec![d(50.0, 5.0)], 0.3, 1).len(), 1);
        // A chain of windows each overlapping the next does not become one box: the best
        // takes its neighbours, the rest start groups of their own.
        let chain: Vec<Detection> = (0..12)
            .map(|k| d(k as f64 * 4.0, 12.0 - k as f64))
            .collect();
        let g = group(chain, 0.3, 1);
        assert!(g.len() >= 3, "{}", g.len());
        assert!(g.iter().all(|x| (x.rect.w - 10.0).abs() < 1e-12));
        assert!(g.windows(2).all(|p| p[0].score >= p[1].score));
    }

    #[test]
    fn grouping_finds_neighbours_across_sizes() {
        // Windows of widths 10 to 30 around the same centre, IoU ≥ 0.33 with the 10 px one
        // only at the smaller sizes; the same set shuffled gives the same groups.
        let sq = |w: f64, s: f64| Detection {
            rect: Rect {
                x: 100.0 - w / 2.0,
                y: 100.0 - w / 2.0,
                w,
                h: w,
            },
            score: s,
            hits: 1,
        };
        let hits: Vec<Detection> = [10.0, 11.0, 12.5, 14.0, 16.0, 30.0]
            .iter()
            .enumerate()
            .map(|(k, &w)| sq(w, 6.0 - k as f64))
            .collect();
        let g = group(hits, 0.3, 1);
        // IoU with the 10 px seed is (10/w)^2: ≥ 0.3 up to w = 18.
        assert_eq!(g[0].hits, 5);
        assert_eq!(g.len(), 2);
    }

    #[test]
    fn a_window_around_a_box_reports_the_box_back() {
        let b = Rect {
            x: 10.0,
            y: 20.0,
            w: 30.0,
            h: 10.0,
        };
        let w = b.window_around(24.0 / 14.0);
        assert!((w.w / w.h - 24.0 / 14.0).abs() < 1e-12);
        assert!(w.iou(&b) > 0.3, "{}", w.iou(&b));
        assert!(w.object_in_window().iou(&b) > 0.5);
    }
}

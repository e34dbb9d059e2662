//! The baseline the cascade is measured against: one matched template of a bright echo
//! followed by a dark shadow along range, scored by normalised cross-correlation with the
//! window, scanned over the same pyramid and grouped the same way.
//!
//! The template fills the object box of the window (the window less [`super::model::MARGIN`]):
//! +1 over its nearest fifth in range (the echo), −1 over the rest (the shadow), 0 outside the
//! box. With ±1 and 0 values the correlation needs only two rectangle sums.

use super::features::Window;
use super::image::Gray;
use super::model::{pyramid, Detection, Rect, ScanParams, ScanStats};

#[derive(Clone, Copy, Debug)]
pub struct Template {
    pub window_w: usize,
    pub window_h: usize,
    /// (x, y, w, h) of the echo and of the shadow, window pixels.
    echo: (usize, usize, usize, usize),
    shadow: (usize, usize, usize, usize),
}

impl Template {
    pub fn new(window_w: usize, window_h: usize) -> Template {
        let bx = (window_w as f64 * 0.1 / 1.2).round() as usize;
        let by = (window_h as f64 * 0.1 / 1.2).round() as usize;
        let bw = window_w - 2 * bx;
        let bh = window_h - 2 * by;
        let ew = (bw / 5).max(1);
        Template {
            window_w,
            window_h,
            echo: (bx, by, ew, bh),
            shadow: (bx + ew, by, bw - ew, bh),
        }
    }

    /// Normalised cross-correlation of the window with the template, in [−1, 1].
    pub fn score(&self, win: &Window) -> f64 {
        let (e, s) = (self.echo, self.shadow);
        let n = (self.window_w * self.window_h) as f64;
        let (ne, ns) = ((e.2 * e.3) as f64, (s.2 * s.3) as f64);
        let t_mean = (ne - ns) / n;
        let t_var = (ne + ns) / n - t_mean * t_mean;
        let (mean, sigma) = win.mean_sigma();
        if sigma < 1.0 || t_var <= 0.0 {
            return 0.0;
        }
        let dot = win.rect(e.0, e.1, e.2, e.3) - win.rect(s.0, s.1, s.2, s.3);
        // Σ (v − μ)(t − t̄) = Σ v t − n μ t̄.
        (dot - n * mean * t_mean) / (n * sigma * t_var.sqrt())
    }

    /// Windows scoring at least `floor`, each with its score less the floor.
    pub fn scan(&self, img: &Gray, p: &ScanParams, floor: f64) -> (Vec<Detection>, ScanStats) {
        let mut hits = Vec::new();
        let mut stats = ScanStats::default();
        let (w, h) = (self.window_w, self.window_h);
        for level in pyramid(img, w, h, p) {
            for y in (0..=level.img.h - h).step_by(p.step_px.max(1)) {
                for x in (0..=level.img.w - w).step_by(p.step_px.max(1)) {
                    stats.windows += 1;
                    let win = Window::new(&level.img, &level.ii, x, y, w, h);
                    let s = self.score(&win);
                    if s >= floor {
                        stats.accepted += 1;
                        let k = level.scale;
                        let r = Rect {
                            x: x as f64 * k,
                            y: y as f64 * k,
                            w: w as f64 * k,
                            h: h as f64 * k,
                        };
                        hits.push(Detection {
                            rect: r.object_in_window(),
                            score: s,
                            hits: 1,
                        });
                    }
                }
            }
        }
        (hits, stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cascade::image::Integral;

    #[test]
    fn the_template_scores_its_own_pattern_highest() {
        let t = Template::new(24, 14);
        let mut img = Gray::new(24, 14);
        let mut flipped = Gray::new(24, 14);
        for y in 0..14 {
            for x in 0..24 {
                let inside = (t.echo.1..t.echo.1 + t.echo.3).contains(&y);
                let v = if inside && (t.echo.0..t.echo.0 + t.echo.2).contains(&x) {
                    220.0
                } else if inside && (t.shadow.0..t.shadow.0 + t.shadow.2).contains(&x) {
                    10.0
                } else {
                    100.0
                };
                img.px[y * 24 + x] = v;
                flipped.px[y * 24 + 23 - x] = v;
            }
        }
        let ii = Integral::new(&img);
        let s = t.score(&Window::new(&img, &ii, 0, 0, 24, 14));
        let fi = Integral::new(&flipped);
        let f = t.score(&Window::new(&flipped, &fi, 0, 0, 24, 14));
        assert!(s > 0.9, "{s}");
        assert!(f < s - 0.5, "the echo beyond the shadow scores lower: {f}");
    }
}

//! The picture of the FastSLAM-on-walls paper's Fig. 5: (a) the estimated path (black) against
//! the true one (grey) with the landmark map, each landmark a circle that grows with how
//! often it was observed (the paper's "confidence"); (b) below it, the position error over
//! time, one curve per run (several seeds in one plot), the first in black.
//!
//! No text is drawn (no font): panel (a) has a 10 m scale bar; panel (b) has grid lines every
//! minute of time and every metre of error (every k metres, 10 lines at most).

use crate::msg::MapPoint;
use image::{Rgb, RgbImage};

/// What to draw.
pub struct Plot<'a> {
    /// (north, east) of the true and the estimated path.
    pub truth: &'a [[f64; 2]],
    pub estimate: &'a [[f64; 2]],
    pub map: &'a [MapPoint],
    /// (time s, error m) of each run.
    pub errors: &'a [Vec<[f64; 2]>],
}

const PX_PER_M: f64 = 8.0;
const MARGIN: f64 = 5.0;
const ERROR_PANEL: u32 = 200;

fn put(img: &mut RgbImage, x: f64, y: f64, c: Rgb<u8>) {
    if x >= 0.0 && y >= 0.0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

fn line(img: &mut RgbImage, a: [f64; 2], b: [f64; 2], c: Rgb<u8>, width: i32) {
    let steps = ((b[0] - a[0]).abs().max((b[1] - a[1]).abs()).ceil() as usize).max(1);
    for s in 0..=steps {
        let t = s as f64 / steps as f64;
        let (x, y) = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
        for dx in 0..width {
            for dy in 0..width {
                put(img, x + dx as f64, y + dy as f64, c);
            }
        }
    }
}

fn circle(img: &mut RgbImage, centre: [f64; 2], radius: f64, c: Rgb<u8>) {
    let steps = (radius * 8.0) as usize + 12;
    for s in 0..steps {
        let a = s as f64 / steps as f64 * std::f64::consts::TAU;
        put(
            img,
            centre[0] + radius * a.cos(),
            centre[1] + radius * a.sin(),
            c,
        );
    }
}

/// Renders both panels. North is up, east to the right.
pub fn render(p: &Plot) -> RgbImage {
    let all = p
        .truth
        .iter()
        .chain(p.estimate)
        .copied()
        .chain(p.map.iter().map(|m| [m.north_m, m.east_m]));
    let (mut n0, mut n1, mut e0, mut e1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for [n, e] in all {
        if n.is_finite() && e.is_finite() {
            (n0, n1, e0, e1) = (n0.min(n), n1.max(n), e0.min(e), e1.max(e));
        }
    }
    if n0 > n1 {
        (n0, n1, e0, e1) = (0.0, 1.0, 0.0, 1.0);
    }
    // Bounded, so a diverged estimate cannot ask for a huge image.
    let span = |lo: f64, hi: f64| (hi - lo + 2.0 * MARGIN).min(2000.0);
    let width = (span(e0, e1) * PX_PER_M).ceil() as u32;
    let map_h = (span(n0, n1) * PX_PER_M).ceil() as u32;
    let mut img = RgbImage::from_pixel(width.max(200), map_h + ERROR_PANEL, Rgb([255; 3]));
    let xy = |q: [f64; 2]| {
        [
            (q[1] - e0 + MARGIN) * PX_PER_M,
            (n1 - q[0] + MARGIN) * PX_PER_M,
        ]
    };
    for m in p.map {
        let r = 1.5 + (m.hits as f64).log2().max(0.0);
        circle(&mut img, xy([m.north_m, m.east_m]), r, Rgb([60, 110, 200]));
    }
    for (path, colour, w) in [
        (p.truth, Rgb([150, 150, 150]), 2),
        (p.estimate, Rgb([0, 0, 0]), 1),
    ] {
        for s in path.windows(2) {
            line(&mut img, xy(s[0]), xy(s[1]), colour, w);
        }
    }
    let y_bar = map_h as f64 - 10.0;
    line(
        &mut img,
        [10.0, y_bar],
        [10.0 + 10.0 * PX_PER_M, y_bar],
        Rgb([0, 0, 0]),
        3,
    );
    draw_errors(&mut img, map_h, p.errors);
    img
}

/// Panel (b) alone: the error over time of several runs (seeds), the first in black.
pub fn render_errors(errors: &[Vec<[f64; 2]>]) -> RgbImage {
    let mut img = RgbImage::from_pixel(800, ERROR_PANEL + 100, Rgb([255; 3]));
    draw_errors(&mut img, 0, errors);
    img
}

/// Draws the error curves over the image's full width, below row `top`.
fn draw_errors(img: &mut RgbImage, top: u32, errors: &[Vec<[f64; 2]>]) {
    let top = top as f64;
    let h = img.height() as f64 - top - 20.0;
    let t_max = errors.iter().flatten().map(|e| e[0]).fold(1.0, f64::max);
    let e_max = errors
        .iter()
        .flatten()
        .map(|e| e[1])
        .filter(|e| e.is_finite())
        .fold(1.0, f64::max)
        .ceil();
    let w = img.width() as f64 - 20.0;
    let to_px = |e: [f64; 2]| [10.0 + e[0] / t_max * w, top + 10.0 + h - e[1] / e_max * h];
    let grid = Rgb([225, 225, 225]);
    let step_m = (e_max / 10.0).ceil().max(1.0);
    let mut m = 0.0;
    while m <= e_max {
        line(img, to_px([0.0, m]), to_px([t_max, m]), grid, 1);
        m += step_m;
    }
    let mut t = 0.0;
    while t <= t_max {
        line(img, to_px([t, 0.0]), to_px([t, e_max]), grid, 1);
        t += 60.0;
    }
    for (k, run) in errors.iter().enumerate().rev() {
        let c = if k == 0 {
            Rgb([0, 0, 0])
        } else {
            Rgb([200, 120, 60])
        };
        for s in run.windows(2) {
            line(img, to_px(s[0]), to_px(s[1]), c, 1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_landmarks_and_errors_land_where_they_belong() {
        let truth = [[0.0, 0.0], [20.0, 0.0]];
        let estimate = [[0.0, 0.0], [20.0, 10.0]];
        let map = [MapPoint {
            north_m: 10.0,
            east_m: 10.0,
            cov_m2: [0.1, 0.0, 0.1],
            hits: 16,
        }];
        let errors = vec![vec![[0.0, 0.0], [100.0, 4.0]]];
        let img = render(&Plot {
            truth: &truth,
            estimate: &estimate,
            map: &map,
            errors: &errors,
        });
        // 10 m east by 20 m north plus margins, 8 px per metre, and the error panel.
        assert_eq!(img.width(), 200);
        assert_eq!(img.height(), (30.0 * PX_PER_M) as u32 + ERROR_PANEL);
        // The true path runs down the left margin (grey); the landmark's circle is blue.
        let px = |n: f64, e: f64| {
            let [x, y] = [(e + MARGIN) * PX_PER_M, (20.0 - n + MARGIN) * PX_PER_M];
            *img.get_pixel(x as u32, y as u32)
        };
        assert_eq!(px(10.0, 0.0), Rgb([150, 150, 150]));
        let r = 1.5 + 4.0;
        assert_eq!(px(10.0, 10.0 + r / PX_PER_M), Rgb([60, 110, 200]));
        assert_eq!(px(5.0, 5.0), Rgb([255; 3]));
    }
}

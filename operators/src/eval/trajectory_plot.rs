//! The picture of the FastSLAM-on-walls paper's Fig. 5, with axes: (a) the estimated path
//! (black) against the true one (grey) with the landmark map, each landmark a circle that grows
//! with how often it was observed (the paper's "confidence"), east and north in metres at one
//! scale; (b) below it, the position error over time, one curve per run (several seeds in one
//! plot), the first in black. Drawn with `plotters` in the bundled font (`crate::font`).

use crate::msg::MapPoint;
use image::RgbImage;
use plotters::prelude::*;

/// What to draw.
pub struct Plot<'a> {
    /// Names the figure (the graph, the run).
    pub title: &'a str,
    /// (north, east) of the true and the estimated path.
    pub truth: &'a [[f64; 2]],
    pub estimate: &'a [[f64; 2]],
    pub map: &'a [MapPoint],
    /// (time s, error m) of each run.
    pub errors: &'a [Vec<[f64; 2]>],
}

/// The figure's width, pixels.
pub const WIDTH: u32 = 900;
/// The error panel's height, pixels.
pub const ERROR_PANEL: u32 = 300;
const PATH_GREY: RGBColor = RGBColor(150, 150, 150);
const LANDMARK_BLUE: RGBColor = RGBColor(60, 110, 200);
const OTHER_RUNS: RGBColor = RGBColor(200, 120, 60);

/// The range of the finite values, padded by `pad`, never empty.
fn range(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
    if lo > hi {
        return (0.0, 1.0);
    }
    (lo - pad, hi + pad)
}

/// Renders both panels. North is up, east to the right, one metre the same length both ways.
pub fn render(p: &Plot) -> RgbImage {
    crate::font::register();
    let points = || {
        (p.truth.iter().chain(p.estimate).copied())
            .chain(p.map.iter().map(|m| [m.north_m, m.east_m]))
    };
    let (mut n0, mut n1) = range(points().map(|q| q[0]), 5.0);
    let (mut e0, mut e1) = range(points().map(|q| q[1]), 5.0);
    // Bounded, so a diverged estimate cannot ask for a huge image.
    (n1, e1) = (n1.min(n0 + 2000.0), e1.min(e0 + 2000.0));
    // The plot area is about 780 px wide; its height follows at one scale, within bounds, and
    // the shorter axis is widened where the bounds cut it.
    let plot_w = 780.0;
    let scale = plot_w / (e1 - e0);
    let plot_h = ((n1 - n0) * scale).clamp(250.0, 1400.0);
    let (want_n, want_e) = (plot_h / scale, plot_w / (plot_h / (n1 - n0)).min(scale));
    if want_n > n1 - n0 {
        let c = (n0 + n1) / 2.0;
        (n0, n1) = (c - want_n / 2.0, c + want_n / 2.0);
    } else if want_e > e1 - e0 {
        let c = (e0 + e1) / 2.0;
        (e0, e1) = (c - want_e / 2.0, c + want_e / 2.0);
    }
    let map_h = plot_h as u32 + 110;
    let (w, h) = (WIDTH, map_h + ERROR_PANEL);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let (upper, lower) = root.split_vertically(map_h);
        let _ = draw_map(&upper, p, (e0, e1), (n0, n1));
        let title = match p.truth.is_empty() {
            true => "position error over time: no truth to measure it against",
            false => "position error over time",
        };
        let _ = draw_errors(&lower, p.errors, title);
        let _ = root.present();
    }
    RgbImage::from_raw(w, h, buf).expect("the buffer is w × h × 3")
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;
type Drawn = Result<(), Box<dyn std::error::Error>>;

fn draw_map(area: &Area, p: &Plot, e: (f64, f64), n: (f64, f64)) -> Drawn {
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!("{}: estimated and true path, landmark map", p.title),
            ("sans-serif", 20),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(e.0..e.1, n.0..n.1)?;
    chart
        .configure_mesh()
        .x_desc("east (m)")
        .y_desc("north (m)")
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    let pts = |path: &[[f64; 2]]| path.iter().map(|q| (q[1], q[0])).collect::<Vec<_>>();
    chart
        .draw_series(p.map.iter().map(|m| {
            let r = 1.5 + (m.hits as f64).log2().max(0.0);
            Circle::new((m.east_m, m.north_m), r, LANDMARK_BLUE.stroke_width(1))
        }))?
        .label("landmarks (size: times seen)")
        .legend(|(x, y)| Circle::new((x + 10, y), 4, LANDMARK_BLUE.stroke_width(1)));
    chart
        .draw_series(LineSeries::new(pts(p.truth), PATH_GREY.stroke_width(3)))?
        .label("true path")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], PATH_GREY.stroke_width(3)));
    chart
        .draw_series(LineSeries::new(pts(p.estimate), BLACK.stroke_width(1)))?
        .label("estimate")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    Ok(())
}

/// Panel (b) alone: the error over time of several runs (seeds), the first in black.
pub fn render_errors(errors: &[Vec<[f64; 2]>], title: &str) -> RgbImage {
    crate::font::register();
    let (w, h) = (WIDTH, ERROR_PANEL + 100);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let _ = draw_errors(&root, errors, title);
        let _ = root.present();
    }
    RgbImage::from_raw(w, h, buf).expect("the buffer is w × h × 3")
}

fn draw_errors(area: &Area, errors: &[Vec<[f64; 2]>], title: &str) -> Drawn {
    let t_max = errors.iter().flatten().map(|e| e[0]).fold(1.0, f64::max);
    let e_max = (errors.iter().flatten().map(|e| e[1]))
        .filter(|e| e.is_finite())
        .fold(1.0, f64::max)
        .ceil();
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_max, 0.0..e_max)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("position error (m)")
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    for (k, run) in errors.iter().enumerate().rev() {
        let c = if k == 0 { BLACK } else { OTHER_RUNS };
        let s = chart.draw_series(LineSeries::new(run.iter().map(|e| (e[0], e[1])), c))?;
        // One legend entry for the first run and one for the rest.
        if k == 0 {
            s.label(if errors.len() > 1 {
                "first run"
            } else {
                "error"
            })
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        } else if k == 1 {
            s.label(format!("the other {} runs", errors.len() - 1))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], OTHER_RUNS));
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dark(p: &image::Rgb<u8>) -> bool {
        p.0.iter().all(|&v| v < 100)
    }

    /// Dark pixels (text, ticks) in a band of rows and columns.
    fn ink(img: &RgbImage, rows: std::ops::Range<u32>, cols: std::ops::Range<u32>) -> usize {
        rows.flat_map(|y| cols.clone().map(move |x| (x, y)))
            .filter(|&(x, y)| dark(img.get_pixel(x, y)))
            .count()
    }

    #[test]
    fn both_panels_have_axes_with_text_a_legend_and_the_data() {
        let truth = [[0.0, 0.0], [20.0, 0.0]];
        let estimate = [[0.0, 0.0], [20.0, 10.0]];
        let map = [MapPoint {
            north_m: 10.0,
            east_m: 10.0,
            cov_m2: [0.1, 0.0, 0.1],
            hits: 16,
        }];
        let errors = vec![
            vec![[0.0, 0.0], [100.0, 4.0]],
            vec![[0.0, 0.0], [100.0, 2.0]],
        ];
        let img = render(&Plot {
            title: "test graph, seed 1",
            truth: &truth,
            estimate: &estimate,
            map: &map,
            errors: &errors,
        });
        assert_eq!(img.width(), WIDTH);
        let map_h = img.height() - ERROR_PANEL;
        assert!(map_h > 300, "{map_h}");
        // Text: the caption across the top, tick labels and the axis title left of the plot,
        // tick labels and the axis title under it, in both panels.
        assert!(ink(&img, 0..30, 200..700) > 100, "no caption");
        assert!(ink(&img, 40..map_h - 60, 0..60) > 100, "no north axis text");
        assert!(
            ink(&img, map_h - 50..map_h, 100..800) > 100,
            "no east axis text"
        );
        assert!(
            ink(&img, map_h + 40..img.height() - 60, 0..60) > 100,
            "no error axis text"
        );
        assert!(
            ink(&img, img.height() - 40..img.height(), 100..800) > 100,
            "no time text"
        );
        // The data: grey true path, blue landmark circle.
        let has = |c: [u8; 3]| img.pixels().any(|p| p.0 == c);
        assert!(has([150, 150, 150]) && has([60, 110, 200]) && has([200, 120, 60]));
    }

    #[test]
    fn the_error_panel_alone_has_axes_and_text() {
        let errors = vec![vec![[0.0, 1.0], [600.0, 3.0]]];
        let img = render_errors(&errors, "seeds 1-10");
        assert_eq!((img.width(), img.height()), (WIDTH, ERROR_PANEL + 100));
        assert!(ink(&img, 0..30, 300..600) > 50, "no title");
        assert!(
            ink(&img, 40..img.height() - 60, 0..60) > 100,
            "no error axis text"
        );
        assert!(
            ink(&img, img.height() - 40..img.height(), 100..800) > 100,
            "no time text"
        );
    }
}

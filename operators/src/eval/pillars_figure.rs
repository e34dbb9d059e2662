//! The picture of the pillar paper's Figs. 8-9: the pillar map (estimated centres with their
//! 95 % confidence ellipses and every hit), the true pillars and walls of the simulated pier,
//! and the ROV's path, east and north in metres at one scale.

use super::pillars::PillarReport;
use crate::msg::{PierTruth, PillarMap};
use image::RgbImage;
use nalgebra::{Matrix2, SymmetricEigen, Vector2};
use plotters::prelude::*;

const HIT: RGBColor = RGBColor(170, 190, 225);
const CENTRE: RGBColor = RGBColor(30, 80, 200);
const TRUE: RGBColor = RGBColor(210, 40, 40);
const PATH: RGBColor = RGBColor(120, 120, 120);

type Drawn = Result<(), Box<dyn std::error::Error>>;

/// The 95 % ellipse of `hits` as a closed polyline (east, north).
fn ellipse(hits: &[[f64; 2]]) -> Vec<(f64, f64)> {
    let n = hits.len().max(1) as f64;
    let m = hits
        .iter()
        .fold([0.0, 0.0], |a, h| [a[0] + h[0] / n, a[1] + h[1] / n]);
    let mut c = Matrix2::<f64>::zeros();
    for h in hits {
        let d = Vector2::new(h[0] - m[0], h[1] - m[1]);
        c += d * d.transpose() / n;
    }
    let e = SymmetricEigen::new(c);
    (0..=48)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / 48.0;
            let mut p = [m[0], m[1]];
            for a in 0..2 {
                let s = (5.991 * e.eigenvalues[a].max(0.0)).sqrt()
                    * if a == 0 { t.cos() } else { t.sin() };
                p[0] += s * e.eigenvectors[(0, a)];
                p[1] += s * e.eigenvectors[(1, a)];
            }
            (p[1], p[0])
        })
        .collect()
}

/// Renders the map (the pillars the report took: the caller leaves the others out). `path` is
/// (north, east) of the ROV's estimate.
pub fn render(
    title: &str,
    map: &PillarMap,
    truth: Option<&PierTruth>,
    path: &[[f64; 2]],
    report: &PillarReport,
) -> RgbImage {
    crate::font::register();
    let pts = map
        .pillars
        .iter()
        .flat_map(|p| p.hits.iter().copied())
        .chain(path.iter().copied())
        .chain(
            truth
                .into_iter()
                .flat_map(|t| t.pillars.iter().map(|p| [p.north_m, p.east_m])),
        );
    let (mut n0, mut n1, mut e0, mut e1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for q in pts.filter(|q| q[0].is_finite() && q[1].is_finite()) {
        (n0, n1, e0, e1) = (n0.min(q[0]), n1.max(q[0]), e0.min(q[1]), e1.max(q[1]));
    }
    if n0 > n1 {
        (n0, n1, e0, e1) = (0.0, 1.0, 0.0, 1.0);
    }
    (n0, n1, e0, e1) = (
        n0 - 2.0,
        (n1 + 2.0).min(n0 + 500.0),
        e0 - 2.0,
        (e1 + 2.0).min(e0 + 500.0),
    );
    let w = 1000u32;
    let scale = 880.0 / (e1 - e0);
    let h = (((n1 - n0) * scale) as u32).clamp(300, 1200) + 120;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let _ = draw(&root, title, map, truth, path, report, (e0, e1), (n0, n1));
        let _ = root.present();
    }
    RgbImage::from_raw(w, h, buf).expect("the buffer is w × h × 3")
}

#[allow(clippy::too_many_arguments)]
fn draw(
    root: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    title: &str,
    map: &PillarMap,
    truth: Option<&PierTruth>,
    path: &[[f64; 2]],
    report: &PillarReport,
    e: (f64, f64),
    n: (f64, f64),
) -> Drawn {
    let caption = format!(
        "{title}: {} of {} pillars mapped, centre error {:.2} m (hit-weighted RMS)",
        report.mapped_true, report.true_pillars, report.centre_error_m
    );
    let mut chart = ChartBuilder::on(root)
        .caption(caption, ("sans-serif", 18))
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
    // The map given holds the pillars the report takes.
    let fixed = || map.pillars.iter();
    chart
        .draw_series(
            fixed()
                .flat_map(|p| p.hits.iter())
                .map(|q| Circle::new((q[1], q[0]), 1, HIT.filled())),
        )?
        .label("hits of the map's pillars")
        .legend(|(x, y)| Circle::new((x + 10, y), 3, HIT.filled()));
    if let Some(t) = truth {
        for wall in &t.walls {
            chart.draw_series(LineSeries::new(
                wall.iter().map(|q| (q[1], q[0])),
                BLACK.stroke_width(2),
            ))?;
        }
        chart
            .draw_series(
                t.pillars
                    .iter()
                    .map(|p| Cross::new((p.east_m, p.north_m), 6, TRUE.stroke_width(2))),
            )?
            .label("true pillar centres")
            .legend(|(x, y)| Cross::new((x + 10, y), 5, TRUE.stroke_width(2)));
    }
    chart
        .draw_series(LineSeries::new(
            path.iter().map(|q| (q[1], q[0])),
            PATH.stroke_width(1),
        ))?
        .label("ROV path (estimate)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], PATH));
    for p in fixed().filter(|p| p.hits.len() >= 3) {
        chart.draw_series(LineSeries::new(ellipse(&p.hits), CENTRE.stroke_width(1)))?;
    }
    chart
        .draw_series(fixed().map(|p| Circle::new((p.east_m, p.north_m), 4, CENTRE.filled())))?
        .label("mapped centres with 95 % ellipses")
        .legend(|(x, y)| Circle::new((x + 10, y), 4, CENTRE.filled()));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    Ok(())
}

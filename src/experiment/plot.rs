//! A report's figure: the mean of each value over the runs at each x (a setting), one line per
//! value (and per value of `series`), with a band (± sd, the 95 % interval or min-max), axes
//! labelled and a legend. Drawn with `plotters` in the bundled font.

use super::exec::RunResult;
use super::file::{Band, Plot};
use super::plan::{show, Run};
use super::stats::{cell, levels, Stats};
use image::RgbImage;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

const WIDTH: u32 = 900;
const HEIGHT: u32 = 520;
const PALETTE: [RGBColor; 6] = [
    RGBColor(0, 0, 0),
    RGBColor(200, 80, 40),
    RGBColor(40, 110, 200),
    RGBColor(60, 150, 60),
    RGBColor(150, 60, 170),
    RGBColor(180, 150, 20),
];

/// One line: its legend and (x, mean, low, high) per level of x.
struct Line {
    label: String,
    points: Vec<(f64, f64, f64, f64)>,
}

fn lines(p: &Plot, results: &[(Run, Option<RunResult>)], xs: &[(toml::Value, f64)]) -> Vec<Line> {
    let series = p.series.as_ref().map(|s| levels(s, results));
    let mut out = Vec::new();
    for y in &p.y {
        for s in series
            .iter()
            .flatten()
            .map(Some)
            .chain(series.is_none().then_some(None))
        {
            let mut points = Vec::new();
            for (xv, x) in xs {
                let mut at = vec![(p.x.as_str(), xv)];
                if let (Some(key), Some(sv)) = (&p.series, s) {
                    at.push((key.as_str(), sv));
                }
                let Some(st) = Stats::of(&cell(results, &at, y)) else {
                    continue;
                };
                let (lo, hi) = match p.band {
                    Band::None => (st.mean, st.mean),
                    Band::Sd => (st.mean - st.sd, st.mean + st.sd),
                    Band::Ci95 => (st.mean - st.ci95, st.mean + st.ci95),
                    Band::MinMax => (st.min, st.max),
                };
                points.push((*x, st.mean, lo, hi));
            }
            let label = match (&p.series, s) {
                (Some(key), Some(sv)) => format!("{y}, {key} = {}", show(sv)),
                _ => y.clone(),
            };
            out.push(Line { label, points });
        }
    }
    out
}

/// The figure; x is numeric when every level is a number, otherwise the levels in order.
pub fn render(p: &Plot, results: &[(Run, Option<RunResult>)]) -> RgbImage {
    sonarflow_operators::font::register();
    let levels = levels(&p.x, results);
    let numeric = levels.iter().all(|v| as_f64(v).is_some());
    let xs: Vec<(toml::Value, f64)> = levels
        .iter()
        .enumerate()
        .map(|(i, v)| {
            (
                v.clone(),
                if numeric {
                    as_f64(v).unwrap_or(0.0)
                } else {
                    i as f64
                },
            )
        })
        .collect();
    let lines = lines(p, results, &xs);
    let mut buf = vec![255u8; (WIDTH * HEIGHT * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (WIDTH, HEIGHT)).into_drawing_area();
        let names: Vec<String> = levels.iter().map(show).collect();
        let _ = draw(&root, p, &lines, if numeric { None } else { Some(&names) });
        let _ = root.present();
    }
    RgbImage::from_raw(WIDTH, HEIGHT, buf).expect("the buffer is WIDTH × HEIGHT × 3")
}

fn as_f64(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(f) => Some(*f),
        _ => None,
    }
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// The corner for the legend: the upper right unless the plotted lines pass there and another
/// corner holds less of them (a corner: the outer 40 % of the plot each way; each line
/// sampled at 16 points a segment).
fn legend_corner(lines: &[Line], x: (f64, f64), y: (f64, f64)) -> SeriesLabelPosition {
    let unit = |v: f64, (a, b): (f64, f64)| if b > a { (v - a) / (b - a) } else { 0.5 };
    let mut count = [0usize; 4]; // upper right, upper left, lower right, lower left
    let mut tally = |px: f64, py: f64| {
        let (u, v) = (unit(px, x), unit(py, y));
        let (right, left, top, bottom) = (u > 0.6, u < 0.4, v > 0.6, v < 0.4);
        for (k, inside) in [right && top, left && top, right && bottom, left && bottom]
            .into_iter()
            .enumerate()
        {
            count[k] += inside as usize;
        }
    };
    for l in lines {
        if let [only] = &l.points[..] {
            tally(only.0, only.1);
        }
        for w in l.points.windows(2) {
            for k in 0..16 {
                let t = k as f64 / 16.0;
                tally(
                    w[0].0 + t * (w[1].0 - w[0].0),
                    w[0].1 + t * (w[1].1 - w[0].1),
                );
            }
        }
        if let Some(last) = l.points.last() {
            tally(last.0, last.1);
        }
    }
    let corners = [
        SeriesLabelPosition::UpperRight,
        SeriesLabelPosition::UpperLeft,
        SeriesLabelPosition::LowerRight,
        SeriesLabelPosition::LowerLeft,
    ];
    let best = (0..4).min_by_key(|&k| (count[k], k)).unwrap_or(0);
    corners[if count[0] == 0 { 0 } else { best }].clone()
}

/// Whether category names that would overlap side by side (about 7 px a character at 12 px)
/// are written upright, and the height of the x label area that takes them.
fn name_layout(names: Option<&Vec<String>>) -> (bool, u32) {
    let longest = names.map_or(0, |n| {
        n.iter().map(|s| s.chars().count()).max().unwrap_or(0)
    });
    let upright = names.is_some_and(|n| {
        let total: usize = n.iter().map(|s| s.chars().count() + 2).sum();
        total * 7 > WIDTH as usize - 120
    });
    let area = if upright {
        (longest as u32 * 7 + 30).min(HEIGHT / 3)
    } else {
        44
    };
    (upright, area)
}

fn draw(
    area: &Area,
    p: &Plot,
    lines: &[Line],
    names: Option<&Vec<String>>,
) -> Result<(), Box<dyn std::error::Error>> {
    let all = lines.iter().flat_map(|l| &l.points);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, _, lo, hi) in all {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(lo), y1.max(hi));
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let xpad = if x1 > x0 { (x1 - x0) * 0.06 } else { 0.5 };
    let ypad = ((y1 - y0) * 0.08).max(1e-3 * y1.abs().max(1.0));
    let title = p.title.clone().unwrap_or_else(|| p.y.join(", "));
    let (upright, label_area) = name_layout(names);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(label_area)
        .y_label_area_size(70)
        .build_cartesian_2d(x0 - xpad..x1 + xpad, y0 - ypad..y1 + ypad)?;
    let x_label = p.x_label.clone().unwrap_or_else(|| p.x.clone());
    let y_label = p.y_label.clone().unwrap_or_else(|| p.y.join(", "));
    // Categorical x (names): a label at each level's index and none between.
    let formatter = |x: &f64| {
        let n = names.map_or(&[][..], |n| &n[..]);
        let i = x.round();
        if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < n.len() {
            n[i as usize].clone()
        } else {
            String::new()
        }
    };
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(x_label)
        .y_desc(y_label)
        .light_line_style(RGBColor(235, 235, 235));
    if let Some(n) = names {
        mesh.x_label_formatter(&formatter).x_labels(n.len() * 2 + 1);
    }
    if upright {
        // Written below, upright: the mesh draws no names of its own.
        mesh.x_label_formatter(&|_: &f64| String::new());
    }
    mesh.draw()?;
    if let (true, Some(n)) = (upright, names) {
        // A quarter turn clockwise, each name starting just below its tick and running down.
        let style = TextStyle::from(("sans-serif", 12).into_font())
            .transform(FontTransform::Rotate90)
            .pos(Pos::new(HPos::Left, VPos::Center));
        for (i, name) in n.iter().enumerate() {
            let (px, py) = chart.backend_coord(&(i as f64, y0 - ypad));
            area.draw(&Text::new(name.clone(), (px, py + 6), style.clone()))?;
        }
    }
    for (k, line) in lines.iter().enumerate() {
        let c = PALETTE[k % PALETTE.len()];
        if p.band != Band::None && line.points.len() > 1 {
            let band: Vec<(f64, f64)> = (line.points.iter().map(|q| (q.0, q.3)))
                .chain(line.points.iter().rev().map(|q| (q.0, q.2)))
                .collect();
            chart.draw_series(std::iter::once(Polygon::new(band, c.mix(0.15).filled())))?;
        }
        if p.band != Band::None {
            chart.draw_series(
                line.points
                    .iter()
                    .map(|q| PathElement::new(vec![(q.0, q.2), (q.0, q.3)], c.stroke_width(1))),
            )?;
        }
        chart
            .draw_series(LineSeries::new(
                line.points.iter().map(|q| (q.0, q.1)),
                c.stroke_width(2),
            ))?
            .label(line.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        chart.draw_series(
            line.points
                .iter()
                .map(|q| Circle::new((q.0, q.1), 3, c.filled())),
        )?;
    }
    let band = match p.band {
        Band::None => "",
        Band::Sd => "band: ± 1 sd over the runs",
        Band::Ci95 => "band: 95 % interval of the mean",
        Band::MinMax => "band: smallest to largest run",
    };
    if !band.is_empty() {
        chart
            .draw_series(std::iter::once(PathElement::new(vec![], BLACK)))?
            .label(band)
            .legend(|(x, y)| {
                Rectangle::new([(x, y - 5), (x + 20, y + 5)], BLACK.mix(0.15).filled())
            });
    }
    chart
        .configure_series_labels()
        .position(legend_corner(lines, (x0, x1), (y0, y1)))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    Ok(())
}

//! `sink.ply`: point clouds as PLY (ASCII, opens in CloudCompare, MeshLab, Foxglove's 3-D
//! panel via a converter), and optionally a PNG of the cloud from above and from the side with
//! the true objects' outlines.
//!
//! PLY axes: x east, y north, z up (a right-handed frame; our clouds are north, east, up,
//! which is left-handed and would open mirrored). Each vertex has its colour (by height),
//! the stage that made it (`source`: 0 FLS, 1 FLS corrected, 2 PS, 3 PS padded) and whether
//! the line features labelled it an object (`object`). The cloud is held until the end (the
//! header counts the vertices); past `max_points` points are dropped and counted.

use super::figure::{layout, Area, Drawn};
use crate::msg::{Cloud, CloudPoint, PointSource, SceneTruth, Shape};
use async_trait::async_trait;
use image::RgbImage;
use plotters::prelude::*;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, In, Kind, NodeImpl, NodeInfo, OpError, Operator, Outputs,
    PortSpec, Process, Received,
};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Parameters of `sink.ply`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The PLY file, relative to the graph file. Required.
    pub path: String,
    /// A PNG of the cloud from above and from the side; none when absent.
    #[serde(default)]
    pub png_path: Option<String>,
    /// The figure's title. Default: the node's id.
    #[serde(default)]
    pub title: Option<String>,
    /// Most points kept. Default 5 000 000.
    #[serde(default = "max_points")]
    pub max_points: usize,
}

fn max_points() -> usize {
    5_000_000
}

pub struct PlySink {
    path: PathBuf,
    png: Option<PathBuf>,
    title: String,
    max: usize,
    points: Vec<CloudPoint>,
    dropped: u64,
    truth: Option<SceneTruth>,
}

const POINTS: In<Cloud> = In::new("points", "point clouds (all are joined)");
const TRUTH: In<SceneTruth> = In::new("truth", "the true objects, outlined in the PNG").optional();

impl Operator for PlySink {
    const NAME: &'static str = "sink.ply";
    const SUMMARY: &'static str = "Point clouds as a PLY file, and a PNG from above and the side";
    const KIND: Kind = Kind::Sink;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![POINTS.spec(), TRUTH.spec()]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::at_least("max_points", c.max_points, 1)?;
        Ok(NodeImpl::Process(Box::new(PlySink {
            path: ctx.resolve_path(&c.path),
            png: c.png_path.map(|p| ctx.resolve_path(&p)),
            title: c.title.unwrap_or_else(|| ctx.node.clone()),
            max: c.max_points,
            points: Vec::new(),
            dropped: 0,
            truth: None,
        })))
    }
}

fn source_code(s: PointSource) -> u8 {
    match s {
        PointSource::Fls => 0,
        PointSource::FlsCorrected => 1,
        PointSource::Ps => 2,
        PointSource::PsPadded => 3,
    }
}

/// Height colour: blue at the seabed through green to red at `top` metres.
pub fn height_colour(z: f64, top: f64) -> RGBColor {
    let t = (z / top.max(1e-6)).clamp(0.0, 1.0);
    let f = |a: f64, b: f64, u: f64| (a + (b - a) * u).round() as u8;
    if t < 0.5 {
        let u = t * 2.0;
        RGBColor(f(40.0, 40.0, u), f(70.0, 170.0, u), f(200.0, 60.0, u))
    } else {
        let u = (t - 0.5) * 2.0;
        RGBColor(f(40.0, 220.0, u), f(170.0, 50.0, u), f(60.0, 40.0, u))
    }
}

/// The PLY text of `points`.
pub fn ply(points: &[CloudPoint], comment: &str) -> String {
    let mut s = String::with_capacity(64 * points.len() + 400);
    let _ = write!(
        s,
        "ply\nformat ascii 1.0\ncomment {comment}\ncomment x east, y north, z up from the seabed, metres\n\
         element vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\n\
         property uchar source\nproperty uchar object\nend_header\n",
        points.len()
    );
    for p in points {
        let c = height_colour(p.p[2], 0.6);
        let _ = writeln!(
            s,
            "{:.4} {:.4} {:.4} {} {} {} {} {}",
            p.p[1],
            p.p[0],
            p.p[2],
            c.0,
            c.1,
            c.2,
            source_code(p.source),
            p.object as u8
        );
    }
    s
}

#[async_trait]
impl Process for PlySink {
    async fn on_start(&mut self, _: &NodeInfo) -> Result<(), OpError> {
        super::check_writable(&self.path)?;
        if let Some(p) = &self.png {
            super::check_writable(p)?;
        }
        Ok(())
    }

    async fn on_message(&mut self, msg: Received, _: &mut Outputs) -> Result<(), OpError> {
        if let Some(t) = msg.on(&TRUTH)? {
            self.truth = Some((*t).clone());
            return Ok(());
        }
        let c = msg.as_ref(&POINTS)?;
        for p in &c.points {
            if !p.p.iter().all(|v| v.is_finite()) || self.points.len() >= self.max {
                self.dropped += 1;
            } else {
                self.points.push(*p);
            }
        }
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        if self.dropped > 0 {
            tracing::warn!(
                "sink.ply: {} points dropped (not finite, or past max_points = {})",
                self.dropped,
                self.max
            );
        }
        super::write_file(&self.path, ply(&self.points, &self.title))?;
        if let Some(png) = &self.png {
            let img = render(&self.points, self.truth.as_ref(), &self.title);
            super::save_png(img.into(), png)?;
        }
        Ok(())
    }
}

/// The cloud's figure: from above (along-track x against across-track y) and from the side
/// (x against height z), one scale, points coloured by height, true outlines in black.
pub fn render(points: &[CloudPoint], truth: Option<&SceneTruth>, title: &str) -> RgbImage {
    crate::font::register();
    let obj: Vec<&CloudPoint> = points.iter().filter(|p| p.p[2] > -0.5).collect();
    let fold = |k: usize| {
        obj.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.p[k]), b.max(p.p[k]))
            })
    };
    let (mut x, mut y) = (fold(0), fold(1));
    if x.0.is_nan() || x.1.is_nan() || x.0 >= x.1 {
        (x, y) = ((0.0, 1.0), (-0.5, 0.5));
    }
    let (x, y) = ((x.0, x.1.min(x.0 + 200.0)), (y.0, y.1.min(y.0 + 50.0)));
    let z = (-0.1, 1.0);
    let width = 1600u32;
    let scale = (width - 160) as f64 / (x.1 - x.0);
    let h_top = ((y.1 - y.0) * scale).clamp(120.0, 900.0) as u32 + 120;
    let h_side = ((z.1 - z.0) * scale).clamp(120.0, 600.0) as u32 + 120;
    let (w, h) = (width, h_top + h_side);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let (upper, lower) = root.split_vertically(h_top);
        let top_title = format!("{title}: from above, coloured by height (blue seabed, red 0.6 m)");
        let _ = draw_view(&upper, &top_title, &obj, truth, (x, y), false);
        let _ = draw_view(&lower, "from the side", &obj, truth, (x, z), true);
        let _ = root.present();
    }
    RgbImage::from_raw(w, h, buf).expect("the buffer is w × h × 3")
}

/// One view of `points` in a chart over `x` and `v` (across, or up with `side`), coloured by
/// height, with the true objects' outlines.
pub fn draw_view(
    area: &Area,
    title: &str,
    points: &[&CloudPoint],
    truth: Option<&SceneTruth>,
    (x, v): ((f64, f64), (f64, f64)),
    side: bool,
) -> Drawn {
    let mut chart = layout(area, title, x, v, false)?;
    chart
        .configure_mesh()
        .x_desc("along the track, x north (m)")
        .y_desc(if side {
            "height above the seabed (m)"
        } else {
            "across, y east (m)"
        })
        .label_style(("sans-serif", 14))
        .draw()?;
    chart.draw_series(points.iter().map(|p| {
        let c = height_colour(p.p[2], 0.6);
        let q = if side { p.p[2] } else { p.p[1] };
        Circle::new((p.p[0], q), 1, c.filled())
    }))?;
    for o in truth.map(|t| t.objects.as_slice()).unwrap_or(&[]) {
        chart.draw_series(std::iter::once(PathElement::new(
            outline(&o.shape, side),
            BLACK.stroke_width(2),
        )))?;
    }
    Ok(())
}

/// A shape's outline from above (x, y) or from the side (x, z).
pub fn outline(s: &Shape, side: bool) -> Vec<(f64, f64)> {
    let circle = |c: (f64, f64), r: f64| -> Vec<(f64, f64)> {
        (0..=48)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 48.0;
                (c.0 + r * a.cos(), c.1 + r * a.sin())
            })
            .collect()
    };
    let rect =
        |x0: f64, x1: f64, y0: f64, y1: f64| vec![(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)];
    let b = s.bounds();
    match (*s, side) {
        (Shape::Sphere { centre, radius_m }, true) => circle((centre[0], radius_m), radius_m),
        (Shape::Sphere { centre, radius_m }, false)
        | (
            Shape::Cylinder {
                centre, radius_m, ..
            },
            false,
        ) => circle((centre[0], centre[1]), radius_m),
        (Shape::Ramp { .. }, true) => vec![(b[0], 0.0), (b[1], b[4]), (b[1], 0.0), (b[0], 0.0)],
        (
            Shape::Ramp {
                centre_y,
                bottom_width_m: wb,
                top_width_m: wt,
                ..
            },
            false,
        ) => vec![
            (b[0], centre_y - wb / 2.0),
            (b[1], centre_y - wt / 2.0),
            (b[1], centre_y + wt / 2.0),
            (b[0], centre_y + wb / 2.0),
            (b[0], centre_y - wb / 2.0),
        ],
        (_, true) => rect(b[0], b[1], 0.0, b[4]),
        (_, false) => rect(b[0], b[1], b[2], b[3]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ply_header_counts_the_vertices_in_a_right_handed_frame() {
        let pts = [CloudPoint {
            p: [10.0, 2.0, 0.5],
            source: PointSource::PsPadded,
            object: true,
        }];
        let s = ply(&pts, "test");
        assert!(s.contains("element vertex 1\n"));
        let body = s.split("end_header\n").nth(1).unwrap();
        let f: Vec<&str> = body.split_whitespace().collect();
        // x east, y north.
        assert_eq!(&f[..3], ["2.0000", "10.0000", "0.5000"]);
        assert_eq!(&f[6..], ["3", "1"]);
    }

    #[test]
    fn the_figure_draws_points_and_outlines() {
        let pts: Vec<CloudPoint> = (0..200)
            .map(|i| CloudPoint {
                p: [5.0 + i as f64 * 0.01, 0.0, 0.3],
                source: PointSource::Fls,
                object: false,
            })
            .collect();
        let img = render(&pts, None, "t");
        let coloured = img
            .pixels()
            .filter(|p| p.0[0] != p.0[1] || p.0[1] != p.0[2])
            .count();
        assert!(coloured > 200, "{coloured}");
        assert_eq!(
            outline(
                &Shape::Block {
                    centre: [0.0, 0.0],
                    size_m: [1.0, 1.0, 1.0]
                },
                true
            )
            .len(),
            5
        );
    }
}

//! `sink.fls_png`: forward-looking sonar images drawn as fans (PNG).
//!
//! Each image is resampled from its polar grid (range rows × beams) to a Cartesian one at one
//! scale both ways: a pixel at (across x, forward y) takes the row of range √(x² + y²) and the
//! beams either side of bearing atan2(x, y), interpolated linearly in bearing. Outside the
//! fan is white; the fan's edges are drawn. Axes: across in metres (starboard positive) and
//! forward in metres; the title names the ping, its range, beams and frequency. Contrast as
//! `sink.waterfall` (`super::contrast`), over each image's own values.
//!
//! `path` with `{n}` writes one file per image (the ping number, four digits); without it,
//! the latest image is rewritten in place (to a temporary file, then renamed), a live view.

use super::contrast::Stretch;
use super::figure::{grey_key, layout, overhead, Area};
use crate::msg::FlsImage;
use async_trait::async_trait;
use image::RgbImage;
use plotters::prelude::*;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, In, Kind, NodeImpl, NodeInfo, OpError, Operator, Outputs,
    PortSpec, Process, Received,
};
use std::path::PathBuf;

/// Parameters of `sink.fls_png`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Output PNG, relative to the graph file; `{n}` in it is replaced by the ping number
    /// (one file per image), else the file is rewritten with each image. Required.
    pub path: String,
    /// Draw one image in `every`. Default 1.
    #[serde(default = "default_every")]
    pub every: usize,
    /// Width of the fan's plot area, pixels (its height follows at one scale). Default 800.
    #[serde(default = "default_width")]
    pub width_px: usize,
    /// Lower contrast percentile, 0-100. Default 1.
    #[serde(default = "default_low")]
    pub low_percentile: f64,
    /// Upper contrast percentile, 0-100. Default 99.5.
    #[serde(default = "default_high")]
    pub high_percentile: f64,
    /// Log-compress values before stretching. Default false.
    #[serde(default)]
    pub log: bool,
    /// Gamma applied after stretching (<1 brightens). Default 1.
    #[serde(default = "default_gamma")]
    pub gamma: f64,
    /// The figure's title (the ping's number, range, beams and frequency follow). Default:
    /// the image's source.
    #[serde(default)]
    pub title: Option<String>,
}

fn default_every() -> usize {
    1
}
fn default_width() -> usize {
    800
}
fn default_low() -> f64 {
    1.0
}
fn default_high() -> f64 {
    99.5
}
fn default_gamma() -> f64 {
    1.0
}

const IMAGES: In<FlsImage> = In::new("images", "forward-looking sonar images");
const EDGE: RGBColor = RGBColor(40, 90, 200);

pub struct FlsPng {
    path: String,
    every: usize,
    seen: usize,
    written: u64,
    width_px: usize,
    stretch: Stretch,
    title: Option<String>,
}

impl Operator for FlsPng {
    const NAME: &'static str = "sink.fls_png";
    const SUMMARY: &'static str =
        "Draws forward-looking sonar images as fans with metric axes (PNG)";
    const KIND: Kind = Kind::Sink;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![IMAGES.spec()]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        let stretch = Stretch::checked(c.low_percentile, c.high_percentile, c.log, c.gamma)?;
        check::at_least("every", c.every, 1)?;
        check::in_range("width_px", c.width_px as f64, 100.0, 8000.0)?;
        Ok(NodeImpl::Process(Box::new(FlsPng {
            path: ctx.resolve_path(&c.path).display().to_string(),
            every: c.every,
            seen: 0,
            written: 0,
            width_px: c.width_px,
            stretch,
            title: c.title,
        })))
    }
}

impl FlsPng {
    fn path_for(&self, n: u64) -> PathBuf {
        PathBuf::from(self.path.replace("{n}", &format!("{n:04}")))
    }
}

#[async_trait]
impl Process for FlsPng {
    async fn on_start(&mut self, _: &NodeInfo) -> Result<(), OpError> {
        super::check_writable(&self.path_for(0))
    }

    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        let seen = self.seen;
        self.seen += 1;
        if !seen.is_multiple_of(self.every) {
            out.discard(1);
            return Ok(());
        }
        let img = msg.as_ref(&IMAGES)?;
        let title = self.title.clone().unwrap_or_else(|| img.source.clone());
        let fig = render(img, &title, self.width_px, &self.stretch)
            .map_err(|e| OpError::new(format!("ping {}: {e}", img.ping_number)))?;
        let grey = image::DynamicImage::ImageRgb8(fig);
        let path = self.path_for(img.ping_number);
        // Written whole (a temporary file renamed): the live view's reader never sees half.
        super::save_png(grey, &path)?;
        self.written += 1;
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        tracing::info!("{}: {} fan image(s) written", self.path, self.written);
        Ok(())
    }
}

/// A tick label to a tenth, without "-0.0".
fn tick(v: &f64) -> String {
    let s = format!("{v:.1}");
    if s == "-0.0" {
        "0.0".into()
    } else {
        s
    }
}

/// The fan's extent in metres: across (min, max) and forward (min, max).
fn extent(img: &FlsImage) -> ((f64, f64), (f64, f64)) {
    let r = img.range_m();
    let (mut x0, mut x1, mut y0, mut y1) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    // The corners of the sector and, where the sector spans them, the arc's extremes.
    let (lo, hi) = bearing_span(img);
    let mut angles = vec![lo, hi];
    for a in [-90.0, 0.0, 90.0] {
        if lo < a && a < hi {
            angles.push(a);
        }
    }
    for a in angles {
        let (s, c) = a.to_radians().sin_cos();
        (x0, x1) = (x0.min(r * s), x1.max(r * s));
        (y0, y1) = (y0.min(r * c), y1.max(r * c));
    }
    ((x0, x1), (y0, y1))
}

/// The bearings the fan covers, degrees: the outer beams widened by half a beam spacing.
fn bearing_span(img: &FlsImage) -> (f64, f64) {
    let b = &img.bearings_deg;
    let (first, last) = (b[0], b[b.len() - 1]);
    let half = if b.len() > 1 {
        (last - first) / (b.len() - 1) as f64 / 2.0
    } else {
        0.5
    };
    (first - half, last + half)
}

/// The sample value at bearing `deg`, row `row`: linear between the two beams around it.
fn sample(img: &FlsImage, row: usize, deg: f64, stretch: &Stretch) -> f32 {
    let b = &img.bearings_deg;
    let n = b.len();
    let i = b.partition_point(|&x| x < deg);
    let v = |k: usize| stretch.value(img.at(row, k));
    if i == 0 {
        v(0)
    } else if i >= n {
        v(n - 1)
    } else {
        let t = ((deg - b[i - 1]) / (b[i] - b[i - 1])).clamp(0.0, 1.0) as f32;
        let (a, b) = (v(i - 1), v(i));
        a + (b - a) * t
    }
}

/// Checks the image's shape: bearings ascending and finite, the sample count right.
fn validate(img: &FlsImage) -> Result<(), String> {
    let n = img.n_beams();
    if n == 0 || img.n_ranges == 0 {
        return Err("an empty image".into());
    }
    if img.intensity.len() != n * img.n_ranges {
        return Err(format!(
            "{} samples for {} ranges × {n} beams",
            img.intensity.len(),
            img.n_ranges
        ));
    }
    if !(img
        .bearings_deg
        .iter()
        .all(|b| b.is_finite() && b.abs() <= 180.0)
        && img.bearings_deg.windows(2).all(|w| w[0] < w[1]))
    {
        return Err("bearings are not finite and strictly ascending".into());
    }
    if !(img.range_resolution_m.is_finite() && img.range_resolution_m > 0.0) {
        return Err(format!("range resolution {} m", img.range_resolution_m));
    }
    if !(img.start_range_m.is_finite() && img.start_range_m >= 0.0) {
        return Err(format!("start range {} m", img.start_range_m));
    }
    Ok(())
}

/// An image resampled to a Cartesian grid, row 0 the farthest forward.
struct Fan {
    width: usize,
    height: usize,
    m_per_px: f64,
    /// Values through the stretch's `value`; NaN outside the fan or where the sample is.
    values: Vec<f32>,
    inside: Vec<bool>,
}

impl Fan {
    fn of(img: &FlsImage, width_px: usize, stretch: &Stretch) -> Fan {
        let ((x0, x1), (y0, y1)) = extent(img);
        let m_per_px = (x1 - x0) / width_px as f64;
        let height = (((y1 - y0) / m_per_px).round() as usize).clamp(1, 8 * width_px);
        let span = bearing_span(img);
        let mut values = vec![f32::NAN; width_px * height];
        let mut inside = vec![false; width_px * height];
        for py in 0..height {
            let y = y1 - (py as f64 + 0.5) * m_per_px;
            for px in 0..width_px {
                let x = x0 + (px as f64 + 0.5) * m_per_px;
                let deg = x.atan2(y).to_degrees();
                let r = x.hypot(y) - img.start_range_m;
                let row = (r / img.range_resolution_m) as usize;
                if r >= 0.0 && row < img.n_ranges && deg >= span.0 && deg <= span.1 {
                    values[py * width_px + px] = sample(img, row, deg, stretch);
                    inside[py * width_px + px] = true;
                }
            }
        }
        Fan {
            width: width_px,
            height,
            m_per_px,
            values,
            inside,
        }
    }
}

/// The image as a fan of greys, `width_px` wide, row 0 the farthest forward: (width, height,
/// greys row-major, and whether each pixel lies inside the fan). The same resampling and
/// stretch as [`render`], without the axes (`sink.foxglove` sends it as a `RawImage`).
pub fn fan_greys(
    img: &FlsImage,
    width_px: usize,
    stretch: &Stretch,
) -> Result<(usize, usize, Vec<u8>, Vec<bool>), String> {
    validate(img)?;
    let fan = Fan::of(img, width_px, stretch);
    let bounds = stretch.bounds(fan.values.iter().copied());
    let greys = (fan.values.iter().zip(&fan.inside))
        .map(|(&v, &inside)| if inside { stretch.grey(v, bounds) } else { 0 })
        .collect();
    Ok((fan.width, fan.height, greys, fan.inside))
}

/// The figure of one image.
pub fn render(
    img: &FlsImage,
    title: &str,
    width_px: usize,
    stretch: &Stretch,
) -> Result<RgbImage, String> {
    validate(img)?;
    let fan = Fan::of(img, width_px, stretch);
    let (width_px, height_px) = (fan.width, fan.height);
    let ((x0, x1), (y0, y1)) = extent(img);
    let (ow, oh) = overhead(false);
    let (fw, fh) = (width_px as u32 + ow, height_px as u32 + oh);
    let (values, inside) = (&fan.values, &fan.inside);
    let bounds = stretch.bounds(values.iter().copied());
    let mut buf = vec![255u8; (fw * fh * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (fw, fh)).into_drawing_area();
        let axes = ((x0, x1), (y0, y1), fan.m_per_px);
        draw(&root, img, title, axes, |chart_area, (ax, ay)| {
            for py in 0..height_px {
                for px in 0..width_px {
                    let k = py * width_px + px;
                    if inside[k] {
                        let g = stretch.grey(values[k], bounds);
                        let _ = chart_area
                            .draw_pixel((ax + px as i32, ay + py as i32), &RGBColor(g, g, g));
                    }
                }
            }
        })
        .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(RgbImage::from_raw(fw, fh, buf).expect("the buffer is w × h × 3"))
}

fn draw(
    root: &Area,
    img: &FlsImage,
    title: &str,
    (x, y, m_per_px): ((f64, f64), (f64, f64), f64),
    raster: impl FnOnce(&Area, (i32, i32)),
) -> Result<(), Box<dyn std::error::Error>> {
    let id = img
        .device_ping_id
        .map_or(String::new(), |id| format!(" (id {id})"));
    let title = format!(
        "{title}: ping {}{id}, {:.2} m range, {} beams, {:.3} MHz",
        img.ping_number,
        img.range_m(),
        img.n_beams(),
        img.frequency_hz / 1e6
    );
    let mut chart = layout(root, &title, x, y, false)?;
    let (px, py) = chart.plotting_area().get_pixel_range();
    raster(root, (px.start, py.start));
    chart
        .configure_mesh()
        .disable_mesh()
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 16))
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .x_desc(format!(
            "across (m), starboard positive;  1 px = {:.1} mm both ways",
            m_per_px * 1e3
        ))
        .y_desc("forward (m)")
        .draw()?;
    // The fan's edges: the two outer bearings and the arc at the last range.
    let (lo, hi) = bearing_span(img);
    let r = img.range_m();
    let at = |deg: f64, r: f64| {
        let (s, c) = deg.to_radians().sin_cos();
        (r * s, r * c)
    };
    let arc: Vec<(f64, f64)> = (0..=100)
        .map(|k| at(lo + (hi - lo) * k as f64 / 100.0, r))
        .collect();
    let mut outline = vec![(0.0, 0.0)];
    outline.extend(arc);
    outline.push((0.0, 0.0));
    chart
        .draw_series(LineSeries::new(outline, EDGE.stroke_width(2)))?
        .label(format!("fan edge: {lo:.1}° to {hi:.1}°"))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], EDGE.stroke_width(2)));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    // The key in the plot's top-left corner, outside the fan.
    grey_key(root, px.start + 40, py.start + 10)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::SampleFormat;

    /// 64 beams over ±30°, 100 rows of 0.02 m (2 m); one bright sample at row 50 on the
    /// middle-right beam, the rest 10.
    fn image() -> FlsImage {
        let beams = 64;
        let bearings_deg = (0..beams)
            .map(|i| -30.0 + 60.0 * i as f64 / (beams - 1) as f64)
            .collect();
        let mut intensity = vec![10.0; 100 * beams];
        intensity[50 * beams + 32] = 250.0;
        FlsImage {
            time: sonarflow_runtime::Timestamp(0),
            ping_number: 3,
            device_ping_id: None,
            source: "test".into(),
            bearings_deg,
            range_resolution_m: 0.02,
            start_range_m: 0.0,
            n_ranges: 100,
            intensity,
            row_gains: None,
            sample_format: SampleFormat::U8,
            frequency_hz: 1.2e6,
            sound_speed_m_s: 1500.0,
            gain_percent: None,
            device_time: None,
            vertical_aperture_deg: None,
            tilt_deg: None,
            nav: None,
        }
    }

    const STRETCH: Stretch = Stretch {
        low_percentile: 1.0,
        high_percentile: 99.5,
        log: false,
        gamma: 1.0,
    };

    #[test]
    fn the_fan_spans_its_bearings_at_one_scale() {
        let img = image();
        let ((x0, x1), (y0, y1)) = extent(&img);
        // ±(30° + half a beam spacing) at 2 m: across ±2 sin(30.48°), forward 0 to 2 m.
        let half = 60.0 / 63.0 / 2.0;
        let s = 2.0 * (30.0f64 + half).to_radians().sin();
        assert!((x0 + s).abs() < 1e-9 && (x1 - s).abs() < 1e-9, "{x0} {x1}");
        assert!(y0.abs() < 1e-12 && (y1 - 2.0).abs() < 1e-12, "{y0} {y1}");
        let fig = render(&img, "test", 400, &STRETCH).unwrap();
        let (ow, oh) = overhead(false);
        // One scale: 2 m forward over 2 s metres across in 400 pixels.
        let want_h = (2.0 / (2.0 * s / 400.0)).round() as u32;
        assert_eq!(fig.dimensions(), (400 + ow, want_h + oh));
    }

    #[test]
    fn the_figure_has_axes_text_and_the_fan() {
        let img = image();
        let fig = render(&img, "test", 400, &STRETCH).unwrap();
        let (w, h) = fig.dimensions();
        let dark = |p: &image::Rgb<u8>| p.0.iter().all(|&v| v < 100);
        let ink = |rows: std::ops::Range<u32>, cols: std::ops::Range<u32>| {
            rows.flat_map(|y| cols.clone().map(move |x| (x, y)))
                .filter(|&(x, y)| dark(fig.get_pixel(x, y)))
                .count()
        };
        assert!(ink(0..30, 50..w - 200) > 50, "no title");
        assert!(ink(50..h - 80, 0..70) > 100, "no forward axis text");
        assert!(ink(h - 70..h, 80..w - 20) > 100, "no across axis text");
        // The fan's edge colour is drawn, and the fan (all 10s: black after the stretch) is
        // inside it, with the bright sample white near 1 m forward, slightly to starboard.
        assert!(fig.pixels().any(|p| p.0 == [40, 90, 200]), "no fan edge");
        let black = fig.pixels().filter(|p| p.0 == [0, 0, 0]).count();
        assert!(black > 10_000, "{black} black pixels");
    }

    #[test]
    fn a_sample_lands_at_its_range_and_bearing() {
        let img = image();
        let fan = Fan::of(&img, 400, &STRETCH);
        let ((x0, _), (_, y1)) = extent(&img);
        let (k, v) = (fan.values.iter().enumerate())
            .filter(|(_, v)| v.is_finite())
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap();
        assert!(*v > 200.0, "{v}");
        let x = x0 + ((k % fan.width) as f64 + 0.5) * fan.m_per_px;
        let y = y1 - ((k / fan.width) as f64 + 0.5) * fan.m_per_px;
        // Row 50 (1.00-1.02 m), beam 32 at 0.476°.
        let (r, deg) = (x.hypot(y), x.atan2(y).to_degrees());
        assert!((1.0..1.02).contains(&r), "range {r}");
        assert!((deg - 30.0 / 63.0).abs() < 0.5, "bearing {deg}");
        // Outside the fan: nothing.
        assert!(!fan.inside[0] && fan.values[0].is_nan());
    }

    #[test]
    fn a_malformed_image_is_an_error_not_a_panic() {
        let mut img = image();
        img.intensity.pop();
        assert!(render(&img, "t", 400, &STRETCH)
            .unwrap_err()
            .contains("samples"));
        let mut img = image();
        img.bearings_deg.swap(0, 1);
        assert!(render(&img, "t", 400, &STRETCH).is_err());
        let mut img = image();
        img.bearings_deg.clear();
        img.intensity.clear();
        assert!(render(&img, "t", 400, &STRETCH).is_err());
    }
}

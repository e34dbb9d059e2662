//! `sink.waterfall`: a side-scan waterfall image (PNG).
//!
//! Port on the left (far range at the left edge), starboard on the right, nadir in the middle,
//! the run downwards. By default a figure (`super::waterfall_figure`): the bins resampled to
//! metres across (slant range, not corrected to ground range) and the pings placed by the
//! distance their navigation travelled, so the seabed keeps its shape at a stated aspect
//! ratio, with axes (slant range m, along-track m, time s). `figure = false` writes the bare
//! raster instead, one pixel per bin and one row per ping. Contrast: values are optionally
//! log-compressed, then stretched between two percentiles and gamma-corrected. Invalid (NaN)
//! bins are drawn black.
//!
//! Memory is bounded, not proportional to the log: past `max_samples` held samples the
//! waterfall keeps every other row (and from then on every other ping), so a long log gives an
//! image of the whole run at a coarser along-track step, stated in the log line. The image is
//! rewritten (to a temporary file, then renamed) at most every `save_every_s` seconds while
//! pings arrive, so a run that dies late leaves the waterfall up to then.

use crate::msg::SidescanPing;
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, In, Kind, NodeImpl, NodeInfo, OpError, Operator, Outputs,
    PortSpec, Process, Received,
};
use std::path::PathBuf;

use super::contrast::Stretch;
pub use super::waterfall_figure::{AlongTrack, Figure, Raster, Rows};

/// Parameters of `sink.waterfall`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Output PNG, relative to the graph file. Required.
    pub path: String,
    /// Lower contrast percentile, 0-100. Default 1.
    #[serde(default = "default_low")]
    pub low_percentile: f64,
    /// Upper contrast percentile, 0-100. Default 99.
    #[serde(default = "default_high")]
    pub high_percentile: f64,
    /// Log-compress values before stretching (for 16-bit data with a wide range). Default false.
    #[serde(default)]
    pub log: bool,
    /// Gamma applied after stretching (<1 brightens). Default 1.
    #[serde(default = "default_gamma")]
    pub gamma: f64,
    /// Keep one ping in `every` (rows). Default 1.
    #[serde(default = "default_every")]
    pub every: usize,
    /// Most samples (bins of both sides, all rows) held for the image; past it, rows are
    /// halved (every other one kept). At least 1000. Default 16 000 000 (64 MiB).
    #[serde(default = "default_max_samples")]
    pub max_samples: usize,
    /// Seconds (wall time) between rewrites of the image while pings arrive; 0 writes only at
    /// the end. Default 10.
    #[serde(default = "default_save_every")]
    pub save_every_s: f64,
    /// Draw a figure: slant range in metres across, distance along the track down (from the
    /// pings' navigation; ping number without it), time on the right axis, at `aspect`.
    /// `false` writes the bare raster, one pixel per bin and row per ping. Default true.
    #[serde(default = "default_true")]
    pub figure: bool,
    /// The figure's along-track metres per row ÷ its across-track metres per pixel: 1 draws
    /// the seabed at its true shape. Raised where the run would exceed `max_height`; the
    /// figure states the ratio it used. Default 1.
    #[serde(default = "default_aspect")]
    pub aspect: f64,
    /// The figure's raster width (both sides), pixels: bins are averaged to fit. Default 1600.
    #[serde(default = "default_max_width")]
    pub max_width: usize,
    /// The figure's raster height, pixels: rows are coarsened to fit. Default 4000.
    #[serde(default = "default_max_height")]
    pub max_height: usize,
    /// The figure's title. Default: the node's id.
    #[serde(default)]
    pub title: Option<String>,
}

fn default_true() -> bool {
    true
}
fn default_aspect() -> f64 {
    1.0
}
fn default_max_width() -> usize {
    1600
}
fn default_max_height() -> usize {
    4000
}

fn default_max_samples() -> usize {
    16_000_000
}
fn default_save_every() -> f64 {
    10.0
}

fn default_low() -> f64 {
    1.0
}
fn default_high() -> f64 {
    99.0
}
fn default_gamma() -> f64 {
    1.0
}
fn default_every() -> usize {
    1
}

/// One held ping: its bins and where and when it was.
struct Row {
    port: Vec<f32>,
    starboard: Vec<f32>,
    /// Slant-range metres per bin.
    bin_m: f64,
    /// Seconds since the first ping the sink saw.
    time_s: f64,
    /// Distance travelled since the first ping, metres (from the pings' navigation).
    along_m: f64,
}

/// Builds waterfall images from pings.
pub struct Waterfall {
    pub stretch: Stretch,
    rows: Vec<Row>,
    /// Samples held in `rows`.
    samples: usize,
}

impl Waterfall {
    pub fn new(stretch: Stretch) -> Self {
        Waterfall {
            stretch,
            rows: Vec::new(),
            samples: 0,
        }
    }

    /// Holds `ping`, seen `time_s` after the first ping and `along_m` metres along the track
    /// from it.
    pub fn push(&mut self, ping: &SidescanPing, time_s: f64, along_m: f64) {
        self.samples += ping.port.len() + ping.starboard.len();
        self.rows.push(Row {
            port: ping.port.clone(),
            starboard: ping.starboard.clone(),
            bin_m: ping.bin_size_m,
            time_s,
            along_m,
        });
    }

    /// Samples held.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Keeps every other row (the first, third, ...).
    pub fn halve(&mut self) {
        let mut i = 0;
        self.rows.retain(|_| {
            i += 1;
            i % 2 == 1
        });
        self.samples = self
            .rows
            .iter()
            .map(|r| r.port.len() + r.starboard.len())
            .sum();
    }

    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Seconds from the first held ping to the last.
    pub fn duration_s(&self) -> f64 {
        match (self.rows.first(), self.rows.last()) {
            (Some(a), Some(b)) => b.time_s - a.time_s,
            _ => 0.0,
        }
    }

    fn value(&self, v: f32) -> f32 {
        self.stretch.value(v)
    }

    /// The bare greyscale raster: one pixel per bin across (width 2 × the widest side), one
    /// row per held ping, no axes.
    pub fn image(&self) -> image::GrayImage {
        let side = (self.rows.iter())
            .map(|r| r.port.len().max(r.starboard.len()))
            .max()
            .unwrap_or(0)
            .max(1);
        let bins = self
            .rows
            .iter()
            .flat_map(|r| r.port.iter().chain(&r.starboard));
        let range = self.stretch.bounds(bins.map(|&v| self.value(v)));
        let mut img = image::GrayImage::new((2 * side) as u32, self.rows.len().max(1) as u32);
        for (y, r) in self.rows.iter().enumerate() {
            let mut put = |x: usize, v: f32| {
                let g = self.stretch.grey(self.value(v), range);
                img.put_pixel(x as u32, y as u32, image::Luma([g]));
            };
            for (i, &v) in r.port.iter().enumerate() {
                put(side - 1 - i, v);
            }
            for (i, &v) in r.starboard.iter().enumerate() {
                put(side + i, v);
            }
        }
        img
    }

    /// The rows resampled to a metric grid: `across_m_per_px` = the finest bin, coarsened so
    /// both sides fit `max_width` pixels; along the track (where the pings have navigation)
    /// `aspect` × that per row, coarsened so the run fits `max_height` rows. A pixel is the
    /// mean of the bins and pings that fall in it (the nearest ping where none does).
    pub fn raster(&self, max_width: usize, max_height: usize, aspect: f64) -> Raster {
        let side_m = (self.rows.iter())
            .map(|r| r.port.len().max(r.starboard.len()) as f64 * r.bin_m)
            .filter(|m| m.is_finite())
            .fold(0.0, f64::max);
        let finest = (self.rows.iter().map(|r| r.bin_m))
            .filter(|b| b.is_finite() && *b > 0.0)
            .fold(f64::INFINITY, f64::min);
        let (side_m, finest) = if side_m > 0.0 && finest.is_finite() {
            (side_m, finest)
        } else {
            (1.0, 1.0)
        };
        let across = finest.max(2.0 * side_m / max_width.max(2) as f64);
        let side_px = ((side_m / across).ceil() as usize).clamp(1, max_width.max(2) / 2);
        let width = 2 * side_px;
        let placed = self.placed();
        let total_m = match (placed.first(), placed.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        };
        let along = if total_m > 0.0 && total_m.is_finite() {
            let m_per_row = (across * aspect).max(total_m / (max_height.max(2) - 1) as f64);
            AlongTrack::Distance { m_per_row, total_m }
        } else {
            AlongTrack::Pings
        };
        let height = match along {
            AlongTrack::Distance { m_per_row, total_m } => (total_m / m_per_row) as usize + 1,
            AlongTrack::Pings => self.rows.len().max(1),
        };
        let mut values = vec![f32::NAN; width * height];
        let mut sums = vec![(0.0f64, 0u32); width];
        let mut line = vec![f32::NAN; width];
        for y in 0..height {
            let held = match along {
                AlongTrack::Pings => y..(y + 1).min(self.rows.len()),
                AlongTrack::Distance { m_per_row, .. } => {
                    let a0 = placed[0];
                    let (from, to) = (a0 + y as f64 * m_per_row, a0 + (y + 1) as f64 * m_per_row);
                    let i0 = placed.partition_point(|&a| a < from);
                    let i1 = placed.partition_point(|&a| a < to);
                    if i1 > i0 {
                        i0..i1
                    } else {
                        // No ping in this row (the vehicle moved more than a row between
                        // two): the nearer of the two around it.
                        let mid = (from + to) / 2.0;
                        let near = if i0 == 0 {
                            0
                        } else if i0 >= placed.len() || mid - placed[i0 - 1] < placed[i0] - mid {
                            i0 - 1
                        } else {
                            i0
                        };
                        near..near + 1
                    }
                }
            };
            sums.iter_mut().for_each(|s| *s = (0.0, 0));
            for r in &self.rows[held] {
                self.resample(r, across, side_px, &mut line);
                for (s, &v) in sums.iter_mut().zip(&line) {
                    if v.is_finite() {
                        *s = (s.0 + v as f64, s.1 + 1);
                    }
                }
            }
            for (x, &(sum, n)) in sums.iter().enumerate() {
                if n > 0 {
                    values[y * width + x] = (sum / n as f64) as f32;
                }
            }
        }
        Raster {
            width,
            height,
            values,
            across_m_per_px: across,
            side_m: side_px as f64 * across,
            along,
        }
    }

    /// One row on the metric grid: pixel i of a side covers slant range [i, i + 1) × `across`;
    /// its value is the mean of the (logged) bins in it, or the bin it falls in.
    fn resample(&self, r: &Row, across: f64, side_px: usize, line: &mut [f32]) {
        let bin = if r.bin_m.is_finite() && r.bin_m > 0.0 {
            r.bin_m
        } else {
            across
        };
        for (side, bins) in [(0, &r.port), (1, &r.starboard)] {
            for i in 0..side_px {
                let j0 = (i as f64 * across / bin).floor() as usize;
                let j1 = (((i + 1) as f64 * across / bin).ceil() as usize).max(j0 + 1);
                let (mut sum, mut n) = (0.0f64, 0u32);
                for &v in bins.get(j0..j1.min(bins.len())).unwrap_or(&[]) {
                    if v.is_finite() {
                        sum += self.value(v) as f64;
                        n += 1;
                    }
                }
                let x = if side == 0 {
                    side_px - 1 - i
                } else {
                    side_px + i
                };
                line[x] = if n > 0 {
                    (sum / n as f64) as f32
                } else {
                    f32::NAN
                };
            }
        }
    }

    /// Seconds since the first ping at `along_m` metres along the track (the first ping that
    /// far), for the time axis.
    pub fn time_at_along(&self, along_m: f64) -> f64 {
        let placed = self.placed();
        let (Some(first), Some(&a0)) = (self.rows.first(), placed.first()) else {
            return 0.0;
        };
        let i = (placed.partition_point(|&a| a - a0 < along_m)).min(self.rows.len() - 1);
        self.rows[i].time_s - first.time_s
    }

    /// Each held row's place along the track, metres: the travelled distance, interpolated in
    /// time between the rows where it changes. A log's positions often repeat for several
    /// pings (quantised, or fixed less often than the sonar pings: the Iver2 log moves in steps
    /// of 0.3-0.4 m every third ping); placed as they are, those pings would share a row and
    /// leave rows empty after them. Non-decreasing.
    fn placed(&self) -> Vec<f64> {
        let n = self.rows.len();
        // Knots: the first row, each row where the distance changes, and the last row.
        let knots: Vec<usize> = (0..n)
            .filter(|&i| i == 0 || i == n - 1 || self.rows[i].along_m > self.rows[i - 1].along_m)
            .collect();
        let mut placed = Vec::with_capacity(n);
        for pair in knots.windows(2) {
            let (a, b) = (&self.rows[pair[0]], &self.rows[pair[1]]);
            let dt = b.time_s - a.time_s;
            for r in &self.rows[pair[0]..pair[1]] {
                let f = if dt > 0.0 {
                    (r.time_s - a.time_s) / dt
                } else {
                    0.0
                };
                placed.push(a.along_m + f.clamp(0.0, 1.0) * (b.along_m - a.along_m));
            }
        }
        if let Some(last) = self.rows.last() {
            placed.push(last.along_m);
        }
        placed.truncate(n);
        placed
    }

    /// Seconds since the first ping of held row `i`.
    pub fn time_at_row(&self, i: usize) -> f64 {
        match (
            self.rows.first(),
            self.rows.get(i.min(self.rows.len().saturating_sub(1))),
        ) {
            (Some(a), Some(b)) => b.time_s - a.time_s,
            _ => 0.0,
        }
    }

    /// The raster as greys, stretched over its own values.
    pub fn raster_grey(&self, r: &Raster) -> Vec<u8> {
        let range = self.stretch.bounds(r.values.iter().copied());
        r.values
            .iter()
            .map(|&v| self.stretch.grey(v, range))
            .collect()
    }
}

impl Rows for Waterfall {
    fn raster(&self, max_width: usize, max_height: usize, aspect: f64) -> Raster {
        Waterfall::raster(self, max_width, max_height, aspect)
    }
    fn raster_grey(&self, r: &Raster) -> Vec<u8> {
        Waterfall::raster_grey(self, r)
    }
    fn rows(&self) -> usize {
        self.len()
    }
    fn duration_s(&self) -> f64 {
        Waterfall::duration_s(self)
    }
    fn time_at_along(&self, along_m: f64) -> f64 {
        Waterfall::time_at_along(self, along_m)
    }
    fn time_at_row(&self, i: usize) -> f64 {
        Waterfall::time_at_row(self, i)
    }
}

pub struct WaterfallSink {
    path: PathBuf,
    figure: Option<Figure>,
    /// Time of the first ping.
    t0: Option<sonarflow_runtime::Timestamp>,
    /// Distance travelled since the first ping, metres, and the last (north, east) seen.
    along_m: f64,
    last_pos: Option<(f64, f64)>,
    /// Pings that came without navigation (their along-track place is the last one known).
    without_nav: u64,
    every: usize,
    seen: usize,
    max_samples: usize,
    save_every: Option<std::time::Duration>,
    last_save: std::time::Instant,
    /// Whether rows came since the image was last written.
    unsaved: bool,
    waterfall: Waterfall,
}

const PINGS: In<SidescanPing> = In::new("pings", "side-scan pings");

impl Operator for WaterfallSink {
    const NAME: &'static str = "sink.waterfall";
    const SUMMARY: &'static str =
        "Writes side-scan pings as a waterfall PNG (port left, time down)";
    const KIND: Kind = Kind::Sink;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![PINGS.spec()]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        let stretch = Stretch::checked(c.low_percentile, c.high_percentile, c.log, c.gamma)?;
        check::at_least("every", c.every, 1)?;
        check::at_least("max_samples", c.max_samples, 1000)?;
        check::in_range("save_every_s", c.save_every_s, 0.0, 86_400.0)?;
        check::in_range("aspect", c.aspect, 0.01, 100.0)?;
        check::in_range("max_width", c.max_width as f64, 100.0, 20_000.0)?;
        check::in_range("max_height", c.max_height as f64, 100.0, 50_000.0)?;
        Ok(NodeImpl::Process(Box::new(WaterfallSink {
            path: ctx.resolve_path(&c.path),
            figure: c.figure.then(|| Figure {
                title: c.title.unwrap_or_else(|| ctx.node.clone()),
                aspect: c.aspect,
                max_width: c.max_width,
                max_height: c.max_height,
            }),
            t0: None,
            along_m: 0.0,
            last_pos: None,
            without_nav: 0,
            every: c.every,
            seen: 0,
            max_samples: c.max_samples,
            save_every: (c.save_every_s > 0.0)
                .then(|| std::time::Duration::from_secs_f64(c.save_every_s)),
            last_save: std::time::Instant::now(),
            unsaved: false,
            waterfall: Waterfall::new(stretch),
        })))
    }
}

#[async_trait]
impl Process for WaterfallSink {
    /// A bad output path fails the run before the survey, not after it.
    async fn on_start(&mut self, _: &NodeInfo) -> Result<(), OpError> {
        super::check_writable(&self.path)
    }

    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        let ping = msg.as_ref(&PINGS)?;
        // Distance travelled, from every ping's navigation (kept or not).
        match &ping.nav {
            Some(nav) if nav.north_m.is_finite() && nav.east_m.is_finite() => {
                if let Some((n, e)) = self.last_pos {
                    self.along_m += (nav.north_m - n).hypot(nav.east_m - e);
                }
                self.last_pos = Some((nav.north_m, nav.east_m));
            }
            _ => self.without_nav += 1,
        }
        let t0 = *self.t0.get_or_insert(ping.time);
        if self.seen.is_multiple_of(self.every) {
            let time_s = (ping.time.as_nanos() - t0.as_nanos()) as f64 * 1e-9;
            self.waterfall.push(ping, time_s, self.along_m);
            self.unsaved = true;
            if self.waterfall.samples() > self.max_samples {
                self.waterfall.halve();
                self.every *= 2;
                // The rows kept are the pings whose number is a multiple of the new step, and
                // so are the ones kept from now on.
                tracing::info!(
                    "{}: more than {} samples held; keeping one ping in {} from now on",
                    self.path.display(),
                    self.max_samples,
                    self.every
                );
            }
        } else {
            out.discard(1);
        }
        self.seen += 1;
        if self.unsaved
            && self
                .save_every
                .is_some_and(|d| self.last_save.elapsed() >= d)
        {
            self.save()?;
        }
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        self.save()?;
        tracing::info!(
            "wrote {} ({} pings held, one in {}; {} without navigation)",
            self.path.display(),
            self.waterfall.len(),
            self.every,
            self.without_nav
        );
        Ok(())
    }
}

impl WaterfallSink {
    /// Writes the image so far: to a temporary file, then renamed over the last one (a reader
    /// never sees half a PNG).
    fn save(&mut self) -> Result<(), OpError> {
        let img = match &self.figure {
            None => image::DynamicImage::ImageLuma8(self.waterfall.image()),
            // Every pixel of the figure is a grey: written as one (a third of the bytes).
            Some(f) => image::DynamicImage::ImageLuma8(
                image::DynamicImage::ImageRgb8(f.render(&self.waterfall, self.every)).to_luma8(),
            ),
        };
        super::save_png(img, &self.path)?;
        self.last_save = std::time::Instant::now();
        self.unsaved = false;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{SampleFormat, SidescanGeometry};

    const STRETCH: Stretch = Stretch {
        low_percentile: 1.0,
        high_percentile: 99.0,
        log: false,
        gamma: 1.0,
    };

    /// A ping of `bins` bins of 0.05 m a side, all 1 but a bright bin 10 m out to starboard.
    fn ping(bins: usize) -> SidescanPing {
        let mut starboard = vec![1.0; bins];
        starboard[200] = 100.0;
        SidescanPing {
            time: sonarflow_runtime::Timestamp(0),
            ping_number: 0,
            port: vec![1.0; bins],
            starboard,
            bin_size_m: 0.05,
            range_m: 0.05 * bins as f64,
            sample_format: SampleFormat::F32,
            frequency_hz: 640e3,
            sound_speed_m_s: 1500.0,
            nav: None,
            sensor: std::sync::Arc::new(SidescanGeometry::default()),
        }
    }

    /// 200 pings 0.1 m apart (20 m), 400 bins of 0.05 m a side (20 m).
    fn survey(moved: bool) -> Waterfall {
        let mut w = Waterfall::new(STRETCH);
        for k in 0..200 {
            let along = if moved { 0.1 * k as f64 } else { 0.0 };
            w.push(&ping(400), 0.1 * k as f64, along);
        }
        w
    }

    #[test]
    fn the_raster_keeps_the_seabeds_shape() {
        let w = survey(true);
        // 1:1: 0.05 m a pixel both ways, so 19.9 m of track is 399 rows (two pings a row).
        let r = w.raster(1600, 4000, 1.0);
        assert_eq!((r.width, r.height), (800, 399));
        assert_eq!(
            r.along,
            AlongTrack::Distance {
                m_per_row: 0.05,
                total_m: 0.1 * 199.0
            }
        );
        // The bright bin 10 m out to starboard, in every row.
        assert!((0..r.height).all(|y| r.values[y * 800 + 400 + 200] == 100.0));
        assert_eq!(r.values[400 + 201], 1.0);
        // Aspect 2: twice the metres a row, half the rows.
        assert_eq!(w.raster(1600, 4000, 2.0).height, 200);
        // A narrower figure averages bins: 4 bins a pixel, the bright one in pixel 50.
        let r = w.raster(200, 4000, 1.0);
        assert_eq!((r.width, r.across_m_per_px), (200, 0.2));
        assert!((r.values[100 + 50] - (100.0 + 3.0) / 4.0).abs() < 1e-6);
        // The height is bounded, the aspect raised to fit.
        let r = w.raster(1600, 100, 1.0);
        assert_eq!(r.height, 100);
        let AlongTrack::Distance { m_per_row, .. } = r.along else {
            panic!("{:?}", r.along)
        };
        assert!((m_per_row - 19.9 / 99.0).abs() < 1e-9, "{m_per_row}");
    }

    /// Positions that repeat for three pings, then step 0.3 m: the pings between two steps are
    /// spread by time, 0.1 m apart, not piled at one place.
    #[test]
    fn repeated_positions_are_spread_by_time() {
        let mut w = Waterfall::new(STRETCH);
        for k in 0..10 {
            w.push(&ping(400), 0.1 * k as f64, 0.3 * (k / 3) as f64);
        }
        let placed = w.placed();
        let want = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9];
        for (k, (p, q)) in placed.iter().zip(want).enumerate() {
            assert!((p - q).abs() < 1e-9, "ping {k}: {p} for {q}: {placed:?}");
        }
        assert_eq!(placed.len(), 10);
        // Every ping moving: the places are the distances themselves.
        let w = survey(true);
        assert!(w
            .placed()
            .iter()
            .enumerate()
            .all(|(k, &p)| (p - 0.1 * k as f64).abs() < 1e-12));
    }

    #[test]
    fn without_navigation_a_row_is_a_ping() {
        let w = survey(false);
        let r = w.raster(1600, 4000, 1.0);
        assert_eq!((r.width, r.height, r.along), (800, 200, AlongTrack::Pings));
        assert!((w.time_at_row(150) - 15.0).abs() < 1e-9);
    }

    #[test]
    fn the_figure_has_axes_text_around_the_raster() {
        let w = survey(true);
        let f = Figure {
            title: "test".into(),
            aspect: 1.0,
            max_width: 1600,
            max_height: 4000,
        };
        let img = f.render(&w, 1);
        let (fw, fh) = img.dimensions();
        assert!(fw > 800 && fh > 399, "{fw} × {fh}");
        let dark = |p: &image::Rgb<u8>| p.0.iter().all(|&v| v < 100);
        let ink = |rows: std::ops::Range<u32>, cols: std::ops::Range<u32>| {
            rows.flat_map(|y| cols.clone().map(move |x| (x, y)))
                .filter(|&(x, y)| dark(img.get_pixel(x, y)))
                .count()
        };
        assert!(ink(0..30, fw / 2 - 100..fw / 2 + 100) > 50, "no title");
        assert!(ink(60..fh - 80, 0..70) > 100, "no along-track axis text");
        assert!(ink(60..fh - 80, fw - 70..fw) > 100, "no time axis text");
        assert!(ink(fh - 70..fh, 100..fw - 100) > 100, "no range axis text");
        // The raster is in: black (all 1s stretch to the bottom) but its bright column, 10 m
        // to starboard of the middle, white.
        let white: Vec<u32> = (fw / 2 - 300..fw / 2 + 300)
            .filter(|&x| (fh / 4..fh * 3 / 4).all(|y| img.get_pixel(x, y).0 == [255, 255, 255]))
            .collect();
        assert_eq!(white.len(), 1, "{white:?}");
        assert!(white[0] > fw / 2 + 150, "{white:?} of {fw}");
        assert_eq!(img.get_pixel(fw / 2 - 100, fh / 2).0, [0, 0, 0]);
    }
}

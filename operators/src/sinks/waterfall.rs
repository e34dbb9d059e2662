//! `sink.waterfall`: a side-scan waterfall image (PNG).
//!
//! One row per ping, time downwards; port on the left (far range at the left edge), starboard
//! on the right, nadir in the middle. Contrast: values are optionally log-compressed, then
//! stretched between two percentiles of all samples and gamma-corrected. Invalid (NaN) bins are
//! drawn black.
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

/// Builds waterfall images from pings.
pub struct Waterfall {
    pub low_percentile: f64,
    pub high_percentile: f64,
    pub log: bool,
    pub gamma: f64,
    rows: Vec<(Vec<f32>, Vec<f32>)>,
    /// Samples held in `rows`.
    samples: usize,
}

impl Waterfall {
    pub fn new(low_percentile: f64, high_percentile: f64, log: bool, gamma: f64) -> Self {
        Waterfall {
            low_percentile,
            high_percentile,
            log,
            gamma,
            rows: Vec::new(),
            samples: 0,
        }
    }

    pub fn push(&mut self, ping: &SidescanPing) {
        self.samples += ping.port.len() + ping.starboard.len();
        self.rows.push((ping.port.clone(), ping.starboard.clone()));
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
        self.samples = self.rows.iter().map(|(p, s)| p.len() + s.len()).sum();
    }

    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    fn value(&self, v: f32) -> f32 {
        if self.log {
            (1.0 + v.max(0.0)).ln()
        } else {
            v
        }
    }

    /// The greyscale image: width 2 × the widest side, one row per ping.
    pub fn image(&self) -> image::GrayImage {
        let side = self
            .rows
            .iter()
            .map(|(p, s)| p.len().max(s.len()))
            .max()
            .unwrap_or(0)
            .max(1);
        let mut values: Vec<f32> = self
            .rows
            .iter()
            .flat_map(|(p, s)| p.iter().chain(s.iter()))
            .filter(|v| v.is_finite())
            .map(|&v| self.value(v))
            .collect();
        let (lo, hi) = if values.is_empty() {
            (0.0, 1.0)
        } else {
            // The values at the percentiles' ranks, by selection (linear time; the same
            // values a full sort would give at those ranks).
            let n = values.len();
            let mut at = |p: f64| {
                let i = (((p / 100.0) * (n - 1) as f64).round() as usize).min(n - 1);
                *values.select_nth_unstable_by(i, |a, b| a.total_cmp(b)).1
            };
            let (lo, hi) = (at(self.low_percentile), at(self.high_percentile));
            (lo, if hi > lo { hi } else { lo + 1.0 })
        };
        let mut img = image::GrayImage::new((2 * side) as u32, self.rows.len().max(1) as u32);
        for (y, (port, stbd)) in self.rows.iter().enumerate() {
            let mut put = |x: usize, v: f32| {
                let g = if v.is_finite() {
                    let t = ((self.value(v) - lo) / (hi - lo)).clamp(0.0, 1.0) as f64;
                    (t.powf(self.gamma) * 255.0).round() as u8
                } else {
                    0
                };
                img.put_pixel(x as u32, y as u32, image::Luma([g]));
            };
            for (i, &v) in port.iter().enumerate() {
                put(side - 1 - i, v);
            }
            for (i, &v) in stbd.iter().enumerate() {
                put(side + i, v);
            }
        }
        img
    }
}

pub struct WaterfallSink {
    path: PathBuf,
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
        check::in_range("low_percentile", c.low_percentile, 0.0, 100.0)?;
        check::in_range("high_percentile", c.high_percentile, 0.0, 100.0)?;
        if c.low_percentile >= c.high_percentile {
            let (lo, hi) = (c.low_percentile, c.high_percentile);
            let why = format!("must exceed `low_percentile` ({lo}), got {hi}");
            return Err(ConfigError::key("high_percentile", why));
        }
        check::positive("gamma", c.gamma)?;
        check::at_least("every", c.every, 1)?;
        check::at_least("max_samples", c.max_samples, 1000)?;
        check::in_range("save_every_s", c.save_every_s, 0.0, 86_400.0)?;
        Ok(NodeImpl::Process(Box::new(WaterfallSink {
            path: ctx.resolve_path(&c.path),
            every: c.every,
            seen: 0,
            max_samples: c.max_samples,
            save_every: (c.save_every_s > 0.0)
                .then(|| std::time::Duration::from_secs_f64(c.save_every_s)),
            last_save: std::time::Instant::now(),
            unsaved: false,
            waterfall: Waterfall::new(c.low_percentile, c.high_percentile, c.log, c.gamma),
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
        if self.seen.is_multiple_of(self.every) {
            self.waterfall.push(msg.as_ref(&PINGS)?);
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
            "wrote {} ({} rows, one ping in {})",
            self.path.display(),
            self.waterfall.len(),
            self.every
        );
        Ok(())
    }
}

impl WaterfallSink {
    /// Writes the image so far: to a temporary file, then renamed over the last one (a reader
    /// never sees half a PNG).
    fn save(&mut self) -> Result<(), OpError> {
        let img = image::DynamicImage::ImageLuma8(self.waterfall.image());
        super::replace_whole(&self.path, |tmp| super::save_png(img, tmp))?;
        self.last_save = std::time::Instant::now();
        self.unsaved = false;
        Ok(())
    }
}

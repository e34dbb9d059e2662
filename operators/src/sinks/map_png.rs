//! `sink.png`: map images, one per batch and a mosaic of all at the end.
//!
//! Grey levels span `low`..`high` of the normalised reflectance (0.6..1.4 by default: 1 is the
//! seabed's mean); unobserved cells are dark blue. Landmarks, when connected, are drawn as
//! circles (red: elevated, cyan: lowered) of their extent; a 10 m scale bar sits bottom left.
//! North is up.

use crate::msg::{LandmarkClass, LandmarkList, SonarMap};
use async_trait::async_trait;
use image::{Rgb, RgbImage};
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, In, Kind, NodeImpl, NodeInfo, OpError, Operator, Outputs,
    PortSpec, Process, Received,
};
use std::path::{Path, PathBuf};

/// Parameters of `sink.png`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Per-batch images: a path with `{batch}` for the batch number; omit for none.
    pub path: Option<String>,
    /// The mosaic of every map, written at the end; omit for none.
    pub mosaic_path: Option<String>,
    /// Reflectance shown black. Default 0.6.
    #[serde(default = "low")]
    pub low: f64,
    /// Reflectance shown white. Default 1.4.
    #[serde(default = "high")]
    pub high: f64,
}

fn low() -> f64 {
    0.6
}
fn high() -> f64 {
    1.4
}

/// A map area as pixels with the landmarks to draw on it.
pub struct Canvas {
    pub origin_north_m: f64,
    pub origin_east_m: f64,
    pub resolution_m: f64,
    pub rows: usize,
    pub cols: usize,
    pub values: Vec<f32>,
}

impl Canvas {
    pub fn from_map(m: &SonarMap) -> Canvas {
        Canvas {
            origin_north_m: m.origin_north_m,
            origin_east_m: m.origin_east_m,
            resolution_m: m.resolution_m,
            rows: m.rows,
            cols: m.cols,
            values: m.intensity.clone(),
        }
    }

    /// All maps on one grid: where they overlap, the later map's observed cells win.
    pub fn mosaic(maps: &[SonarMap]) -> Option<Canvas> {
        let res = maps.first()?.resolution_m;
        let north = maps
            .iter()
            .map(|m| m.origin_north_m)
            .fold(f64::NEG_INFINITY, f64::max);
        let west = maps
            .iter()
            .map(|m| m.origin_east_m)
            .fold(f64::INFINITY, f64::min);
        let south = maps
            .iter()
            .map(|m| m.origin_north_m - m.rows as f64 * res)
            .fold(f64::INFINITY, f64::min);
        let east = maps
            .iter()
            .map(|m| m.origin_east_m + m.cols as f64 * res)
            .fold(f64::NEG_INFINITY, f64::max);
        let rows = ((north - south) / res).round() as usize;
        let cols = ((east - west) / res).round() as usize;
        let mut values = vec![f32::NAN; rows * cols];
        for m in maps {
            let dr = ((north - m.origin_north_m) / res).round() as usize;
            let dc = ((m.origin_east_m - west) / res).round() as usize;
            for r in 0..m.rows {
                for c in 0..m.cols {
                    let v = m.intensity[r * m.cols + c];
                    if v.is_finite() && r + dr < rows && c + dc < cols {
                        values[(r + dr) * cols + c + dc] = v;
                    }
                }
            }
        }
        Some(Canvas {
            origin_north_m: north,
            origin_east_m: west,
            resolution_m: res,
            rows,
            cols,
            values,
        })
    }

    pub fn render(&self, low: f64, high: f64, landmarks: &[&LandmarkList]) -> RgbImage {
        let mut img = RgbImage::new(self.cols.max(1) as u32, self.rows.max(1) as u32);
        for r in 0..self.rows {
            for c in 0..self.cols {
                let v = self.values[r * self.cols + c];
                let px = if v.is_finite() {
                    let g = (((v as f64 - low) / (high - low)).clamp(0.0, 1.0) * 255.0) as u8;
                    Rgb([g, g, g])
                } else {
                    Rgb([16, 24, 48])
                };
                img.put_pixel(c as u32, r as u32, px);
            }
        }
        for list in landmarks {
            for l in &list.landmarks {
                let color = match l.class {
                    LandmarkClass::Elevated => Rgb([230, 40, 40]),
                    LandmarkClass::Lowered => Rgb([40, 210, 230]),
                };
                let cr = (self.origin_north_m - l.north_m) / self.resolution_m;
                let cc = (l.east_m - self.origin_east_m) / self.resolution_m;
                let rad = (l.extent_m / 2.0 / self.resolution_m).max(4.0) + 3.0;
                let steps = (rad * 8.0) as usize + 16;
                for s in 0..steps {
                    let a = s as f64 / steps as f64 * std::f64::consts::TAU;
                    for w in [0.0, 1.0] {
                        let (y, x) = (cr + (rad + w) * a.sin(), cc + (rad + w) * a.cos());
                        if y >= 0.0
                            && x >= 0.0
                            && (y as u32) < img.height()
                            && (x as u32) < img.width()
                        {
                            img.put_pixel(x as u32, y as u32, color);
                        }
                    }
                }
            }
        }
        // 10 m scale bar, bottom left.
        let len = (10.0 / self.resolution_m) as u32;
        let (x0, y0) = (10u32, img.height().saturating_sub(14));
        for x in x0..(x0 + len).min(img.width()) {
            for y in y0..(y0 + 4).min(img.height()) {
                img.put_pixel(x, y, Rgb([255, 255, 255]));
            }
        }
        img
    }
}

pub struct MapPng {
    path: Option<String>,
    mosaic: Option<PathBuf>,
    base: PathBuf,
    low: f64,
    high: f64,
    maps: Vec<SonarMap>,
    landmarks: Vec<LandmarkList>,
}

const MAPS: In<SonarMap> = In::new("maps", "maps to draw");
const LANDMARKS: In<LandmarkList> = In::new("landmarks", "landmarks to draw on them")
    .optional()
    .many();

impl Operator for MapPng {
    const NAME: &'static str = "sink.png";
    const SUMMARY: &'static str =
        "Map images (grey reflectance, landmarks, scale bar): one per batch and a mosaic";
    const KIND: Kind = Kind::Sink;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![MAPS.spec(), LANDMARKS.spec()]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        if c.path.is_none() && c.mosaic_path.is_none() {
            return Err(ConfigError::node(
                "give `path` (per batch, with {batch}) and/or `mosaic_path`",
            ));
        }
        check::finite("low", c.low)?;
        if !(c.high.is_finite() && c.high > c.low) {
            return Err(ConfigError::key(
                "high",
                format!(
                    "must be finite and exceed `low` ({}), got {}",
                    c.low, c.high
                ),
            ));
        }
        Ok(NodeImpl::Process(Box::new(MapPng {
            path: c.path,
            mosaic: c.mosaic_path.map(|p| ctx.resolve_path(&p)),
            base: ctx.base_dir.clone(),
            low: c.low,
            high: c.high,
            maps: Vec::new(),
            landmarks: Vec::new(),
        })))
    }
}

fn save(img: RgbImage, path: &Path) -> Result<(), OpError> {
    super::save_png(image::DynamicImage::ImageRgb8(img), path)
}

#[async_trait]
impl Process for MapPng {
    /// A bad output path fails the run before the survey, not after it.
    async fn on_start(&mut self, _: &NodeInfo) -> Result<(), OpError> {
        if let Some(pattern) = &self.path {
            super::check_writable(&self.base.join(pattern.replace("{batch}", "000")))?;
        }
        if let Some(file) = &self.mosaic {
            super::check_writable(file)?;
        }
        Ok(())
    }

    async fn on_message(&mut self, msg: Received, _: &mut Outputs) -> Result<(), OpError> {
        if let Some(map) = msg.on(&MAPS)? {
            self.maps.push((*map).clone());
        } else {
            self.landmarks.push((*msg.get(&LANDMARKS)?).clone());
        }
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        // Landmarks are drawn on every image they fall in (they arrive after their map).
        let lists: Vec<&LandmarkList> = self.landmarks.iter().collect();
        if let Some(pattern) = &self.path {
            for m in &self.maps {
                let file = self
                    .base
                    .join(pattern.replace("{batch}", &format!("{:03}", m.batch)));
                save(
                    Canvas::from_map(m).render(self.low, self.high, &lists),
                    &file,
                )?;
            }
        }
        if let (Some(file), Some(canvas)) = (&self.mosaic, Canvas::mosaic(&self.maps)) {
            save(canvas.render(self.low, self.high, &lists), file)?;
            tracing::info!("wrote mosaic {} ({} maps)", file.display(), self.maps.len());
        }
        Ok(())
    }
}

//! `sss.cascade`: the trained cascade slid over waterfall tiles of any side-scan source.
//!
//! Pings are gathered into tiles of `tile_pings` (each side its own image, range increasing
//! rightwards, bins averaged `range_step` to a pixel so that pixels are about square), tiles
//! overlap by half, and each detection belongs to the tile where it lies in the middle half
//! (so an object on a tile's edge is judged whole in the next one, and none is reported
//! twice). A tile's values are stretched between their 1st and 99th percentiles to 0-255, the
//! scale the cascade was trained at; invalid (NaN) bins are 0.
//!
//! A detection becomes a landmark at the echo (the near fifth of its box, where the object
//! is): slant range from the bin, ground range with the ping's altitude (flat seabed; lever
//! arms not applied), across the track from the ping's position and heading. Its height
//! comes from the shadow by similar triangles, h = a · L / g_far (altitude a, shadow length L
//! on the ground, ground range of the shadow's end g_far), an approximation that assumes the
//! box ends where the shadow does. Detections on pings without navigation are counted and not
//! placed.

use super::image::Gray;
use super::model::{Cascade, Detection, ScanParams};
use crate::geo::LocalFrame;
use crate::msg::{Landmark, LandmarkClass, LandmarkList, SidescanPing};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, In, Kind, NodeImpl, OpError, Operator, Out, Outputs,
    PortSpec, Process, Received,
};

/// Parameters of `sss.cascade`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The model (JSON from `sonarflow train cascade`), relative to the graph file. Required.
    pub model: String,
    /// Pings per tile (rows), at least 32. Default 256.
    #[serde(default = "default_tile")]
    pub tile_pings: usize,
    /// Bins averaged into one pixel across; 0 chooses it per tile from the pings' spacing
    /// (the along-track metres between pings over the bin size), so pixels are about square.
    /// Default 0.
    #[serde(default)]
    pub range_step: usize,
    /// The scan over each tile.
    #[serde(default)]
    pub scan: ScanParams,
    /// Detections scoring below this (the last layer's margin) are dropped. Default 0.
    #[serde(default)]
    pub min_score: f64,
}

fn default_tile() -> usize {
    256
}

const PINGS: In<SidescanPing> = In::new("pings", "side-scan pings with navigation");
const LANDMARKS: Out<LandmarkList> = Out::new(
    "landmarks",
    "the objects detected in each tile, with their scores",
);

pub struct CascadeOp {
    model: std::sync::Arc<Cascade>,
    c: Config,
    buf: Vec<SidescanPing>,
    /// Whether a tile has been scanned (later tiles claim from their first quarter on).
    scanned: bool,
    next_id: u64,
    windows: u64,
    unplaced: u64,
    /// Detections whose echo lay in the water column, dropped.
    in_water: u64,
    tiles: u64,
}

impl Operator for CascadeOp {
    const NAME: &'static str = "sss.cascade";
    const SUMMARY: &'static str =
        "Objects in side-scan pings by a trained Haar-feature cascade (the cascade paper)";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![PINGS.spec()]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![LANDMARKS.spec()]
    }
    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::in_range("tile_pings", c.tile_pings as f64, 32.0, 100_000.0)?;
        check::positive("scan.min_scale", c.scan.min_scale)?;
        check::not_above(
            "scan.min_scale",
            c.scan.min_scale,
            "scan.max_scale",
            c.scan.max_scale,
        )?;
        check::in_open_range("scan.scale_step", c.scan.scale_step, 1.0, 4.0)?;
        check::in_range("scan.group_iou", c.scan.group_iou, 0.0, 1.0)?;
        check::finite("min_score", c.min_score)?;
        let path = ctx.resolve_path(&c.model);
        let model = read_model(&path).map_err(|e| ConfigError::key("model", e))?;
        Ok(NodeImpl::Process(Box::new(CascadeOp {
            model: std::sync::Arc::new(model),
            c,
            buf: Vec::new(),
            scanned: false,
            next_id: 0,
            windows: 0,
            unplaced: 0,
            in_water: 0,
            tiles: 0,
        })))
    }
}

/// Reads and checks a model file.
pub fn read_model(path: &std::path::Path) -> Result<Cascade, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read `{}`: {e}", path.display()))?;
    let c: Cascade = serde_json::from_str(&text)
        .map_err(|e| format!("`{}` is not a cascade model: {e}", path.display()))?;
    if c.format != super::model::FORMAT {
        return Err(format!(
            "`{}`: format `{}`, expected `{}`",
            path.display(),
            c.format,
            super::model::FORMAT
        ));
    }
    if c.window_w < 4 || c.window_h < 4 || c.window_w > 255 || c.window_h > 255 {
        return Err(format!(
            "`{}`: window {} x {} (4-255 px each way)",
            path.display(),
            c.window_w,
            c.window_h
        ));
    }
    for (k, s) in c.stages.iter().enumerate() {
        for st in &s.stumps {
            if !st.feature.fits(c.window_w, c.window_h) {
                return Err(format!(
                    "`{}`: layer {} has a feature outside the {} x {} window",
                    path.display(),
                    k + 1,
                    c.window_w,
                    c.window_h
                ));
            }
        }
    }
    Ok(c)
}

/// One side of a tile as an image, and its bins per pixel.
fn side_image(pings: &[SidescanPing], starboard: bool, step: usize) -> Gray {
    let bins = pings
        .iter()
        .map(|p| {
            if starboard {
                p.starboard.len()
            } else {
                p.port.len()
            }
        })
        .min()
        .unwrap_or(0);
    let w = bins / step;
    let mut img = Gray::new(w, pings.len());
    for (y, p) in pings.iter().enumerate() {
        let s = if starboard { &p.starboard } else { &p.port };
        for x in 0..w {
            let cell = &s[x * step..(x + 1) * step];
            let (sum, n) = cell
                .iter()
                .filter(|v| v.is_finite())
                .fold((0.0f64, 0usize), |(a, n), &v| (a + v as f64, n + 1));
            img.px[y * w + x] = if n > 0 {
                (sum / n as f64) as f32
            } else {
                f32::NAN
            };
        }
    }
    stretch(&mut img);
    img
}

/// Finite values from their 1st to 99th percentile onto 0-255; NaN to 0.
fn stretch(img: &mut Gray) {
    let mut v: Vec<f32> = img.px.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        img.px.iter_mut().for_each(|x| *x = 0.0);
        return;
    }
    v.sort_by(f32::total_cmp);
    let lo = v[v.len() / 100];
    let hi = v[(v.len() * 99 / 100).min(v.len() - 1)];
    let span = (hi - lo).max(f32::EPSILON);
    for x in &mut img.px {
        *x = if x.is_finite() {
            ((*x - lo) / span * 255.0).clamp(0.0, 255.0)
        } else {
            0.0
        };
    }
}

/// Bins per pixel making pixels about square: median along-track metres between pings over
/// the bin size.
fn auto_step(pings: &[SidescanPing]) -> usize {
    let mut d: Vec<f64> = pings
        .windows(2)
        .filter_map(|w| match (&w[0].nav, &w[1].nav) {
            (Some(a), Some(b)) => Some((a.north_m - b.north_m).hypot(a.east_m - b.east_m)),
            _ => None,
        })
        .collect();
    let bin = pings.first().map(|p| p.bin_size_m).unwrap_or(0.0);
    if d.is_empty() || bin <= 0.0 {
        return 1;
    }
    d.sort_by(f64::total_cmp);
    ((d[d.len() / 2] / bin).round() as usize).clamp(1, 64)
}

/// Where a detection ends up.
enum Placed {
    At(Landmark),
    NoNavigation,
    WaterColumn,
}

impl CascadeOp {
    /// Scans the buffered tile; keeps the detections whose centre row is in `rows`.
    async fn scan(&mut self, rows: std::ops::Range<usize>) -> Result<Vec<Landmark>, OpError> {
        let step = match self.c.range_step {
            0 => auto_step(&self.buf),
            s => s,
        };
        let [port, starboard] = [false, true].map(|sb| side_image(&self.buf, sb, step));
        let (model, scan) = (std::sync::Arc::clone(&self.model), self.c.scan);
        // A tile takes a second or more on 2 cores: off the runtime's threads, both sides at
        // once on rayon's.
        let (a, b) = tokio::task::spawn_blocking(move || {
            rayon::join(
                || model.detect(&port, &scan),
                || model.detect(&starboard, &scan),
            )
        })
        .await
        .map_err(|e| OpError::new(format!("the scan of a tile failed: {e}")))?;
        self.windows += a.1.windows + b.1.windows;
        self.tiles += 1;
        let mut out = Vec::new();
        for (starboard, dets) in [(false, a.0), (true, b.0)] {
            for d in dets {
                let row = (d.rect.y + d.rect.h / 2.0).floor().max(0.0) as usize;
                if !rows.contains(&row) || d.score < self.c.min_score {
                    continue;
                }
                match self.place(&d, row.min(self.buf.len() - 1), starboard, step) {
                    Placed::At(l) => out.push(l),
                    Placed::NoNavigation => self.unplaced += 1,
                    Placed::WaterColumn => self.in_water += 1,
                }
            }
        }
        Ok(out)
    }

    fn place(&mut self, d: &Detection, row: usize, starboard: bool, step: usize) -> Placed {
        let ping = &self.buf[row];
        let Some((nav, heading)) = ping
            .nav
            .as_ref()
            .and_then(|n| n.heading_deg.map(|h| (n, h)))
        else {
            return Placed::NoNavigation;
        };
        let alt = nav.altitude_m.unwrap_or(0.0).max(0.0);
        let slant = |px: f64| (px * step as f64 + 0.5) * ping.bin_size_m;
        // The echo nearer than the seabed's first return is in the water column: the
        // transmit pulse or the surface, not an object on the seabed.
        if slant(d.rect.x + 0.1 * d.rect.w) < alt {
            return Placed::WaterColumn;
        }
        let ground = |px: f64| {
            let r = slant(px);
            (r * r - alt * alt).max(0.0).sqrt()
        };
        let g_echo = ground(d.rect.x + 0.1 * d.rect.w);
        let g_far = ground(d.rect.x + d.rect.w);
        let dir = (heading + if starboard { 90.0 } else { -90.0 }).to_radians();
        let (dn, de) = (g_echo * dir.cos(), g_echo * dir.sin());
        let (lat, lon, _) = LocalFrame::new(nav.lat_deg, nav.lon_deg).to_geodetic([dn, de, 0.0]);
        let along = d.rect.h * self.along_spacing(row);
        let across = (g_far - g_echo).max(0.0);
        let height = if g_far > 0.0 {
            alt * (g_far - ground(d.rect.x + 0.2 * d.rect.w)).max(0.0) / g_far
        } else {
            0.0
        };
        self.next_id += 1;
        Placed::At(Landmark {
            id: self.next_id,
            north_m: nav.north_m + dn,
            east_m: nav.east_m + de,
            lat_deg: lat,
            lon_deg: lon,
            class: LandmarkClass::Elevated,
            height_m: height,
            extent_m: along.max((d.rect.w * 0.2 * step as f64) * ping.bin_size_m),
            area_m2: along * across,
            observing_swaths: 1,
            score: Some(d.score),
        })
    }

    /// Metres between pings around `row`.
    fn along_spacing(&self, row: usize) -> f64 {
        let (a, b) = (row.saturating_sub(1), (row + 1).min(self.buf.len() - 1));
        match (&self.buf[a].nav, &self.buf[b].nav) {
            (Some(p), Some(q)) if b > a => {
                (p.north_m - q.north_m).hypot(p.east_m - q.east_m) / (b - a) as f64
            }
            _ => 0.0,
        }
    }

    async fn emit(
        &mut self,
        rows: std::ops::Range<usize>,
        out: &mut Outputs,
    ) -> Result<(), OpError> {
        let landmarks = self.scan(rows.clone()).await?;
        let Some(last) = self
            .buf
            .get(rows.end.saturating_sub(1).min(self.buf.len() - 1))
        else {
            return Ok(());
        };
        let time = last.time;
        out.send(
            &LANDMARKS,
            time,
            LandmarkList {
                time,
                landmarks,
                stages: None,
            },
        )
        .await;
        Ok(())
    }
}

#[async_trait]
impl Process for CascadeOp {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        let ping = msg.get(&PINGS)?;
        self.buf.push((*ping).clone());
        let t = self.c.tile_pings;
        if self.buf.len() >= t {
            let from = if self.scanned { t / 4 } else { 0 };
            self.emit(from..3 * t / 4, out).await?;
            self.scanned = true;
            self.buf.drain(..t / 2);
        }
        Ok(())
    }

    async fn on_finish(&mut self, out: &mut Outputs) -> Result<(), OpError> {
        let t = self.c.tile_pings;
        let from = if self.scanned { t / 4 } else { 0 };
        if self.buf.len() > from && self.buf.len() >= self.model.window_h {
            self.emit(from..self.buf.len(), out).await?;
        }
        tracing::info!(
            "{} tiles, {} windows scanned; {} detections on pings without navigation not placed, {} with their echo in the water column (nearer than the altitude) dropped",
            self.tiles,
            self.windows,
            self.unplaced,
            self.in_water
        );
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{NavState, SampleFormat, SidescanGeometry};
    use sonarflow_runtime::Timestamp;
    use std::sync::Arc;

    fn op() -> CascadeOp {
        CascadeOp {
            model: Arc::new(Cascade {
                format: super::super::model::FORMAT.into(),
                window_w: 24,
                window_h: 14,
                stages: vec![],
                min_hits: None,
                training: serde_json::Value::Null,
            }),
            c: Config {
                model: String::new(),
                tile_pings: 64,
                range_step: 0,
                scan: ScanParams::default(),
                min_score: 0.0,
            },
            buf: Vec::new(),
            scanned: false,
            next_id: 0,
            windows: 0,
            unplaced: 0,
            in_water: 0,
            tiles: 0,
        }
    }

    /// Pings 0.2 m apart heading east at 5 m altitude, 0.05 m bins.
    fn pings(n: usize) -> Vec<SidescanPing> {
        (0..n)
            .map(|i| {
                let mut nav = NavState::at(
                    Timestamp::from_secs_f64(i as f64),
                    48.0,
                    -68.0,
                    0.0,
                    0.2 * i as f64,
                );
                nav.heading_deg = Some(90.0);
                nav.altitude_m = Some(5.0);
                SidescanPing {
                    time: Timestamp::from_secs_f64(i as f64),
                    ping_number: i as u64,
                    port: vec![1.0; 400],
                    starboard: vec![1.0; 400],
                    bin_size_m: 0.05,
                    range_m: 20.0,
                    sample_format: SampleFormat::U16,
                    frequency_hz: 600e3,
                    sound_speed_m_s: 1500.0,
                    nav: Some(nav),
                    sensor: Arc::new(SidescanGeometry::default()),
                }
            })
            .collect()
    }

    #[test]
    fn a_detection_is_placed_at_its_echo_across_the_track() {
        let mut o = op();
        o.buf = pings(64);
        assert_eq!(auto_step(&o.buf), 4, "0.2 m between pings over 0.05 m bins");
        // Box from pixel 40 (bins 160-) with 4 bins a pixel, 10 px wide, rows 20-27.
        let d = Detection {
            rect: super::super::model::Rect {
                x: 40.0,
                y: 20.0,
                w: 10.0,
                h: 8.0,
            },
            score: 1.5,
            hits: 3,
        };
        let Placed::At(l) = o.place(&d, 24, true, 4) else {
            panic!("not placed")
        };
        // Echo at pixel 41: slant (41 · 4 + 0.5) · 0.05 = 8.225 m, ground √(8.225² − 5²).
        let g = (8.225f64.powi(2) - 25.0).sqrt();
        // Heading east: starboard is south.
        assert!((l.north_m + g).abs() < 1e-9, "{}", l.north_m);
        assert!((l.east_m - 0.2 * 24.0).abs() < 1e-9, "{}", l.east_m);
        assert_eq!(l.score, Some(1.5));
        assert!(l.height_m > 0.0 && l.height_m < 5.0, "{}", l.height_m);
        let Placed::At(p) = o.place(&d, 24, false, 4) else {
            panic!("not placed")
        };
        assert!((p.north_m - g).abs() < 1e-9, "port is north");
        // An echo at pixel 20 (slant 4.0 m) is nearer than the 5 m altitude.
        let near = Detection {
            rect: super::super::model::Rect { x: 20.0, ..d.rect },
            ..d.clone()
        };
        assert!(matches!(o.place(&near, 24, true, 4), Placed::WaterColumn));
        o.buf[24].nav = None;
        assert!(matches!(o.place(&d, 24, true, 4), Placed::NoNavigation));
    }

    #[test]
    fn a_tile_is_stretched_and_nan_is_zero() {
        let mut p = pings(2);
        p[0].starboard[0] = f32::NAN;
        for (i, v) in p[1].starboard.iter_mut().enumerate() {
            *v = i as f32;
        }
        let img = side_image(&p, true, 1);
        assert_eq!((img.w, img.h), (400, 2));
        assert_eq!(img.at(0, 0), 0.0);
        assert!(img.px.iter().all(|v| (0.0..=255.0).contains(v)));
        assert_eq!(img.at(399, 1), 255.0);
    }
}

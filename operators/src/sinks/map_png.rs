//! `sink.png`: map images, one per batch (written as each map comes) and a mosaic of all at the end.
//!
//! Grey levels span `low`..`high` of the normalised reflectance (0.6..1.4 by default: 1 is the
//! seabed's mean); unobserved cells are dark blue. Landmarks, when connected, are drawn as
//! circles (red: elevated, cyan: lowered) of their extent; a 10 m scale bar sits bottom left.
//! North is up.

use crate::msg::{Landmark, LandmarkClass, LandmarkList, SonarMap};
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
    /// The largest mosaic, cells, in [1, 10⁹]. Default 100 000 000 (10 km² at 0.1 m, about
    /// 700 MB with its image). A map that would widen the mosaic beyond is left out of it,
    /// counted, with a warning (a far-off map, as a bad position fix gives, would otherwise
    /// make the mosaic allocate for the whole area between).
    #[serde(default = "max_mosaic_cells")]
    pub max_mosaic_cells: u64,
    /// Beside every image, where it lies for GIS: a world file (`.pgw`), a projection
    /// (`.prj`) and GDAL's sidecar (`.png.aux.xml`), so QGIS places the map where the survey
    /// was. Default true.
    #[serde(default = "yes")]
    pub world_files: bool,
}

fn yes() -> bool {
    true
}

fn max_mosaic_cells() -> u64 {
    100_000_000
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

    pub fn render(&self, low: f64, high: f64, landmarks: &[&LandmarkList]) -> RgbImage {
        self.render_at(&self.geometry(), low, high, landmarks, &[])
    }

    fn render_at(
        &self,
        at: &Placed,
        low: f64,
        high: f64,
        l: &[&LandmarkList],
        truth: &[Landmark],
    ) -> RgbImage {
        let mut img = self.render_map(low, high);
        at.draw(&mut img, l, truth);
        img
    }

    fn geometry(&self) -> Placed {
        Placed {
            origin_north_m: self.origin_north_m,
            origin_east_m: self.origin_east_m,
            resolution_m: self.resolution_m,
            frame: None,
        }
    }

    fn render_map(&self, low: f64, high: f64) -> RgbImage {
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
        img
    }
}

/// Where an image lies: the north-west corner of its first cell and its cell size.
#[derive(Clone, Copy, Debug)]
struct Placed {
    origin_north_m: f64,
    origin_east_m: f64,
    resolution_m: f64,
    /// The local frame's geographic origin, when known (for the corner's latitude and
    /// longitude).
    frame: Option<(f64, f64)>,
}

impl Placed {
    fn in_frame(mut self, frame: Option<(f64, f64)>) -> Placed {
        self.frame = frame;
        self
    }

    /// Draws the landmarks (circles of their extent) and then the scale bar over an image.
    fn draw(&self, img: &mut RgbImage, landmarks: &[&LandmarkList], truth: &[Landmark]) {
        // The true landmarks first, as yellow crosses, so the detections' rings stay on top.
        for t in truth {
            let cr = (self.origin_north_m - t.north_m) / self.resolution_m;
            let cc = (t.east_m - self.origin_east_m) / self.resolution_m;
            for d in -6..=6 {
                for w in [0.0, 1.0] {
                    let (d, x0, y0) = (d as f64, cc + w, cr + w);
                    for (x, y) in [(x0 + d, cr), (cc, y0 + d)] {
                        let inside = x >= 0.0 && y >= 0.0;
                        if inside && (y as u32) < img.height() && (x as u32) < img.width() {
                            img.put_pixel(x as u32, y as u32, TRUE_COLOUR);
                        }
                    }
                }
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
        self.annotate(img, !truth.is_empty());
    }

    /// The map's legend, in opaque boxes (so drawing it again over itself, as the per-batch
    /// images are at the end, gives the same pixels): the scale bar's length, a north arrow,
    /// the north-west corner's position (local north/east and, where the frame is known,
    /// latitude and longitude) and the landmark colours. Left out on images too small for
    /// text.
    fn annotate(&self, img: &mut RgbImage, truth: bool) {
        use plotters::prelude::*;
        let (w, h) = img.dimensions();
        if w < 260 || h < 120 {
            return;
        }
        crate::font::register();
        let corner = match self.frame {
            Some((lat0, lon0)) => {
                let f = crate::geo::LocalFrame::new(lat0, lon0);
                let (lat, lon, _) = f.to_geodetic([self.origin_north_m, self.origin_east_m, 0.0]);
                let ns = if lat >= 0.0 { 'N' } else { 'S' };
                let ew = if lon >= 0.0 { 'E' } else { 'W' };
                format!("{:.6}°{ns} {:.6}°{ew}", lat.abs(), lon.abs())
            }
            None => String::new(),
        };
        let nw = format!(
            "NW corner: north {:.1} m, east {:.1} m",
            self.origin_north_m, self.origin_east_m
        );
        let backend = BitMapBackend::with_buffer(img, (w, h));
        let root = backend.into_drawing_area();
        let bg = RGBColor(16, 24, 48);
        let font = ("sans-serif", 13).into_font().color(&WHITE);
        let boxed = |x: i32, y: i32, bw: i32, bh: i32| {
            root.draw(&Rectangle::new([(x, y), (x + bw, y + bh)], bg.filled()))
        };
        let mut lines = vec![nw];
        if !corner.is_empty() {
            lines.push(corner);
        }
        let tw = (lines.iter())
            .map(|l| {
                root.estimate_text_size(l, &font)
                    .map_or(200, |s| s.0 as i32)
            })
            .max()
            .unwrap_or(200);
        let _ = boxed(4, 4, tw + 10, 18 * lines.len() as i32 + 4);
        for (i, l) in lines.iter().enumerate() {
            let _ = root.draw(&Text::new(l.as_str(), (9, 7 + 18 * i as i32), font.clone()));
        }
        // The scale bar's length, above it.
        let (bx, by) = (10, h as i32 - 34);
        let _ = boxed(bx - 2, by - 2, 44, 18);
        let _ = root.draw(&Text::new("10 m", (bx + 2, by), font.clone()));
        // North arrow, top right.
        let (ax, ay) = (w as i32 - 26, 8);
        let _ = boxed(ax - 12, ay - 2, 26, 46);
        let _ = root.draw(&Polygon::new(
            vec![(ax, ay + 2), (ax - 8, ay + 22), (ax + 8, ay + 22)],
            WHITE.filled(),
        ));
        let _ = root.draw(&Text::new("N", (ax - 5, ay + 25), font.clone()));
        // Landmark colours, bottom right.
        let rows = if truth { 3 } else { 2 };
        let (kx, ky) = (w as i32 - 112, h as i32 - 8 - 18 * rows);
        let _ = boxed(kx, ky, 108, 18 * rows + 4);
        if truth {
            let (x, y) = (kx + 12, ky + 11 + 36);
            let c = RGBColor(TRUE_COLOUR.0[0], TRUE_COLOUR.0[1], TRUE_COLOUR.0[2]);
            let _ = root.draw(&PathElement::new(
                vec![(x - 6, y), (x + 6, y)],
                c.stroke_width(2),
            ));
            let _ = root.draw(&PathElement::new(
                vec![(x, y - 6), (x, y + 6)],
                c.stroke_width(2),
            ));
            let _ = root.draw(&Text::new("true", (kx + 24, y - 8), font.clone()));
        }
        for (i, (c, name)) in [
            (RGBColor(230, 40, 40), "detected elevated"),
            (RGBColor(40, 210, 230), "detected lowered"),
        ]
        .into_iter()
        .enumerate()
        {
            let y = ky + 11 + 18 * i as i32;
            let _ = root.draw(&Circle::new((kx + 12, y), 6, c.stroke_width(2)));
            let _ = root.draw(&Text::new(name, (kx + 24, y - 8), font.clone()));
        }
        let _ = root.present();
    }

    /// Whether any of these landmarks' circles reaches into an image of `rows` × `cols`.
    fn touches(&self, rows: usize, cols: usize, landmarks: &[LandmarkList]) -> bool {
        landmarks.iter().flat_map(|l| &l.landmarks).any(|l| {
            let cr = (self.origin_north_m - l.north_m) / self.resolution_m;
            let cc = (l.east_m - self.origin_east_m) / self.resolution_m;
            let rad = (l.extent_m / 2.0 / self.resolution_m).max(4.0) + 5.0;
            cr + rad >= 0.0 && cc + rad >= 0.0 && cr - rad < rows as f64 && cc - rad < cols as f64
        })
    }
}

/// A per-batch image written when its map came: where it is, and how many landmark lists
/// were drawn on it then.
struct Written {
    file: PathBuf,
    placed: Placed,
    rows: usize,
    cols: usize,
    lists: usize,
}

/// All maps on one grid, built as they arrive (memory bounded by the mosaic, not by the
/// number of maps): where they overlap, the later map's observed cells win.
pub struct Mosaic {
    /// North, west, south and east edges of the maps so far, metres.
    edges: [f64; 4],
    canvas: Option<Canvas>,
    max_cells: f64,
    /// Maps left out: the mosaic would have exceeded `max_cells`.
    pub skipped: u64,
    pub maps: u64,
}

impl Mosaic {
    pub fn new(max_cells: u64) -> Mosaic {
        Mosaic {
            edges: [
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ],
            canvas: None,
            max_cells: max_cells as f64,
            skipped: 0,
            maps: 0,
        }
    }

    /// Paints `m` in, widening the mosaic where it reaches beyond; false (counted) if the
    /// mosaic would then exceed its cell limit.
    pub fn add(&mut self, m: &SonarMap) -> bool {
        let res = self
            .canvas
            .as_ref()
            .map_or(m.resolution_m, |c| c.resolution_m);
        let [n0, w0, s0, e0] = self.edges;
        let edges = [
            n0.max(m.origin_north_m),
            w0.min(m.origin_east_m),
            s0.min(m.origin_north_m - m.rows as f64 * res),
            e0.max(m.origin_east_m + m.cols as f64 * res),
        ];
        let [north, west, south, east] = edges;
        let (rows, cols) = ((north - south) / res, (east - west) / res);
        let cells = rows * cols;
        if cells.is_nan() || cells > self.max_cells {
            self.skipped += 1;
            return false;
        }
        let (rows, cols) = (rows.round() as usize, cols.round() as usize);
        let mut canvas = match self.canvas.take() {
            Some(c) if c.rows == rows && c.cols == cols => c,
            old => {
                let mut values = vec![f32::NAN; rows * cols];
                if let Some(c) = old {
                    let dr = ((north - c.origin_north_m) / res).round() as usize;
                    let dc = ((c.origin_east_m - west) / res).round() as usize;
                    for r in 0..c.rows.min(rows.saturating_sub(dr)) {
                        let n = c.cols.min(cols.saturating_sub(dc));
                        let to = (r + dr) * cols + dc;
                        values[to..to + n].copy_from_slice(&c.values[r * c.cols..r * c.cols + n]);
                    }
                }
                Canvas {
                    origin_north_m: north,
                    origin_east_m: west,
                    resolution_m: res,
                    rows,
                    cols,
                    values,
                }
            }
        };
        let dr = ((north - m.origin_north_m) / res).round() as usize;
        let dc = ((m.origin_east_m - west) / res).round() as usize;
        for r in 0..m.rows {
            for c in 0..m.cols {
                let v = m.intensity[r * m.cols + c];
                if v.is_finite() && r + dr < rows && c + dc < cols {
                    canvas.values[(r + dr) * cols + c + dc] = v;
                }
            }
        }
        self.edges = edges;
        self.canvas = Some(canvas);
        self.maps += 1;
        true
    }

    pub fn canvas(&self) -> Option<&Canvas> {
        self.canvas.as_ref()
    }
}

pub struct MapPng {
    path: Option<String>,
    mosaic: Option<PathBuf>,
    base: PathBuf,
    low: f64,
    high: f64,
    /// The per-batch images written so far (landmarks that come later are drawn on them at
    /// the end).
    written: Vec<Written>,
    mosaic_canvas: Mosaic,
    landmarks: Vec<LandmarkList>,
    world_files: bool,
    /// The local frame's origin, from the first map's swaths (None until then).
    origin: Option<(f64, f64)>,
    /// True landmarks, where a truth input is connected (drawn as crosses).
    truth: Vec<Landmark>,
}

/// The colour of the true landmarks' crosses.
const TRUE_COLOUR: Rgb<u8> = Rgb([255, 210, 0]);

const MAPS: In<SonarMap> = In::new("maps", "maps to draw");
const LANDMARKS: In<LandmarkList> = In::new("landmarks", "landmarks to draw on them")
    .optional()
    .many();
const TRUTH: In<LandmarkList> =
    In::new("truth", "true landmarks (a simulator's), drawn as crosses").optional();

impl Operator for MapPng {
    const NAME: &'static str = "sink.png";
    const SUMMARY: &'static str =
        "Map images (grey reflectance, landmarks, scale bar): one per batch and a mosaic";
    const KIND: Kind = Kind::Sink;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![MAPS.spec(), LANDMARKS.spec(), TRUTH.spec()]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        if c.path.is_none() && c.mosaic_path.is_none() {
            return Err(ConfigError::node(
                "give `path` (per batch, with {batch}) and/or `mosaic_path`",
            ));
        }
        check::finite("low", c.low)?;
        check::count_in("max_mosaic_cells", c.max_mosaic_cells, 1, 1_000_000_000)?;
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
            written: Vec::new(),
            mosaic_canvas: Mosaic::new(c.max_mosaic_cells),
            landmarks: Vec::new(),
            world_files: c.world_files,
            origin: None,
            truth: Vec::new(),
        })))
    }
}

fn save(img: RgbImage, path: &Path) -> Result<(), OpError> {
    super::save_png(image::DynamicImage::ImageRgb8(img), path)
}

impl MapPng {
    /// The GIS sidecars of an image placed at `p` (when asked for and the origin is known).
    fn georef(&self, file: &Path, p: &Placed) -> Result<(), OpError> {
        match (self.world_files, self.origin) {
            (true, Some(o)) => {
                super::georef::write(file, p.origin_north_m, p.origin_east_m, p.resolution_m, o)
            }
            _ => Ok(()),
        }
    }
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
            if self.origin.is_none() {
                self.origin = map.swaths.iter().find_map(super::georef::frame_origin);
            }
            if self.mosaic.is_some() {
                self.mosaic_canvas.add(&map);
            }
            if let Some(pattern) = &self.path {
                // Written now, with the landmarks so far; those of later batches that fall on
                // it are drawn over it at the end.
                let file =
                    (self.base).join(pattern.replace("{batch}", &format!("{:03}", map.batch)));
                let lists: Vec<&LandmarkList> = self.landmarks.iter().collect();
                let canvas = Canvas::from_map(&map);
                let placed = canvas.geometry().in_frame(self.origin);
                save(
                    canvas.render_at(&placed, self.low, self.high, &lists, &self.truth),
                    &file,
                )?;
                self.georef(&file, &placed)?;
                self.written.push(Written {
                    file,
                    placed,
                    rows: map.rows,
                    cols: map.cols,
                    lists: lists.len(),
                });
            }
        } else if let Some(truth) = msg.on(&TRUTH)? {
            self.truth.extend(truth.landmarks.iter().cloned());
        } else {
            self.landmarks.push((*msg.get(&LANDMARKS)?).clone());
        }
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        // Landmarks are drawn on every image they fall in (they arrive after their map).
        let lists: Vec<&LandmarkList> = self.landmarks.iter().collect();
        for w in &self.written {
            let later = &self.landmarks[w.lists..];
            if !w.placed.touches(w.rows, w.cols, later) {
                continue;
            }
            // The image as written, with the later landmarks (and the scale bar) drawn over
            // it: the same pixels as drawing them all at once.
            let mut img = image::open(&w.file)
                .map_err(|e| OpError::new(format!("cannot read back `{}`: {e}", w.file.display())))?
                .into_rgb8();
            w.placed.draw(&mut img, &lists[w.lists..], &self.truth);
            save(img, &w.file)?;
        }
        if let (Some(file), Some(canvas)) = (&self.mosaic, self.mosaic_canvas.canvas()) {
            let placed = canvas.geometry().in_frame(self.origin);
            let truth = &self.truth;
            save(
                canvas.render_at(&placed, self.low, self.high, &lists, truth),
                file,
            )?;
            self.georef(file, &placed)?;
            let m = &self.mosaic_canvas;
            tracing::info!("wrote mosaic {} ({} maps)", file.display(), m.maps);
            if m.skipped > 0 {
                tracing::warn!(
                    "{}: {} map(s) left out of the mosaic: it would have exceeded max_mosaic_cells",
                    file.display(),
                    m.skipped
                );
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sonarflow_runtime::Timestamp;

    /// A map of `rows` × `cols` cells whose north-west corner is cell (r0, c0) of a 0.1 m
    /// lattice, every third cell unobserved, values tagged with `tag`.
    fn map(r0: i64, c0: i64, rows: usize, cols: usize, tag: f32) -> SonarMap {
        let res = 0.1;
        SonarMap {
            time: Timestamp(0),
            batch: 0,
            origin_north_m: -(r0 as f64) * res,
            origin_east_m: c0 as f64 * res,
            resolution_m: res,
            rows,
            cols,
            intensity: (0..rows * cols)
                .map(|k| if k % 3 == 0 { f32::NAN } else { tag + k as f32 })
                .collect(),
            weight: vec![1.0; rows * cols],
            observer_offsets: vec![0; rows * cols + 1],
            observers: Vec::new(),
            swaths: Vec::new(),
        }
    }

    /// The mosaic built map by map equals the one composed from all maps at the end: each
    /// cell holds the last observed value of the maps over it.
    #[test]
    fn the_mosaic_built_as_maps_arrive_is_the_composition_of_all() {
        let maps = [
            map(10, 10, 30, 40, 1000.0),
            map(0, 30, 25, 20, 2000.0),
            map(35, -5, 10, 60, 3000.0),
            map(12, 12, 5, 5, 4000.0),
        ];
        let mut mosaic = Mosaic::new(1_000_000);
        for m in &maps {
            assert!(mosaic.add(m));
        }
        let c = mosaic.canvas().unwrap();
        // Rows 0..45 and columns −5..55 of the lattice.
        assert_eq!((c.rows, c.cols), (45, 60));
        for r in 0..c.rows as i64 {
            for col in 0..c.cols as i64 {
                let (gr, gc) = (r, col - 5);
                let mut want = f32::NAN;
                for (m, (r0, c0)) in maps.iter().zip([(10, 10), (0, 30), (35, -5), (12, 12)]) {
                    let (mr, mc) = (gr - r0, gc - c0);
                    if mr >= 0 && mc >= 0 && (mr as usize) < m.rows && (mc as usize) < m.cols {
                        let v = m.intensity[mr as usize * m.cols + mc as usize];
                        if v.is_finite() {
                            want = v;
                        }
                    }
                }
                let got = c.values[r as usize * c.cols + col as usize];
                assert_eq!(got.to_bits(), want.to_bits(), "cell ({r}, {col})");
            }
        }
    }

    /// A map far from the others is left out (counted) instead of making the mosaic allocate
    /// the area between.
    #[test]
    fn a_far_off_map_is_left_out_of_the_mosaic() {
        let mut mosaic = Mosaic::new(10_000_000);
        assert!(mosaic.add(&map(0, 0, 100, 100, 1.0)));
        assert!(!mosaic.add(&map(10_000_000, 0, 100, 100, 2.0)));
        assert!(mosaic.add(&map(50, 50, 100, 100, 3.0)));
        assert_eq!((mosaic.maps, mosaic.skipped), (2, 1));
        let c = mosaic.canvas().unwrap();
        assert_eq!((c.rows, c.cols), (150, 150));
    }

    /// A map image large enough for text carries its legend: the corner's position (two
    /// lines when the frame is known), the scale bar's length, the north arrow and the
    /// landmark colours, as light text in dark boxes.
    #[test]
    fn a_map_image_has_its_position_scale_north_and_colour_key_written_on_it() {
        let canvas = Canvas::from_map(&map(0, 0, 200, 400, 1.0));
        let placed = canvas.geometry().in_frame(Some((63.44, 10.40)));
        let truth = [Landmark {
            id: 1,
            north_m: -10.0,
            east_m: 10.0,
            lat_deg: 0.0,
            lon_deg: 0.0,
            class: LandmarkClass::Elevated,
            height_m: 0.5,
            extent_m: 1.0,
            area_m2: 1.0,
            observing_swaths: 0,
            score: None,
        }];
        let img = canvas.render_at(&placed, 0.6, 1.4, &[], &truth);
        assert_eq!(img.dimensions(), (400, 200));
        let light = |x0: u32, x1: u32, y0: u32, y1: u32| {
            (y0..y1)
                .flat_map(|y| (x0..x1).map(move |x| (x, y)))
                .filter(|&(x, y)| img.get_pixel(x, y).0.iter().all(|&v| v > 180))
                .count()
        };
        assert!(light(8, 200, 6, 22) > 40, "no corner position text");
        assert!(light(8, 200, 24, 40) > 40, "no latitude and longitude line");
        assert!(light(10, 50, 166, 182) > 15, "no scale bar length");
        assert!(light(370, 396, 8, 54) > 40, "no north arrow");
        assert!(light(324, 396, 156, 196) > 40, "no colour key text");
        let red = img.pixels().filter(|p| p.0 == [230, 40, 40]).count();
        assert!(red > 10, "no red ring in the key");
        // The true landmark's yellow cross at (north -10, east 10): pixel (100, 100), and the
        // key's third row for it.
        assert_eq!(img.get_pixel(100, 100).0, TRUE_COLOUR.0);
        assert_eq!(img.get_pixel(105, 100).0, TRUE_COLOUR.0);
        let yellow_in_key = (300..400)
            .flat_map(|x| (130..200).map(move |y| (x, y)))
            .any(|(x, y)| img.get_pixel(x, y).0 == TRUE_COLOUR.0);
        assert!(yellow_in_key, "no true-landmark entry in the key");
    }
}

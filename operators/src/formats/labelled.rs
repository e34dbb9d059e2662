//! Labelled side-scan images for training and testing detectors: folders of images with YOLO
//! box files (MILCO / NOMBO) or with pixel masks (SDVDs), loaded into one list of tiles.
//!
//! Every tile is turned so that range increases rightwards (the orientation the cascade
//! works in): a waterfall image with port on the left and starboard on the right (MILCO, nadir
//! in the middle) becomes two tiles, its left half mirrored; an SDVDs `left_*` tile is
//! mirrored, a `right_*` tile kept. Boxes move with their tiles, and [`Tile::to_image`] takes a
//! tile's box back to the image it came from.
//!
//! - **YOLO** (`NAME.jpg` + `NAME.txt`, `class cx cy w h` normalised): a line that is not five
//!   numbers is dropped and counted (MILCO 2015's `0001_2015.txt` has one with a space inside a
//!   number); boxes under 2 pixels wide or high are dropped and counted (label noise).
//! - **Masks** (`images/NAME` + `masks/NAME`, 255 object, threshold > 127): each 8-connected
//!   component is a box; components under 9 pixels are dropped and counted (specks). The masks
//!   cover the object only, not its shadow; the box is extended beyond the object along range
//!   by its own width (clipped to the tile) so that it holds the echo and the shadow as a YOLO
//!   labeller draws them: our choice, stated with the results. The object-free tiles
//!   (`1_*` … `7_*`) do not say their side and are kept unmirrored.

use crate::cascade::image::Gray;
use crate::cascade::model::Rect;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Which side of the vehicle a tile shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    Port,
    Starboard,
}

/// One labelled tile, range increasing rightwards.
#[derive(Clone, Debug)]
pub struct Tile {
    /// `path` of the image, with `#port` / `#starboard` for a half.
    pub name: String,
    pub path: PathBuf,
    /// `milco` or `sdvds`.
    pub source: &'static str,
    pub side: Side,
    pub image: Gray,
    pub boxes: Vec<Rect>,
    /// Class of each box (YOLO class; 0 for masks).
    pub classes: Vec<u32>,
    /// Where the tile lies in its image: columns `x0..x0 + image.w`, mirrored or not.
    pub x0: usize,
    pub mirrored: bool,
    /// False for an image without a label file (detections only, no evaluation).
    pub labelled: bool,
}

impl Tile {
    /// A tile box in the pixels of the image it came from.
    pub fn to_image(&self, r: &Rect) -> Rect {
        let x = if self.mirrored {
            self.image.w as f64 - r.x - r.w
        } else {
            r.x
        };
        Rect {
            x: x + self.x0 as f64,
            ..*r
        }
    }
}

/// What loading kept and dropped.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct LoadReport {
    pub images: usize,
    pub tiles: usize,
    pub boxes: usize,
    pub malformed_lines: usize,
    pub degenerate_boxes: usize,
    pub specks: usize,
    pub unreadable_images: usize,
    /// One line per dropped item: file, line or component, why.
    pub warnings: Vec<String>,
}

impl LoadReport {
    pub fn merge(&mut self, o: LoadReport) {
        self.images += o.images;
        self.tiles += o.tiles;
        self.boxes += o.boxes;
        self.malformed_lines += o.malformed_lines;
        self.degenerate_boxes += o.degenerate_boxes;
        self.specks += o.specks;
        self.unreadable_images += o.unreadable_images;
        self.warnings.extend(o.warnings);
    }
}

/// Loads a folder: a mask set (it has `images/` and `masks/`) or a YOLO set (images with
/// `.txt` labels beside them). An image without a label file is loaded unlabelled
/// ([`Tile::labelled`] false): training and evaluation leave it out.
pub fn load(dir: &Path) -> Result<(Vec<Tile>, LoadReport), String> {
    if dir.join("images").is_dir() && dir.join("masks").is_dir() {
        load_masks(dir)
    } else if dir.is_dir() {
        load_yolo(dir)
    } else {
        Err(format!(
            "`{}` is not a folder of labelled images",
            dir.display()
        ))
    }
}

fn sorted_files(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| format!("cannot read `{}`: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            matches!(
                p.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()),
                Some(e) if e == "jpg" || e == "jpeg" || e == "png"
            )
        })
        .collect();
    files.sort();
    Ok(files)
}

/// An image file as luminance (ITU-R BT.601 weights for colour images).
pub fn read_gray(path: &Path) -> Result<Gray, String> {
    let img = image::open(path).map_err(|e| format!("`{}`: {e}", path.display()))?;
    let rgb = img.to_rgb8();
    let (w, h) = (rgb.width() as usize, rgb.height() as usize);
    let px = rgb
        .pixels()
        .map(|p| 0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32)
        .collect();
    Ok(Gray { w, h, px })
}

/// YOLO lines of one label file: the boxes in pixels with their classes.
pub fn parse_yolo(
    text: &str,
    file: &str,
    w: usize,
    h: usize,
    rep: &mut LoadReport,
) -> Vec<(Rect, u32)> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split_whitespace().collect();
        let nums: Option<Vec<f64>> = f.iter().map(|s| s.parse::<f64>().ok()).collect();
        let (Some(v), 5) = (nums, f.len()) else {
            rep.malformed_lines += 1;
            rep.warnings.push(format!(
                "{file}:{}: `{line}` is not `class cx cy w h`; dropped",
                n + 1
            ));
            continue;
        };
        let (cx, cy, bw, bh) = (
            v[1] * w as f64,
            v[2] * h as f64,
            v[3] * w as f64,
            v[4] * h as f64,
        );
        if v[0] < 0.0 || v[0].fract() != 0.0 || !(bw >= 2.0 && bh >= 2.0) || !cx.is_finite() {
            rep.degenerate_boxes += 1;
            rep.warnings.push(format!(
                "{file}:{}: box {bw:.1} x {bh:.1} px (or class {}) dropped",
                n + 1,
                v[0]
            ));
            continue;
        }
        let r = Rect {
            x: cx - bw / 2.0,
            y: cy - bh / 2.0,
            w: bw,
            h: bh,
        };
        out.push((r, v[0] as u32));
    }
    out
}

fn load_yolo(dir: &Path) -> Result<(Vec<Tile>, LoadReport), String> {
    let mut rep = LoadReport::default();
    let mut tiles = Vec::new();
    for path in sorted_files(dir)? {
        let label = path.with_extension("txt");
        let text = std::fs::read_to_string(&label).ok();
        let img = match read_gray(&path) {
            Ok(i) => i,
            Err(e) => {
                rep.unreadable_images += 1;
                rep.warnings.push(format!("{e}; skipped"));
                continue;
            }
        };
        rep.images += 1;
        let boxes = match &text {
            Some(t) => parse_yolo(t, &label.display().to_string(), img.w, img.h, &mut rep),
            None => Vec::new(),
        };
        let half = img.w / 2;
        for (side, x0, x1) in [(Side::Port, 0, half), (Side::Starboard, half, img.w)] {
            let part = img.columns(x0, x1);
            let mirrored = side == Side::Port;
            let mut t = Tile {
                name: format!(
                    "{}#{}",
                    path.display(),
                    if mirrored { "port" } else { "starboard" }
                ),
                path: path.clone(),
                source: "milco",
                side,
                image: if mirrored { part.mirrored() } else { part },
                boxes: Vec::new(),
                classes: Vec::new(),
                x0,
                mirrored,
                labelled: text.is_some(),
            };
            for (r, c) in &boxes {
                let cx = r.centre().0;
                if cx >= x0 as f64 && cx < x1 as f64 {
                    let local = Rect {
                        x: r.x - x0 as f64,
                        ..*r
                    };
                    // to_image is its own inverse on x.
                    let canonical = Rect {
                        x: t.to_image(&local).x - x0 as f64,
                        ..local
                    };
                    t.boxes.push(canonical);
                    t.classes.push(*c);
                }
            }
            rep.boxes += t.boxes.len();
            rep.tiles += 1;
            tiles.push(t);
        }
    }
    Ok((tiles, rep))
}

/// Bounding boxes of the 8-connected components of `mask` (true = object) with their pixel
/// counts.
pub fn components(mask: &[bool], w: usize, h: usize) -> Vec<(Rect, usize)> {
    let mut seen = vec![false; mask.len()];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for start in 0..mask.len() {
        if !mask[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        let (mut x0, mut y0, mut x1, mut y1, mut n) = (w, h, 0, 0, 0);
        while let Some(p) = stack.pop() {
            let (x, y) = (p % w, p / w);
            n += 1;
            x0 = x0.min(x);
            y0 = y0.min(y);
            x1 = x1.max(x);
            y1 = y1.max(y);
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (qx, qy) = (x as i64 + dx, y as i64 + dy);
                    if qx < 0 || qy < 0 || qx >= w as i64 || qy >= h as i64 {
                        continue;
                    }
                    let q = qy as usize * w + qx as usize;
                    if mask[q] && !seen[q] {
                        seen[q] = true;
                        stack.push(q);
                    }
                }
            }
        }
        let r = Rect {
            x: x0 as f64,
            y: y0 as f64,
            w: (x1 - x0 + 1) as f64,
            h: (y1 - y0 + 1) as f64,
        };
        out.push((r, n));
    }
    out
}

fn load_masks(dir: &Path) -> Result<(Vec<Tile>, LoadReport), String> {
    let mut rep = LoadReport::default();
    let mut tiles = Vec::new();
    for path in sorted_files(&dir.join("images"))? {
        let Some(file) = path.file_name() else {
            continue;
        };
        let mask_path = dir.join("masks").join(file);
        let (img, mask) = match (read_gray(&path), read_gray(&mask_path)) {
            (Ok(i), Ok(m)) if (i.w, i.h) == (m.w, m.h) => (i, m),
            (Ok(i), Ok(m)) => {
                rep.unreadable_images += 1;
                rep.warnings.push(format!(
                    "`{}`: mask {}x{} for an image of {}x{}; skipped",
                    mask_path.display(),
                    m.w,
                    m.h,
                    i.w,
                    i.h
                ));
                continue;
            }
            (Err(e), _) | (_, Err(e)) => {
                rep.unreadable_images += 1;
                rep.warnings.push(format!("{e}; skipped"));
                continue;
            }
        };
        rep.images += 1;
        // `left_*` is port; `right_*` and the object-free tiles (`1_*` … `7_*`, side not
        // given) are kept as they are.
        let mirrored = file.to_string_lossy().starts_with("left");
        let on: Vec<bool> = mask.px.iter().map(|&v| v > 127.0).collect();
        let on = if mirrored {
            let g = Gray {
                w: mask.w,
                h: mask.h,
                px: on.iter().map(|&b| if b { 1.0 } else { 0.0 }).collect(),
            }
            .mirrored();
            g.px.iter().map(|&v| v > 0.5).collect()
        } else {
            on
        };
        let mut t = Tile {
            name: path.display().to_string(),
            path: path.clone(),
            source: "sdvds",
            side: if mirrored {
                Side::Port
            } else {
                Side::Starboard
            },
            image: if mirrored { img.mirrored() } else { img },
            boxes: Vec::new(),
            classes: Vec::new(),
            x0: 0,
            mirrored,
            labelled: true,
        };
        for (r, n) in components(&on, mask.w, mask.h) {
            if n < 9 {
                rep.specks += 1;
                rep.warnings.push(format!(
                    "`{}`: a component of {n} px at ({}, {}) dropped as a speck",
                    mask_path.display(),
                    r.x,
                    r.y
                ));
                continue;
            }
            // The shadow lies beyond the object along range: extend by the object's width.
            let w = (r.w * 2.0).min(t.image.w as f64 - r.x);
            t.boxes.push(Rect { w, ..r });
            t.classes.push(0);
        }
        rep.boxes += t.boxes.len();
        rep.tiles += 1;
        tiles.push(t);
    }
    Ok((tiles, rep))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yolo_lines_that_are_not_five_numbers_or_too_small_are_counted() {
        let mut rep = LoadReport::default();
        let text = "0 0.5 0.5 0.1 0.05\n0 0.1 0.2 0.05 0.02929687    5\n1 0.3 0.3 0.001 0.1\n\nx 1 2 3 4\n";
        let b = parse_yolo(text, "a.txt", 400, 400, &mut rep);
        assert_eq!(b.len(), 1);
        assert_eq!(
            b[0].0,
            Rect {
                x: 180.0,
                y: 190.0,
                w: 40.0,
                h: 20.0
            }
        );
        assert_eq!((rep.malformed_lines, rep.degenerate_boxes), (2, 1));
        assert!(
            rep.warnings[0].starts_with("a.txt:2:"),
            "{:?}",
            rep.warnings
        );
    }

    #[test]
    fn mask_components_are_eight_connected() {
        // Two diagonal pixels (one component) and a separate 2 × 2 block.
        let w = 6;
        let mut m = vec![false; 36];
        m[0] = true;
        m[7] = true;
        for (x, y) in [(4, 4), (5, 4), (4, 5), (5, 5)] {
            m[y * w + x] = true;
        }
        let c = components(&m, 6, 6);
        assert_eq!(c.len(), 2);
        assert_eq!(
            c[0],
            (
                Rect {
                    x: 0.0,
                    y: 0.0,
                    w: 2.0,
                    h: 2.0
                },
                2
            )
        );
        assert_eq!(c[1].1, 4);
    }

    #[test]
    fn a_mirrored_tile_gives_its_boxes_back_in_image_pixels() {
        let t = Tile {
            name: String::new(),
            path: PathBuf::new(),
            source: "milco",
            side: Side::Port,
            image: Gray::new(100, 10),
            boxes: vec![],
            classes: vec![],
            x0: 0,
            mirrored: true,
            labelled: true,
        };
        let r = Rect {
            x: 10.0,
            y: 1.0,
            w: 20.0,
            h: 5.0,
        };
        assert_eq!(t.to_image(&r).x, 70.0);
        let s = Tile {
            x0: 100,
            mirrored: false,
            ..t
        };
        assert_eq!(s.to_image(&r).x, 110.0);
    }
}

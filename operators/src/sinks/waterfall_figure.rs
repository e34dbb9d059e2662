//! The waterfall as a figure: a metric raster of side-scan rows ([`Rows`]) with axes
//! (slant range in metres across, port left and starboard right; distance along the track in
//! metres down, or the ping count without navigation; time since the first ping on the right),
//! a title, a line that states the scale and aspect ratio, and a grey key. Drawn with
//! `plotters` in the bundled font (`crate::font`); the raster is copied in pixel for pixel.

use super::figure::{grey_key, layout, overhead, Area};
use image::RgbImage;
use plotters::prelude::*;

/// How the rows of a figure's raster map to the survey.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AlongTrack {
    /// Row y covers travelled distance [y, y + 1) × `m_per_row` from the first ping (the
    /// pings' navigation); the pings in it are averaged.
    Distance { m_per_row: f64, total_m: f64 },
    /// One row per held ping (no navigation: the along-track scale is not known).
    Pings,
}

/// A waterfall resampled for a figure: values after the log, NaN where nothing was seen.
pub struct Raster {
    pub width: usize,
    pub height: usize,
    pub values: Vec<f32>,
    /// Slant range per pixel across, metres.
    pub across_m_per_px: f64,
    /// Slant range of the outer edge of each side, metres.
    pub side_m: f64,
    pub along: AlongTrack,
}

/// What a figure needs of the rows it draws (`super::waterfall::Waterfall` has them).
pub trait Rows {
    /// The rows on a metric grid (see `Waterfall::raster`).
    fn raster(&self, max_width: usize, max_height: usize, aspect: f64) -> Raster;
    /// The raster as greys.
    fn raster_grey(&self, r: &Raster) -> Vec<u8>;
    /// Rows held.
    fn rows(&self) -> usize;
    /// Seconds from the first held row to the last.
    fn duration_s(&self) -> f64;
    /// Seconds since the first row at `along_m` metres along the track.
    fn time_at_along(&self, along_m: f64) -> f64;
    /// Seconds since the first row of held row `i`.
    fn time_at_row(&self, i: usize) -> f64;
}

/// How a waterfall is drawn (the sink's parameters).
#[derive(Clone, Debug)]
pub struct Figure {
    pub title: String,
    pub aspect: f64,
    pub max_width: usize,
    pub max_height: usize,
}

impl Figure {
    /// The figure of everything held so far; `every` is the sink's ping step (one in `every`).
    pub fn render(&self, w: &impl Rows, every: usize) -> RgbImage {
        let raster = w.raster(self.max_width, self.max_height, self.aspect);
        let grey = w.raster_grey(&raster);
        let (ow, oh) = overhead(true);
        let (fw, fh) = (raster.width as u32 + ow, raster.height as u32 + oh);
        let mut buf = vec![255u8; (fw * fh * 3) as usize];
        let mut at = (0i32, 0i32);
        {
            let root = BitMapBackend::with_buffer(&mut buf, (fw, fh)).into_drawing_area();
            // A failure to draw text loses the text, not the raster.
            if let Ok(origin) = self.draw(&root, w, &raster, every) {
                at = origin;
            }
            let _ = root.present();
        }
        let mut img = RgbImage::from_raw(fw, fh, buf).expect("the buffer is w × h × 3");
        for y in 0..raster.height {
            for x in 0..raster.width {
                let (px, py) = (at.0 + x as i32, at.1 + y as i32);
                if px >= 0 && py >= 0 && (px as u32) < fw && (py as u32) < fh {
                    let g = grey[y * raster.width + x];
                    img.put_pixel(px as u32, py as u32, image::Rgb([g, g, g]));
                }
            }
        }
        img
    }

    /// Draws the axes, title, scale line and key; returns the raster's top-left pixel.
    fn draw(
        &self,
        root: &Area,
        w: &impl Rows,
        r: &Raster,
        every: usize,
    ) -> Result<(i32, i32), Box<dyn std::error::Error>> {
        let (rows_m, y_desc, scale) = match r.along {
            AlongTrack::Distance { m_per_row, .. } => (
                r.height as f64 * m_per_row,
                "distance along the track (m)".to_string(),
                format!(
                    "1 px = {:.3} m across, {:.3} m along the track (aspect {:.2}:1, from the navigation)",
                    r.across_m_per_px,
                    m_per_row,
                    m_per_row / r.across_m_per_px
                ),
            ),
            AlongTrack::Pings => (
                r.height as f64,
                if every > 1 {
                    format!("ping (one row per {every})")
                } else {
                    "ping".to_string()
                },
                format!(
                    "1 px = {:.3} m across; one row per ping (no navigation: along-track scale unknown)",
                    r.across_m_per_px
                ),
            ),
        };
        let title = format!(
            "{}: {} pings over {:.1} s",
            self.title,
            w.rows() * every.max(1),
            w.duration_s()
        );
        let mut chart = layout(root, &title, (-r.side_m, r.side_m), (-rows_m, 0.0), true)?
            .set_secondary_coord(-r.side_m..r.side_m, -rows_m..0.0);
        let along = r.along;
        let time = |v: f64| match along {
            AlongTrack::Distance { .. } => w.time_at_along(-v),
            AlongTrack::Pings => w.time_at_row((-v).max(0.0) as usize),
        };
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(format!("port  <  slant range (m)  >  starboard;  {scale}"))
            .y_desc(y_desc)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 16))
            .x_label_formatter(&|v| format!("{}", v.abs().round()))
            .y_label_formatter(&|v| match along {
                AlongTrack::Distance { .. } => format!("{}", (-v).round().abs()),
                AlongTrack::Pings => format!("{}", ((-v).round() as usize) * every.max(1)),
            })
            .draw()?;
        chart
            .configure_secondary_axes()
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 16))
            .y_desc("time since the first ping (s)")
            .y_label_formatter(&|v| format!("{:.1}", time(*v)))
            .draw()?;
        let (x, y) = chart.plotting_area().get_pixel_range();
        grey_key(root, x.end - 190, 8)?;
        Ok((x.start, y.start))
    }
}

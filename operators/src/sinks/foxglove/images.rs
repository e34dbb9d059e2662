//! The view's images: the side-scan waterfall and the forward-looking sonar's fan, as
//! `foxglove.RawImage` (`mono8`).

use super::convert::{display_stretch, grey, stamp};
use crate::msg::{FlsImage, SidescanPing};
use crate::sinks::contrast::Stretch;
use foxglove::messages::RawImage;
use std::collections::VecDeque;

/// The last pings of a side-scan as a scrolling image, newest on top: port on the left (its far
/// range at the left edge), starboard on the right, each side averaged down so the image is at
/// most `max_width` pixels wide. Greys stretch between the 1st and 99th percentile of each
/// ping (of every fourth pixel), smoothed over pings (a running mean with weight 1/20) so the image does not flicker.
/// A ping whose bin count differs from the first one's is resampled to the same widths.
pub struct Waterfall {
    max_rows: usize,
    max_width: usize,
    /// Pixels per side, fixed by the first ping.
    widths: Option<(usize, usize)>,
    rows: VecDeque<Vec<u8>>,
    bounds: Option<(f32, f32)>,
    stretch: Stretch,
    scratch: Vec<f32>,
}

impl Waterfall {
    pub fn new(max_rows: usize, max_width: usize) -> Waterfall {
        Waterfall {
            max_rows: max_rows.max(1),
            max_width: max_width.max(2),
            widths: None,
            rows: VecDeque::new(),
            bounds: None,
            stretch: display_stretch(99.0),
            scratch: Vec::new(),
        }
    }

    /// Adds a ping as the newest row.
    pub fn push(&mut self, ping: &SidescanPing) {
        let (np, ns) = (ping.port.len(), ping.starboard.len());
        let (wp, ws) = *self.widths.get_or_insert_with(|| {
            let factor = (np + ns).div_ceil(self.max_width).max(1);
            (np.div_ceil(factor).max(1), ns.div_ceil(factor).max(1))
        });
        self.scratch.clear();
        // Port reversed: its last (farthest) bin at the left edge.
        let port = average_down(&ping.port, wp);
        self.scratch.extend(port.iter().rev());
        self.scratch.extend(average_down(&ping.starboard, ws));
        // The percentiles of every fourth pixel: enough for a display's contrast.
        let (lo, hi) = self.stretch.bounds(self.scratch.iter().step_by(4).copied());
        let bounds = match self.bounds {
            Some((l, h)) => (l + (lo - l) / 20.0, h + (hi - h) / 20.0),
            None => (lo, hi),
        };
        let bounds = (bounds.0, bounds.1.max(bounds.0 + f32::EPSILON));
        self.bounds = Some(bounds);
        let mut row = if self.rows.len() >= self.max_rows {
            self.rows.pop_back().unwrap_or_default()
        } else {
            Vec::new()
        };
        row.clear();
        let (lo, scale) = (bounds.0, 255.0 / (bounds.1 - bounds.0));
        row.extend((self.scratch.iter()).map(|&v| grey(v, lo, scale).unwrap_or(0)));
        self.rows.push_front(row);
    }

    /// The image now (None before the first ping): `mono8`, newest row first.
    pub fn image(&self, time: sonarflow_runtime::Timestamp, frame: &str) -> Option<RawImage> {
        let (wp, ws) = self.widths?;
        let width = wp + ws;
        let mut data = Vec::with_capacity(width * self.rows.len());
        for row in &self.rows {
            data.extend_from_slice(row);
        }
        Some(RawImage {
            timestamp: Some(stamp(time)),
            frame_id: frame.into(),
            width: width as u32,
            height: self.rows.len() as u32,
            encoding: "mono8".into(),
            step: width as u32,
            data: data.into(),
        })
    }
}

/// `values` averaged into `n` cells of (nearly) equal numbers of bins; NaN bins are left out
/// of a cell's mean, a cell of only NaN is NaN (drawn black).
fn average_down(values: &[f32], n: usize) -> Vec<f32> {
    let len = values.len();
    // The usual case, a whole number of bins a cell: no division per cell.
    if n > 0 && len >= n && len.is_multiple_of(n) {
        return values.chunks_exact(len / n).map(finite_mean).collect();
    }
    (0..n)
        .map(|j| {
            let a = j * len / n;
            let b = ((j + 1) * len / n).max(a + 1).min(len);
            finite_mean(values.get(a..b).unwrap_or(&[]))
        })
        .collect()
}

/// The mean of the finite values, NaN without any.
fn finite_mean(cell: &[f32]) -> f32 {
    let (mut sum, mut count) = (0.0f32, 0u32);
    for &v in cell {
        if v.is_finite() {
            sum += v;
            count += 1;
        }
    }
    if count == 0 {
        f32::NAN
    } else {
        sum / count as f32
    }
}

/// A forward-looking sonar image as a fan (`mono8`, `width_px` wide, the far range at the
/// top), resampled and stretched as `sink.fls_png` draws it; pixels outside the fan are 0.
pub fn fls_fan(img: &FlsImage, width_px: usize, frame: &str) -> Result<RawImage, String> {
    let stretch = display_stretch(99.5);
    let (w, h, greys, _) = crate::sinks::fls_png::fan_greys(img, width_px, &stretch)?;
    Ok(RawImage {
        timestamp: Some(stamp(img.time)),
        frame_id: frame.into(),
        width: w as u32,
        height: h as u32,
        encoding: "mono8".into(),
        step: w as u32,
        data: greys.into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{SampleFormat, SidescanGeometry};
    use sonarflow_runtime::Timestamp as T;
    use std::sync::Arc;

    fn ping(port: Vec<f32>, starboard: Vec<f32>) -> SidescanPing {
        SidescanPing {
            time: T(1_500_000_000),
            ping_number: 0,
            port,
            starboard,
            bin_size_m: 0.1,
            range_m: 1.0,
            sample_format: SampleFormat::F32,
            frequency_hz: 1e5,
            sound_speed_m_s: 1500.0,
            nav: None,
            sensor: Arc::new(SidescanGeometry::default()),
        }
    }

    #[test]
    fn the_waterfall_puts_the_far_port_bin_left_and_the_newest_ping_on_top() {
        let mut w = Waterfall::new(2, 1000);
        w.push(&ping(vec![0.0, 0.0, 10.0], vec![0.0, 5.0, 0.0]));
        w.push(&ping(vec![10.0, 0.0, 0.0], vec![0.0, 0.0, 0.0]));
        w.push(&ping(vec![0.0, 10.0, 0.0], vec![0.0, 0.0, 0.0]));
        let img = w.image(T(0), "x").unwrap();
        assert_eq!((img.width, img.height, img.step), (6, 2, 6));
        assert_eq!(img.encoding, "mono8");
        // Newest (third) ping: port bin 1 bright, in the middle of the port half.
        assert_eq!(&img.data[..3], &[0, 255, 0]);
        // The one before: port bin 0 (nearest) bright, next to the centre.
        assert_eq!(img.data[6 + 2], 255);
        assert_eq!(img.data.len(), 12, "the oldest ping left the image");
    }

    #[test]
    fn a_wide_ping_is_averaged_down_to_the_width_asked() {
        let mut w = Waterfall::new(10, 100);
        w.push(&ping(vec![1.0; 1000], vec![1.0; 1000]));
        let img = w.image(T(0), "x").unwrap();
        assert_eq!(img.width, 100);
        // A later ping with other bin counts keeps the width.
        w.push(&ping(vec![1.0; 300], vec![2.0; 700]));
        let img = w.image(T(0), "x").unwrap();
        assert_eq!((img.width, img.height, img.data.len()), (100, 2, 200));
        assert_eq!(average_down(&[1.0, f32::NAN, 3.0, 5.0], 2), vec![1.0, 4.0]);
        assert!(average_down(&[f32::NAN], 1)[0].is_nan());
    }
}

//! Grey images, their integral images (Section III-B of the cascade paper, Fig. 8) and the
//! resampling the cascade needs (patches for training, pyramid levels for scanning).

/// A luminance image, row-major, values as stored (0-255 for 8-bit images).
#[derive(Clone, Debug, PartialEq)]
pub struct Gray {
    pub w: usize,
    pub h: usize,
    pub px: Vec<f32>,
}

impl Gray {
    pub fn new(w: usize, h: usize) -> Self {
        Gray {
            w,
            h,
            px: vec![0.0; w * h],
        }
    }

    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.px[y * self.w + x]
    }

    /// The image mirrored left to right (a port-side tile into the range-increases-rightwards
    /// orientation every cascade works in).
    pub fn mirrored(&self) -> Gray {
        let mut out = self.clone();
        for row in out.px.chunks_mut(self.w.max(1)) {
            row.reverse();
        }
        out
    }

    /// The columns `x0..x1` (all rows).
    pub fn columns(&self, x0: usize, x1: usize) -> Gray {
        let x1 = x1.min(self.w);
        let x0 = x0.min(x1);
        let w = x1 - x0;
        let mut px = Vec::with_capacity(w * self.h);
        for y in 0..self.h {
            px.extend_from_slice(&self.px[y * self.w + x0..y * self.w + x1]);
        }
        Gray { w, h: self.h, px }
    }

    /// The region `[x, x + w) × [y, y + h)` (real-valued, may reach outside the image: outside
    /// pixels repeat the edge) resampled to `out_w × out_h` by box averaging: each output
    /// pixel is the mean of the source area it covers, sampled on a 2×2 grid per output pixel
    /// when shrinking by less than 2 (bilinear), more when shrinking more.
    pub fn resample(&self, x: f64, y: f64, w: f64, h: f64, out_w: usize, out_h: usize) -> Gray {
        let mut out = Gray::new(out_w, out_h);
        if self.w == 0 || self.h == 0 {
            return out;
        }
        let sx = w / out_w as f64;
        let sy = h / out_h as f64;
        let nx = (sx.ceil() as usize).clamp(2, 16);
        let ny = (sy.ceil() as usize).clamp(2, 16);
        for oy in 0..out_h {
            for ox in 0..out_w {
                let mut acc = 0.0;
                for j in 0..ny {
                    let py = y + (oy as f64 + (j as f64 + 0.5) / ny as f64) * sy;
                    for i in 0..nx {
                        let qx = x + (ox as f64 + (i as f64 + 0.5) / nx as f64) * sx;
                        acc += self.bilinear(qx - 0.5, py - 0.5);
                    }
                }
                out.px[oy * out_w + ox] = (acc / (nx * ny) as f64) as f32;
            }
        }
        out
    }

    /// The value at pixel coordinates (x, y) (pixel centres at integers), edges repeated.
    fn bilinear(&self, x: f64, y: f64) -> f64 {
        let cx = x.clamp(0.0, (self.w - 1) as f64);
        let cy = y.clamp(0.0, (self.h - 1) as f64);
        let x0 = cx.floor() as usize;
        let y0 = cy.floor() as usize;
        let x1 = (x0 + 1).min(self.w - 1);
        let y1 = (y0 + 1).min(self.h - 1);
        let fx = cx - x0 as f64;
        let fy = cy - y0 as f64;
        let a = self.at(x0, y0) as f64 * (1.0 - fx) + self.at(x1, y0) as f64 * fx;
        let b = self.at(x0, y1) as f64 * (1.0 - fx) + self.at(x1, y1) as f64 * fx;
        a * (1.0 - fy) + b * fy
    }

    /// The image shrunk by `factor` ≥ 1 (a pyramid level).
    pub fn shrunk(&self, factor: f64) -> Gray {
        let w = ((self.w as f64 / factor).floor() as usize).max(1);
        let h = ((self.h as f64 / factor).floor() as usize).max(1);
        self.resample(0.0, 0.0, w as f64 * factor, h as f64 * factor, w, h)
    }
}

/// The integral image and the squared integral image, f64, with a zero first row and column:
/// `sum[y][x]` is the sum of the pixels above and left of (x, y) (Fig. 8).
#[derive(Clone, Debug)]
pub struct Integral {
    /// Width + 1.
    stride: usize,
    sum: Vec<f64>,
    sq: Vec<f64>,
}

impl Integral {
    pub fn new(img: &Gray) -> Self {
        let stride = img.w + 1;
        let mut sum = vec![0.0; stride * (img.h + 1)];
        let mut sq = vec![0.0; stride * (img.h + 1)];
        for y in 0..img.h {
            let (mut row, mut row_sq) = (0.0, 0.0);
            for x in 0..img.w {
                let v = img.px[y * img.w + x] as f64;
                row += v;
                row_sq += v * v;
                let i = (y + 1) * stride + x + 1;
                sum[i] = sum[i - stride] + row;
                sq[i] = sq[i - stride] + row_sq;
            }
        }
        Integral { stride, sum, sq }
    }

    /// Sum of the pixels in `[x, x + w) × [y, y + h)`: four lookups.
    #[inline]
    pub fn rect(&self, x: usize, y: usize, w: usize, h: usize) -> f64 {
        let s = self.stride;
        let (a, b) = (y * s + x, y * s + x + w);
        let (c, d) = ((y + h) * s + x, (y + h) * s + x + w);
        self.sum[d] - self.sum[b] - self.sum[c] + self.sum[a]
    }

    /// Sum of the squared pixels in the rectangle.
    #[inline]
    pub fn rect_sq(&self, x: usize, y: usize, w: usize, h: usize) -> f64 {
        let s = self.stride;
        let (a, b) = (y * s + x, y * s + x + w);
        let (c, d) = ((y + h) * s + x, (y + h) * s + x + w);
        self.sq[d] - self.sq[b] - self.sq[c] + self.sq[a]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn rectangle_sums_match_brute_force() {
        let mut rng = Rng::new(3);
        let mut img = Gray::new(17, 11);
        for p in &mut img.px {
            *p = (rng.uniform() * 255.0).round() as f32;
        }
        let ii = Integral::new(&img);
        for _ in 0..500 {
            let x = (rng.uniform() * 17.0) as usize;
            let y = (rng.uniform() * 11.0) as usize;
            let w = (rng.uniform() * (17 - x) as f64) as usize;
            let h = (rng.uniform() * (11 - y) as f64) as usize;
            let (mut s, mut s2) = (0.0, 0.0);
            for yy in y..y + h {
                for xx in x..x + w {
                    let v = img.at(xx, yy) as f64;
                    s += v;
                    s2 += v * v;
                }
            }
            assert_eq!(ii.rect(x, y, w, h), s, "sum of {w}x{h} at ({x}, {y})");
            assert_eq!(ii.rect_sq(x, y, w, h), s2);
        }
    }

    #[test]
    fn resampling_keeps_the_mean_and_mirroring_reverses_rows() {
        let mut img = Gray::new(8, 4);
        for (i, p) in img.px.iter_mut().enumerate() {
            *p = (i % 8) as f32;
        }
        let half = img.shrunk(2.0);
        assert_eq!((half.w, half.h), (4, 2));
        // Columns 0-1 average to 0.5, 6-7 to 6.5.
        assert!((half.at(0, 0) - 0.5).abs() < 1e-5, "{}", half.at(0, 0));
        assert!((half.at(3, 1) - 6.5).abs() < 1e-5, "{}", half.at(3, 1));
        let m = img.mirrored();
        assert_eq!(m.at(0, 2), 7.0);
        assert_eq!(img.columns(2, 5).px[..3], [2.0, 3.0, 4.0]);
    }
}

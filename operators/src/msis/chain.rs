//! The wall filter chain of *Sonar-based FastSLAM in an Underwater Environment Using Walls as
//! Features*, Section IV-A and IV-B, as plain functions over one beam (bin 0 nearest the head):
//!
//! 1. [`snr`]: signal over the known noise level of the sonar setting, per bin.
//! 2. [`wall_candidate`]: the SNR smoothed with a Gaussian kernel, swept from far to near; the
//!    first bin whose smoothed SNR reaches the threshold (Fig. 3).
//! 3. [`wall_features`]: the nine features F1-F9 of eq. (5)-(14) for the SVM.
//!
//! Choices where the paper is silent, each a parameter with this default:
//! - SNR is the linear ratio signal / noise (not dB); a noise level ≤ 0 gives SNR 0.
//! - The smoothing σ (2 bins) and the threshold (SNR 4) are not given in the paper.
//! - Means and variances are over the bins the window holds inside the beam, variances with
//!   1/n (population); a ratio with an empty or zero denominator is 0.
//! - The paper's indices run from 1; here bins run from 0, so "δ ∈ [1, x_w]" is bins 0..=x_w.

use crate::msg::SonarBeam;

/// Step 1 on a whole beam: the noise level of bin i is `noise_base + noise_per_m · r_i`, r_i
/// the range of the bin's centre; the beam comes back in SNR.
pub fn beam_snr(b: &SonarBeam, noise_base: f64, noise_per_m: f64) -> SonarBeam {
    let noise: Vec<f32> = (0..b.bins.len())
        .map(|i| (noise_base + noise_per_m * (i as f64 + 0.5) * b.bin_size_m) as f32)
        .collect();
    let v = snr(&b.bins, &noise);
    SonarBeam {
        bins: v.iter().map(|&x| x as f32).collect(),
        snr: true,
        ..b.clone()
    }
}

/// eq. step 1: SNR per bin from the beam's samples and the noise level of each bin.
pub fn snr(samples: &[f32], noise: &[f32]) -> Vec<f64> {
    samples
        .iter()
        .enumerate()
        .map(|(i, &s)| {
            let n = noise.get(i).copied().unwrap_or(0.0);
            if n > 0.0 {
                s as f64 / n as f64
            } else {
                0.0
            }
        })
        .collect()
}

/// A Gaussian-smoothed copy of `x` (σ in bins, kernel cut at 3σ, renormalised at the ends).
pub fn gaussian_smooth(x: &[f64], sigma_bins: f64) -> Vec<f64> {
    if sigma_bins <= 0.0 {
        return x.to_vec();
    }
    let half = (3.0 * sigma_bins).ceil() as isize;
    let kernel: Vec<f64> = (-half..=half)
        .map(|d| (-0.5 * (d as f64 / sigma_bins).powi(2)).exp())
        .collect();
    (0..x.len() as isize)
        .map(|i| {
            let (mut sum, mut weight) = (0.0, 0.0);
            for (k, w) in kernel.iter().enumerate() {
                let j = i + k as isize - half;
                if j >= 0 && (j as usize) < x.len() {
                    sum += w * x[j as usize];
                    weight += w;
                }
            }
            sum / weight
        })
        .collect()
}

/// Step 2 (Fig. 3): sweeping from the far end towards the head, the first bin whose smoothed
/// SNR reaches `threshold`; None when nothing does.
pub fn wall_candidate(snr: &[f64], sigma_bins: f64, threshold: f64) -> Option<usize> {
    gaussian_smooth(snr, sigma_bins)
        .iter()
        .rposition(|&v| v >= threshold)
}

/// Window sizes of the features (the paper's k, k_p, k_m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Windows {
    pub k: usize,
    pub k_p: usize,
    pub k_m: usize,
}

impl Default for Windows {
    /// The paper's values: k = 20, k_p = 5, k_m = 3.
    fn default() -> Self {
        Windows {
            k: 20,
            k_p: 5,
            k_m: 3,
        }
    }
}

fn mean_var(v: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = v.clone().count();
    if n == 0 {
        return (0.0, 0.0);
    }
    let mean = v.clone().sum::<f64>() / n as f64;
    let var = v.map(|x| (x - mean) * (x - mean)).sum::<f64>() / n as f64;
    (mean, var)
}

fn ratio(a: f64, b: f64) -> f64 {
    if b != 0.0 {
        a / b
    } else {
        0.0
    }
}

/// The bins of `snr` within `radius` of `center`, clipped to the beam.
fn window(snr: &[f64], center: usize, radius: usize) -> impl Iterator<Item = f64> + Clone + '_ {
    let lo = center.saturating_sub(radius);
    let hi = (center + radius).min(snr.len().saturating_sub(1));
    snr[lo..=hi].iter().copied()
}

/// Step 3: F1-F9 of the wall candidate `x_w` (a bin of `snr`), with the previous beam's
/// candidate for F5 (0 without one).
pub fn wall_features(snr: &[f64], x_w: usize, previous: Option<usize>, w: &Windows) -> [f64; 9] {
    let x_w = x_w.min(snr.len().saturating_sub(1));
    // eq. (5): the highest peak within k of the candidate.
    let lo = x_w.saturating_sub(w.k);
    let hi = (x_w + w.k).min(snr.len() - 1);
    let x_p = (lo..=hi).fold(lo, |best, i| if snr[i] > snr[best] { i } else { best });
    let f1 = snr[x_p]; // eq. (6)
    let (front_mean, front_var) = mean_var(snr[..=x_w].iter().copied());
    let (back_mean, back_var) = mean_var(snr[x_w + 1..].iter().copied());
    let f2 = ratio(front_mean, back_mean); // eq. (7)
    let f3 = ratio(front_var, back_var); // eq. (8)
    let f4 = x_w as f64; // eq. (9)
    let f5 = previous.map_or(0.0, |p| x_w as f64 - p as f64); // eq. (10)
    let (f6, f7) = mean_var(window(snr, x_p, w.k_p)); // eq. (11), (12)
    let (f8, f9) = mean_var(window(snr, x_w, w.k_m)); // eq. (13), (14)
    [f1, f2, f3, f4, f5, f6, f7, f8, f9]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snr_divides_by_the_noise_of_each_bin() {
        assert_eq!(
            snr(&[2.0, 9.0, 4.0, 1.0], &[1.0, 3.0, 0.0]),
            vec![2.0, 3.0, 0.0, 0.0]
        );
    }

    #[test]
    fn smoothing_keeps_constants_and_spreads_a_spike() {
        let flat = gaussian_smooth(&[2.0; 10], 2.0);
        assert!(flat.iter().all(|v| (v - 2.0).abs() < 1e-12));
        let mut spike = vec![0.0; 21];
        spike[10] = 1.0;
        let s = gaussian_smooth(&spike, 1.0);
        let total: f64 = s.iter().sum();
        assert!((total - 1.0).abs() < 1e-12);
        assert!(s[9] < s[10] && (s[9] - s[11]).abs() < 1e-15);
    }

    #[test]
    fn the_candidate_is_the_farthest_crossing() {
        // Two echoes above the threshold: the far one is the wall (dark behind it).
        let mut v = vec![1.0; 100];
        v[20..24].fill(10.0);
        v[60..64].fill(10.0);
        let c = wall_candidate(&v, 1.0, 4.0).unwrap();
        assert!((60..=64).contains(&c), "{c}");
        assert_eq!(wall_candidate(&[1.0; 50], 1.0, 4.0), None);
    }

    #[test]
    fn features_follow_eq_5_to_14_on_a_worked_beam() {
        // Bins 0-9 at 1, a wall at 10-12 (5, 9, 5), behind it 13-19 at 0.5.
        let mut v = vec![1.0; 10];
        v.extend([5.0, 9.0, 5.0]);
        v.extend([0.5; 7]);
        let w = Windows {
            k: 4,
            k_p: 1,
            k_m: 1,
        };
        let f = wall_features(&v, 12, Some(10), &w);
        assert_eq!(f[0], 9.0); // F1: the peak at bin 11
                               // F2: front bins 0..=12 mean (10 + 19) / 13, back bins 13..=19 mean 0.5.
        assert!((f[1] - (29.0 / 13.0) / 0.5).abs() < 1e-12);
        assert_eq!(f[2], 0.0); // F3: the back is constant, so its variance is 0
        assert_eq!(f[3], 12.0); // F4
        assert_eq!(f[4], 2.0); // F5
        assert!((f[5] - 19.0 / 3.0).abs() < 1e-12); // F6: bins 10..=12
        let m = 19.0 / 3.0;
        let var = ((5.0 - m) * (5.0 - m) * 2.0 + (9.0 - m) * (9.0 - m)) / 3.0;
        assert!((f[6] - var).abs() < 1e-12); // F7
        assert!((f[7] - (9.0 + 5.0 + 0.5) / 3.0).abs() < 1e-12); // F8: bins 11..=13
        assert!(f[8] > 0.0); // F9
                             // Without a previous candidate F5 is 0, and windows clip at the ends of the beam.
        let g = wall_features(&v, 19, None, &Windows::default());
        assert_eq!(g[4], 0.0);
        assert!(g.iter().all(|x| x.is_finite()));
    }
}

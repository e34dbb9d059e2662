#![allow(clippy::needless_range_loop)] // small fixed-size linear algebra reads best indexed
//! Bounded Levenberg-Marquardt fit of the Gaussian derivative of eq. (9):
//! `f(x) = a / (√(2π) c³) · (x − b) · exp(−(x − b)² / (2c²)) + d`.

/// Bounds and start of one fit.
#[derive(Clone, Copy, Debug)]
pub struct Bounds {
    pub lo: [f64; 4],
    pub hi: [f64; 4],
}

fn model(p: &[f64; 4], x: f64) -> (f64, [f64; 4]) {
    let [a, b, c, d] = *p;
    let k = 1.0 / ((2.0 * std::f64::consts::PI).sqrt() * c.powi(3));
    let u = x - b;
    let e = (-u * u / (2.0 * c * c)).exp();
    let g = k * u * e; // f without a and d
    let f = a * g + d; // eq. (9)
                       // Partial derivatives.
    let df_da = g;
    let df_db = a * k * e * (u * u / (c * c) - 1.0);
    let df_dc = a * k * u * e * (u * u / c.powi(3) - 3.0 / c);
    (f, [df_da, df_db, df_dc, 1.0])
}

fn sse(p: &[f64; 4], x: &[f64], y: &[f64]) -> f64 {
    x.iter()
        .zip(y)
        .map(|(&xi, &yi)| (model(p, xi).0 - yi).powi(2))
        .sum()
}

fn solve4(mut a: [[f64; 4]; 4], mut b: [f64; 4]) -> Option<[f64; 4]> {
    for i in 0..4 {
        let piv = (i..4).max_by(|&r, &s| a[r][i].abs().total_cmp(&a[s][i].abs()))?;
        if a[piv][i].abs() < 1e-300 {
            return None;
        }
        a.swap(i, piv);
        b.swap(i, piv);
        for r in i + 1..4 {
            let f = a[r][i] / a[i][i];
            for c in i..4 {
                a[r][c] -= f * a[i][c];
            }
            b[r] -= f * b[i];
        }
    }
    let mut x = [0.0; 4];
    for i in (0..4).rev() {
        let s: f64 = (i + 1..4).map(|c| a[i][c] * x[c]).sum();
        x[i] = (b[i] - s) / a[i][i];
    }
    Some(x)
}

/// Fits eq. (9) from `start`, keeping every parameter within `bounds` (steps are projected
/// onto the box). Returns the parameters and the sum of squared errors.
pub fn fit_gaussian_derivative(
    x: &[f64],
    y: &[f64],
    start: [f64; 4],
    bounds: Bounds,
) -> ([f64; 4], f64) {
    let clamp = |p: [f64; 4]| {
        let mut q = p;
        for i in 0..4 {
            q[i] = q[i].clamp(bounds.lo[i], bounds.hi[i]);
        }
        q
    };
    let mut p = clamp(start);
    let mut err = sse(&p, x, y);
    let mut lambda = 1e-3;
    for _ in 0..200 {
        let mut jtj = [[0.0; 4]; 4];
        let mut jtr = [0.0; 4];
        for (&xi, &yi) in x.iter().zip(y) {
            let (f, j) = model(&p, xi);
            let r = yi - f;
            for a in 0..4 {
                jtr[a] += j[a] * r;
                for b in 0..4 {
                    jtj[a][b] += j[a] * j[b];
                }
            }
        }
        let mut improved = false;
        for _ in 0..10 {
            let mut m = jtj;
            for (i, row) in m.iter_mut().enumerate() {
                row[i] += lambda * (jtj[i][i].abs() + 1e-12);
            }
            let Some(step) = solve4(m, jtr) else { break };
            let cand = clamp([
                p[0] + step[0],
                p[1] + step[1],
                p[2] + step[2],
                p[3] + step[3],
            ]);
            let e = sse(&cand, x, y);
            if e < err {
                let small = (err - e) < 1e-12 * err.max(1e-30);
                p = cand;
                err = e;
                lambda = (lambda * 0.3).max(1e-12);
                improved = !small;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    (p, err)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profile(a: f64, noise_seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut r = crate::rng::Rng::new(noise_seed);
        let x: Vec<f64> = (0..120).map(|i| i as f64 * 0.1).collect();
        let y = x
            .iter()
            .map(|&xi| model(&[a, 6.0, 0.8, 1.0], xi).0 + 0.03 * r.normal())
            .collect();
        (x, y)
    }

    #[test]
    fn recovers_the_sign_of_a_from_either_start() {
        let bounds = Bounds {
            lo: [-50.0, 0.0, 0.1, 0.0],
            hi: [50.0, 12.0, 6.0, 2.0],
        };
        for (truth, seed) in [(-2.0, 1), (2.0, 2), (-0.8, 3), (1.2, 4)] {
            let (x, y) = profile(truth, seed);
            for start_a in [-1.0, 1.0] {
                let (p, _) = fit_gaussian_derivative(&x, &y, [start_a, 6.0, 1.0, 1.0], bounds);
                assert_eq!(
                    p[0].signum(),
                    f64::signum(truth),
                    "a = {truth}, start {start_a}: fitted {p:?}"
                );
            }
        }
    }

    #[test]
    fn stays_in_bounds() {
        let (x, y) = profile(-2.0, 5);
        let bounds = Bounds {
            lo: [-1.0, 5.0, 0.5, 0.9],
            hi: [0.0, 7.0, 1.0, 1.1],
        };
        let (p, _) = fit_gaussian_derivative(&x, &y, [-0.5, 6.0, 0.7, 1.0], bounds);
        for i in 0..4 {
            assert!(p[i] >= bounds.lo[i] && p[i] <= bounds.hi[i]);
        }
    }
}

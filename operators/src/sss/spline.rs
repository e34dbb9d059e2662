//! Smoothing cubic spline in the csaps convention, solved in O(n).
//!
//! Minimises `p Σ w_i (y_i − f(x_i))² + (1 − p) ∫ f''(t)² dt` (the convention of csaps and
//! MATLAB's `csaps`). With `h_i = x_{i+1} − x_i`, `Qᵀ` the (n−2)×n second-difference matrix
//! (rows `1/h_i, −1/h_i − 1/h_{i+1}, 1/h_{i+1}`) and `R` the tridiagonal
//! `(h_{i+1}, 2(h_i + h_{i+1}), h_{i+1})`, the spline's second-derivative coefficients `u` solve
//! `(6(1 − p) Qᵀ W⁻¹ Q + p R) u = Qᵀ y` and the fitted values are `f = y − 6(1 − p) W⁻¹ Q u`
//! (Reinsch's algorithm). The system is pentadiagonal, symmetric and positive definite; it is
//! solved by a banded LDLᵀ factorisation, so the cost is linear in the number of points.

/// A fitted smoothing spline: its knots, its values there and its second derivatives there
/// (zero at both ends: a natural spline).
#[derive(Clone, Debug)]
pub struct Spline {
    x: Vec<f64>,
    g: Vec<f64>,
    gamma: Vec<f64>,
}

impl Spline {
    /// The fitted values at the knots (the data points).
    pub fn values(&self) -> &[f64] {
        &self.g
    }

    /// The spline at `xq`. Within the knots, the natural cubic through the values and second
    /// derivatives (Green & Silverman, *Nonparametric Regression and Generalized Linear Models*,
    /// eq. 2.5); beyond them, the end value (constant, not the natural spline's straight line,
    /// so a luminance cannot be extrapolated below zero). `hint` is the interval index to start
    /// the search from, updated: queries in increasing order cost O(1) each.
    pub fn eval(&self, xq: f64, hint: &mut usize) -> f64 {
        let n = self.x.len();
        if n == 0 {
            return f64::NAN;
        }
        if n == 1 || xq <= self.x[0] {
            return self.g[0];
        }
        if xq >= self.x[n - 1] {
            return self.g[n - 1];
        }
        let mut i = (*hint).min(n - 2);
        if self.x[i] > xq {
            i = 0;
        }
        while self.x[i + 1] < xq {
            i += 1;
        }
        *hint = i;
        let h = self.x[i + 1] - self.x[i];
        let (a, b) = (xq - self.x[i], self.x[i + 1] - xq);
        (b * self.g[i] + a * self.g[i + 1]) / h
            - a * b / 6.0 * ((1.0 + a / h) * self.gamma[i + 1] + (1.0 + b / h) * self.gamma[i])
    }
}

/// Values of the smoothing spline at the data points `x` (strictly increasing), unit weights.
pub fn smooth(x: &[f64], y: &[f64], p: f64) -> Vec<f64> {
    fit(x, y, p).g
}

/// The smoothing spline through `(x, y)` (`x` strictly increasing), unit weights, `p` in
/// (0, 1]: p = 1 interpolates.
pub fn fit(x: &[f64], y: &[f64], p: f64) -> Spline {
    let n = x.len();
    assert_eq!(n, y.len(), "x and y must have the same length");
    if n < 3 {
        return Spline {
            x: x.to_vec(),
            g: y.to_vec(),
            gamma: vec![0.0; n],
        };
    }
    let p = p.min(1.0);
    let m = n - 2;
    let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    // Rows of Qᵀ: (c0 at column i, c1 at i + 1, c2 at i + 2).
    let c: Vec<[f64; 3]> = (0..m)
        .map(|i| [1.0 / h[i], -1.0 / h[i] - 1.0 / h[i + 1], 1.0 / h[i + 1]])
        .collect();
    let s1 = 6.0 * (1.0 - p);
    // Bands of A = s1 QᵀQ + p R (unit weights): diagonal, first and second off-diagonals.
    let mut a0 = vec![0.0; m];
    let mut a1 = vec![0.0; m];
    let mut a2 = vec![0.0; m];
    for i in 0..m {
        let [q0, q1, q2] = c[i];
        a0[i] = s1 * (q0 * q0 + q1 * q1 + q2 * q2) + p * 2.0 * (h[i] + h[i + 1]);
        if i + 1 < m {
            let n1 = c[i + 1];
            a1[i] = s1 * (q1 * n1[0] + q2 * n1[1]) + p * h[i + 1];
        }
        if i + 2 < m {
            a2[i] = s1 * q2 * c[i + 2][0];
        }
    }
    // Right-hand side: second divided differences, Qᵀ y.
    let mut u: Vec<f64> = (0..m)
        .map(|i| (y[i + 2] - y[i + 1]) / h[i + 1] - (y[i + 1] - y[i]) / h[i])
        .collect();
    solve_pentadiagonal(&mut a0, &mut a1, &mut a2, &mut u);
    // f = y − s1 Q u.
    let g = (0..n)
        .map(|k| {
            let mut d2 = 0.0;
            if k < m {
                d2 += c[k][0] * u[k];
            }
            if k >= 1 && k - 1 < m {
                d2 += c[k - 1][1] * u[k - 1];
            }
            if k >= 2 && k - 2 < m {
                d2 += c[k - 2][2] * u[k - 2];
            }
            y[k] - s1 * d2
        })
        .collect();
    // The second derivatives at the interior knots are γ = 6 p u (Reinsch's γ with
    // α = (1 − p) / p, both sides of his system multiplied by 6 p); zero at the ends.
    let mut gamma = vec![0.0; n];
    for (i, ui) in u.iter().enumerate() {
        gamma[i + 1] = 6.0 * p * ui;
    }
    Spline {
        x: x.to_vec(),
        g,
        gamma,
    }
}

/// Solves a symmetric positive-definite pentadiagonal system in place by LDLᵀ: `d` the
/// diagonal, `e` the first and `f` the second off-diagonal; `b` becomes the solution.
fn solve_pentadiagonal(d: &mut [f64], e: &mut [f64], f: &mut [f64], b: &mut [f64]) {
    let m = d.len();
    // Factorise: A = L D Lᵀ with L unit lower triangular of bandwidth 2; e, f become L's
    // sub-diagonals (l1, l2) and d the pivots.
    for i in 0..m {
        if i >= 2 {
            // l2[i-2] = A[i][i-2] / d[i-2]
            f[i - 2] /= d[i - 2];
        }
        if i >= 1 {
            let mut s = e[i - 1];
            if i >= 2 {
                s -= f[i - 2] * e[i - 2] * d[i - 2];
            }
            // l1[i-1] = (A[i][i-1] − l2[i-2] l1[i-2] d[i-2]) / d[i-1]
            e[i - 1] = s / d[i - 1];
        }
        let mut piv = d[i];
        if i >= 1 {
            piv -= e[i - 1] * e[i - 1] * d[i - 1];
        }
        if i >= 2 {
            piv -= f[i - 2] * f[i - 2] * d[i - 2];
        }
        d[i] = piv;
    }
    // Forward: L z = b.
    for i in 0..m {
        if i >= 1 {
            b[i] -= e[i - 1] * b[i - 1];
        }
        if i >= 2 {
            b[i] -= f[i - 2] * b[i - 2];
        }
    }
    for i in 0..m {
        b[i] /= d[i];
    }
    // Back: Lᵀ x = z.
    for i in (0..m).rev() {
        if i + 1 < m {
            b[i] -= e[i] * b[i + 1];
        }
        if i + 2 < m {
            b[i] -= f[i] * b[i + 2];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn p_one_interpolates_and_p_zero_fits_a_line() {
        let x: Vec<f64> = (0..20).map(|i| i as f64).collect();
        let y: Vec<f64> = x.iter().map(|v| (v * 0.7).sin() * 3.0 + v).collect();
        assert_eq!(smooth(&x, &y, 1.0), y);
        // p → 0: the least-squares straight line.
        let f = smooth(&x, &y, 1e-12);
        let n = x.len() as f64;
        let (sx, sy) = (x.iter().sum::<f64>(), y.iter().sum::<f64>());
        let sxy: f64 = x.iter().zip(&y).map(|(a, b)| a * b).sum();
        let sxx: f64 = x.iter().map(|a| a * a).sum();
        let slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
        let icpt = (sy - slope * sx) / n;
        for (xi, fi) in x.iter().zip(&f) {
            assert!(
                (fi - (icpt + slope * xi)).abs() < 1e-5,
                "{fi} vs {}",
                icpt + slope * xi
            );
        }
    }
}

#[cfg(test)]
mod oracle {
    //! Agreement with the `csaps` crate (a test dependency only).
    use super::smooth;
    use ndarray::Array1;

    fn reference(x: &[f64], y: &[f64], p: f64) -> Vec<f64> {
        let xs = Array1::from(x.to_vec());
        let ys = Array1::from(y.to_vec());
        let s = csaps::CubicSmoothingSpline::new(&xs, &ys)
            .with_smooth(p)
            .make()
            .expect("csaps spline");
        s.evaluate(&xs).expect("csaps evaluate").to_vec()
    }

    #[test]
    fn agrees_with_csaps_on_sonar_like_swaths() {
        // A decaying, speckled swath of 600 valid bins (x = bin index, as the normaliser uses).
        let mut r = crate::rng::Rng::new(9);
        let x: Vec<f64> = (400..1000).map(|i| i as f64).collect();
        let y: Vec<f64> = x
            .iter()
            .map(|&i| 3000.0 * (-(i - 400.0) / 500.0).exp() * r.rayleigh() + 50.0)
            .collect();
        for p in [6.0e-6, 1e-3, 0.5, 0.99] {
            let ours = smooth(&x, &y, p);
            let theirs = reference(&x, &y, p);
            let worst = ours
                .iter()
                .zip(&theirs)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let scale = theirs.iter().map(|v| v.abs()).fold(0.0, f64::max);
            assert!(
                worst <= 1e-9 * scale.max(1.0),
                "p = {p}: differs by {worst}"
            );
        }
    }

    #[test]
    fn evaluates_between_the_knots_as_csaps_does() {
        // Knots with gaps (bins left out, as the robust normaliser leaves shadows out), the
        // spline evaluated at every bin inside the knots' span.
        let mut r = crate::rng::Rng::new(4);
        let x: Vec<f64> = (0..400)
            .filter(|i| !(120..190).contains(i) && i % 7 != 3)
            .map(|i| i as f64)
            .collect();
        let y: Vec<f64> = x
            .iter()
            .map(|&i| 500.0 + 300.0 * (i / 60.0).sin() * r.rayleigh())
            .collect();
        let all: Vec<f64> = (0..400).map(|i| i as f64).collect();
        for p in [6.0e-6, 1e-2, 1.0] {
            let s = super::fit(&x, &y, p);
            let mut hint = 0;
            let ours: Vec<f64> = all.iter().map(|&q| s.eval(q, &mut hint)).collect();
            let xs = Array1::from(x.clone());
            let ys = Array1::from(y.clone());
            let spline = csaps::CubicSmoothingSpline::new(&xs, &ys)
                .with_smooth(p)
                .make()
                .expect("csaps spline");
            let theirs = spline
                .evaluate(&Array1::from(all.clone()))
                .expect("evaluate");
            for (q, (a, b)) in all.iter().zip(ours.iter().zip(theirs.iter())) {
                assert!(
                    (a - b).abs() < 1e-7 * b.abs().max(1.0),
                    "p {p}, x {q}: {a} vs {b}"
                );
            }
        }
    }
}

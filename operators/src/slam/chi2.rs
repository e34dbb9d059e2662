//! The χ² distribution's quantiles, for the gates of data association (individual and joint
//! compatibility) and the NEES bounds of a consistency test.
//!
//! P(k/2, x/2), the regularised lower incomplete gamma function, by its series for
//! x < a + 1 and by Lentz's continued fraction otherwise (Numerical Recipes §6.2); the quantile
//! by bisection on it, to 1e-10 relative.

/// ln Γ(a), a > 0 (Lanczos, g = 7, nine coefficients: 1e-15 relative).
fn ln_gamma(a: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if a < 0.5 {
        // Reflection: Γ(a) Γ(1 − a) = π / sin(π a).
        return (std::f64::consts::PI / (std::f64::consts::PI * a).sin()).ln() - ln_gamma(1.0 - a);
    }
    let a = a - 1.0;
    let mut x = G[0];
    for (k, g) in G.iter().enumerate().skip(1) {
        x += g / (a + k as f64);
    }
    let t = a + 7.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (a + 0.5) * t.ln() - t + x.ln()
}

/// P(a, x) = γ(a, x) / Γ(a), a > 0, x ≥ 0.
pub fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let log_front = -x + a * x.ln() - ln_gamma(a);
    if x < a + 1.0 {
        // Series: γ(a, x) = e^−x x^a Σ x^n / (a (a+1) … (a+n)).
        let (mut term, mut sum, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..1000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (sum.ln() + log_front).exp().min(1.0)
    } else {
        // Continued fraction for Γ(a, x), modified Lentz.
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (1.0 - (h.ln() + log_front).exp()).max(0.0)
    }
}

/// The χ² cumulative distribution with `dof` degrees of freedom at `x`.
pub fn cdf(x: f64, dof: usize) -> f64 {
    gamma_p(dof as f64 / 2.0, x / 2.0)
}

/// The `p` quantile of χ² with `dof` degrees of freedom (`p` in (0, 1), `dof` ≥ 1): the x
/// with P(χ² ≤ x) = p.
pub fn quantile(p: f64, dof: usize) -> f64 {
    let p = p.clamp(1e-12, 1.0 - 1e-12);
    let k = dof.max(1) as f64;
    let (mut lo, mut hi) = (0.0, k + 10.0 * (2.0 * k).sqrt() + 50.0);
    while cdf(hi, dof) < p {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if cdf(mid, dof) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-10 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_match_the_tables() {
        // Standard tables (e.g. NIST/SEMATECH e-Handbook, 1.3.6.7.4), to their 3 decimals.
        for (p, dof, x) in [
            (0.95, 1, 3.841),
            (0.95, 2, 5.991),
            (0.99, 2, 9.210),
            (0.95, 3, 7.815),
            (0.95, 10, 18.307),
            (0.99, 20, 37.566),
            (0.025, 2, 0.0506),
            (0.975, 2, 7.378),
            (0.05, 20, 10.851),
        ] {
            let q = quantile(p, dof);
            assert!(
                (q - x).abs() < 6e-4 * x.max(1.0),
                "χ²({dof}) at {p}: {q} vs {x}"
            );
        }
    }

    #[test]
    fn the_cdf_of_two_degrees_is_one_minus_an_exponential() {
        for x in [0.1, 1.0, 3.0, 10.0, 40.0] {
            let exact = 1.0 - (-x / 2.0f64).exp();
            assert!((cdf(x, 2) - exact).abs() < 1e-12, "{x}");
        }
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-12);
    }
}

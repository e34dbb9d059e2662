//! The median wall-clock time of `n` calls, for the ratios the benches print after criterion's
//! own report.

use std::time::Instant;

pub fn median_time(mut f: impl FnMut(), n: usize) -> f64 {
    let mut t: Vec<f64> = (0..n)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[n / 2]
}

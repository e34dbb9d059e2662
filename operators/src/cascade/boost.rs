//! Discrete AdaBoost with decision stumps, as Viola and Jones train each layer of their
//! cascade (the cascade paper's [4], Table 1 there): weights start at 1/2m for the m negatives
//! and 1/2l for the l positives, every round picks the stump of least weighted error ε,
//! weights of the samples it classifies right are multiplied by β = ε/(1 − ε), and the stump
//! votes with α = ln(1/β). A layer accepts when the sum of its votes reaches its threshold,
//! which training lowers from ½ Σ α until the layer keeps its detection target.

use super::features::{Feature, Window};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// A weak classifier: one feature against a threshold.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stump {
    pub feature: Feature,
    pub threshold: f32,
    /// True: votes "object" when the value is at or above the threshold; false: below it.
    pub above: bool,
    pub alpha: f64,
}

impl Stump {
    #[inline]
    pub fn votes(&self, v: f32) -> bool {
        (v >= self.threshold) == self.above
    }
}

/// One layer of the cascade: a boosted strong classifier.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stage {
    pub stumps: Vec<Stump>,
    /// The window passes when its score reaches this.
    pub threshold: f64,
}

impl Stage {
    pub fn score(&self, w: &Window) -> f64 {
        self.stumps
            .iter()
            .filter(|s| s.votes(w.value(&s.feature)))
            .map(|s| s.alpha)
            .sum()
    }
}

/// Feature values of every training sample, feature-major, with each feature's samples in
/// ascending order of value (sorted once per layer: weights change between rounds, values
/// do not).
pub struct Matrix {
    pub samples: usize,
    values: Vec<f32>,
    order: Vec<u32>,
}

impl Matrix {
    /// `value(f, s)` is feature `f` of sample `s`; computed and sorted on every core.
    pub fn build(
        features: usize,
        samples: usize,
        value: impl Fn(usize, usize) -> f32 + Sync,
    ) -> Matrix {
        let mut values = vec![0.0f32; features * samples];
        let mut order = vec![0u32; features * samples];
        values
            .par_chunks_mut(samples.max(1))
            .zip(order.par_chunks_mut(samples.max(1)))
            .enumerate()
            .for_each(|(f, (vals, ord))| {
                for (s, v) in vals.iter_mut().enumerate() {
                    *v = value(f, s);
                }
                for (s, o) in ord.iter_mut().enumerate() {
                    *o = s as u32;
                }
                ord.sort_by(|&a, &b| vals[a as usize].total_cmp(&vals[b as usize]));
            });
        Matrix {
            samples,
            values,
            order,
        }
    }

    pub fn features(&self) -> usize {
        self.values.len().checked_div(self.samples).unwrap_or(0)
    }

    pub fn value(&self, f: usize, s: usize) -> f32 {
        self.values[f * self.samples + s]
    }
}

/// The best stump of a round: (feature index, threshold, above, weighted error). Ties go to
/// the lowest feature index, so the choice does not depend on the thread count.
pub fn best_stump(m: &Matrix, positive: &[bool], weights: &[f64]) -> (usize, f32, bool, f64) {
    let (tp, tn) =
        positive.iter().zip(weights).fold(
            (0.0, 0.0),
            |(p, n), (&y, &w)| if y { (p + w, n) } else { (p, n + w) },
        );
    let n = m.samples;
    (0..m.features())
        .into_par_iter()
        .map(|f| {
            let vals = &m.values[f * n..(f + 1) * n];
            let ord = &m.order[f * n..(f + 1) * n];
            // Split before sorted position i: below it (sp, sn) of the weights.
            let (mut sp, mut sn) = (0.0, 0.0);
            let mut best = (f32::NEG_INFINITY, true, f64::INFINITY);
            for i in 0..=n {
                let splittable =
                    i == 0 || i == n || vals[ord[i] as usize] > vals[ord[i - 1] as usize];
                if splittable {
                    let thr = match i {
                        0 => f32::NEG_INFINITY,
                        _ if i == n => f32::INFINITY,
                        _ => 0.5 * (vals[ord[i - 1] as usize] + vals[ord[i] as usize]),
                    };
                    // "Object at or above": positives below and negatives above are wrong.
                    let up = sp + (tn - sn);
                    let down = sn + (tp - sp);
                    if up < best.2 {
                        best = (thr, true, up);
                    }
                    if down < best.2 {
                        best = (thr, false, down);
                    }
                }
                if i < n {
                    let s = ord[i] as usize;
                    if positive[s] {
                        sp += weights[s];
                    } else {
                        sn += weights[s];
                    }
                }
            }
            (f, best.0, best.1, best.2)
        })
        .reduce(
            || (usize::MAX, 0.0, true, f64::INFINITY),
            |a, b| {
                if b.3 < a.3 || (b.3 == a.3 && b.0 < a.0) {
                    b
                } else {
                    a
                }
            },
        )
}

/// The AdaBoost state of one layer being trained.
pub struct Booster {
    pub weights: Vec<f64>,
}

impl Booster {
    /// Viola-Jones's initial weights: 1/2l per positive, 1/2m per negative.
    pub fn new(positive: &[bool]) -> Booster {
        let l = positive.iter().filter(|&&p| p).count().max(1) as f64;
        let m = positive.iter().filter(|&&p| !p).count().max(1) as f64;
        Booster {
            weights: positive
                .iter()
                .map(|&p| if p { 0.5 / l } else { 0.5 / m })
                .collect(),
        }
    }

    /// One round: normalise, choose the stump, reweight. Returns the stump (its feature's
    /// index into the matrix in place of the feature) and its weighted error.
    pub fn round(&mut self, m: &Matrix, positive: &[bool]) -> (usize, f32, bool, f64, f64) {
        let total: f64 = self.weights.iter().sum();
        for w in &mut self.weights {
            *w /= total;
        }
        let (f, thr, above, err) = best_stump(m, positive, &self.weights);
        let eps = err.clamp(1e-10, 0.5 - 1e-10);
        let beta = eps / (1.0 - eps);
        for (s, w) in self.weights.iter_mut().enumerate() {
            let vote = (m.value(f, s) >= thr) == above;
            if vote == positive[s] {
                *w *= beta;
            }
        }
        (f, thr, above, err, (1.0 / beta).ln())
    }
}

/// The highest threshold that keeps at least `target` of the positive scores (the layer's
/// detection target); −∞ when there are none.
pub fn threshold_for(mut scores: Vec<f64>, target: f64) -> f64 {
    if scores.is_empty() {
        return f64::NEG_INFINITY;
    }
    scores.sort_by(|a, b| b.total_cmp(a));
    let keep = ((target * scores.len() as f64).ceil() as usize).clamp(1, scores.len());
    // A hair below the kept score, so rounding in a later sum does not drop it.
    scores[keep - 1] - 1e-9
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two features of 40 samples: feature 1 separates them (positives above 0.6), feature 0 is
    /// noise.
    #[test]
    fn adaboost_reaches_zero_training_error_on_a_separable_problem() {
        let mut rng = crate::rng::Rng::new(5);
        let x: Vec<[f32; 2]> = (0..40)
            .map(|i| {
                let pos = i % 2 == 0;
                let v = if pos {
                    rng.range(0.7, 1.0)
                } else {
                    rng.range(0.0, 0.5)
                };
                [rng.uniform() as f32, v as f32]
            })
            .collect();
        let y: Vec<bool> = (0..40).map(|i| i % 2 == 0).collect();
        let m = Matrix::build(2, 40, |f, s| x[s][f]);
        let mut b = Booster::new(&y);
        let (f, thr, above, err, alpha) = b.round(&m, &y);
        assert_eq!((f, above), (1, true));
        assert!(err < 1e-12, "{err}");
        assert!(thr > 0.5 && thr < 0.7, "{thr}");
        assert!(alpha > 10.0);
        for (s, &label) in y.iter().enumerate() {
            assert_eq!((m.value(f, s) >= thr) == above, label);
        }
    }

    /// An XOR-like problem no single stump solves; boosting three rounds on two features does.
    #[test]
    fn boosting_combines_stumps() {
        // Positives: x0 > 0.5 and x1 > 0.5 (an AND, which a weighted vote of two stumps gives).
        let pts: Vec<[f32; 2]> = (0..100)
            .map(|i| [(i % 10) as f32 / 10.0 + 0.05, (i / 10) as f32 / 10.0 + 0.05])
            .collect();
        let y: Vec<bool> = pts.iter().map(|p| p[0] > 0.5 && p[1] > 0.5).collect();
        let m = Matrix::build(2, 100, |f, s| pts[s][f]);
        let mut b = Booster::new(&y);
        let rounds: Vec<_> = (0..3).map(|_| b.round(&m, &y)).collect();
        let score = |s: usize| -> f64 {
            rounds
                .iter()
                .filter(|r| (m.value(r.0, s) >= r.1) == r.2)
                .map(|r| r.4)
                .sum()
        };
        let half: f64 = rounds.iter().map(|r| r.4).sum::<f64>() / 2.0;
        let wrong = (0..100).filter(|&s| (score(s) >= half) != y[s]).count();
        assert_eq!(wrong, 0);
    }

    #[test]
    fn a_stage_threshold_keeps_its_detection_target() {
        let scores: Vec<f64> = (0..1000).map(|i| i as f64 / 10.0).collect();
        let t = threshold_for(scores.clone(), 0.995);
        let kept = scores.iter().filter(|&&s| s >= t).count();
        assert!(kept as f64 >= 995.0, "{kept}");
        assert!(
            kept <= 996,
            "the threshold is the highest that keeps the target: {kept}"
        );
        assert_eq!(threshold_for(vec![], 0.9), f64::NEG_INFINITY);
    }
}

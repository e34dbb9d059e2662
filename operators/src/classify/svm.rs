//! C-support vector classification after libsvm (Chang and Lin), the classifier of the
//! scanning-sonar papers (*Sonar-based FastSLAM in an Underwater Environment Using Walls as
//! Features*, Section IV; the pillar paper's three classes).
//!
//! - Dual of C-SVC: min ½αᵀQα − eᵀα subject to 0 ≤ αᵢ ≤ C and yᵀα = 0, with
//!   Qᵢⱼ = yᵢyⱼK(xᵢ, xⱼ).
//! - Solved by SMO with libsvm's second-order working set selection (Fan, Chen and Lin 2005,
//!   "WSS 3"), its update and clipping of the pair, its stopping rule (max violation below
//!   `eps`, default 1e-3) and its bias ρ (mean of yᵢ∇ᵢ over free αᵢ, else the middle of the
//!   feasible interval). libsvm's shrinking heuristic is not implemented: it changes the
//!   running time, not the solution (up to `eps`).
//! - Kernels with libsvm's conventions: linear xᵀy, polynomial (γxᵀy + coef0)^degree, RBF
//!   exp(−γ‖x − y‖²); γ defaults to 1 / number of features.
//! - More than two classes: one-vs-one, a binary machine per pair, the class with the most
//!   votes wins (ties to the class seen first in the training data, as libsvm).
//! - Features scaled like `svm-scale` to [−1, 1] from the training data's range, or as the
//!   pillar paper does (mean and 2σ per dimension, [`ScalingKind::MeanTwoSd`]); the scaling is
//!   saved in the model and applied at prediction.

use serde::{Deserialize, Serialize};

/// Kernel function and its parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Kernel {
    Linear,
    Polynomial { gamma: f64, coef0: f64, degree: u32 },
    Rbf { gamma: f64 },
}

impl Kernel {
    pub fn eval(&self, a: &[f64], b: &[f64]) -> f64 {
        match *self {
            Kernel::Linear => dot(a, b),
            Kernel::Polynomial {
                gamma,
                coef0,
                degree,
            } => (gamma * dot(a, b) + coef0).powi(degree as i32),
            Kernel::Rbf { gamma } => {
                let d2: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
                (-gamma * d2).exp()
            }
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Training parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrainParams {
    pub kernel: Kernel,
    /// The cost C.
    pub c: f64,
    /// Stopping tolerance of the solver (libsvm `-e`, default 1e-3).
    pub eps: f64,
    /// Iteration limit (libsvm stops at max(10⁷, 100·l) as well).
    pub max_iter: usize,
    pub scaling: ScalingKind,
}

impl TrainParams {
    pub fn new(kernel: Kernel, c: f64) -> Self {
        TrainParams {
            kernel,
            c,
            eps: 1e-3,
            max_iter: 10_000_000,
            scaling: ScalingKind::MinMax,
        }
    }
}

/// A two-class machine: f(x) = Σ coefᵢ K(svᵢ, x) − ρ, positive for the first class.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BinaryModel {
    /// Indices of the support vectors in the model's vector table.
    pub sv: Vec<usize>,
    /// yᵢαᵢ of each support vector.
    pub coef: Vec<f64>,
    pub rho: f64,
}

/// What the solver found for one binary problem, in the order of its input.
#[derive(Clone, Debug)]
pub struct Solution {
    pub alpha: Vec<f64>,
    pub rho: f64,
    pub iterations: usize,
}

/// Solves the C-SVC dual for points `x` with labels `y` (±1) by SMO (libsvm's `Solver`).
pub fn solve(x: &[&[f64]], y: &[f64], p: &TrainParams) -> Solution {
    let l = x.len();
    // The kernel matrix, once: these problems are small (hundreds of points).
    let k: Vec<f64> = (0..l * l)
        .map(|ij| p.kernel.eval(x[ij / l], x[ij % l]))
        .collect();
    let smo = Smo { k, y, l, c: p.c };
    let mut alpha = vec![0.0; l];
    let mut grad = vec![-1.0; l]; // ∇ = Qα − e at α = 0
    let max_iter = p.max_iter.min((100 * l).max(10_000_000));
    let mut iter = 0;
    while iter < max_iter {
        let Some((i, j, gap)) = smo.working_set(&alpha, &grad) else {
            break;
        };
        if gap < p.eps {
            break;
        }
        iter += 1;
        let (ai, aj) = (alpha[i], alpha[j]);
        smo.update_pair(&mut alpha, &grad, i, j);
        let (di, dj) = (alpha[i] - ai, alpha[j] - aj);
        for (t, g) in grad.iter_mut().enumerate() {
            *g += smo.q(t, i) * di + smo.q(t, j) * dj;
        }
    }
    Solution {
        rho: smo.rho(&alpha, &grad),
        alpha,
        iterations: iter,
    }
}

/// The SMO problem: the kernel matrix, the labels and the box [0, C].
struct Smo<'a> {
    k: Vec<f64>,
    y: &'a [f64],
    l: usize,
    c: f64,
}

/// Smallest curvature used where the kernel gives none.
const TAU: f64 = 1e-12;

impl Smo<'_> {
    fn q(&self, i: usize, j: usize) -> f64 {
        self.y[i] * self.y[j] * self.k[i * self.l + j]
    }
    fn upper(&self, a: f64) -> bool {
        a >= self.c
    }
    fn lower(a: f64) -> bool {
        a <= 0.0
    }

    /// Working set selection (WSS 3): i maximises the violation −yᵢ∇ᵢ over I_up, j the largest
    /// second-order decrease over I_low. Returns (i, j, the duality gap m − M).
    fn working_set(&self, alpha: &[f64], grad: &[f64]) -> Option<(usize, usize, f64)> {
        let (k, y, l) = (&self.k, self.y, self.l);
        let (mut gmax, mut gmax_i) = (f64::NEG_INFINITY, None);
        for t in 0..l {
            let in_up = if y[t] > 0.0 {
                !self.upper(alpha[t])
            } else {
                !Self::lower(alpha[t])
            };
            if in_up && -y[t] * grad[t] >= gmax {
                gmax = -y[t] * grad[t];
                gmax_i = Some(t);
            }
        }
        let i = gmax_i?;
        let (mut gmax2, mut obj_min, mut gmin_j) = (f64::NEG_INFINITY, f64::INFINITY, None);
        for t in 0..l {
            let in_low = if y[t] > 0.0 {
                !Self::lower(alpha[t])
            } else {
                !self.upper(alpha[t])
            };
            if !in_low {
                continue;
            }
            let yg = y[t] * grad[t];
            gmax2 = gmax2.max(yg);
            let grad_diff = gmax + yg;
            if grad_diff > 0.0 {
                let quad = k[i * l + i] + k[t * l + t] - 2.0 * k[i * l + t];
                let obj = -(grad_diff * grad_diff) / if quad > 0.0 { quad } else { TAU };
                if obj <= obj_min {
                    obj_min = obj;
                    gmin_j = Some(t);
                }
            }
        }
        Some((i, gmin_j?, gmax + gmax2))
    }

    /// The pair's analytic update with clipping to the box (libsvm's two cases).
    fn update_pair(&self, alpha: &mut [f64], grad: &[f64], i: usize, j: usize) {
        let (k, l, c) = (&self.k, self.l, self.c);
        if self.y[i] != self.y[j] {
            let quad = (k[i * l + i] + k[j * l + j] + 2.0 * self.q(i, j)).max(TAU);
            let delta = (-grad[i] - grad[j]) / quad;
            let diff = alpha[i] - alpha[j];
            alpha[i] += delta;
            alpha[j] += delta;
            if diff > 0.0 {
                if alpha[j] < 0.0 {
                    alpha[j] = 0.0;
                    alpha[i] = diff;
                }
            } else if alpha[i] < 0.0 {
                alpha[i] = 0.0;
                alpha[j] = -diff;
            }
            if diff > 0.0 {
                if alpha[i] > c {
                    alpha[i] = c;
                    alpha[j] = c - diff;
                }
            } else if alpha[j] > c {
                alpha[j] = c;
                alpha[i] = c + diff;
            }
        } else {
            let quad = (k[i * l + i] + k[j * l + j] - 2.0 * self.q(i, j)).max(TAU);
            let delta = (grad[i] - grad[j]) / quad;
            let sum = alpha[i] + alpha[j];
            alpha[i] -= delta;
            alpha[j] += delta;
            if sum > c {
                if alpha[i] > c {
                    alpha[i] = c;
                    alpha[j] = sum - c;
                }
            } else if alpha[j] < 0.0 {
                alpha[j] = 0.0;
                alpha[i] = sum;
            }
            if sum > c {
                if alpha[j] > c {
                    alpha[j] = c;
                    alpha[i] = sum - c;
                }
            } else if alpha[i] < 0.0 {
                alpha[i] = 0.0;
                alpha[j] = sum;
            }
        }
    }

    /// ρ: the mean of yᵢ∇ᵢ over free αᵢ, or the middle of the interval the bounds allow.
    fn rho(&self, alpha: &[f64], grad: &[f64]) -> f64 {
        let y = self.y;
        let (mut ub, mut lb, mut sum, mut free) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0);
        for t in 0..self.l {
            let yg = y[t] * grad[t];
            if self.upper(alpha[t]) {
                if y[t] < 0.0 {
                    ub = ub.min(yg);
                } else {
                    lb = lb.max(yg);
                }
            } else if Self::lower(alpha[t]) {
                if y[t] > 0.0 {
                    ub = ub.min(yg);
                } else {
                    lb = lb.max(yg);
                }
            } else {
                free += 1;
                sum += yg;
            }
        }
        if free > 0 {
            sum / free as f64
        } else {
            (ub + lb) / 2.0
        }
    }
}

/// How features are scaled before the kernel, fitted on the training data and saved in the
/// model.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum ScalingKind {
    /// svm-scale's [−1, 1] from the training range (the wall classifier).
    #[default]
    MinMax,
    /// The pillar paper's (Section V-A): the first `dims` features less their training mean
    /// and divided by twice their training standard deviation; the others as they are (the
    /// feature has normalised them already).
    MeanTwoSd { dims: usize },
}

/// The fitted scaling.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Scaling {
    /// svm-scale: each feature mapped from the training range [min, max] to [−1, 1]; a feature
    /// constant in training is mapped to 0.
    MinMax { min: Vec<f64>, max: Vec<f64> },
    /// (v − mean) / (2σ) for the features that have a mean; the rest unscaled.
    MeanTwoSd {
        mean: Vec<f64>,
        sd: Vec<f64>,
        dims: usize,
    },
}

impl Scaling {
    /// svm-scale's fit.
    pub fn fit(x: &[Vec<f64>]) -> Scaling {
        let d = x.first().map_or(0, Vec::len);
        let mut min = vec![f64::INFINITY; d];
        let mut max = vec![f64::NEG_INFINITY; d];
        for row in x {
            for (k, v) in row.iter().enumerate() {
                min[k] = min[k].min(*v);
                max[k] = max[k].max(*v);
            }
        }
        Scaling::MinMax { min, max }
    }

    /// The fit of `kind`.
    pub fn fit_kind(x: &[Vec<f64>], kind: ScalingKind) -> Scaling {
        let ScalingKind::MeanTwoSd { dims } = kind else {
            return Scaling::fit(x);
        };
        let d = x.first().map_or(0, Vec::len);
        let n = x.len().max(1) as f64;
        let mean: Vec<f64> = (0..d.min(dims))
            .map(|k| x.iter().map(|r| r[k]).sum::<f64>() / n)
            .collect();
        let sd: Vec<f64> = (0..mean.len())
            .map(|k| (x.iter().map(|r| (r[k] - mean[k]).powi(2)).sum::<f64>() / n).sqrt())
            .collect();
        Scaling::MeanTwoSd { mean, sd, dims: d }
    }

    /// Number of features the scaling takes.
    pub fn dims(&self) -> usize {
        match self {
            Scaling::MinMax { min, .. } => min.len(),
            Scaling::MeanTwoSd { dims, .. } => *dims,
        }
    }

    pub fn apply(&self, x: &[f64]) -> Vec<f64> {
        match self {
            Scaling::MinMax { min, max } => x
                .iter()
                .zip(min.iter().zip(max))
                .map(|(v, (lo, hi))| {
                    if hi > lo {
                        -1.0 + 2.0 * (v - lo) / (hi - lo)
                    } else {
                        0.0
                    }
                })
                .collect(),
            Scaling::MeanTwoSd { mean, sd, .. } => x
                .iter()
                .enumerate()
                .map(|(k, v)| match (mean.get(k), sd.get(k)) {
                    (Some(m), Some(s)) if *s > 0.0 => (v - m) / (2.0 * s),
                    (Some(_), Some(_)) => 0.0,
                    _ => *v,
                })
                .collect(),
        }
    }
}

/// A trained classifier: scaling, kernel, the support vectors, and one binary machine per
/// pair of classes (pairs (0,1), (0,2), ..., (1,2), ... in label order).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Model {
    /// Class labels in the order they first appear in the training data.
    pub labels: Vec<i32>,
    pub kernel: Kernel,
    pub c: f64,
    pub scaling: Scaling,
    /// Scaled support vectors shared by the machines.
    pub vectors: Vec<Vec<f64>>,
    pub machines: Vec<BinaryModel>,
}

/// Errors of training.
#[derive(Debug, Clone, PartialEq)]
pub enum SvmError {
    /// Fewer than two classes, no data, or rows of different lengths.
    BadData(String),
}

impl std::fmt::Display for SvmError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SvmError::BadData(m) => write!(f, "{m}"),
        }
    }
}

/// Trains on raw (unscaled) features `x` with integer labels.
pub fn train(x: &[Vec<f64>], labels: &[i32], p: &TrainParams) -> Result<Model, SvmError> {
    if x.is_empty() || x.len() != labels.len() {
        return Err(SvmError::BadData(format!(
            "{} feature rows for {} labels",
            x.len(),
            labels.len()
        )));
    }
    let d = x[0].len();
    if let Some(k) = x.iter().position(|r| r.len() != d) {
        return Err(SvmError::BadData(format!(
            "row {k} has {} features, row 0 has {d}",
            x[k].len()
        )));
    }
    let mut classes: Vec<i32> = Vec::new();
    for l in labels {
        if !classes.contains(l) {
            classes.push(*l);
        }
    }
    if classes.len() < 2 {
        return Err(SvmError::BadData(
            "training needs two classes or more".into(),
        ));
    }
    let scaling = Scaling::fit_kind(x, p.scaling);
    let xs: Vec<Vec<f64>> = x.iter().map(|r| scaling.apply(r)).collect();
    let mut used = vec![None::<usize>; xs.len()];
    let mut vectors = Vec::new();
    let mut machines = Vec::new();
    for a in 0..classes.len() {
        for b in a + 1..classes.len() {
            let idx: Vec<usize> = (0..xs.len())
                .filter(|&t| labels[t] == classes[a] || labels[t] == classes[b])
                .collect();
            let px: Vec<&[f64]> = idx.iter().map(|&t| xs[t].as_slice()).collect();
            let py: Vec<f64> = idx
                .iter()
                .map(|&t| if labels[t] == classes[a] { 1.0 } else { -1.0 })
                .collect();
            let sol = solve(&px, &py, p);
            let mut m = BinaryModel {
                sv: Vec::new(),
                coef: Vec::new(),
                rho: sol.rho,
            };
            for (k, &t) in idx.iter().enumerate() {
                if sol.alpha[k] > 0.0 {
                    let v = *used[t].get_or_insert_with(|| {
                        vectors.push(xs[t].clone());
                        vectors.len() - 1
                    });
                    m.sv.push(v);
                    m.coef.push(py[k] * sol.alpha[k]);
                }
            }
            machines.push(m);
        }
    }
    Ok(Model {
        labels: classes,
        kernel: p.kernel,
        c: p.c,
        scaling,
        vectors,
        machines,
    })
}

impl Model {
    /// Decision values of every pair for raw features `x`, in pair order.
    pub fn decision_values(&self, x: &[f64]) -> Vec<f64> {
        let xs = self.scaling.apply(x);
        let kv: Vec<f64> = self
            .vectors
            .iter()
            .map(|v| self.kernel.eval(v, &xs))
            .collect();
        self.machines
            .iter()
            .map(|m| {
                m.sv.iter()
                    .zip(&m.coef)
                    .map(|(&s, c)| c * kv[s])
                    .sum::<f64>()
                    - m.rho
            })
            .collect()
    }

    /// The predicted label of raw features `x` (one-vs-one vote).
    pub fn predict(&self, x: &[f64]) -> i32 {
        let dec = self.decision_values(x);
        let n = self.labels.len();
        let mut votes = vec![0u32; n];
        let mut k = 0;
        for a in 0..n {
            for b in a + 1..n {
                if dec[k] > 0.0 {
                    votes[a] += 1;
                } else {
                    votes[b] += 1;
                }
                k += 1;
            }
        }
        let mut best = 0;
        for (c, v) in votes.iter().enumerate() {
            if *v > votes[best] {
                best = c;
            }
        }
        self.labels[best]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    /// A separable set whose maximum-margin solution follows by hand: the support vectors are
    /// (2, 0) and (0, 0); w = (1, 0), so f(x) = x₁ − 1, ρ = 1, and w = α·(2,0) − α·(0,0) gives
    /// α = 0.5 for both (yᵀα = 0 holds). The other points lie beyond the margins.
    #[test]
    fn a_separable_toy_set_has_its_hand_computed_solution() {
        let x: Vec<&[f64]> = vec![&[2.0, 0.0], &[3.0, 1.0], &[0.0, 0.0], &[-1.0, 1.0]];
        let y = [1.0, 1.0, -1.0, -1.0];
        let sol = solve(&x, &y, &TrainParams::new(Kernel::Linear, 1000.0));
        let want = [0.5, 0.0, 0.5, 0.0];
        for (a, w) in sol.alpha.iter().zip(want) {
            assert!(close(*a, w, 1e-3), "{:?}", sol.alpha);
        }
        assert!(close(sol.rho, 1.0, 1e-3), "rho {}", sol.rho);
        // The decision value of each point: x₁ − 1.
        for (p, want) in x.iter().zip([1.0, 2.0, -1.0, -2.0]) {
            let f: f64 = x
                .iter()
                .zip(&sol.alpha)
                .zip(&y)
                .map(|((v, a), yy)| a * yy * Kernel::Linear.eval(v, p))
                .sum::<f64>()
                - sol.rho;
            assert!(close(f, want, 2e-3), "{p:?}: {f}");
        }
    }

    /// With C below the hard-margin α, the box binds: both support vectors sit at C.
    #[test]
    fn a_small_cost_puts_the_support_vectors_at_the_bound() {
        let x: Vec<&[f64]> = vec![&[2.0, 0.0], &[3.0, 1.0], &[0.0, 0.0], &[-1.0, 1.0]];
        let y = [1.0, 1.0, -1.0, -1.0];
        let sol = solve(&x, &y, &TrainParams::new(Kernel::Linear, 0.1));
        assert!(close(sol.alpha[0], 0.1, 1e-9) && close(sol.alpha[2], 0.1, 1e-9));
        let s: f64 = sol.alpha.iter().zip(&y).map(|(a, yy)| a * yy).sum();
        assert!(s.abs() < 1e-12, "yᵀα = {s}");
        assert!(sol.alpha.iter().all(|a| (0.0..=0.1).contains(a)));
    }

    #[test]
    fn rbf_separates_xor_and_the_kernel_follows_libsvm() {
        let x = vec![
            vec![0.0, 0.0],
            vec![1.0, 1.0],
            vec![0.0, 1.0],
            vec![1.0, 0.0],
        ];
        let labels = [1, 1, -1, -1];
        let m = train(
            &x,
            &labels,
            &TrainParams::new(Kernel::Rbf { gamma: 2.0 }, 100.0),
        )
        .unwrap();
        for (p, l) in x.iter().zip(labels) {
            assert_eq!(m.predict(p), l);
        }
        // exp(−γ‖a − b‖²) and (γ aᵀb + coef0)^d.
        let k = Kernel::Rbf { gamma: 0.5 }.eval(&[1.0, 2.0], &[2.0, 0.0]);
        assert!(close(k, (-0.5f64 * 5.0).exp(), 1e-15));
        let poly = Kernel::Polynomial {
            gamma: 0.5,
            coef0: 1.0,
            degree: 3,
        };
        assert!(close(poly.eval(&[1.0, 2.0], &[2.0, 0.0]), 8.0, 1e-12));
    }

    #[test]
    fn three_classes_vote_one_against_one() {
        // Three clusters; pairs (a,b), (a,c), (b,c) in order of first appearance.
        let mut x = Vec::new();
        let mut labels = Vec::new();
        for (k, (cx, cy)) in [(0.0, 0.0), (5.0, 0.0), (0.0, 5.0)].iter().enumerate() {
            for d in [(-0.5, 0.0), (0.5, 0.0), (0.0, -0.5), (0.0, 0.5)] {
                x.push(vec![cx + d.0, cy + d.1]);
                labels.push([7, 3, 5][k]);
            }
        }
        let m = train(&x, &labels, &TrainParams::new(Kernel::Linear, 10.0)).unwrap();
        assert_eq!(m.labels, [7, 3, 5]);
        assert_eq!(m.machines.len(), 3);
        assert_eq!(m.predict(&[0.2, 0.1]), 7);
        assert_eq!(m.predict(&[4.8, -0.3]), 3);
        assert_eq!(m.predict(&[0.1, 5.4]), 5);
    }

    #[test]
    fn scaling_maps_the_training_range_to_minus_one_one() {
        let s = Scaling::fit(&[vec![0.0, 5.0, 2.0], vec![10.0, 5.0, 4.0]]);
        assert_eq!(s.apply(&[0.0, 5.0, 2.0]), vec![-1.0, 0.0, -1.0]);
        assert_eq!(s.apply(&[10.0, 9.0, 3.0]), vec![1.0, 0.0, 0.0]);
        assert_eq!(s.apply(&[15.0, 5.0, 4.0]), vec![2.0, 0.0, 1.0]);
    }

    #[test]
    fn the_pillar_scaling_centres_the_intensities_and_leaves_the_distances() {
        let x = [vec![1.0, 0.5], vec![3.0, 1.0]];
        let s = Scaling::fit_kind(&x, ScalingKind::MeanTwoSd { dims: 1 });
        // Mean 2, σ 1: (v − 2) / 2; the second feature untouched.
        assert_eq!(s.apply(&[4.0, 0.25]), vec![1.0, 0.25]);
        assert_eq!(s.dims(), 2);
        let back: Scaling = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
        assert_eq!(back, s);
        let old: Scaling = serde_json::from_str(r#"{"min":[0.0],"max":[1.0]}"#).unwrap();
        assert_eq!(old, Scaling::fit(&[vec![0.0], vec![1.0]]));
    }

    #[test]
    fn training_refuses_bad_data() {
        let p = TrainParams::new(Kernel::Linear, 1.0);
        assert!(train(&[], &[], &p).is_err());
        assert!(train(&[vec![1.0], vec![2.0]], &[1, 1], &p).is_err());
        assert!(train(&[vec![1.0], vec![2.0, 3.0]], &[1, 2], &p).is_err());
    }

    #[test]
    fn a_model_survives_json() {
        let x = vec![vec![0.0], vec![1.0], vec![3.0], vec![4.0]];
        let m = train(
            &x,
            &[0, 0, 1, 1],
            &TrainParams::new(Kernel::Rbf { gamma: 0.5 }, 1.0),
        )
        .unwrap();
        let back: Model = serde_json::from_str(&serde_json::to_string(&m).unwrap()).unwrap();
        assert_eq!(back, m);
        assert_eq!(back.predict(&[0.5]), 0);
        assert_eq!(back.predict(&[3.5]), 1);
    }
}

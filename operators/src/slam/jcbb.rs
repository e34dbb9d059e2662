//! Data association by Joint Compatibility Branch and Bound (JCBB; J. Neira and J. D. Tardós,
//! "Data association in stochastic mapping using the joint compatibility test", IEEE Trans.
//! Robotics and Automation 17(6), 2001), the association the Selective Submap Joining SLAM of
//! the cascade paper (001) uses, and individual compatibility with nearest neighbours as the
//! baseline it is measured against.
//!
//! An observation z_i (dimension d, noise R_i) and a feature j (predicted observation h_j, its
//! Jacobian H_j with respect to the whole state, covariance P) are individually compatible when
//! the innovation's Mahalanobis distance
//!
//!   D²_ij = ν_ijᵀ S_ij⁻¹ ν_ij,   ν_ij = z_i − h_j,   S_ij = H_j P H_jᵀ + R_i
//!
//! is within χ²(d, α). A hypothesis H = {(i₁, j₁) … (i_k, j_k)} is jointly compatible when the
//! stacked innovation ν_H and its covariance C_H (blocks H_ja P H_jbᵀ, plus R_ia on the
//! diagonal) give ν_Hᵀ C_H⁻¹ ν_H ≤ χ²(d k, α): the pairings must be explained together by the
//! same state error, which is what tells two close features apart when the vehicle's own error
//! is large. JCBB searches the interpretation tree, observation by observation, for the jointly
//! compatible hypothesis with the most pairings, testing joint compatibility at every node (not
//! only at the leaves) and cutting branches that cannot pair as many observations as the best
//! found so far.
//!
//! Choices where the paper leaves room:
//! - Among hypotheses with as many pairings, the one of least joint NIS wins (the paper keeps
//!   the first found). The bound therefore keeps branches that can *equal* the best, so the
//!   answer is the exhaustive search's exactly (tested).
//! - A hypothesis is valid when each pair is individually compatible and each prefix, in
//!   observation order, is jointly compatible: the test the search applies at its nodes.
//!   The exhaustive search checks the same.

use super::chi2;
use nalgebra::{DMatrix, DVector};
use std::collections::HashMap;

/// An observation and the covariance of its noise.
#[derive(Clone, Debug)]
pub struct Observation {
    pub z: DVector<f64>,
    pub r: DMatrix<f64>,
}

/// A feature's predicted observation and its Jacobian with respect to the state (d × n).
#[derive(Clone, Debug)]
pub struct Prediction {
    pub h: DVector<f64>,
    pub jacobian: DMatrix<f64>,
}

/// One association problem: observations against the features' predictions, given the state's
/// covariance (n × n), with gates at `confidence` (0.95 is usual).
pub struct Problem<'a> {
    pub observations: &'a [Observation],
    pub predictions: &'a [Prediction],
    pub covariance: &'a DMatrix<f64>,
    pub confidence: f64,
}

/// What an association found.
#[derive(Clone, Debug, PartialEq)]
pub struct Association {
    /// For each observation, the feature it is paired with, or None (new or spurious).
    pub pairs: Vec<Option<usize>>,
    /// ν_Hᵀ C_H⁻¹ ν_H of the pairs (0 with none).
    pub joint_nis: f64,
    /// Interpretation-tree nodes visited (the search's cost).
    pub nodes: u64,
}

impl Association {
    pub fn pairings(&self) -> usize {
        self.pairs.iter().flatten().count()
    }
}

/// The search's working data: the individual tests, the cross-covariances H_j P H_lᵀ as they
/// are needed, and the gates by number of pairings.
struct Search<'a> {
    p: &'a Problem<'a>,
    d: usize,
    /// Per feature, the state columns its Jacobian touches and those columns of it: H_j is
    /// sparse (the vehicle's pose and one landmark), so H_j P H_lᵀ is taken over them alone.
    sparse: Vec<(Vec<usize>, DMatrix<f64>)>,
    cross: HashMap<(usize, usize), DMatrix<f64>>,
    /// Individually compatible pairs: `compatible[i][j]`, and their D².
    compatible: Vec<Vec<bool>>,
    nis: Vec<Vec<f64>>,
    /// χ²(d k, confidence) for k = 0 … m.
    gates: Vec<f64>,
    nodes: u64,
    best: (Vec<(usize, usize)>, f64),
}

impl<'a> Search<'a> {
    fn new(p: &'a Problem<'a>) -> Result<Search<'a>, String> {
        if !(p.confidence > 0.0 && p.confidence < 1.0) {
            return Err(format!("confidence {} is not in (0, 1)", p.confidence));
        }
        let n = p.covariance.nrows();
        if p.covariance.ncols() != n {
            return Err(format!("the covariance is {n} × {}", p.covariance.ncols()));
        }
        let d = (p.observations.first().map(|o| o.z.len()))
            .or(p.predictions.first().map(|f| f.h.len()))
            .unwrap_or(0);
        for (i, o) in p.observations.iter().enumerate() {
            if o.z.len() != d || o.r.shape() != (d, d) {
                return Err(format!(
                    "observation {i}: z of {} and R of {:?}, expected {d} and ({d}, {d})",
                    o.z.len(),
                    o.r.shape()
                ));
            }
        }
        for (j, f) in p.predictions.iter().enumerate() {
            if f.h.len() != d || f.jacobian.shape() != (d, n) {
                return Err(format!(
                    "feature {j}: h of {} and a Jacobian of {:?}, expected {d} and ({d}, {n})",
                    f.h.len(),
                    f.jacobian.shape()
                ));
            }
        }
        let sparse = (p.predictions.iter())
            .map(|f| {
                let cols: Vec<usize> = (0..n)
                    .filter(|&c| f.jacobian.column(c).iter().any(|v| *v != 0.0))
                    .collect();
                let h = f.jacobian.select_columns(cols.iter());
                (cols, h)
            })
            .collect();
        let m = p.observations.len();
        let gates = (0..=m)
            .map(|k| {
                if k == 0 {
                    0.0
                } else {
                    chi2::quantile(p.confidence, d * k)
                }
            })
            .collect();
        let mut s = Search {
            p,
            d,
            sparse,
            cross: HashMap::new(),
            compatible: vec![vec![false; p.predictions.len()]; m],
            nis: vec![vec![f64::INFINITY; p.predictions.len()]; m],
            gates,
            nodes: 0,
            best: (Vec::new(), 0.0),
        };
        for i in 0..m {
            for j in 0..p.predictions.len() {
                let nis = s.joint_nis(&[(i, j)]);
                s.nis[i][j] = nis;
                s.compatible[i][j] = nis <= s.gates[1];
            }
        }
        Ok(s)
    }

    /// H_j P H_lᵀ (d × d).
    fn cross(&mut self, j: usize, l: usize) -> DMatrix<f64> {
        if let Some(c) = self.cross.get(&(j, l)) {
            return c.clone();
        }
        let ((cj, hj), (cl, hl)) = (&self.sparse[j], &self.sparse[l]);
        let block = DMatrix::from_fn(cj.len(), cl.len(), |a, b| self.p.covariance[(cj[a], cl[b])]);
        let c = hj * block * hl.transpose();
        self.cross.insert((j, l), c.clone());
        c
    }

    /// ν_Hᵀ C_H⁻¹ ν_H of a hypothesis; infinite when C_H is not positive definite.
    fn joint_nis(&mut self, h: &[(usize, usize)]) -> f64 {
        let (d, k) = (self.d, h.len());
        if k == 0 {
            return 0.0;
        }
        let mut nu = DVector::zeros(d * k);
        let mut c = DMatrix::zeros(d * k, d * k);
        for (a, &(i, j)) in h.iter().enumerate() {
            let o = &self.p.observations[i];
            nu.rows_mut(a * d, d)
                .copy_from(&(&o.z - &self.p.predictions[j].h));
            for (b, &(_, l)) in h.iter().enumerate() {
                let mut block = self.cross(j, l);
                if a == b {
                    block += &o.r;
                }
                c.view_mut((a * d, b * d), (d, d)).copy_from(&block);
            }
        }
        match c.cholesky() {
            Some(ch) => nu.dot(&ch.solve(&nu)),
            None => f64::INFINITY,
        }
    }

    fn better(&self, h: &[(usize, usize)], nis: f64) -> bool {
        h.len() > self.best.0.len() || (h.len() == self.best.0.len() && nis < self.best.1)
    }

    /// The branch and bound below observation `i`, with hypothesis `h` (of joint NIS `nis`)
    /// and `used` features.
    fn branch(&mut self, i: usize, h: &mut Vec<(usize, usize)>, nis: f64, used: &mut [bool]) {
        self.nodes += 1;
        let m = self.p.observations.len();
        if i == m {
            if self.better(h, nis) {
                self.best = (h.clone(), nis);
            }
            return;
        }
        let remaining = m - i - 1;
        for j in 0..self.p.predictions.len() {
            // Bound: this branch cannot pair as many as the best.
            if !self.compatible[i][j] || used[j] || h.len() + 1 + remaining < self.best.0.len() {
                continue;
            }
            h.push((i, j));
            let joint = self.joint_nis(h);
            if joint <= self.gates[h.len()] {
                used[j] = true;
                self.branch(i + 1, h, joint, used);
                used[j] = false;
            }
            h.pop();
        }
        // The star node: observation i paired with nothing.
        if h.len() + remaining >= self.best.0.len() {
            self.branch(i + 1, h, nis, used);
        }
    }

    fn association(&self, pairs: &[(usize, usize)], nis: f64) -> Association {
        let mut out = vec![None; self.p.observations.len()];
        for &(i, j) in pairs {
            out[i] = Some(j);
        }
        Association {
            pairs: out,
            joint_nis: nis,
            nodes: self.nodes,
        }
    }
}

/// JCBB: the jointly compatible hypothesis with the most pairings (least joint NIS among
/// equals). Errors say which observation or feature has the wrong dimensions.
pub fn jcbb(p: &Problem) -> Result<Association, String> {
    let mut s = Search::new(p)?;
    let mut used = vec![false; p.predictions.len()];
    s.branch(0, &mut Vec::new(), 0.0, &mut used);
    let (pairs, nis) = s.best.clone();
    Ok(s.association(&pairs, nis))
}

/// Individual compatibility with nearest neighbours, the baseline: every individually
/// compatible pair by increasing D², each observation and feature taken once. Its joint NIS is
/// reported but not tested.
pub fn individual_compatibility(p: &Problem) -> Result<Association, String> {
    let mut s = Search::new(p)?;
    let mut candidates: Vec<(f64, usize, usize)> = Vec::new();
    for (i, row) in s.nis.iter().enumerate() {
        for (j, &nis) in row.iter().enumerate() {
            if s.compatible[i][j] {
                candidates.push((nis, i, j));
            }
        }
    }
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (mut obs_used, mut feat_used) = (
        vec![false; p.observations.len()],
        vec![false; p.predictions.len()],
    );
    let mut pairs = Vec::new();
    for (_, i, j) in candidates {
        if !obs_used[i] && !feat_used[j] {
            obs_used[i] = true;
            feat_used[j] = true;
            pairs.push((i, j));
        }
    }
    pairs.sort_unstable();
    s.nodes = (p.observations.len() * p.predictions.len()) as u64;
    let nis = s.joint_nis(&pairs);
    Ok(s.association(&pairs, nis))
}

/// Every node of the interpretation tree, no bound: the reference JCBB must equal (tests and
/// benches). Exponential: a few observations and features only.
pub fn exhaustive(p: &Problem) -> Result<Association, String> {
    fn walk(s: &mut Search, i: usize, h: &mut Vec<(usize, usize)>, valid: bool, used: &mut [bool]) {
        s.nodes += 1;
        let m = s.p.observations.len();
        if i == m {
            if valid {
                let nis = s.joint_nis(h);
                if s.better(h, nis) {
                    s.best = (h.clone(), nis);
                }
            }
            return;
        }
        for j in 0..s.p.predictions.len() {
            if used[j] {
                continue;
            }
            h.push((i, j));
            let ok = valid && s.compatible[i][j] && {
                let nis = s.joint_nis(h);
                nis <= s.gates[h.len()]
            };
            used[j] = true;
            walk(s, i + 1, h, ok, used);
            used[j] = false;
            h.pop();
        }
        walk(s, i + 1, h, valid, used);
    }
    let mut s = Search::new(p)?;
    let mut used = vec![false; p.predictions.len()];
    walk(&mut s, 0, &mut Vec::new(), true, &mut used);
    let (pairs, nis) = s.best.clone();
    Ok(s.association(&pairs, nis))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A 2-D world: the state is the vehicle's position then each feature's; feature j is
    /// predicted at f_j − p (Jacobian −I at the vehicle, I at the feature).
    fn world(
        p_var: f64,
        f_var: f64,
        features: &[[f64; 2]],
        vehicle: [f64; 2],
    ) -> (Vec<Prediction>, DMatrix<f64>) {
        let n = 2 + 2 * features.len();
        let mut cov = DMatrix::zeros(n, n);
        for k in 0..n {
            cov[(k, k)] = if k < 2 { p_var } else { f_var };
        }
        let preds = (features.iter().enumerate())
            .map(|(j, f)| {
                let mut jac = DMatrix::zeros(2, n);
                for a in 0..2 {
                    jac[(a, a)] = -1.0;
                    jac[(a, 2 + 2 * j + a)] = 1.0;
                }
                Prediction {
                    h: DVector::from_vec(vec![f[0] - vehicle[0], f[1] - vehicle[1]]),
                    jacobian: jac,
                }
            })
            .collect();
        (preds, cov)
    }

    fn obs(z: [f64; 2], var: f64) -> Observation {
        Observation {
            z: DVector::from_vec(z.to_vec()),
            r: DMatrix::identity(2, 2) * var,
        }
    }

    /// Two features 1 m apart, the vehicle's position uncertain by 0.5 m (σ) and really 0.6 m
    /// off: both observations are shifted by the same 0.6 m. The nearest neighbour pairs the
    /// first with the wrong feature (0.4 m away against 0.6 m) and then has nothing for the
    /// second; JCBB sees that one shift of the vehicle explains both pairings.
    #[test]
    fn joint_compatibility_resolves_what_nearest_neighbours_get_wrong() {
        let (preds, cov) = world(0.25, 0.001, &[[0.0, 0.0], [1.0, 0.0]], [0.0, 0.0]);
        let o = [obs([0.6, 0.0], 0.01), obs([1.6, 0.0], 0.01)];
        let p = Problem {
            observations: &o,
            predictions: &preds,
            covariance: &cov,
            confidence: 0.95,
        };
        let ic = individual_compatibility(&p).unwrap();
        assert_eq!(ic.pairs, vec![Some(1), None], "nearest neighbour: {ic:?}");
        let j = jcbb(&p).unwrap();
        assert_eq!(j.pairs, vec![Some(0), Some(1)], "JCBB: {j:?}");
        // ν = (0.6, 0.6) along x with C = [[0.261, 0.25], [0.25, 0.261]]: 2 · 0.36 / 0.511.
        assert!((j.joint_nis - 0.72 / 0.511).abs() < 1e-9, "{}", j.joint_nis);
        assert_eq!(exhaustive(&p).unwrap().pairs, j.pairs);
    }

    #[test]
    fn a_spurious_observation_stays_unpaired() {
        let (preds, cov) = world(0.04, 0.001, &[[0.0, 0.0], [5.0, 0.0]], [0.0, 0.0]);
        let o = [
            obs([0.1, 0.0], 0.01),
            obs([2.5, 2.0], 0.01),
            obs([5.1, 0.0], 0.01),
        ];
        let p = Problem {
            observations: &o,
            predictions: &preds,
            covariance: &cov,
            confidence: 0.95,
        };
        assert_eq!(jcbb(&p).unwrap().pairs, vec![Some(0), None, Some(1)]);
    }

    #[test]
    fn wrong_dimensions_are_named() {
        let (preds, cov) = world(0.04, 0.001, &[[0.0, 0.0]], [0.0, 0.0]);
        let o = [Observation {
            z: DVector::from_vec(vec![0.0, 0.0, 0.0]),
            r: DMatrix::identity(3, 3),
        }];
        let p = Problem {
            observations: &o,
            predictions: &preds,
            covariance: &cov,
            confidence: 0.95,
        };
        let e = jcbb(&p).unwrap_err();
        assert!(e.contains("feature 0"), "{e}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Random scenes: up to 5 features, up to 5 observations (some of features seen
        /// through a common vehicle error, some spurious). JCBB gives the exhaustive search's
        /// answer and visits fewer nodes.
        #[test]
        fn jcbb_equals_exhaustive_search_with_fewer_nodes(
            features in prop::collection::vec((-4.0f64..4.0, -4.0f64..4.0), 2..6),
            seen in prop::collection::vec((0usize..6, -0.1f64..0.1, -0.1f64..0.1), 1..6),
            offset in (-1.0f64..1.0, -1.0f64..1.0),
            p_var in 0.01f64..0.5,
        ) {
            let f: Vec<[f64; 2]> = features.iter().map(|&(x, y)| [x, y]).collect();
            let (preds, cov) = world(p_var, 0.01, &f, [0.0, 0.0]);
            let o: Vec<Observation> = (seen.iter())
                .map(|&(k, nx, ny)| match f.get(k) {
                    Some(ft) => obs([ft[0] - offset.0 + nx, ft[1] - offset.1 + ny], 0.01),
                    // An index past the features: a spurious detection.
                    None => obs([nx * 40.0, ny * 40.0], 0.01),
                })
                .collect();
            let p = Problem {
                observations: &o,
                predictions: &preds,
                covariance: &cov,
                confidence: 0.95,
            };
            let j = jcbb(&p).unwrap();
            let e = exhaustive(&p).unwrap();
            prop_assert_eq!(j.pairings(), e.pairings());
            prop_assert!((j.joint_nis - e.joint_nis).abs() <= 1e-9 * e.joint_nis.max(1.0));
            prop_assert_eq!(&j.pairs, &e.pairs);
            prop_assert!(j.nodes < e.nodes, "{} nodes against {}", j.nodes, e.nodes);
        }
    }
}

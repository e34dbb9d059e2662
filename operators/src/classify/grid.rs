//! Model selection after libsvm's tools: stratified k-fold cross-validation
//! (`svm_cross_validation`) and the grid search of `grid.py` over C and γ.
//!
//! `grid.py` searches log₂C from −5 to 15 and log₂γ from 3 to −15, both in steps of 2, with
//! 5 folds. Here the grid is walked in that order (C rising, γ falling) and the first setting
//! with the best accuracy wins; `grid.py` visits the same settings in another order and keeps a
//! later tie only for a smaller C at the same γ, so on ties the two may pick different, equally
//! accurate settings.

use super::svm::{train, Kernel, Model, ScalingKind, SvmError, TrainParams};
use crate::rng::Rng;
use serde::Serialize;

/// Which kernel to search, with the parameters that are not searched.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum KernelFamily {
    Linear,
    /// libsvm's defaults: degree 3, coef0 0.
    Polynomial {
        degree: u32,
        coef0: f64,
    },
    Rbf,
}

impl KernelFamily {
    fn with_gamma(self, gamma: f64) -> Kernel {
        match self {
            KernelFamily::Linear => Kernel::Linear,
            KernelFamily::Polynomial { degree, coef0 } => Kernel::Polynomial {
                gamma,
                coef0,
                degree,
            },
            KernelFamily::Rbf => Kernel::Rbf { gamma },
        }
    }
}

/// The search: exponents of 2 for C and γ, folds, and the seed of the fold assignment.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    pub log2_c: Vec<f64>,
    pub log2_gamma: Vec<f64>,
    pub folds: usize,
    pub seed: u64,
    pub scaling: ScalingKind,
}

impl Default for Grid {
    /// `grid.py`'s defaults.
    fn default() -> Self {
        Grid {
            log2_c: (0..=10).map(|k| -5.0 + 2.0 * k as f64).collect(),
            log2_gamma: (0..=9).map(|k| 3.0 - 2.0 * k as f64).collect(),
            folds: 5,
            seed: 1,
            scaling: ScalingKind::MinMax,
        }
    }
}

/// One grid point and its cross-validation accuracy.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GridPoint {
    pub c: f64,
    /// None for the linear kernel.
    pub gamma: Option<f64>,
    pub accuracy: f64,
}

/// Fold of each sample: each class is shuffled and dealt to the folds in turn, so every fold
/// holds about the same share of every class (libsvm stratifies the same way).
pub fn stratified_folds(labels: &[i32], folds: usize, seed: u64) -> Vec<usize> {
    let mut rng = Rng::new(seed);
    let mut fold = vec![0; labels.len()];
    let mut classes: Vec<i32> = Vec::new();
    for l in labels {
        if !classes.contains(l) {
            classes.push(*l);
        }
    }
    let mut next = 0;
    for c in classes {
        let mut idx: Vec<usize> = (0..labels.len()).filter(|&i| labels[i] == c).collect();
        // Fisher-Yates.
        for i in (1..idx.len()).rev() {
            let j = (rng.next_u64() % (i as u64 + 1)) as usize;
            idx.swap(i, j);
        }
        for i in idx {
            fold[i] = next % folds;
            next += 1;
        }
    }
    fold
}

/// Accuracy of k-fold cross-validation: train on all folds but one, predict that one.
pub fn cross_validate(
    x: &[Vec<f64>],
    labels: &[i32],
    p: &TrainParams,
    folds: usize,
    seed: u64,
) -> Result<f64, SvmError> {
    if folds < 2 || folds > x.len() {
        return Err(SvmError::BadData(format!(
            "{folds} folds for {} samples",
            x.len()
        )));
    }
    let fold = stratified_folds(labels, folds, seed);
    let mut correct = 0;
    for f in 0..folds {
        let (mut tx, mut tl) = (Vec::new(), Vec::new());
        for i in (0..x.len()).filter(|&i| fold[i] != f) {
            tx.push(x[i].clone());
            tl.push(labels[i]);
        }
        let model = train(&tx, &tl, p)?;
        correct += (0..x.len())
            .filter(|&i| fold[i] == f && model.predict(&x[i]) == labels[i])
            .count();
    }
    Ok(correct as f64 / x.len() as f64)
}

/// Searches the grid; returns every point tried and the model trained on all the data with
/// the best one.
pub fn grid_search(
    x: &[Vec<f64>],
    labels: &[i32],
    family: KernelFamily,
    grid: &Grid,
) -> Result<(Vec<GridPoint>, Model), SvmError> {
    let gammas: Vec<Option<f64>> = match family {
        KernelFamily::Linear => vec![None],
        _ => grid.log2_gamma.iter().map(|g| Some(g.exp2())).collect(),
    };
    let mut tried = Vec::new();
    let mut best: Option<GridPoint> = None;
    for &lc in &grid.log2_c {
        for &g in &gammas {
            let c = lc.exp2();
            let mut p = TrainParams::new(family.with_gamma(g.unwrap_or(1.0)), c);
            p.scaling = grid.scaling;
            let accuracy = cross_validate(x, labels, &p, grid.folds, grid.seed)?;
            let point = GridPoint {
                c,
                gamma: g,
                accuracy,
            };
            if best.as_ref().is_none_or(|b| accuracy > b.accuracy) {
                best = Some(point.clone());
            }
            tried.push(point);
        }
    }
    let best = best.ok_or_else(|| SvmError::BadData("an empty grid".into()))?;
    let mut p = TrainParams::new(family.with_gamma(best.gamma.unwrap_or(1.0)), best.c);
    p.scaling = grid.scaling;
    Ok((tried, train(x, labels, &p)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rings(n: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<i32>) {
        // Two concentric rings: not linearly separable, easy for an RBF kernel.
        let mut rng = Rng::new(seed);
        let mut x = Vec::new();
        let mut y = Vec::new();
        for k in 0..n {
            let label = (k % 2) as i32;
            let r = if label == 0 { 1.0 } else { 3.0 } + rng.range(-0.3, 0.3);
            let t = rng.range(0.0, std::f64::consts::TAU);
            x.push(vec![r * t.cos(), r * t.sin()]);
            y.push(label);
        }
        (x, y)
    }

    #[test]
    fn folds_are_stratified_and_deterministic() {
        let labels: Vec<i32> = (0..50).map(|k| if k < 40 { 0 } else { 1 }).collect();
        let f = stratified_folds(&labels, 5, 7);
        assert_eq!(f, stratified_folds(&labels, 5, 7));
        for fold in 0..5 {
            let ones = (0..50).filter(|&i| f[i] == fold && labels[i] == 1).count();
            let all = f.iter().filter(|&&g| g == fold).count();
            assert_eq!(all, 10, "fold {fold}");
            assert_eq!(ones, 2, "fold {fold}");
        }
    }

    #[test]
    fn the_grid_finds_an_rbf_that_separates_rings_and_linear_cannot() {
        let (x, y) = rings(120, 3);
        let grid = Grid {
            log2_c: vec![-1.0, 3.0, 7.0],
            log2_gamma: vec![-7.0, -3.0, 1.0],
            ..Grid::default()
        };
        let (tried, model) = grid_search(&x, &y, KernelFamily::Rbf, &grid).unwrap();
        assert_eq!(tried.len(), 9);
        let best = tried.iter().map(|p| p.accuracy).fold(0.0, f64::max);
        assert!(best > 0.95, "{tried:?}");
        let (tx, ty) = rings(200, 99);
        let held_out = tx
            .iter()
            .zip(&ty)
            .filter(|(p, l)| model.predict(p) == **l)
            .count() as f64
            / 200.0;
        assert!(held_out > 0.95, "held-out accuracy {held_out}");
        let (linear, _) = grid_search(&x, &y, KernelFamily::Linear, &grid).unwrap();
        assert!(linear.iter().all(|p| p.accuracy < 0.75), "{linear:?}");
    }

    #[test]
    fn the_default_grid_is_grid_py() {
        let g = Grid::default();
        assert_eq!(g.log2_c.first(), Some(&-5.0));
        assert_eq!(g.log2_c.last(), Some(&15.0));
        assert_eq!(g.log2_gamma.first(), Some(&3.0));
        assert_eq!(g.log2_gamma.last(), Some(&-15.0));
        assert_eq!((g.log2_c.len(), g.log2_gamma.len(), g.folds), (11, 10, 5));
    }
}

/// Reads labelled samples from CSV: one sample per line, `label,feature1,feature2,...`; a first
/// line that does not start with a number is a header; `#` starts a comment line.
pub fn read_samples_csv(text: &str, file: &str) -> Result<(Vec<Vec<f64>>, Vec<i32>), String> {
    let mut x = Vec::new();
    let mut y = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut fields = line.split(',').map(str::trim);
        let first = fields.next().unwrap_or("");
        let Ok(label) = first.parse::<i32>() else {
            if n == 0 {
                continue; // header
            }
            return Err(format!(
                "{file}:{}: the label `{first}` is not an integer",
                n + 1
            ));
        };
        let row: Result<Vec<f64>, String> = fields
            .enumerate()
            .map(|(k, f)| {
                f.parse::<f64>().map_err(|_| {
                    format!("{file}:{}: feature {} `{f}` is not a number", n + 1, k + 1)
                })
            })
            .collect();
        let row = row?;
        if let Some(first_row) = x.first().map(Vec::len) {
            if row.len() != first_row {
                return Err(format!(
                    "{file}:{}: {} features, the first sample has {first_row}",
                    n + 1,
                    row.len()
                ));
            }
        }
        x.push(row);
        y.push(label);
    }
    if x.is_empty() {
        return Err(format!("{file}: no samples"));
    }
    Ok((x, y))
}

#[cfg(test)]
mod csv_tests {
    use super::read_samples_csv;

    #[test]
    fn samples_are_read_and_bad_lines_are_named() {
        let (x, y) =
            read_samples_csv("label,a,b\n1,0.5,2\n# note\n-1, 3 ,4e-1\n", "s.csv").unwrap();
        assert_eq!(y, [1, -1]);
        assert_eq!(x, [vec![0.5, 2.0], vec![3.0, 0.4]]);
        let e = read_samples_csv("1,2,3\n1,x,3\n", "s.csv").unwrap_err();
        assert_eq!(e, "s.csv:2: feature 1 `x` is not a number");
        let e = read_samples_csv("1,2,3\n1,2\n", "s.csv").unwrap_err();
        assert_eq!(e, "s.csv:2: 1 features, the first sample has 2");
        assert!(read_samples_csv("a,b\n", "s.csv").is_err());
    }
}

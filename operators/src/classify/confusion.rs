//! The confusion matrix of a classifier and the per-class measures of *Underwater feature
//! extraction and pillar mapping*, eqs. 43-45: precision TP/(TP+FP), recall TP/(TP+FN) and
//! accuracy (TP+TN)/(TP+TN+FP+FN), one class against the rest.
//!
//! The paper's Table III does not follow from its own Table II in most rows: for the RBF
//! kernel's pillars Table II gives TP 84, FP 9 + 4 = 13 and FN 35 + 1 = 36, so precision 0.87
//! and recall 0.70, where Table III prints precision 0.7 and recall 0.87: the two columns are
//! swapped (the "Nothing" row likewise). Ours are computed from the matrix, rows the truth and
//! columns the prediction, as Table II is laid out.

use serde::Serialize;
use std::fmt::Write as _;

/// Counts of (true label, predicted label).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Confusion {
    pub labels: Vec<i32>,
    /// counts[t][p]: samples of the t-th label predicted as the p-th.
    pub counts: Vec<Vec<u64>>,
}

/// One class's measures.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClassMeasures {
    pub label: i32,
    pub precision: f64,
    pub recall: f64,
    pub accuracy: f64,
}

impl Confusion {
    pub fn new(labels: &[i32]) -> Confusion {
        Confusion {
            labels: labels.to_vec(),
            counts: vec![vec![0; labels.len()]; labels.len()],
        }
    }

    /// Counts one sample; a label outside the list is added to it.
    pub fn add(&mut self, truth: i32, predicted: i32) {
        let t = self.index(truth);
        let p = self.index(predicted);
        self.counts[t][p] += 1;
    }

    fn index(&mut self, label: i32) -> usize {
        if let Some(i) = self.labels.iter().position(|&l| l == label) {
            return i;
        }
        self.labels.push(label);
        for row in &mut self.counts {
            row.push(0);
        }
        self.counts.push(vec![0; self.labels.len()]);
        self.labels.len() - 1
    }

    pub fn total(&self) -> u64 {
        self.counts.iter().flatten().sum()
    }

    /// Eqs. 43-45 for each class (a ratio with nothing to count is NaN).
    pub fn measures(&self) -> Vec<ClassMeasures> {
        let n = self.total() as f64;
        (0..self.labels.len())
            .map(|k| {
                let tp = self.counts[k][k] as f64;
                let fn_: f64 = self.counts[k].iter().sum::<u64>() as f64 - tp;
                let fp: f64 = self.counts.iter().map(|r| r[k]).sum::<u64>() as f64 - tp;
                let tn = n - tp - fn_ - fp;
                ClassMeasures {
                    label: self.labels[k],
                    precision: tp / (tp + fp),
                    recall: tp / (tp + fn_),
                    accuracy: (tp + tn) / n,
                }
            })
            .collect()
    }

    /// Overall accuracy: the share on the diagonal.
    pub fn accuracy(&self) -> f64 {
        let right: u64 = (0..self.labels.len()).map(|k| self.counts[k][k]).sum();
        right as f64 / self.total() as f64
    }

    /// Tables II and III as Markdown, with the class names given.
    pub fn markdown(&self, name: impl Fn(i32) -> String) -> String {
        let mut s = String::from("| truth \\ predicted |");
        for &l in &self.labels {
            let _ = write!(s, " {} |", name(l));
        }
        s.push_str("\n|---|");
        s.push_str(&"---:|".repeat(self.labels.len()));
        s.push('\n');
        for (k, row) in self.counts.iter().enumerate() {
            let _ = write!(s, "| {} |", name(self.labels[k]));
            for v in row {
                let _ = write!(s, " {v} |");
            }
            s.push('\n');
        }
        s.push_str("\n| class | precision (eq. 43) | recall (eq. 44) | accuracy (eq. 45) |\n|---|---:|---:|---:|\n");
        for m in self.measures() {
            let _ = writeln!(
                s,
                "| {} | {:.3} | {:.3} | {:.3} |",
                name(m.label),
                m.precision,
                m.recall,
                m.accuracy
            );
        }
        let _ = writeln!(s, "| all | | | {:.3} |", self.accuracy());
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_rbf_matrix_gives_its_accuracies_and_swapped_precision_recall() {
        // Table II, RBF kernel: rows truth (nothing, wall, pillar), columns prediction.
        let mut c = Confusion::new(&[0, 1, 2]);
        let table = [[253, 4, 9], [3, 144, 4], [35, 1, 84]];
        for (t, row) in table.iter().enumerate() {
            for (p, &n) in row.iter().enumerate() {
                for _ in 0..n {
                    c.add(t as i32, p as i32);
                }
            }
        }
        let m = c.measures();
        let r2 = |v: f64| (v * 100.0).round() / 100.0;
        // Table III prints pillar precision 0.7, recall 0.87, accuracy 0.91.
        assert_eq!((r2(m[2].precision), r2(m[2].recall)), (0.87, 0.70));
        assert_eq!(r2(m[2].accuracy), 0.91);
        assert_eq!(
            (r2(m[1].precision), r2(m[1].recall), r2(m[1].accuracy)),
            (0.97, 0.95, 0.98)
        );
        // 481 of 537 on the diagonal: 0.896, which Table III prints as 0.89 (truncated).
        assert_eq!(r2(c.accuracy()), 0.90);
    }
}

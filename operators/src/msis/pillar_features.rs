//! `msis.pillar_features`: the 40-D input of the three-class SVM of *Underwater feature
//! extraction and pillar mapping*, Section V-A (eqs. 41-42):
//! x = [I₁ … I₂₀, D₁ … D₂₀], the intensities of a candidate's hits in scan order and their
//! distances from the ROV when first seen. More than 20 hits: the edges are removed (centre
//! crop, one more from the end when the excess is odd); fewer: zero hits are added on both
//! ends (one more at the end when odd). The distances are divided by the sample's largest
//! distance D_max here; the intensities stay raw, and the model scales them by the training
//! set's mean and 2σ per dimension (`sonarflow train svm --scaling mean-2sd:20`), as the
//! paper does: that scaling belongs to the model, not to the feature.
//!
//! `sink.scan_features_csv` writes them with the simulator's label as `sonarflow train svm`
//! reads them (0 nothing, 1 wall, 2 pillar).

use crate::msg::{Candidate, Scan};
use crate::sinks::write_file;
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    BuildContext, ConfigError, In, Kind, Map, NodeImpl, NodeInfo, OpError, Operator, Out, Outputs,
    PortSpec, Process, Received,
};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Hits per feature vector (eq. 42).
pub const HITS: usize = 20;

/// Eq. 42 for a candidate's hits in scan order.
pub fn features(c: &Candidate) -> Vec<f64> {
    let n = c.points.len();
    let (skip, pad) = if n > HITS {
        ((n - HITS) / 2, 0)
    } else {
        (0, (HITS - n) / 2)
    };
    let mut i = vec![0.0; HITS];
    let mut d = vec![0.0; HITS];
    for (k, p) in c.points.iter().skip(skip).take(HITS).enumerate() {
        i[pad + k] = p.intensity;
        d[pad + k] = p.range_m;
    }
    let dmax = d.iter().cloned().fold(0.0, f64::max);
    if dmax > 0.0 {
        for v in &mut d {
            *v /= dmax;
        }
    }
    i.extend(d);
    i
}

/// Parameters of `msis.pillar_features` (none).
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {}

pub struct PillarFeatures;

impl Map for PillarFeatures {
    const NAME: &'static str = "msis.pillar_features";
    const SUMMARY: &'static str =
        "The 40-D vector of each candidate: 20 intensities and 20 distances (eq. 42)";
    type Config = Config;
    type In = Scan;
    type Out = Scan;
    const INPUT: In<Scan> = In::new("scans", "scans with candidates");
    const OUTPUT: Out<Scan> = Out::new("scans", "the scans, each candidate with its features");

    fn new(_: Config, _: &BuildContext) -> Result<Self, ConfigError> {
        Ok(PillarFeatures)
    }

    fn map(&mut self, s: &Scan) -> Result<Option<Scan>, OpError> {
        let mut scan = s.clone();
        for c in &mut scan.candidates {
            c.features = Some(features(c));
        }
        Ok(Some(scan))
    }
}

/// Parameters of `sink.scan_features_csv`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CsvConfig {
    /// Output file, relative to the graph file. Required.
    pub path: String,
}

pub struct ScanFeaturesCsv {
    path: PathBuf,
    text: String,
    rows: u64,
}

const SCANS: In<Scan> = In::new("scans", "scans with featured candidates");

impl Operator for ScanFeaturesCsv {
    const NAME: &'static str = "sink.scan_features_csv";
    const SUMMARY: &'static str =
        "Scan candidates' 40-D features with truth labels as CSV (SVM training data)";
    const KIND: Kind = Kind::Sink;
    type Config = CsvConfig;

    fn inputs() -> Vec<PortSpec> {
        vec![SCANS.spec()]
    }

    fn build(c: CsvConfig, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        let mut text = String::from("label");
        for k in 1..=HITS {
            let _ = write!(text, ",i{k}");
        }
        for k in 1..=HITS {
            let _ = write!(text, ",d{k}");
        }
        text.push('\n');
        Ok(NodeImpl::Process(Box::new(ScanFeaturesCsv {
            path: ctx.resolve_path(&c.path),
            text,
            rows: 0,
        })))
    }
}

#[async_trait]
impl Process for ScanFeaturesCsv {
    async fn on_start(&mut self, _: &NodeInfo) -> Result<(), OpError> {
        crate::sinks::check_writable(&self.path)
    }

    /// Candidates without features or without truth are counted as discarded.
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        let s = msg.as_ref(&SCANS)?;
        for c in &s.candidates {
            let (Some(f), Some(label)) = (&c.features, c.truth) else {
                out.discard(1);
                continue;
            };
            let _ = write!(self.text, "{label}");
            for v in f {
                let _ = write!(self.text, ",{v}");
            }
            self.text.push('\n');
            self.rows += 1;
        }
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        write_file(&self.path, self.text.as_bytes())?;
        tracing::info!("wrote {} ({} candidates)", self.path.display(), self.rows);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::ScanPoint;
    use sonarflow_runtime::Timestamp;

    fn candidate(n: usize) -> Candidate {
        Candidate {
            line: false,
            points: (0..n)
                .map(|k| ScanPoint {
                    north_m: 0.0,
                    east_m: 0.0,
                    intensity: 1.0 + k as f64,
                    range_m: 2.0 + k as f64,
                    time: Timestamp(k as i64),
                    from: [0.0; 3],
                    truth: None,
                    truth_pillar: None,
                })
                .collect(),
            features: None,
            class: None,
            truth: None,
        }
    }

    #[test]
    fn short_candidates_are_padded_on_both_ends_and_long_ones_cropped_to_the_centre() {
        let f = features(&candidate(4));
        assert_eq!(f.len(), 40);
        // 16 zeros: 8 before, 8 after.
        assert_eq!(
            &f[..10],
            &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 2.0]
        );
        assert_eq!(&f[10..12], &[3.0, 4.0]);
        // Distances 2..5 over D_max = 5.
        assert_eq!(&f[28..32], &[0.4, 0.6, 0.8, 1.0]);
        assert!(f[32..].iter().all(|&v| v == 0.0));
        let g = features(&candidate(25));
        // 5 too many: 2 dropped at the start, 3 at the end: intensities 3..22.
        assert_eq!(g[0], 3.0);
        assert_eq!(g[19], 22.0);
        assert!((g[39] - 1.0).abs() < 1e-12 && (g[20] - 4.0 / 23.0).abs() < 1e-12);
    }
}

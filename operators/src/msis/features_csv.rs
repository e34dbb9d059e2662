//! `sink.features_csv`: wall candidates with their features F1-F9 as CSV rows
//! `label,f1,...,f9`, the input of `sonarflow train svm`. The label is the simulator's truth
//! (1 wall, -1 not a wall); candidates without truth are written with label 0 unless
//! `labelled_only` (the default) leaves them out (counted as discarded).

use crate::msg::WallCandidate;
use crate::sinks::write_file;
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    BuildContext, ConfigError, In, Kind, NodeImpl, NodeInfo, OpError, Operator, Outputs, PortSpec,
    Process, Received,
};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Parameters of `sink.features_csv`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Output file, relative to the graph file. Required.
    pub path: String,
    /// Only candidates with truth. Default true.
    #[serde(default = "yes")]
    pub labelled_only: bool,
}

fn yes() -> bool {
    true
}

pub struct FeaturesCsv {
    path: PathBuf,
    labelled_only: bool,
    text: String,
    rows: u64,
}

const CANDIDATES: In<WallCandidate> = In::new("candidates", "candidates with features");

impl Operator for FeaturesCsv {
    const NAME: &'static str = "sink.features_csv";
    const SUMMARY: &'static str =
        "Wall candidates' features F1-F9 with truth labels as CSV (SVM training data)";
    const KIND: Kind = Kind::Sink;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![CANDIDATES.spec()]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Process(Box::new(FeaturesCsv {
            path: ctx.resolve_path(&c.path),
            labelled_only: c.labelled_only,
            text: "label,f1,f2,f3,f4,f5,f6,f7,f8,f9\n".into(),
            rows: 0,
        })))
    }
}

#[async_trait]
impl Process for FeaturesCsv {
    /// A bad output path fails the run before the survey, not after it.
    async fn on_start(&mut self, _: &NodeInfo) -> Result<(), OpError> {
        crate::sinks::check_writable(&self.path)
    }

    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        let c = msg.as_ref(&CANDIDATES)?;
        let (Some(f), label) = (c.features, c.truth_is_wall) else {
            out.discard(1);
            return Ok(());
        };
        let label = match label {
            Some(true) => 1,
            Some(false) => -1,
            None if self.labelled_only => {
                out.discard(1);
                return Ok(());
            }
            None => 0,
        };
        let _ = write!(self.text, "{label}");
        for v in f {
            let _ = write!(self.text, ",{v}");
        }
        self.text.push('\n');
        self.rows += 1;
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        write_file(&self.path, self.text.as_bytes())?;
        tracing::info!("wrote {} ({} candidates)", self.path.display(), self.rows);
        Ok(())
    }
}

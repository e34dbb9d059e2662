//! `classify.svm`: keeps the wall candidates a trained SVM (see [`super::svm`], trained with
//! `sonarflow train svm`) classifies as walls, Section IV-A step 3 of 002_3bd69f195c20e491.txt.
//! The others are counted as discarded.

use super::svm::Model;
use crate::msg::WallCandidate;
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    BuildContext, Kind, NodeImpl, OpError, Operator, Outputs, Packet, PortSpec, Process,
};

/// Parameters of `classify.svm`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The model (JSON from `sonarflow train svm`), relative to the graph file. Required.
    pub model: String,
    /// The label that means "wall". Default 1.
    #[serde(default = "one")]
    pub keep_label: i32,
}

fn one() -> i32 {
    1
}

pub struct SvmFilter {
    model: Model,
    keep: i32,
}

impl Operator for SvmFilter {
    const NAME: &'static str = "classify.svm";
    const SUMMARY: &'static str = "Keeps the wall candidates a trained SVM classifies as walls";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::of::<WallCandidate>(
            "candidates",
            "candidates with features",
        )]
    }

    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::of::<WallCandidate>(
            "walls",
            "the candidates classified as walls",
        )]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, String> {
        let path = ctx.resolve_path(&c.model);
        let text = std::fs::read_to_string(&path)
            .map_err(|e| format!("cannot read the model `{}`: {e}", path.display()))?;
        let model: Model = serde_json::from_str(&text)
            .map_err(|e| format!("`{}` is not an SVM model: {e}", path.display()))?;
        if model.scaling.min.len() != 9 {
            return Err(format!(
                "`{}` takes {} features; wall candidates have 9",
                path.display(),
                model.scaling.min.len()
            ));
        }
        if !model.labels.contains(&c.keep_label) {
            return Err(format!(
                "the model's labels are {:?}; `keep_label` {} is not one of them",
                model.labels, c.keep_label
            ));
        }
        Ok(NodeImpl::Process(Box::new(SvmFilter {
            model,
            keep: c.keep_label,
        })))
    }
}

#[async_trait]
impl Process for SvmFilter {
    async fn on_message(&mut self, _: usize, p: Packet, out: &mut Outputs) -> Result<(), OpError> {
        let c = p.as_ref::<WallCandidate>()?;
        let Some(f) = c.features else {
            return Err(OpError::new(
                "classify.svm received a candidate without features",
            ));
        };
        if self.model.predict(&f) == self.keep {
            out.send(0, p).await;
        } else {
            out.discard(1);
        }
        Ok(())
    }
}

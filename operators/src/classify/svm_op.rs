//! `classify.svm`: keeps the wall candidates a trained SVM (see [`super::svm`], trained with
//! `sonarflow train svm`) classifies as walls, Section IV-A step 3 of *Sonar-based FastSLAM in an
//! Underwater Environment Using Walls as Features*. The others are counted as discarded.

use super::svm::Model;
use crate::msg::WallCandidate;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{BuildContext, ConfigError, In, Map, OpError, Out};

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

impl Map for SvmFilter {
    const NAME: &'static str = "classify.svm";
    const SUMMARY: &'static str = "Keeps the wall candidates a trained SVM classifies as walls";
    type Config = Config;
    type In = WallCandidate;
    type Out = WallCandidate;
    const INPUT: In<WallCandidate> = In::new("candidates", "candidates with features");
    const OUTPUT: Out<WallCandidate> = Out::new("walls", "the candidates classified as walls");

    fn new(c: Config, ctx: &BuildContext) -> Result<Self, ConfigError> {
        let path = ctx.resolve_path(&c.model);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            ConfigError::key("model", format!("cannot read `{}`: {e}", path.display()))
        })?;
        let model: Model = serde_json::from_str(&text).map_err(|e| {
            ConfigError::key(
                "model",
                format!("`{}` is not an SVM model: {e}", path.display()),
            )
        })?;
        if model.scaling.dims() != 9 {
            return Err(ConfigError::key(
                "model",
                format!(
                    "`{}` takes {} features; wall candidates have 9",
                    path.display(),
                    model.scaling.dims()
                ),
            ));
        }
        if !model.labels.contains(&c.keep_label) {
            return Err(ConfigError::key(
                "keep_label",
                format!(
                    "the model's labels are {:?}; {} is not one of them",
                    model.labels, c.keep_label
                ),
            ));
        }
        Ok(SvmFilter {
            model,
            keep: c.keep_label,
        })
    }

    /// The others are consumed (counted as discarded).
    fn map(&mut self, c: &WallCandidate) -> Result<Option<WallCandidate>, OpError> {
        let Some(f) = c.features else {
            return Err(OpError::new(
                "classify.svm received a candidate without features",
            ));
        };
        Ok((self.model.predict(&f) == self.keep).then(|| c.clone()))
    }
}

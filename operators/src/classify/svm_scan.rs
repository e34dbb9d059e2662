//! `classify.svm_scan`: the three-class SVM of *Underwater feature extraction and pillar
//! mapping*, Section V (nothing / wall / pillar, one-vs-one, trained by `sonarflow train
//! svm`), on every candidate of a scan. The model's labels are the classes (0 nothing, 1 wall,
//! 2 pillar in the shipped model); each candidate gets its `class`, and the counts per class
//! are reported at the end.

use super::svm::Model;
use crate::msg::Scan;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{BuildContext, ConfigError, In, Map, OpError, Out};
use std::collections::BTreeMap;

/// Parameters of `classify.svm_scan`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The model (JSON from `sonarflow train svm`), relative to the graph file. Required.
    pub model: String,
}

pub struct SvmScan {
    model: Model,
    counts: BTreeMap<i32, u64>,
}

/// Reads a model and checks it takes `dims` features.
pub fn load_model(ctx: &BuildContext, path: &str, dims: usize) -> Result<Model, ConfigError> {
    let path = ctx.resolve_path(path);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| ConfigError::key("model", format!("cannot read `{}`: {e}", path.display())))?;
    let model: Model = serde_json::from_str(&text).map_err(|e| {
        ConfigError::key(
            "model",
            format!("`{}` is not an SVM model: {e}", path.display()),
        )
    })?;
    if model.scaling.dims() != dims {
        return Err(ConfigError::key(
            "model",
            format!(
                "`{}` takes {} features; these candidates have {dims}",
                path.display(),
                model.scaling.dims()
            ),
        ));
    }
    Ok(model)
}

impl Map for SvmScan {
    const NAME: &'static str = "classify.svm_scan";
    const SUMMARY: &'static str =
        "Classifies each candidate of a scan as nothing, wall or pillar with a trained SVM";
    type Config = Config;
    type In = Scan;
    type Out = Scan;
    const INPUT: In<Scan> = In::new("scans", "scans whose candidates have features");
    const OUTPUT: Out<Scan> = Out::new("scans", "the scans, each candidate with its class");

    fn new(c: Config, ctx: &BuildContext) -> Result<Self, ConfigError> {
        let model = load_model(ctx, &c.model, 2 * crate::msis::pillar_features::HITS)?;
        Ok(SvmScan {
            model,
            counts: BTreeMap::new(),
        })
    }

    fn map(&mut self, s: &Scan) -> Result<Option<Scan>, OpError> {
        let mut scan = s.clone();
        for c in &mut scan.candidates {
            let Some(f) = &c.features else {
                return Err(OpError::new(
                    "classify.svm_scan received a candidate without features (run msis.pillar_features first)",
                ));
            };
            if f.len() != self.model.scaling.dims() {
                return Err(OpError::new(format!(
                    "classify.svm_scan: a candidate has {} features, the model takes {}",
                    f.len(),
                    self.model.scaling.dims()
                )));
            }
            let label = self.model.predict(f);
            *self.counts.entry(label).or_default() += 1;
            c.class = Some(label);
        }
        Ok(Some(scan))
    }

    fn finish(&mut self) -> Result<(), OpError> {
        tracing::info!("classify.svm_scan: candidates per class {:?}", self.counts);
        Ok(())
    }
}

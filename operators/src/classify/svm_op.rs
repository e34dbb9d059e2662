//! `classify.svm`: a trained SVM (see [`super::svm`], trained with `sonarflow train svm`) on the
//! candidates of either scanning-sonar suite; the model's feature count says which.
//!
//! - A 9-feature model classifies wall candidates (`candidates` → `walls`), Section IV-A step 3
//!   of *Sonar-based FastSLAM in an Underwater Environment Using Walls as Features*: those of
//!   label `keep_label` go on, the others are counted as discarded.
//! - A 40-feature model classifies every candidate of a scan (`scans` → `scans`): the
//!   three-class SVM of *Underwater feature extraction and pillar mapping*, Section V
//!   (nothing / wall / pillar, one-vs-one; 0, 1 and 2 in the shipped model). Each candidate
//!   gets its `class`, and the counts per class are reported at the end.
//!
//! The input that does not go with the model must be left unconnected; the run refuses to
//! start otherwise, naming the model and the input.

use super::svm::Model;
use crate::msg::{Scan, WallCandidate};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    BuildContext, ConfigError, In, Kind, NodeImpl, NodeInfo, OpError, Operator, Out, Outputs,
    PortSpec, Process, Received,
};
use std::collections::BTreeMap;

/// Parameters of `classify.svm`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The model (JSON from `sonarflow train svm`), relative to the graph file: 9 features for
    /// wall candidates, 40 for the candidates of scans. Required.
    pub model: String,
    /// With wall candidates: the label that means "wall". Default 1.
    #[serde(default = "one")]
    pub keep_label: i32,
}

fn one() -> i32 {
    1
}

/// Features of a wall candidate (F1-F9 of the FastSLAM paper).
const WALL_FEATURES: usize = 9;
/// Features of a scan's candidate (eq. 42 of the pillar paper).
const SCAN_FEATURES: usize = 2 * crate::msis::pillar_features::HITS;

const CANDIDATES: In<WallCandidate> = In::new(
    "candidates",
    "wall candidates with features (a 9-feature model)",
)
.optional();
const SCANS_IN: In<Scan> = In::new(
    "scans",
    "scans whose candidates have features (a 40-feature model)",
)
.optional();
const WALLS: Out<WallCandidate> = Out::new("walls", "the candidates classified as walls");
const SCANS: Out<Scan> = Out::new("scans", "the scans, each candidate with its class");

pub struct Svm {
    model: Model,
    path: String,
    keep: i32,
    counts: BTreeMap<i32, u64>,
}

/// Reads a model and checks it takes 9 or 40 features.
pub fn load_model(ctx: &BuildContext, path: &str) -> Result<Model, ConfigError> {
    let full = ctx.resolve_path(path);
    let text = std::fs::read_to_string(&full)
        .map_err(|e| ConfigError::key("model", format!("cannot read `{}`: {e}", full.display())))?;
    let model: Model = serde_json::from_str(&text).map_err(|e| {
        ConfigError::key(
            "model",
            format!("`{}` is not an SVM model: {e}", full.display()),
        )
    })?;
    let dims = model.scaling.dims();
    if dims != WALL_FEATURES && dims != SCAN_FEATURES {
        let why = format!(
            "`{}` takes {dims} features; wall candidates have {WALL_FEATURES}, a scan's candidates {SCAN_FEATURES}",
            full.display()
        );
        return Err(ConfigError::key("model", why));
    }
    Ok(model)
}

impl Operator for Svm {
    const NAME: &'static str = "classify.svm";
    const SUMMARY: &'static str =
        "A trained SVM on wall candidates (keeps the walls) or on every candidate of a scan (nothing / wall / pillar)";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![CANDIDATES.spec(), SCANS_IN.spec()]
    }

    fn outputs() -> Vec<PortSpec> {
        vec![WALLS.spec(), SCANS.spec()]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        let model = load_model(ctx, &c.model)?;
        if model.scaling.dims() == WALL_FEATURES && !model.labels.contains(&c.keep_label) {
            let why = format!(
                "the model's labels are {:?}; {} is not one of them",
                model.labels, c.keep_label
            );
            return Err(ConfigError::key("keep_label", why));
        }
        Ok(NodeImpl::Process(Box::new(Svm {
            model,
            path: c.model,
            keep: c.keep_label,
            counts: BTreeMap::new(),
        })))
    }
}

impl Svm {
    fn for_walls(&self) -> bool {
        self.model.scaling.dims() == WALL_FEATURES
    }

    /// Every candidate of `s` with its class.
    fn classify_scan(&mut self, s: &Scan) -> Result<Scan, OpError> {
        let mut scan = s.clone();
        for c in &mut scan.candidates {
            let Some(f) = &c.features else {
                return Err(OpError::new(
                    "classify.svm received a scan's candidate without features (run msis.pillar_features first)",
                ));
            };
            if f.len() != self.model.scaling.dims() {
                return Err(OpError::new(format!(
                    "classify.svm: a scan's candidate has {} features, the model takes {}",
                    f.len(),
                    self.model.scaling.dims()
                )));
            }
            let label = self.model.predict(f);
            *self.counts.entry(label).or_default() += 1;
            c.class = Some(label);
        }
        Ok(scan)
    }
}

#[async_trait]
impl Process for Svm {
    /// The connected input must be the model's.
    async fn on_start(&mut self, info: &NodeInfo) -> Result<(), OpError> {
        let (wanted, other) = match self.for_walls() {
            true => (0, 1),
            false => (1, 0),
        };
        let names = ["candidates", "scans"];
        let dims = self.model.scaling.dims();
        if info.inputs.iter().any(|e| e.port == other) {
            return Err(OpError::new(format!(
                "`model` `{}` takes {dims} features, so it classifies `{}`: leave `{}` unconnected",
                self.path, names[wanted], names[other]
            )));
        }
        if !info.inputs.iter().any(|e| e.port == wanted) {
            return Err(OpError::new(format!(
                "`model` `{}` takes {dims} features: connect `inputs.{}`",
                self.path, names[wanted]
            )));
        }
        Ok(())
    }

    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        if let Some(s) = msg.on(&SCANS_IN)? {
            let scan = self.classify_scan(&s)?;
            out.send(&SCANS, msg.time(), scan).await;
            return Ok(());
        }
        let c = msg.as_ref(&CANDIDATES)?;
        let Some(f) = c.features else {
            return Err(OpError::new(
                "classify.svm received a wall candidate without features",
            ));
        };
        let label = self.model.predict(&f);
        *self.counts.entry(label).or_default() += 1;
        match label == self.keep {
            true => out.send(&WALLS, msg.time(), c.clone()).await,
            // The others are consumed (counted as discarded).
            false => out.discard(1),
        }
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        if !self.for_walls() {
            tracing::info!("classify.svm: candidates per class {:?}", self.counts);
        }
        Ok(())
    }
}

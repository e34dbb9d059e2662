//! `eval.objects`: the reconstructed objects of the FLS + PS suite against the simulator's
//! truth, single sonar against fused (the paper's Tables 4-6): height, width, front slope and
//! volume (eq. 37) errors and the IoU from above and from the side (eq. 39), per object, as
//! JSON and a Markdown table; and Table 1's comparison, the front slope eq. 21 predicts
//! against the one measured on the single-sonar cloud's upright objects. How the measures are
//! taken is in [`crate::fls::measure`].

use crate::fls::front_slope::{slope, Reading};
use crate::fls::measure::{measure, Measured};
use crate::msg::{Cloud, SceneTruth};
use crate::sinks::write_file;
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use sonarflow_runtime::{
    BuildContext, ConfigError, In, Kind, NodeImpl, NodeInfo, OpError, Operator, Outputs, PortSpec,
    Process, Received,
};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Parameters of `eval.objects`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The results (JSON), relative to the graph file. Required.
    pub json_path: String,
    /// The tables (Markdown); none when absent.
    #[serde(default)]
    pub markdown_path: Option<String>,
    /// The objects one by one (Fig. 17's views: each cloud from the side and from above),
    /// PNG; none when absent.
    #[serde(default)]
    pub png_path: Option<String>,
    /// Names the run in the tables. Default: the node's id.
    #[serde(default)]
    pub title: Option<String>,
}

/// One object's row.
#[derive(Clone, Debug, Serialize)]
pub struct ObjectResult {
    pub name: String,
    pub true_height_m: f64,
    pub true_width_m: f64,
    pub true_slope_deg: f64,
    pub single: Measured,
    pub fused: Measured,
}

/// Table 1's row for this run.
#[derive(Clone, Debug, Serialize)]
pub struct SlopeCheck {
    pub tilt_deg: f64,
    pub spread_deg: f64,
    /// Eq. 21 in the adopted reading and as printed.
    pub predicted_deg: f64,
    pub predicted_as_printed_deg: f64,
    /// The mean front slope measured on the single-sonar cloud's upright objects.
    pub measured_deg: Option<f64>,
    pub objects: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct Results {
    pub experiment: u32,
    pub objects: Vec<ObjectResult>,
    pub table_1: SlopeCheck,
}

pub struct EvalObjects {
    json: PathBuf,
    markdown: Option<PathBuf>,
    png: Option<PathBuf>,
    title: String,
    truth: Option<SceneTruth>,
    clouds: [Vec<[f64; 3]>; 2],
}

const TRUTH: In<SceneTruth> = In::new("truth", "the scene (source.sim.fls_ps)");
const SINGLE: In<Cloud> = In::new("single", "the FLS-only cloud");
const FUSED: In<Cloud> = In::new("fused", "the fused cloud");

impl Operator for EvalObjects {
    const NAME: &'static str = "eval.objects";
    const SUMMARY: &'static str =
        "Object height, width, slope, volume and IoU errors, single sonar against fused (Tables 1, 4-6)";
    const KIND: Kind = Kind::Sink;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![TRUTH.spec(), SINGLE.spec(), FUSED.spec()]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Process(Box::new(EvalObjects {
            json: ctx.resolve_path(&c.json_path),
            markdown: c.markdown_path.map(|p| ctx.resolve_path(&p)),
            png: c.png_path.map(|p| ctx.resolve_path(&p)),
            title: c.title.unwrap_or_else(|| ctx.node.clone()),
            truth: None,
            clouds: [Vec::new(), Vec::new()],
        })))
    }
}

/// Every object measured in both clouds, and Table 1's row.
pub fn evaluate(truth: &SceneTruth, single: &[[f64; 3]], fused: &[[f64; 3]]) -> Results {
    let objects: Vec<ObjectResult> = truth
        .objects
        .iter()
        .map(|o| ObjectResult {
            name: o.name.clone(),
            true_height_m: o.height_m,
            true_width_m: o.width_m,
            true_slope_deg: o.slope_deg,
            single: measure(single, o),
            fused: measure(fused, o),
        })
        .collect();
    let upright: Vec<f64> = objects
        .iter()
        .filter(|o| o.true_slope_deg == 90.0)
        .filter_map(|o| o.single.slope_deg)
        .collect();
    let (t, s) = (truth.fls_tilt_deg, truth.fls_spread_deg);
    Results {
        experiment: truth.experiment,
        table_1: SlopeCheck {
            tilt_deg: t,
            spread_deg: s,
            predicted_deg: slope(t, s, 0.0, Reading::UpperBoundaryTilt),
            predicted_as_printed_deg: slope(t, s, 0.0, Reading::AsPrinted),
            measured_deg: (!upright.is_empty())
                .then(|| upright.iter().sum::<f64>() / upright.len() as f64),
            objects: upright.len(),
        },
        objects,
    }
}

fn opt(v: Option<f64>) -> String {
    v.map_or("—".into(), |v| format!("{v:.4}"))
}

/// The Markdown tables of a run.
pub fn markdown(r: &Results, title: &str) -> String {
    let mut s = format!("# {title}: experiment {}\n\n", r.experiment);
    let _ = writeln!(
        s,
        "| object | points single / fused | height err single / fused | slope err single / fused | volume err single / fused | IoU bottom single / fused | IoU lateral single / fused |\n|---|---|---|---|---|---|---|"
    );
    for o in &r.objects {
        let (a, b) = (&o.single, &o.fused);
        let _ = writeln!(
            s,
            "| {} | {} / {} | {:.4} / {:.4} | {} / {} | {:.4} / {:.4} | {:.4} / {:.4} | {:.4} / {:.4} |",
            o.name,
            a.points,
            b.points,
            a.height_error,
            b.height_error,
            opt(a.slope_error),
            opt(b.slope_error),
            a.volume_error,
            b.volume_error,
            a.iou_bottom,
            b.iou_bottom,
            a.iou_lateral,
            b.iou_lateral
        );
    }
    let t = &r.table_1;
    let _ = writeln!(
        s,
        "\nTable 1 (t = {}°, s = {}°): predicted front slope {:.2}° (eq. 21 as printed: {:.2}°), measured on the single-sonar cloud {} (mean over {} upright objects)",
        t.tilt_deg,
        t.spread_deg,
        t.predicted_deg,
        t.predicted_as_printed_deg,
        t.measured_deg.map_or("—".into(), |v| format!("{v:.2}°")),
        t.objects
    );
    s
}

#[async_trait]
impl Process for EvalObjects {
    async fn on_start(&mut self, _: &NodeInfo) -> Result<(), OpError> {
        crate::sinks::check_writable(&self.json)?;
        for p in [&self.markdown, &self.png].into_iter().flatten() {
            crate::sinks::check_writable(p)?;
        }
        Ok(())
    }

    async fn on_message(&mut self, msg: Received, _: &mut Outputs) -> Result<(), OpError> {
        if let Some(t) = msg.on(&TRUTH)? {
            self.truth = Some((*t).clone());
            return Ok(());
        }
        let (k, c) = match msg.on(&SINGLE)? {
            Some(c) => (0, c),
            None => (1, msg.on(&FUSED)?.ok_or_else(|| OpError::new("no input"))?),
        };
        self.clouds[k].extend(c.points.iter().map(|p| p.p));
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        let Some(truth) = &self.truth else {
            return Err(OpError::new(
                "eval.objects received no truth: connect `truth` to source.sim.fls_ps's truth",
            ));
        };
        let r = evaluate(truth, &self.clouds[0], &self.clouds[1]);
        let md = markdown(&r, &self.title);
        eprint!("{md}");
        write_file(
            &self.json,
            serde_json::to_string_pretty(&r).unwrap_or_default(),
        )?;
        if let Some(p) = &self.markdown {
            write_file(p, md)?;
        }
        if let Some(p) = &self.png {
            let img =
                super::objects_figure::render(truth, &self.clouds[0], &self.clouds[1], &self.title);
            crate::sinks::save_png(img.into(), p)?;
        }
        Ok(())
    }
}

//! `eval.pillars`: the pillar map against the simulator's truth (see [`super::pillars`]):
//! Tables IV and VI and the centre errors as JSON and Markdown, and the map as a PNG.

use super::pillars::{evaluate, PillarReport};
use super::pillars_figure::render;
use crate::msg::{NavState, PierTruth, PillarMap};
use crate::sinks::{save_png, write_file};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, In, Kind, NodeImpl, NodeInfo, OpError, Operator, Outputs,
    PortSpec, Process, Received,
};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Parameters of `eval.pillars`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The report (JSON), relative to the graph file. Required.
    pub json_path: String,
    /// The tables as Markdown, relative to the graph file; none when absent.
    #[serde(default)]
    pub md_path: Option<String>,
    /// The map as PNG (the paper's Figs. 8-9); none when absent.
    #[serde(default)]
    pub png_path: Option<String>,
    /// The figure's and the tables' title. Default: the node's id.
    #[serde(default)]
    pub title: Option<String>,
    /// Fewest hits of a fixed pillar to be reported. Default 5.
    #[serde(default = "min_hits")]
    pub min_hits: usize,
    /// Least intensity of a pillar that is not fixed to be reported (the mapper's ε_m: what it
    /// aligns scans to). Default 0.5.
    #[serde(default = "min_intensity")]
    pub min_intensity: f64,
    /// Largest distance at which a mapped pillar is paired with a true one, metres. Default 1.5.
    #[serde(default = "match_m")]
    pub match_m: f64,
}

fn min_hits() -> usize {
    5
}
fn min_intensity() -> f64 {
    0.5
}
fn match_m() -> f64 {
    1.5
}

const MAP: In<PillarMap> = In::new("map", "the pillar map");
const SCENE: In<PierTruth> = In::new("scene", "the simulator's pillars and walls");
const PATH: In<NavState> = In::new("path", "the ROV's pose estimate, for the figure").optional();

/// Most path points kept for the figure (every k-th beyond that).
const MAX_PATH: usize = 20_000;

pub struct EvalPillars {
    json: PathBuf,
    md: Option<PathBuf>,
    png: Option<PathBuf>,
    title: String,
    min_hits: usize,
    min_intensity: f64,
    match_m: f64,
    scene: Option<PierTruth>,
    map: Option<PillarMap>,
    path: Vec<[f64; 2]>,
    seen: u64,
}

impl Operator for EvalPillars {
    const NAME: &'static str = "eval.pillars";
    const SUMMARY: &'static str =
        "Pillar map against the truth: Tables IV and VI, centre errors, the map as PNG";
    const KIND: Kind = Kind::Sink;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![MAP.spec(), SCENE.spec(), PATH.spec()]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::positive("match_m", c.match_m)?;
        check::in_range("min_intensity", c.min_intensity, 0.0, 1.0)?;
        check::count_in("min_hits", c.min_hits, 1, 1_000_000)?;
        Ok(NodeImpl::Process(Box::new(EvalPillars {
            json: ctx.resolve_path(&c.json_path),
            md: c.md_path.map(|p| ctx.resolve_path(&p)),
            png: c.png_path.map(|p| ctx.resolve_path(&p)),
            title: c.title.unwrap_or_else(|| ctx.node.clone()),
            min_hits: c.min_hits,
            min_intensity: c.min_intensity,
            match_m: c.match_m,
            scene: None,
            map: None,
            path: Vec::new(),
            seen: 0,
        })))
    }
}

/// Tables IV and VI as Markdown.
pub fn markdown(title: &str, r: &PillarReport) -> String {
    let mut s = format!("## {title}\n\n| pillar | hits | RMS (m) | 95 % ellipse major (m) | minor (m) | error to truth (m) |\n|---:|---:|---:|---:|---:|---:|\n");
    for (k, p) in r.rows.iter().enumerate() {
        let err = p
            .error_m
            .map_or("unpaired".to_string(), |e| format!("{e:.2}"));
        let _ = writeln!(
            s,
            "| {} | {} | {:.2} | {:.2} | {:.2} | {err} |",
            k + 1,
            p.hits,
            p.rms_m,
            p.ellipse_major_m,
            p.ellipse_minor_m
        );
    }
    let _ = writeln!(
        s,
        "| average (eq. 46) | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} (hit-weighted RMS) |\n",
        r.mean_hits, r.rms_m, r.ellipse_major_m, r.ellipse_minor_m, r.centre_error_m
    );
    let _ = writeln!(
        s,
        "{} of {} true pillars mapped, {} mapped pillar(s) with no true one; {} scans aligned by ICP, {} not.\n",
        r.mapped_true, r.true_pillars, r.false_pillars, r.aligned_scans, r.unaligned_scans
    );
    if let Some(g) = &r.grid {
        let _ = writeln!(
            s,
            "Grid fit (Table VI) of {} pillars: width {:.3} m, spacing {:.3} m, angle {:.2}°, RMS {:.3} m, linearity {:.4} m.",
            g.pillars, g.width_m, g.spacing_m, g.angle_deg, g.rms_m, g.linearity_m
        );
    }
    s
}

#[async_trait]
impl Process for EvalPillars {
    async fn on_start(&mut self, _: &NodeInfo) -> Result<(), OpError> {
        crate::sinks::check_writable(&self.json)
    }

    async fn on_message(&mut self, msg: Received, _: &mut Outputs) -> Result<(), OpError> {
        if let Some(s) = msg.on(&SCENE)? {
            self.scene = Some((*s).clone());
        } else if let Some(m) = msg.on(&MAP)? {
            self.map = Some((*m).clone());
        } else {
            let p = msg.as_ref(&PATH)?;
            self.seen += 1;
            // Thinned to every 2^k-th pose once the path is long, so memory stays bounded.
            let every = (self.seen as usize / MAX_PATH).next_power_of_two() as u64;
            if self.seen.is_multiple_of(every) && p.north_m.is_finite() && p.east_m.is_finite() {
                if self.path.len() >= MAX_PATH {
                    self.path = self.path.iter().step_by(2).copied().collect();
                }
                self.path.push([p.north_m, p.east_m]);
            }
        }
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        let (Some(map), Some(scene)) = (&self.map, &self.scene) else {
            return Err(OpError::new(
                "eval.pillars: no map or no scene arrived (is slam.pillar_map fed, and the source a pier scenario?)",
            ));
        };
        let report = evaluate(map, scene, self.min_hits, self.min_intensity, self.match_m);
        let json = serde_json::to_string_pretty(&report)
            .map_err(|e| OpError::new(format!("eval.pillars: {e}")))?;
        write_file(&self.json, json)?;
        let md = markdown(&self.title, &report);
        println!("{md}");
        if let Some(p) = &self.md {
            write_file(p, &md)?;
        }
        if let Some(p) = &self.png {
            let mut kept = map.clone();
            kept.pillars.retain(|p| {
                (p.fixed || p.intensity >= self.min_intensity) && p.hits.len() >= self.min_hits
            });
            let img = render(&self.title, &kept, Some(scene), &self.path, &report);
            save_png(image::DynamicImage::ImageRgb8(img), p)?;
        }
        Ok(())
    }
}

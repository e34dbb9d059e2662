//! `sink.geojson` and `sink.csv`: landmarks as files for GIS and spreadsheets.

use crate::msg::{Landmark, LandmarkClass, LandmarkList};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    BuildContext, ConfigError, In, Kind, NodeImpl, NodeInfo, OpError, Operator, Outputs, PortSpec,
    Process, Received,
};
use std::path::PathBuf;

/// Parameters of `sink.csv`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Output file, relative to the graph file. Required.
    pub path: String,
}

/// Parameters of `sink.geojson`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GeoJsonConfig {
    /// Output file, relative to the graph file. Required.
    pub path: String,
    /// Sightings closer than this are one landmark (one feature), metres; 0 writes every
    /// sighting. Default 1.5, as `eval.landmarks` merges.
    #[serde(default = "default_merge")]
    pub merge_m: f64,
}

fn default_merge() -> f64 {
    1.5
}

/// One landmark of the GeoJSON: the sighting seen by most swaths stands for it, and every
/// sighting (one per overlapping batch) is listed.
struct Merged {
    time: String,
    best: Landmark,
    sightings: Vec<(String, Landmark)>,
}

fn class(c: LandmarkClass) -> &'static str {
    match c {
        LandmarkClass::Elevated => "elevated",
        LandmarkClass::Lowered => "lowered",
    }
}

/// The landmarks as a GeoJSON FeatureCollection (WGS84 points, properties in metres), one
/// feature per landmark with its sightings.
fn geojson(landmarks: &[Merged]) -> serde_json::Value {
    let features: Vec<serde_json::Value> = landmarks
        .iter()
        .map(|m| {
            let l = &m.best;
            let sightings: Vec<serde_json::Value> = (m.sightings.iter())
                .map(|(t, s)| {
                    serde_json::json!({
                        "id": s.id, "time_utc": t, "class": class(s.class),
                        "north_m": s.north_m, "east_m": s.east_m,
                        "observing_swaths": s.observing_swaths,
                    })
                })
                .collect();
            let mut f = serde_json::json!({
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": [l.lon_deg, l.lat_deg]},
                "properties": {
                    "id": l.id, "class": class(l.class), "height_m": l.height_m,
                    "extent_m": l.extent_m, "area_m2": l.area_m2,
                    "observing_swaths": l.observing_swaths,
                    "north_m": l.north_m, "east_m": l.east_m, "time_utc": m.time,
                    "sightings": sightings,
                }
            });
            // A detector's confidence (the cascade's margin), where it gives one.
            if let Some(score) = l.score {
                f["properties"]["score"] = serde_json::json!(score);
            }
            f
        })
        .collect();
    serde_json::json!({"type": "FeatureCollection", "features": features})
}

/// Writes as results arrive, so a run that ends early (a crash, a lost vehicle) leaves what
/// was found: the CSV gets each list's rows when it comes (flushed), and the GeoJSON, which
/// is only valid whole, is rewritten (to a temporary file, then renamed over the old one) at
/// most once a second and at the end.
pub struct LandmarkFile {
    path: PathBuf,
    csv: bool,
    merge_m: f64,
    all: Vec<Merged>,
    /// The CSV, open from the start.
    out: Option<std::io::BufWriter<std::fs::File>>,
    /// When the GeoJSON was last written, and whether landmarks came since.
    written: Option<std::time::Instant>,
    dirty: bool,
}

const CSV_HEADER: &str =
    "id,time_utc,class,lat_deg,lon_deg,north_m,east_m,height_m,extent_m,area_m2,observing_swaths\n";

/// At most one GeoJSON rewrite per this long.
const GEOJSON_EVERY: std::time::Duration = std::time::Duration::from_secs(1);

fn build(path: &str, merge_m: f64, ctx: &BuildContext, csv: bool) -> Result<NodeImpl, ConfigError> {
    Ok(NodeImpl::Process(Box::new(LandmarkFile {
        path: ctx.resolve_path(path),
        csv,
        merge_m,
        all: Vec::new(),
        out: None,
        written: None,
        dirty: false,
    })))
}

fn csv_row(t: &str, l: &Landmark) -> String {
    format!(
        "{},{},{},{:.8},{:.8},{:.3},{:.3},{:.3},{:.3},{:.3},{}\n",
        l.id,
        t,
        class(l.class),
        l.lat_deg,
        l.lon_deg,
        l.north_m,
        l.east_m,
        l.height_m,
        l.extent_m,
        l.area_m2,
        l.observing_swaths
    )
}

impl LandmarkFile {
    fn write_geojson(&mut self) -> Result<(), OpError> {
        let text = serde_json::to_string_pretty(&geojson(&self.all))
            .map_err(|e| OpError::new(e.to_string()))?;
        super::replace_whole(&self.path, |tmp| super::write_file(tmp, text))?;
        self.written = Some(std::time::Instant::now());
        self.dirty = false;
        Ok(())
    }

    fn csv_err(&self, e: std::io::Error) -> OpError {
        OpError::new(format!("cannot write `{}`: {e}", self.path.display()))
    }
}

pub struct GeoJsonSink;
pub struct CsvSink;

const LANDMARKS: In<LandmarkList> = In::new("landmarks", "landmarks").many();

impl Operator for GeoJsonSink {
    const NAME: &'static str = "sink.geojson";
    const SUMMARY: &'static str = "Writes landmarks as GeoJSON points (opens in QGIS)";
    const KIND: Kind = Kind::Sink;
    type Config = GeoJsonConfig;
    fn inputs() -> Vec<PortSpec> {
        vec![LANDMARKS.spec()]
    }
    fn build(c: GeoJsonConfig, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        sonarflow_runtime::check::non_negative("merge_m", c.merge_m)?;
        build(&c.path, c.merge_m, ctx, false)
    }
}

impl Operator for CsvSink {
    const NAME: &'static str = "sink.csv";
    const SUMMARY: &'static str = "Writes landmarks as CSV";
    const KIND: Kind = Kind::Sink;
    type Config = Config;
    fn inputs() -> Vec<PortSpec> {
        vec![LANDMARKS.spec()]
    }
    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        build(&c.path, 0.0, ctx, true)
    }
}

#[async_trait]
impl Process for LandmarkFile {
    /// A bad output path fails the run before the survey, not after it.
    async fn on_start(&mut self, _: &NodeInfo) -> Result<(), OpError> {
        super::check_writable(&self.path)?;
        if self.csv {
            use std::io::Write;
            let file = std::fs::File::create(&self.path).map_err(|e| self.csv_err(e))?;
            let mut out = std::io::BufWriter::new(file);
            out.write_all(CSV_HEADER.as_bytes())
                .and_then(|_| out.flush())
                .map_err(|e| self.csv_err(e))?;
            self.out = Some(out);
        } else {
            self.write_geojson()?;
        }
        Ok(())
    }

    async fn on_message(&mut self, msg: Received, _: &mut Outputs) -> Result<(), OpError> {
        let list = msg.get(&LANDMARKS)?;
        let t = crate::formats::time::iso8601(list.time);
        if let Some(out) = &mut self.out {
            use std::io::Write;
            let rows: String = list.landmarks.iter().map(|l| csv_row(&t, l)).collect();
            let written = out.write_all(rows.as_bytes()).and_then(|_| out.flush());
            return written.map_err(|e| self.csv_err(e));
        }
        for l in &list.landmarks {
            let same =
                crate::eval::landmarks::repeated(self.all.iter().map(|m| &m.best), l, self.merge_m);
            match same.map(|i| &mut self.all[i]) {
                Some(m) => {
                    if l.observing_swaths > m.best.observing_swaths {
                        m.best = l.clone();
                        m.time = t.clone();
                    }
                    m.sightings.push((t.clone(), l.clone()));
                }
                None => self.all.push(Merged {
                    time: t.clone(),
                    best: l.clone(),
                    sightings: vec![(t.clone(), l.clone())],
                }),
            }
        }
        self.dirty = true;
        if self.written.is_none_or(|w| w.elapsed() >= GEOJSON_EVERY) {
            self.write_geojson()?;
        }
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        if let Some(mut out) = self.out.take() {
            use std::io::Write;
            return out.flush().map_err(|e| self.csv_err(e));
        }
        if self.dirty {
            self.write_geojson()?;
        }
        Ok(())
    }
}

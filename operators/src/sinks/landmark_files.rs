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

/// Parameters of `sink.geojson` and `sink.csv`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Output file, relative to the graph file. Required.
    pub path: String,
}

fn class(c: LandmarkClass) -> &'static str {
    match c {
        LandmarkClass::Elevated => "elevated",
        LandmarkClass::Lowered => "lowered",
    }
}

/// The landmarks as a GeoJSON FeatureCollection (WGS84 points, properties in metres).
pub fn geojson(landmarks: &[(String, Landmark)]) -> serde_json::Value {
    let features: Vec<serde_json::Value> = landmarks
        .iter()
        .map(|(time, l)| {
            serde_json::json!({
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": [l.lon_deg, l.lat_deg]},
                "properties": {
                    "id": l.id, "class": class(l.class), "height_m": l.height_m,
                    "extent_m": l.extent_m, "area_m2": l.area_m2,
                    "observing_swaths": l.observing_swaths,
                    "north_m": l.north_m, "east_m": l.east_m, "time_utc": time,
                }
            })
        })
        .collect();
    serde_json::json!({"type": "FeatureCollection", "features": features})
}

pub struct LandmarkFile {
    path: PathBuf,
    csv: bool,
    all: Vec<(String, Landmark)>,
}

fn build(c: Config, ctx: &BuildContext, csv: bool) -> Result<NodeImpl, ConfigError> {
    Ok(NodeImpl::Process(Box::new(LandmarkFile {
        path: ctx.resolve_path(&c.path),
        csv,
        all: Vec::new(),
    })))
}

pub struct GeoJsonSink;
pub struct CsvSink;

const LANDMARKS: In<LandmarkList> = In::new("landmarks", "landmarks").many();

impl Operator for GeoJsonSink {
    const NAME: &'static str = "sink.geojson";
    const SUMMARY: &'static str = "Writes landmarks as GeoJSON points (opens in QGIS)";
    const KIND: Kind = Kind::Sink;
    type Config = Config;
    fn inputs() -> Vec<PortSpec> {
        vec![LANDMARKS.spec()]
    }
    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        build(c, ctx, false)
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
        build(c, ctx, true)
    }
}

#[async_trait]
impl Process for LandmarkFile {
    /// A bad output path fails the run before the survey, not after it.
    async fn on_start(&mut self, _: &NodeInfo) -> Result<(), OpError> {
        super::check_writable(&self.path)
    }

    async fn on_message(&mut self, msg: Received, _: &mut Outputs) -> Result<(), OpError> {
        let list = msg.get(&LANDMARKS)?;
        let t = crate::formats::time::iso8601(list.time);
        self.all
            .extend(list.landmarks.iter().map(|l| (t.clone(), l.clone())));
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        let text = if self.csv {
            let mut s = String::from("id,time_utc,class,lat_deg,lon_deg,north_m,east_m,height_m,extent_m,area_m2,observing_swaths\n");
            for (t, l) in &self.all {
                s.push_str(&format!(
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
                ));
            }
            s
        } else {
            serde_json::to_string_pretty(&geojson(&self.all))
                .map_err(|e| OpError::new(e.to_string()))?
        };
        super::write_file(&self.path, text)
    }
}

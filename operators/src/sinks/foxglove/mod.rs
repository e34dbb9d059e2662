//! Foxglove: sonarflow's data in the field's viewer (Foxglove, and its open-source fork
//! Lichtblick), live over the Foxglove WebSocket protocol (`sink.foxglove`) and recorded in
//! MCAP (`sink.mcap_view`), through the official SDK (`foxglove` crate) and its well-known
//! protobuf schemas.
//!
//! Each input edge `node.port` becomes channels named after it, by its message type:
//!
//! | type | topics | schema |
//! |---|---|---|
//! | `SidescanPing` | `/node.port/waterfall` | `foxglove.RawImage` (the last pings, port left) |
//! | `SonarMap` | `/node.port/grid` | `foxglove.Grid` in `map` |
//! | `NavState` | `/node.port/fix`, `/node.port/pose`, `/node.port/tf` | `foxglove.LocationFix`, `foxglove.PoseInFrame`, `foxglove.FrameTransform` (`map` → `node.port`) |
//! | `LandmarkList` | `/node.port/scene`, `/node.port/geojson` | `foxglove.SceneUpdate`, `foxglove.GeoJSON` |
//! | `PointMap` | `/node.port/scene` | `foxglove.SceneUpdate` (95 % ellipses) |
//! | `ParticleCloud` | `/node.port/particles` | `foxglove.PointCloud` |
//! | `FlsImage` | `/node.port/fan` | `foxglove.RawImage` (the fan) |
//! | `Cloud` | `/node.port/cloud` | `foxglove.PointCloud` in `map` |
//! | any other | `/node.port` | JSON of the message (its JSON Schema) |
//!
//! Frames and axes are in [`convert`]. Images (waterfall, fan) are sent at most once per
//! `image_period_s` of sensor time; everything else as it comes.

pub mod convert;
pub mod images;
pub mod json_schema;
pub mod mcap_view;
pub mod server;

use crate::msg::{
    Cloud, FlsImage, LandmarkList, NavState, ParticleCloud, PointMap, SidescanPing, SonarMap,
};
use foxglove::messages::{
    FrameTransform, GeoJson, Grid, LocationFix, PointCloud, PoseInFrame, RawImage, SceneUpdate,
};
use foxglove::{Channel, ChannelBuilder, Context, PartialMetadata, RawChannel, Schema};
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{check, ConfigError, InputEdge, Message, MsgType, OpError, Packet};
use std::collections::BTreeMap;
use std::sync::Arc;

/// How inputs are drawn: shared by `sink.foxglove` and `sink.mcap_view`.
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ViewConfig {
    /// Pings the side-scan waterfall shows (its height, pixels). Default 400.
    pub waterfall_pings: usize,
    /// Widest waterfall, pixels (port and starboard together; bins are averaged down). Default
    /// 1024.
    pub waterfall_width_px: usize,
    /// Least sensor time between two images of one edge (waterfall, FLS fan), seconds: 0.1
    /// sends 10 images a second of sensor time. Default 0.1.
    pub image_period_s: f64,
    /// Width of an FLS fan image, pixels. Default 512.
    pub fls_width_px: usize,
}

impl Default for ViewConfig {
    fn default() -> Self {
        ViewConfig {
            waterfall_pings: 400,
            waterfall_width_px: 1024,
            image_period_s: 0.1,
            fls_width_px: 512,
        }
    }
}

impl ViewConfig {
    pub fn check(&self) -> Result<(), ConfigError> {
        check::count_in("waterfall_pings", self.waterfall_pings as u64, 1, 10_000)?;
        check::count_in(
            "waterfall_width_px",
            self.waterfall_width_px as u64,
            16,
            8192,
        )?;
        check::in_range("image_period_s", self.image_period_s, 0.0, 3600.0)?;
        check::count_in("fls_width_px", self.fls_width_px as u64, 16, 4096)?;
        Ok(())
    }
}

/// What one input edge is sent as.
enum View {
    Waterfall {
        image: Channel<RawImage>,
        waterfall: Box<images::Waterfall>,
    },
    Grid(Channel<Grid>),
    Nav {
        fix: Channel<LocationFix>,
        pose: Channel<PoseInFrame>,
        tf: Channel<FrameTransform>,
    },
    Landmarks {
        scene: Channel<SceneUpdate>,
        geojson: Channel<GeoJson>,
    },
    PointMap(Channel<SceneUpdate>),
    Particles(Channel<PointCloud>),
    Fan(Channel<RawImage>),
    Cloud(Channel<PointCloud>),
    Json(Arc<RawChannel>),
}

struct EdgeView {
    from: String,
    ty: MsgType,
    view: View,
    /// The native channel (CBOR, as `sink.mcap` writes it), where asked for.
    native: Option<Arc<RawChannel>>,
    last_image: Option<i64>,
    /// Messages converted and logged to the context.
    sent: u64,
    /// Messages that could not be drawn (a malformed image), skipped.
    skipped: u64,
}

/// The channels of a set of input edges in one Foxglove context, and the conversion of each
/// message to them.
pub struct Publisher {
    edges: Vec<EdgeView>,
    config: ViewConfig,
    buf: Vec<u8>,
}

fn is<T: Message>(ty: &MsgType) -> bool {
    ty.name == T::TYPE_NAME
}

impl Publisher {
    /// Channels in `ctx` for every input edge; `native` adds the edge's CBOR channel (topic
    /// `node.port`, the metadata `sink.mcap` writes) so `source.mcap` can replay the file.
    pub fn new(
        ctx: &Arc<Context>,
        inputs: &[InputEdge],
        config: ViewConfig,
        native: bool,
    ) -> Result<Publisher, OpError> {
        let mut edges = Vec::new();
        for edge in inputs {
            let ty = edge.ty.ok_or_else(|| {
                OpError::new(format!(
                    "cannot show `{}`: its message type is not known",
                    edge.from
                ))
            })?;
            let topic = |what: &str| format!("/{}/{what}", edge.from);
            let ch = |what: &str| ChannelBuilder::new(topic(what)).context(ctx);
            let view = if is::<SidescanPing>(&ty) {
                View::Waterfall {
                    image: ch("waterfall").build(),
                    waterfall: Box::new(images::Waterfall::new(
                        config.waterfall_pings,
                        config.waterfall_width_px,
                    )),
                }
            } else if is::<SonarMap>(&ty) {
                View::Grid(ch("grid").build())
            } else if is::<NavState>(&ty) {
                View::Nav {
                    fix: ch("fix").build(),
                    pose: ch("pose").build(),
                    tf: ch("tf").build(),
                }
            } else if is::<LandmarkList>(&ty) {
                View::Landmarks {
                    scene: ch("scene").build(),
                    geojson: ch("geojson").build(),
                }
            } else if is::<PointMap>(&ty) {
                View::PointMap(ch("scene").build())
            } else if is::<ParticleCloud>(&ty) {
                View::Particles(ch("particles").build())
            } else if is::<FlsImage>(&ty) {
                View::Fan(ch("fan").build())
            } else if is::<Cloud>(&ty) {
                View::Cloud(ch("cloud").build())
            } else {
                let schema = serde_json::to_vec(&json_schema::for_viewer(ty.schema().as_value()))
                    .unwrap_or_default();
                let raw = ChannelBuilder::new(format!("/{}", edge.from))
                    .context(ctx)
                    .message_encoding("json")
                    .schema(Schema::new(ty.name, "jsonschema", schema))
                    .build_raw()
                    .map_err(|e| OpError::new(format!("`{}`: {e}", edge.from)))?;
                View::Json(raw)
            };
            let native = if native {
                Some(native_channel(ctx, &edge.from, ty)?)
            } else {
                None
            };
            edges.push(EdgeView {
                from: edge.from.clone(),
                ty,
                view,
                native,
                last_image: None,
                sent: 0,
                skipped: 0,
            });
        }
        Ok(Publisher {
            edges,
            config,
            buf: Vec::new(),
        })
    }

    /// Whether every channel has someone to send to (a client subscribed to it, or a file).
    pub fn all_subscribed(&self) -> bool {
        self.edges.iter().all(|e| match &e.view {
            View::Waterfall { image, .. } => image.has_sinks(),
            View::Grid(c) => c.has_sinks(),
            View::Nav { fix, pose, tf } => fix.has_sinks() && pose.has_sinks() && tf.has_sinks(),
            View::Landmarks { scene, geojson } => scene.has_sinks() && geojson.has_sinks(),
            View::PointMap(c) => c.has_sinks(),
            View::Particles(c) | View::Cloud(c) => c.has_sinks(),
            View::Fan(c) => c.has_sinks(),
            View::Json(c) => c.has_sinks(),
        })
    }

    /// Converts and logs one message of input edge `edge`. A message that cannot be drawn is
    /// skipped and counted (see [`Publisher::report`]); a message of the wrong type is an
    /// error (the graph's types say it cannot happen).
    pub fn publish(&mut self, edge: usize, p: &Packet) -> Result<(), OpError> {
        let period_ns = (self.config.image_period_s * 1e9) as i64;
        let fls_width = self.config.fls_width_px;
        let Some(e) = self.edges.get_mut(edge) else {
            return Err(OpError::new(format!("no input edge {edge}")));
        };
        let meta = PartialMetadata::with_log_time(p.time.0.max(0) as u64);
        let t = p.time.0;
        if let Some(native) = &e.native {
            self.buf.clear();
            e.ty.to_cbor(&p.data, &mut self.buf).map_err(OpError::new)?;
            native.log_with_meta(&self.buf, meta);
        }
        // An image is due when none was sent yet or `image_period_s` of sensor time passed.
        let image_due = |last: Option<i64>| last.is_none_or(|l| t - l >= period_ns || t < l);
        let mut sent = true;
        match &mut e.view {
            View::Waterfall { image, waterfall } => {
                waterfall.push(p.as_ref::<SidescanPing>()?);
                if image.has_sinks() && image_due(e.last_image) {
                    if let Some(img) = waterfall.image(p.time, &e.from) {
                        image.log_with_meta(&img, meta);
                        e.last_image = Some(t);
                    }
                } else {
                    sent = false;
                }
            }
            View::Grid(c) => c.log_with_meta(&convert::grid(p.as_ref::<SonarMap>()?), meta),
            View::Nav { fix, pose, tf } => {
                let n = p.as_ref::<NavState>()?;
                fix.log_with_meta(&convert::location_fix(n), meta);
                pose.log_with_meta(&convert::pose_in_frame(n), meta);
                tf.log_with_meta(&convert::frame_transform(n, &e.from), meta);
            }
            View::Landmarks { scene, geojson } => {
                let l = p.as_ref::<LandmarkList>()?;
                scene.log_with_meta(&convert::landmark_scene(l), meta);
                geojson.log_with_meta(&convert::landmark_geojson(l), meta);
            }
            View::PointMap(c) => {
                c.log_with_meta(&convert::point_map_scene(p.as_ref::<PointMap>()?), meta)
            }
            View::Particles(c) => {
                c.log_with_meta(&convert::particle_cloud(p.as_ref::<ParticleCloud>()?), meta)
            }
            View::Cloud(c) => c.log_with_meta(&convert::cloud(p.as_ref::<Cloud>()?), meta),
            View::Fan(c) => {
                if c.has_sinks() && image_due(e.last_image) {
                    match images::fls_fan(p.as_ref::<FlsImage>()?, fls_width, &e.from) {
                        Ok(img) => {
                            c.log_with_meta(&img, meta);
                            e.last_image = Some(t);
                        }
                        Err(why) => {
                            if e.skipped == 0 {
                                tracing::warn!(
                                    "{}: an image at {} not drawn ({why}); skipped, counted",
                                    e.from,
                                    p.time
                                );
                            }
                            e.skipped += 1;
                            sent = false;
                        }
                    }
                } else {
                    sent = false;
                }
            }
            View::Json(c) => {
                if c.has_sinks() {
                    self.buf.clear();
                    let mut result = Ok(());
                    e.ty.with_serialize(&p.data, &mut |v| {
                        result = serde_json::to_writer(&mut self.buf, v);
                    });
                    result.map_err(|err| OpError::new(format!("{}: {err}", e.from)))?;
                    c.log_with_meta(&self.buf, meta);
                } else {
                    sent = false;
                }
            }
        }
        if sent {
            e.sent += 1;
        }
        Ok(())
    }

    /// Per input edge: (edge, messages sent, messages skipped as undrawable).
    pub fn report(&self) -> Vec<(String, u64, u64)> {
        (self.edges.iter())
            .map(|e| (e.from.clone(), e.sent, e.skipped))
            .collect()
    }

    /// Logs what was sent at the end of a run, naming what was skipped.
    pub fn log_report(&self, node: &str) {
        for (from, sent, skipped) in self.report() {
            if skipped > 0 {
                tracing::warn!("{node}: {from}: {sent} sent, {skipped} skipped (not drawable)");
            } else {
                tracing::info!("{node}: {from}: {sent} sent");
            }
        }
    }
}

/// The channel `sink.mcap` would write for an edge: CBOR messages, the type's JSON Schema,
/// the `sonarflow.type` and `sonarflow.fingerprint` metadata.
fn native_channel(ctx: &Arc<Context>, from: &str, ty: MsgType) -> Result<Arc<RawChannel>, OpError> {
    use sonarflow_runtime::cbor::recording as names;
    let schema =
        serde_json::to_vec(&json_schema::for_viewer(ty.schema().as_value())).unwrap_or_default();
    let meta = BTreeMap::from([
        (names::META_TYPE.to_string(), ty.name.to_string()),
        (
            names::META_FINGERPRINT.to_string(),
            format!("{:016x}", ty.fingerprint()),
        ),
    ]);
    ChannelBuilder::new(from)
        .context(ctx)
        .message_encoding(names::MESSAGE_ENCODING)
        .schema(Schema::new(ty.name, names::SCHEMA_ENCODING, schema))
        .metadata(meta)
        .build_raw()
        .map_err(|e| OpError::new(format!("`{from}`: {e}")))
}

pub fn register(reg: &mut sonarflow_runtime::Registry) {
    reg.register::<server::FoxgloveSink>()
        .register::<mcap_view::McapViewSink>();
}

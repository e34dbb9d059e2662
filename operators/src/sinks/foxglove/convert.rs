//! Our messages as Foxglove's well-known schemas: plain functions from a message to the
//! protobuf structs of the `foxglove` crate, no channels and no I/O.
//!
//! Frames: everything spatial is in one frame, `map`: x east, y north, z up from the seabed,
//! metres, the origin at the source's local origin (the NED origin of `NavState::north_m`,
//! `east_m`). ENU with z from a flat seabed is what the 3-D panel expects (x, y, z
//! right-handed) and what the side-scan pipeline assumes (a flat seabed). The vehicle's frame
//! is named after its navigation edge (`sim.nav`): x forward, y to port, z up (FLU).

use crate::msg::{
    Cloud, LandmarkClass, LandmarkList, NavState, ParticleCloud, PointMap, PointSource, SonarMap,
};
use crate::sinks::contrast::Stretch;
use foxglove::messages::{
    location_fix::PositionCovarianceType, packed_element_field::NumericType, Color, FrameTransform,
    GeoJson, Grid, KeyValuePair, LocationFix, PackedElementField, PointCloud, Pose, PoseInFrame,
    Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, TextPrimitive, Timestamp, Vector2,
    Vector3,
};
use std::ops::Add;

/// The frame of every spatial message (see the module docs).
pub const MAP_FRAME: &str = "map";

/// A sensor time (ns since the epoch) as a Foxglove time; times before 1970 become 1970.
pub fn stamp(t: sonarflow_runtime::Timestamp) -> Timestamp {
    let ns = t.0.max(0) as u64;
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn v3(x: f64, y: f64, z: f64) -> Vector3 {
    Vector3 { x, y, z }
}

fn identity() -> Quaternion {
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    }
}

/// The rotation of a vehicle (FLU) in `map` (ENU) from NED attitude in degrees: yaw (ENU,
/// anticlockwise from east) = 90° − heading; pitch about y (to port) = −pitch (nose-up
/// positive in NED turns the nose up, which is a negative rotation about a left-pointing y);
/// roll about x = roll (starboard down in both). Z-Y-X order.
pub fn attitude(roll_deg: f64, pitch_deg: f64, heading_deg: f64) -> Quaternion {
    let (r, p, y) = (
        roll_deg.to_radians() / 2.0,
        -pitch_deg.to_radians() / 2.0,
        (90.0 - heading_deg).to_radians() / 2.0,
    );
    let (sr, cr, sp, cp, sy, cy) = (r.sin(), r.cos(), p.sin(), p.cos(), y.sin(), y.cos());
    Quaternion {
        w: cr * cp * cy + sr * sp * sy,
        x: sr * cp * cy - cr * sp * sy,
        y: cr * sp * cy + sr * cp * sy,
        z: cr * cp * sy - sr * sp * cy,
    }
}

/// Where the vehicle is in `map`: (east, north, height above the seabed where known, else
/// minus the depth, else 0).
fn vehicle_position(n: &NavState) -> Vector3 {
    let z = n.altitude_m.or(n.depth_m.map(|d| -d)).unwrap_or(0.0);
    v3(n.east_m, n.north_m, z)
}

fn vehicle_pose(n: &NavState) -> Pose {
    Pose {
        position: Some(vehicle_position(n)),
        orientation: Some(attitude(
            n.roll_deg.unwrap_or(0.0),
            n.pitch_deg.unwrap_or(0.0),
            n.heading_deg.unwrap_or(0.0),
        )),
    }
}

/// A navigation state as a fix for the Map panel: latitude, longitude, altitude = −depth
/// (0 where the depth is unknown), the (north, east) covariance turned into ENU, the heading.
pub fn location_fix(n: &NavState) -> LocationFix {
    let (covariance, kind) = match n.position_cov_m2 {
        // [nn, ne, en, ee] → ENU rows (east, north, up); the vertical is unknown (0).
        Some([nn, ne, en, ee]) => (
            vec![ee, en, 0.0, ne, nn, 0.0, 0.0, 0.0, 0.0],
            PositionCovarianceType::Known,
        ),
        None => (vec![0.0; 9], PositionCovarianceType::Unknown),
    };
    LocationFix {
        timestamp: Some(stamp(n.time)),
        frame_id: MAP_FRAME.into(),
        latitude: n.lat_deg,
        longitude: n.lon_deg,
        altitude: n.depth_m.map_or(0.0, |d| -d),
        position_covariance: covariance,
        position_covariance_type: kind as i32,
        heading: n.heading_deg.map(f64::to_radians),
        ..Default::default()
    }
}

/// A navigation state as a pose in `map`.
pub fn pose_in_frame(n: &NavState) -> PoseInFrame {
    PoseInFrame {
        timestamp: Some(stamp(n.time)),
        frame_id: MAP_FRAME.into(),
        pose: Some(vehicle_pose(n)),
    }
}

/// A navigation state as the transform from `map` to the vehicle's frame `child`.
pub fn frame_transform(n: &NavState, child: &str) -> FrameTransform {
    let pose = vehicle_pose(n);
    FrameTransform {
        timestamp: Some(stamp(n.time)),
        parent_frame_id: MAP_FRAME.into(),
        child_frame_id: child.into(),
        translation: pose.position,
        rotation: pose.orientation,
    }
}

/// The stretch of the view's images and grids: between two percentiles, linear.
pub(super) fn display_stretch(high_percentile: f64) -> Stretch {
    Stretch {
        low_percentile: 1.0,
        high_percentile,
        log: false,
        gamma: 1.0,
    }
}

/// The grey of `v` between the bounds `lo` and `lo + 255 / scale`, with one multiply (the
/// stretch's grey for gamma 1); NaN is None.
pub(super) fn grey(v: f32, lo: f32, scale: f32) -> Option<u8> {
    v.is_finite()
        .then(|| ((v - lo) * scale).clamp(0.0, 255.0).add(0.5) as u8)
}

fn field(name: &str, offset: u32, ty: NumericType) -> PackedElementField {
    PackedElementField {
        name: name.into(),
        offset,
        r#type: ty as i32,
    }
}

/// A probabilistic map batch as a `Grid` in `map`: one cell per map cell, grey (red, green,
/// blue) from M(q) stretched between its 1st and 99th percentile (of every fourth cell), alpha 0 where unobserved,
/// and the value itself as `intensity` (float32, NaN where unobserved). Grid row 0 is the
/// southern edge (the grid grows along +y = north), so map rows are taken from the last.
pub fn grid(map: &SonarMap) -> Grid {
    let stretch = display_stretch(99.0);
    // The percentiles of every fourth cell: enough for a display's contrast.
    let bounds = stretch.bounds(map.intensity.iter().step_by(4).copied());
    let (rows, cols) = (map.rows, map.cols);
    const STRIDE: usize = 8;
    let mut data = vec![0u8; rows * cols * STRIDE];
    let (lo, scale) = (bounds.0, 255.0 / (bounds.1 - bounds.0));
    for (j, out_row) in data.chunks_exact_mut(cols * STRIDE).enumerate() {
        let row = rows - 1 - j;
        let values = map
            .intensity
            .get(row * cols..(row + 1) * cols)
            .unwrap_or(&[]);
        for (cell, &v) in out_row.chunks_exact_mut(STRIDE).zip(values) {
            // Alpha 0 where unobserved.
            let (g, a) = grey(v, lo, scale).map_or((0, 0), |g| (g, 255));
            cell[..4].copy_from_slice(&[g, g, g, a]);
            cell[4..].copy_from_slice(&v.to_le_bytes());
        }
    }
    let south = map.origin_north_m - rows as f64 * map.resolution_m;
    Grid {
        timestamp: Some(stamp(map.time)),
        frame_id: MAP_FRAME.into(),
        pose: Some(Pose {
            position: Some(v3(map.origin_east_m, south, 0.0)),
            orientation: Some(identity()),
        }),
        column_count: cols as u32,
        cell_size: Some(Vector2 {
            x: map.resolution_m,
            y: map.resolution_m,
        }),
        row_stride: (cols * STRIDE) as u32,
        cell_stride: STRIDE as u32,
        fields: vec![
            field("red", 0, NumericType::Uint8),
            field("green", 1, NumericType::Uint8),
            field("blue", 2, NumericType::Uint8),
            field("alpha", 3, NumericType::Uint8),
            field("intensity", 4, NumericType::Float32),
        ],
        data: data.into(),
    }
}

pub fn class_name(c: LandmarkClass) -> &'static str {
    match c {
        LandmarkClass::Elevated => "elevated",
        LandmarkClass::Lowered => "lowered",
    }
}

/// Elevated objects orange, lowered ones blue.
fn class_colour(c: LandmarkClass) -> Color {
    match c {
        LandmarkClass::Elevated => Color {
            r: 1.0,
            g: 0.55,
            b: 0.1,
            a: 0.9,
        },
        LandmarkClass::Lowered => Color {
            r: 0.2,
            g: 0.5,
            b: 1.0,
            a: 0.9,
        },
    }
}

fn kv(key: &str, value: impl ToString) -> KeyValuePair {
    KeyValuePair {
        key: key.into(),
        value: value.to_string(),
    }
}

/// A list of landmarks as a scene: one entity per landmark (id = the landmark's id), a sphere
/// of its extent and height at its position (above z = 0 for elevated, below for lowered),
/// coloured by class, and a label. Entities have no lifetime: Foxglove keeps each until one of
/// the same id replaces it, so the scene accumulates the detections of every batch.
pub fn landmark_scene(list: &LandmarkList) -> SceneUpdate {
    let entities = (list.landmarks.iter())
        .map(|l| {
            let extent = l.extent_m.max(0.1);
            let height = l.height_m.abs().max(0.1);
            let z = match l.class {
                LandmarkClass::Elevated => height / 2.0,
                LandmarkClass::Lowered => -height / 2.0,
            };
            let at = |z: f64| Pose {
                position: Some(v3(l.east_m, l.north_m, z)),
                orientation: Some(identity()),
            };
            let mut metadata = vec![
                kv("class", class_name(l.class)),
                kv("height_m", format!("{:.3}", l.height_m)),
                kv("extent_m", format!("{:.3}", l.extent_m)),
                kv("observing_swaths", l.observing_swaths),
            ];
            if let Some(s) = l.score {
                metadata.push(kv("score", format!("{s:.4}")));
            }
            SceneEntity {
                timestamp: Some(stamp(list.time)),
                frame_id: MAP_FRAME.into(),
                id: l.id.to_string(),
                metadata,
                spheres: vec![SpherePrimitive {
                    pose: Some(at(z)),
                    size: Some(v3(extent, extent, height)),
                    color: Some(class_colour(l.class)),
                }],
                texts: vec![TextPrimitive {
                    pose: Some(at(z.abs() + height / 2.0 + 0.5)),
                    billboard: true,
                    font_size: 12.0,
                    scale_invariant: true,
                    color: Some(class_colour(l.class)),
                    text: format!("{} {} {:.2} m", l.id, class_name(l.class), l.height_m),
                }],
                ..Default::default()
            }
        })
        .collect();
    SceneUpdate {
        deletions: Vec::new(),
        entities,
    }
}

/// A list of landmarks as GeoJSON points (WGS84) for the Map panel, with class, height and
/// extent as properties.
pub fn landmark_geojson(list: &LandmarkList) -> GeoJson {
    let features: Vec<serde_json::Value> = (list.landmarks.iter())
        .map(|l| {
            let mut f = serde_json::json!({
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": [l.lon_deg, l.lat_deg]},
                "properties": {
                    "id": l.id, "class": class_name(l.class), "height_m": l.height_m,
                    "extent_m": l.extent_m, "name": format!("{} {}", l.id, class_name(l.class)),
                }
            });
            if let Some(s) = l.score {
                f["properties"]["score"] = serde_json::json!(s);
            }
            f
        })
        .collect();
    GeoJson {
        geojson: serde_json::json!({"type": "FeatureCollection", "features": features}).to_string(),
    }
}

/// χ²(2 degrees of freedom) at 95 %: the semi-axes of the 95 % ellipse are √(5.991 λ).
const CHI2_2_95: f64 = 5.991;

/// The 95 % ellipse of a (north², north·east, east²) covariance, in ENU: (diameter along its
/// major axis, along its minor axis, the major axis's angle from east, radians).
pub fn ellipse_95([nn, ne, ee]: [f64; 3]) -> (f64, f64, f64) {
    // ENU covariance [[ee, ne], [ne, nn]]: closed-form eigenvalues of a symmetric 2 × 2.
    let (a, b, c) = (ee, ne, nn);
    let mean = (a + c) / 2.0;
    let d = (((a - c) / 2.0).powi(2) + b * b).sqrt();
    let (l1, l2) = ((mean + d).max(0.0), (mean - d).max(0.0));
    let angle = 0.5 * (2.0 * b).atan2(a - c);
    (
        2.0 * (CHI2_2_95 * l1).sqrt(),
        2.0 * (CHI2_2_95 * l2).sqrt(),
        angle,
    )
}

/// A FastSLAM landmark map as one scene entity (`id` = "map", replaced by each map): a flat
/// disc per landmark, its 95 % position ellipse.
pub fn point_map_scene(map: &PointMap) -> SceneUpdate {
    let spheres = (map.landmarks.iter())
        .map(|p| {
            let (major, minor, angle) = ellipse_95(p.cov_m2);
            let half = angle / 2.0;
            SpherePrimitive {
                pose: Some(Pose {
                    position: Some(v3(p.east_m, p.north_m, 0.0)),
                    orientation: Some(Quaternion {
                        x: 0.0,
                        y: 0.0,
                        z: half.sin(),
                        w: half.cos(),
                    }),
                }),
                size: Some(v3(major.max(0.05), minor.max(0.05), 0.05)),
                color: Some(Color {
                    r: 0.1,
                    g: 0.8,
                    b: 0.3,
                    a: 0.8,
                }),
            }
        })
        .collect();
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![SceneEntity {
            timestamp: Some(stamp(map.time)),
            frame_id: MAP_FRAME.into(),
            id: "map".into(),
            metadata: vec![kv("landmarks", map.landmarks.len())],
            spheres,
            ..Default::default()
        }],
    }
}

/// Packs points of `fields` float32 values each (plus `extra` bytes) into a `PointCloud`.
fn packed_cloud(
    time: sonarflow_runtime::Timestamp,
    fields: Vec<PackedElementField>,
    stride: usize,
    data: Vec<u8>,
) -> PointCloud {
    PointCloud {
        timestamp: Some(stamp(time)),
        frame_id: MAP_FRAME.into(),
        pose: Some(Pose {
            position: Some(v3(0.0, 0.0, 0.0)),
            orientation: Some(identity()),
        }),
        point_stride: stride as u32,
        fields,
        data: data.into(),
    }
}

/// A filter's particles as a point cloud at z = 0: x, y and the normalised weight (float32).
pub fn particle_cloud(p: &ParticleCloud) -> PointCloud {
    let mut data = Vec::with_capacity(p.poses.len() * 16);
    for (i, pose) in p.poses.iter().enumerate() {
        let w = p.weights.get(i).copied().unwrap_or(0.0);
        for v in [pose[1] as f32, pose[0] as f32, 0.0, w as f32] {
            data.extend_from_slice(&v.to_le_bytes());
        }
    }
    let fields = vec![
        field("x", 0, NumericType::Float32),
        field("y", 4, NumericType::Float32),
        field("z", 8, NumericType::Float32),
        field("weight", 12, NumericType::Float32),
    ];
    packed_cloud(p.time, fields, 16, data)
}

/// A 3-D cloud (x north, y east, z up from the seabed) as a point cloud in `map` (x east, y
/// north, z up): x, y, z (float32), `source` (0 FLS, 1 FLS corrected, 2 PS, 3 PS padded) and
/// `object` (1 on an object, 0 seabed), uint8.
pub fn cloud(c: &Cloud) -> PointCloud {
    let mut data = Vec::with_capacity(c.points.len() * 16);
    for p in &c.points {
        for v in [p.p[1] as f32, p.p[0] as f32, p.p[2] as f32] {
            data.extend_from_slice(&v.to_le_bytes());
        }
        let source = match p.source {
            PointSource::Fls => 0u8,
            PointSource::FlsCorrected => 1,
            PointSource::Ps => 2,
            PointSource::PsPadded => 3,
        };
        data.extend_from_slice(&[source, p.object as u8, 0, 0]);
    }
    let fields = vec![
        field("x", 0, NumericType::Float32),
        field("y", 4, NumericType::Float32),
        field("z", 8, NumericType::Float32),
        field("source", 12, NumericType::Uint8),
        field("object", 13, NumericType::Uint8),
    ];
    packed_cloud(c.time, fields, 16, data)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{Landmark, MapPoint};
    use sonarflow_runtime::Timestamp as T;

    #[test]
    fn a_time_splits_into_seconds_and_nanoseconds() {
        let t = stamp(T(3_000_000_007));
        assert_eq!((t.sec(), t.nsec()), (3, 7));
        let t = stamp(T(-5));
        assert_eq!((t.sec(), t.nsec()), (0, 0));
    }

    /// Rotates the body x-axis (forward) by `q`.
    fn forward(q: &Quaternion) -> (f64, f64, f64) {
        let (x, y, z, w) = (q.x, q.y, q.z, q.w);
        (
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y + w * z),
            2.0 * (x * z - w * y),
        )
    }

    #[test]
    fn a_heading_of_90_degrees_points_the_nose_east_and_nose_up_points_up() {
        let (x, y, z) = forward(&attitude(0.0, 0.0, 90.0));
        assert!((x - 1.0).abs() < 1e-12 && y.abs() < 1e-12 && z.abs() < 1e-12);
        let (x, y, _) = forward(&attitude(0.0, 0.0, 0.0));
        assert!(x.abs() < 1e-12 && (y - 1.0).abs() < 1e-12, "north is +y");
        let (_, _, z) = forward(&attitude(0.0, 30.0, 0.0));
        assert!((z - 0.5).abs() < 1e-12, "30° nose up climbs sin 30°: {z}");
    }

    #[test]
    fn a_map_becomes_a_grid_with_its_southern_row_first() {
        let map = SonarMap {
            time: T(0),
            batch: 0,
            origin_north_m: 10.0,
            origin_east_m: 5.0,
            resolution_m: 0.5,
            rows: 2,
            cols: 3,
            // Row 0 (north): 0, 1, NaN; row 1 (south): 2, 3, 4.
            intensity: vec![0.0, 1.0, f32::NAN, 2.0, 3.0, 4.0],
            weight: vec![1.0; 6],
            observer_offsets: vec![0; 7],
            observers: vec![],
            swaths: vec![],
        };
        let g = grid(&map);
        let p = g.pose.unwrap().position.unwrap();
        assert_eq!((p.x, p.y), (5.0, 9.0));
        assert_eq!((g.column_count, g.row_stride, g.cell_stride), (3, 24, 8));
        let cell = |j: usize, c: usize| &g.data[(j * 3 + c) * 8..][..8];
        let value = |j, c| f32::from_le_bytes(cell(j, c)[4..8].try_into().unwrap());
        assert_eq!(value(0, 0), 2.0, "grid row 0 is the southern map row");
        assert_eq!(value(1, 1), 1.0);
        assert!(value(1, 2).is_nan());
        assert_eq!(cell(1, 2)[3], 0, "unobserved cells are transparent");
        assert_eq!(cell(0, 2)[3], 255);
        assert!(cell(0, 2)[0] > cell(0, 0)[0], "brighter for a larger M(q)");
    }

    fn landmark(id: u64, class: LandmarkClass) -> Landmark {
        Landmark {
            id,
            north_m: 3.0,
            east_m: 4.0,
            lat_deg: 41.0,
            lon_deg: 2.0,
            class,
            height_m: 0.5,
            extent_m: 1.2,
            area_m2: 1.0,
            observing_swaths: 7,
            score: None,
        }
    }

    #[test]
    fn one_scene_entity_per_landmark_with_its_class() {
        let list = LandmarkList {
            time: T(0),
            landmarks: vec![
                landmark(4, LandmarkClass::Elevated),
                landmark(9, LandmarkClass::Lowered),
            ],
            stages: None,
        };
        let s = landmark_scene(&list);
        assert_eq!(s.entities.len(), 2);
        let e = &s.entities[1];
        assert_eq!(e.id, "9");
        assert!(e
            .metadata
            .iter()
            .any(|m| m.key == "class" && m.value == "lowered"));
        let sphere = &e.spheres[0];
        let p = sphere.pose.as_ref().unwrap().position.as_ref().unwrap();
        assert_eq!((p.x, p.y), (4.0, 3.0), "x east, y north");
        assert!(p.z < 0.0, "a lowered landmark lies below the seabed");
        let g: serde_json::Value = serde_json::from_str(&landmark_geojson(&list).geojson).unwrap();
        assert_eq!(g["features"][0]["geometry"]["coordinates"][0], 2.0);
        assert_eq!(g["features"][1]["properties"]["class"], "lowered");
    }

    #[test]
    fn the_95_percent_ellipse_of_a_covariance() {
        // Var east 4, north 1, no correlation: major axis along east.
        let (major, minor, angle) = ellipse_95([1.0, 0.0, 4.0]);
        assert!((major - 2.0 * (5.991f64 * 4.0).sqrt()).abs() < 1e-9);
        assert!((minor - 2.0 * 5.991f64.sqrt()).abs() < 1e-9);
        assert!(angle.abs() < 1e-12);
        // The same turned: north-dominant, the major axis along +y.
        let (_, _, angle) = ellipse_95([4.0, 0.0, 1.0]);
        assert!((angle.abs() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        let s = point_map_scene(&PointMap {
            time: T(0),
            landmarks: vec![MapPoint {
                north_m: 1.0,
                east_m: 2.0,
                cov_m2: [1.0, 0.0, 4.0],
                hits: 3,
            }],
        });
        assert_eq!(s.entities[0].spheres.len(), 1);
    }

    #[test]
    fn a_fix_carries_the_position_and_the_covariance_in_enu() {
        let mut n = NavState::at(T(0), 41.5, 2.25, 0.0, 0.0);
        n.position_cov_m2 = Some([1.0, 0.5, 0.5, 9.0]);
        n.depth_m = Some(12.0);
        n.heading_deg = Some(180.0);
        let f = location_fix(&n);
        assert_eq!((f.latitude, f.longitude, f.altitude), (41.5, 2.25, -12.0));
        assert_eq!(f.position_covariance[0], 9.0, "east variance first");
        assert_eq!(f.position_covariance[4], 1.0);
        assert_eq!(
            f.position_covariance_type,
            PositionCovarianceType::Known as i32
        );
        assert!((f.heading.unwrap() - std::f64::consts::PI).abs() < 1e-12);
        let t = frame_transform(&n, "sim.nav");
        assert_eq!(t.child_frame_id, "sim.nav");
        assert_eq!(
            t.translation.unwrap().z,
            -12.0,
            "no altitude: minus the depth"
        );
    }

    #[test]
    fn clouds_swap_north_and_east_and_keep_their_labels() {
        let c = Cloud {
            time: T(0),
            points: vec![crate::msg::CloudPoint {
                p: [1.0, 2.0, 3.0],
                source: PointSource::Ps,
                object: true,
            }],
            predicted_slope_deg: None,
            vehicle_x_m: 0.0,
        };
        let pc = cloud(&c);
        assert_eq!(pc.point_stride, 16);
        let f = |k: usize| f32::from_le_bytes(pc.data[k * 4..k * 4 + 4].try_into().unwrap());
        assert_eq!((f(0), f(1), f(2)), (2.0, 1.0, 3.0));
        assert_eq!((pc.data[12], pc.data[13]), (2, 1));
        let p = particle_cloud(&ParticleCloud {
            time: T(0),
            poses: vec![[1.0, 2.0, 90.0]],
            weights: vec![0.5],
        });
        assert_eq!(p.data.len(), 16);
    }
}

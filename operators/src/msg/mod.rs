//! Message types that sonar operators exchange. All are serde-serialisable for connectors and
//! recordings; inside a graph they travel as `Arc`s.
//!
//! Units are in field names. Positions are WGS84 plus local NED metres (see [`crate::geo`]).

mod cloud;
mod fls;
mod landmark;
mod map;
mod msis;
mod nav;
mod pier;
mod ping;
mod slam;

pub use cloud::{
    Cloud, CloudPoint, FlsAreas, LineFeature, ObjectTruth, PointSource, ProfileBeam, SceneTruth,
    Shape, SliceLines, Submap, SubmapLines,
};
pub use fls::FlsImage;
pub use landmark::{Landmark, LandmarkClass, LandmarkList, RunningScore, StageCounts};
pub use map::{SonarMap, SwathPose};
pub use msis::{
    BeamTruth, MapPoint, ParticleCloud, PointMap, SonarBeam, TargetTruth, WallCandidate,
    WallObservation,
};
pub use nav::NavState;
pub use pier::{
    BeamHit, BeamHits, Candidate, CompassReading, DvlReading, MappedPillar, PierTruth, PillarMap,
    PillarTruth, PoseCorrection, Scan, ScanPoint, UsblFix, NOTHING, PILLAR, WALL,
};
pub use ping::{EchoPing, SampleFormat, SidescanGeometry, SidescanPing};
pub use slam::{AssociationLog, AssociationRecord, Pairing, SubmapInfo, SubmapList};

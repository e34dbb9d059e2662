//! Forward-looking sonar + profiling sonar fusion for 3-D mapping (the fourth suite), after
//! *Sensor fusion of two sonar devices for underwater 3D mapping with an AUV*: the single-sonar
//! heights (eqs. 1-16), the front-slope model (eqs. 17-21), submaps and sectional slices, the
//! line features of a slice (eqs. 22-32), the fusion of the two local maps (eqs. 33-36) and
//! the error measures (eqs. 37-39). The operators are in `stages`, `submaps`, `slice_lines`
//! and `fuse_op`; the computations they share in the other modules.

pub mod edges;
pub mod errors;
pub mod front_slope;
pub mod fronts;
pub mod fuse;
pub mod fuse_op;
pub mod lines;
pub mod measure;
pub mod slice_lines;
pub mod stages;
pub mod submaps;

use sonarflow_runtime::{MapNode, Registry};

pub fn register(reg: &mut Registry) {
    reg.register::<MapNode<stages::Areas>>()
        .register::<MapNode<stages::FrontSlope>>()
        .register::<MapNode<stages::Edges>>()
        .register::<MapNode<stages::Profile>>()
        .register::<submaps::Submaps>()
        .register::<MapNode<slice_lines::Lines>>()
        .register::<fuse_op::Fuse>();
}

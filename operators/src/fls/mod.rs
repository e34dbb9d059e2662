//! Forward-looking sonar + profiling sonar fusion for 3-D mapping (the fourth suite), after
//! *Sensor fusion of two sonar devices for underwater 3D mapping with an AUV*. The stages land
//! one by one; so far the single-sonar heights (eqs. 1-16), the front-slope model (eqs. 17-21) the line features of a sectional slice with the slope correction (eqs. 22-31, 35), the error measures (eqs. 37-39), and the slices, critical points and alignment of the two local maps (eqs. 32-34).

pub mod edges;
pub mod errors;
pub mod front_slope;
pub mod fuse;
pub mod lines;

//! SLAM sinks: FastSLAM 1.0 on point landmarks (002_3bd69f195c20e491.txt).

pub mod fastslam;

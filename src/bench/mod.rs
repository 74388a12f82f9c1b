//! `poxel bench`: run time against error (issue 6).
pub mod metrics;
pub mod plot;

//! The planner: insertion model, step segmentation and the clearance optimiser.

pub mod convex;
pub mod segment;

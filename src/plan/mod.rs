//! The planner: insertion model, step segmentation and the clearance optimiser.

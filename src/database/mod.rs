//! The shape/TDA database: simulated sweeps of achievable body shapes and queries.
//!
//! - [`SweepSettings`] and [`Family`]: the seed's experiment families (seed 000 §IV) as
//!   chains of actuations in the robot's base frame ([`serpentine`] order, from afar).
//! - [`run_chains`]: the deterministic parallel continuation engine.
//! - [`Entry`], [`Database`]: what is stored, in a versioned file that records the robot,
//!   rig and model it was built with ([`Database::load_for`] refuses others).
//! - [`ShapeIndex`]: entries by class and TDA range, and the nearest shapes to a wanted
//!   centerline (exact k-d tree search).

mod build;
mod calibrate;
mod entry;
mod families;
mod fit;
mod grid;
mod import;
mod index;
mod info;
mod phase;
mod store;
mod sweep;

pub use build::{BuildError, BuildSettings, Simulator, build, rig_json};
pub use calibrate::{
    CalibrationError, CalibrationReport, CalibrationSettings, calibrate, predicted_tdas,
    scaled_robot,
};
pub use entry::{
    Actuation, CENTERLINE_POINTS, CompactCenterline, Entry, Family, MagnetPose, Provenance,
    normalise_deg, resample_m, resample_mm,
};
pub use families::{Strategy, SweepSettings, SweepSettingsError};
pub use fit::{FitError, FitReport, FitSettings, least_squares};
pub use grid::{axis, serpentine};
pub use import::{ImportError, Measurement, parse_measurements, read_measurements};
pub use index::{DESCRIPTOR_DIM, Neighbour, ShapeIndex};
pub use info::{ClassRange, FamilyInfo, Info, class_ranges};
pub use phase::{
    PhaseError, PhaseMap, PhaseSettings, class_color, phase_map, render_phase, tda_color,
};
pub use store::{
    Database, DatabaseError, FORMAT_VERSION, FamilySummary, Header, MAGIC, MODEL_VERSION,
    ModelSettings,
};
pub use sweep::{Rejection, RejectionCounts, Step, run_chains};

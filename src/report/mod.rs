//! Outputs: atomic file writing, output directories written as a set, full-precision
//! numbers, plan files, the rig program and pictures.

mod atomic;
pub mod bench;
mod number;
mod output_dir;
pub mod pictures;
pub mod plan_csv;
pub mod plan_file;
pub mod program;

pub use atomic::{WriteError, write_atomic, write_atomic_bytes, write_png};
pub use number::{push_f64, push_f64_mm_from_m};
pub use output_dir::{BENCH_FILES, OutputDir, OwnFiles, PLAN_FILES, write_set};
pub use plan_csv::{ArmFrame, plan_csv, write_plan_csv};
pub use plan_file::{
    CLEAR_ALONE_MARGIN_MM, KEEP_OUT_TOLERANCE_MM, PLAN_FORMAT, PlanContact, PlanFile,
    PlanFileError, PlanFileSettings, PlanFromRobot, PlanLeg, PlanMagnet, PlanPhantom, PlanSample,
    PlanStep, PlanSummary, PlanTransition, PlanWitness,
};

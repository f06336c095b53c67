//! Outputs: atomic file writing, full-precision numbers, plan files and pictures.

mod atomic;
pub mod bench;
mod number;
pub mod pictures;
pub mod plan_csv;
pub mod plan_file;

pub use atomic::{WriteError, write_atomic, write_atomic_bytes, write_png, write_set};
pub use number::{push_f64, push_f64_mm_from_m};
pub use plan_csv::{ArmFrame, plan_csv, write_plan_csv};
pub use plan_file::{
    CLEAR_ALONE_MARGIN_MM, PLAN_FORMAT, PlanContact, PlanFile, PlanFileError, PlanFromRobot,
    PlanLeg, PlanMagnet, PlanPhantom, PlanSample, PlanStep, PlanSummary, PlanTransition,
    PlanWitness,
};

//! The planner: insertion model, step segmentation and the clearance optimiser.

pub mod bound;
pub mod condition;
pub mod continuous;
pub mod convex;
pub mod database_seed;
pub mod evaluate;
pub mod evolve;
pub mod export;
mod final_pass;
pub(crate) mod full_move;
pub mod insertion;
pub mod keep_out;
pub mod objective;
pub mod path_move;
pub mod planner;
pub mod refine;
pub mod relay;
pub mod robustness;
pub mod search;
pub mod segment;
#[cfg(test)]
mod test_lumen;
pub mod transition;

pub use condition::{Condition, PlacedMagnet, Strategy};
pub use objective::Objective;
pub use planner::{
    NoProgress, Plan, PlanError, PlanSettings, PlannedStep, Progress, plan, plan_with_seeder,
};

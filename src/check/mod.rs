//! `magplan check` (SPEC §8): any plan.json run again as the rig would run it, under random
//! draws from the uncertainty set, and the verdict per step and move.
//!
//! - [`PlanRun`]: plan.json made runnable from the file alone (its robot, rig, phantom,
//!   steps and recorded moves), one run per [`Draw`].
//! - [`check`]: the nominal run and the Monte Carlo, in parallel; [`CheckRuns::to_file`]
//!   gives `check.json` ([`CheckFile`]) and [`check_picture`] `check.png`.

mod draw;
mod picture;
mod run;
mod verdict;

pub use draw::{Draw, Placement, Rng};
pub use picture::check_picture;
pub use run::{CheckError, Made, PlanRun, RunOutcome, RunStep, plan_condition};
pub use verdict::{
    CHECK_FORMAT, CheckFile, CheckItem, CheckRuns, CheckSettings, CheckSummary, Spread, check,
};

//! The input the planner refuses, and the check made before any work.

use super::super::condition::Strategy;
use super::super::insertion::Lumen;
use super::super::segment::SegmentError;
use super::PlanSettings;
use crate::rig::Rig;
use crate::rod::Robot;

/// Input the planner cannot work with.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The lumen is narrower than the robot somewhere.
    #[error(
        "the lumen is {width_mm:.2} mm wide at {at_mm:.1} mm along the path, narrower than the robot ({robot_mm:.2} mm): no plan can pass; use a phantom with a wider lumen or check --mm-per-px"
    )]
    LumenTooNarrow {
        /// Narrowest lumen width, mm.
        width_mm: f64,
        /// Where, mm of arc length.
        at_mm: f64,
        /// Robot diameter, mm.
        robot_mm: f64,
    },
    /// The path is too short to plan.
    #[error(
        "the path from entry to target is only {length_mm:.1} mm long; choose an entry and target at least {min_mm:.1} mm apart along the lumen"
    )]
    PathTooShort {
        /// Path length, mm.
        length_mm: f64,
        /// Needed, mm.
        min_mm: f64,
    },
    /// The strategy needs more arms than the rig has.
    #[error(
        "strategy {strategy} needs {needed} arm(s) but the rig has {have}; add arms to the rig or choose another --strategy"
    )]
    TooFewArms {
        /// Strategy.
        strategy: String,
        /// Needed.
        needed: usize,
        /// Present.
        have: usize,
    },
    /// No arm reaches any useful place near the path.
    #[error(
        "no arm of the rig reaches within {radius_mm:.0} mm of the path: check the arms' base_mm and reach_mm in the rig file"
    )]
    RigCannotReach {
        /// Search radius used, mm.
        radius_mm: f64,
    },
    /// The electromagnet strategy with no usable electromagnet.
    #[error("strategy em needs an electromagnet with max_field_mT > 0")]
    NoElectromagnet,
    /// At some depth no condition the search tried is usable.
    #[error(
        "at {insertion_mm:.1} mm insertion no condition that strategy {strategy} tried holds the robot stably, within the rig's limits and on the route to the target (at that depth the free part enters another branch or has no stable shape); try --strategy hybrid or pm2, a rig whose magnets reach closer, or another target"
    )]
    NoUsableCondition {
        /// Strategy.
        strategy: String,
        /// Insertion depth, mm.
        insertion_mm: f64,
    },
    /// Segmentation failed.
    #[error("no sequence of steps covers the insertion: {0}")]
    Segment(#[from] SegmentError),
}

/// Checks the input before any work (bad input is an error, not a poor plan).
pub fn check_input(
    lumen: &dyn Lumen,
    robot: &Robot,
    rig: &Rig,
    settings: &PlanSettings,
) -> Result<(), PlanError> {
    let c = lumen.centerline();
    let robot_d = robot
        .sections
        .iter()
        .map(|s| s.diameter_mm)
        .fold(0.0, f64::max);
    let (mut w, mut at) = (f64::INFINITY, 0.0);
    for (s, hw) in c.s().iter().zip(c.half_width()) {
        if 2.0 * hw < w {
            w = 2.0 * hw;
            at = *s;
        }
    }
    if w * 1e3 < robot_d {
        return Err(PlanError::LumenTooNarrow {
            width_mm: w * 1e3,
            at_mm: at * 1e3,
            robot_mm: robot_d,
        });
    }
    let min = settings.start_depth + 2.0 * settings.sample_spacing;
    if c.length() < min {
        return Err(PlanError::PathTooShort {
            length_mm: c.length() * 1e3,
            min_mm: min * 1e3,
        });
    }
    let needed = settings.strategy.magnets();
    if rig.arms.len() < needed {
        return Err(PlanError::TooFewArms {
            strategy: settings.strategy.to_string(),
            needed,
            have: rig.arms.len(),
        });
    }
    if settings.strategy == Strategy::Em && rig.electromagnet.max_field_mt <= 0.0 {
        return Err(PlanError::NoElectromagnet);
    }
    if needed > 0 {
        let r = settings.seeds.outer_radius;
        let reach = |arm: &crate::rig::Arm| {
            c.points().iter().step_by(8).any(|p| {
                let d = (nalgebra::Point2::new(arm.base().x, arm.base().y) - p).norm();
                let (lo, hi) = arm.reach();
                d + r >= lo && d - r <= hi
            })
        };
        if rig.arms.iter().filter(|a| reach(a)).count() < needed.min(1) {
            return Err(PlanError::RigCannotReach { radius_mm: r * 1e3 });
        }
    }
    Ok(())
}

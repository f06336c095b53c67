//! What the planner returns: the plan, its steps and their numbers.

use super::super::bound::DepthBound;
use super::super::condition::{Condition, Strategy};
use super::super::evaluate::SampleState;
use super::super::transition::TransitionResult;

/// A planned step with its predicted equilibria.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedStep {
    /// First and last sample index (inclusive; the last is the next step's first).
    pub range: (usize, usize),
    /// The magnetic condition.
    pub condition: Condition,
    /// Equilibria of the final pass, one per sample.
    pub samples: Vec<SampleState>,
    /// Their minimum wall distance, m.
    pub min_clearance: f64,
    /// The same if the robot lay on the centerline, m.
    pub ideal_min_clearance: f64,
    /// The segmentation's (coarse) score of the step as segmented, before a handoff or a
    /// hold moved its ends, m.
    pub coarse_score: f64,
    /// The refinement's minimum clearance for the step's condition, m: before the final
    /// pass, or in it for a condition refined there from the robot's state (continued,
    /// lifted off the wall). `None` when the step's condition was not refined for it: the
    /// previous step's condition held, or a member of the evolution kept as found (its
    /// search score is in another model: dipole field, coarse rod, no walls).
    pub refined_score: Option<f64>,
    /// Whether the electromagnet was allowed.
    pub em_allowed: bool,
    /// The move to the next step (none after the last).
    pub transition: Option<TransitionResult>,
    /// Per sample: the best clearance any condition found reaches at that depth alone
    /// ([`crate::plan::bound`]).
    pub bound: Vec<Option<DepthBound>>,
}

impl PlannedStep {
    /// The smallest per-depth bound over the step's samples, m: what the step could at best
    /// have had, had every depth its own condition.
    pub fn bound_min_clearance(&self) -> Option<f64> {
        self.bound
            .iter()
            .flatten()
            .map(|b| b.clearance)
            .reduce(f64::min)
    }
}

/// A plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The strategy used.
    pub strategy: Strategy,
    /// Steps in insertion order.
    pub steps: Vec<PlannedStep>,
    /// Insertion depths of the samples, m.
    pub depths: Vec<f64>,
    /// Wall-clock time, s.
    pub planning_time_s: f64,
    /// Wall-clock time of each stage, s.
    pub stage_times_s: Vec<(&'static str, f64)>,
}

impl Plan {
    /// Mean over steps of the per-step minimum wall distance, m.
    pub fn mean_min_clearance(&self) -> f64 {
        self.steps.iter().map(|s| s.min_clearance).sum::<f64>() / self.steps.len().max(1) as f64
    }

    /// Worst per-step minimum wall distance, m.
    pub fn worst_min_clearance(&self) -> f64 {
        self.steps
            .iter()
            .map(|s| s.min_clearance)
            .fold(f64::INFINITY, f64::min)
    }

    /// Mean over steps of [`PlannedStep::bound_min_clearance`], m.
    pub fn bound_mean_min_clearance(&self) -> Option<f64> {
        let v: Option<Vec<f64>> = self.steps.iter().map(|s| s.bound_min_clearance()).collect();
        v.filter(|v| !v.is_empty())
            .map(|v| v.iter().sum::<f64>() / v.len() as f64)
    }

    /// Worst [`PlannedStep::bound_min_clearance`], m.
    pub fn bound_worst_min_clearance(&self) -> Option<f64> {
        self.steps
            .iter()
            .filter_map(|s| s.bound_min_clearance())
            .reduce(f64::min)
    }

    /// The mean if the robot lay on the centerline, m.
    pub fn ideal_mean_min_clearance(&self) -> f64 {
        self.steps
            .iter()
            .map(|s| s.ideal_min_clearance)
            .sum::<f64>()
            / self.steps.len().max(1) as f64
    }
}

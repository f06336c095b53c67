//! The Monte Carlo over the uncertainty set and its verdict, `check.json` (format
//! `magplan.check/1`, SPEC §8): per step and per move the clearance's minimum, 5th
//! percentile and median over the draws and the share of draws in which the robot touches
//! a wall (comes within its radius).

use std::path::Path;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::draw::{Draw, Rng};
use super::run::{PlanRun, RunOutcome, RunStep};
use crate::robust::Uncertainty;

/// The format tag of `check.json`.
pub const CHECK_FORMAT: &str = "magplan.check/1";

/// How many draws and from which seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckSettings {
    /// Random draws from the set (default 200).
    pub draws: usize,
    /// Seed of the draws (default 1): the same seed gives the same verdict.
    pub seed: u64,
}

impl Default for CheckSettings {
    fn default() -> Self {
        Self {
            draws: 200,
            seed: 1,
        }
    }
}

/// The nominal run and every draw's.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckRuns {
    /// The run with no error (in the set's known background).
    pub nominal: RunOutcome,
    /// The draws' runs, in draw order.
    pub draws: Vec<RunOutcome>,
    /// Within this of a wall the robot touches, m.
    pub robot_radius: f64,
}

/// Runs `plan` nominally and under `settings.draws` draws from `set`, in parallel;
/// `tick` is called after each draw (for a progress bar).
pub fn check(
    plan: &PlanRun,
    set: &Uncertainty,
    settings: &CheckSettings,
    tick: &(dyn Fn() + Sync),
) -> CheckRuns {
    let (arms, placements) = (plan.rig.arms.len(), plan.placements());
    let nominal = plan.run(&Draw::nominal(set, arms, placements));
    let draws = (0..settings.draws)
        .into_par_iter()
        .map(|i| {
            let mut rng = Rng::for_draw(settings.seed, i as u64);
            let out = plan.run(&Draw::random(set, arms, placements, &mut rng));
            tick();
            out
        })
        .collect();
    CheckRuns {
        nominal,
        draws,
        robot_radius: plan.robot_radius(),
    }
}

/// A clearance over the draws, mm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spread {
    /// The smallest.
    pub min: f64,
    /// The 5th percentile (linear between order statistics).
    pub p5: f64,
    /// The median.
    pub median: f64,
}

impl Spread {
    fn of(values_m: &[f64]) -> Self {
        let mut v: Vec<f64> = values_m.iter().map(|x| x * 1e3).collect();
        v.sort_by(f64::total_cmp);
        Self {
            min: v.first().copied().unwrap_or(f64::NAN),
            p5: quantile(&v, 0.05),
            median: quantile(&v, 0.5),
        }
    }
}

/// Quantile `q` of sorted values, linear between order statistics.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        n => {
            let x = q * (n - 1) as f64;
            let (i, f) = (x.floor() as usize, x.fract());
            let next = sorted[(i + 1).min(n - 1)];
            sorted[i] + (next - sorted[i]) * f
        }
    }
}

/// One step's or move's verdict.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckItem {
    /// The step's `index` in plan.json (for a move: the step it leaves).
    pub step: usize,
    /// Its smallest wall distance in the nominal run, mm.
    pub nominal_min_wall_distance_mm: f64,
    /// For a step, the per-depth bound's smallest value over its samples (plan.json's
    /// `best_possible_min_wall_distance_mm`), mm: where the bound itself lies near the
    /// wall, no condition found holds the robot clear at those depths even in the nominal
    /// model, and a step that touches under the set there meets the rig's limit, not the
    /// planner's. Absent for moves and for plans without the bound.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bound_min_wall_distance_mm: Option<f64>,
    /// Its smallest wall distance over the draws, mm.
    pub min_wall_distance_mm: Spread,
    /// Share of draws in which the robot touches a wall in it.
    pub touching_share: f64,
}

/// The whole plan's verdict.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckSummary {
    /// Share of draws in which the robot touches a wall in any step or move.
    pub touching_share: f64,
    /// Share of draws in which it touches in any step (the moves left out).
    pub steps_touching_share: f64,
    /// Mean over the steps of their nominal minimum wall distance, mm.
    pub nominal_mean_min_wall_distance_mm: f64,
    /// Mean over the steps of their median over the draws, mm.
    pub median_mean_min_wall_distance_mm: f64,
    /// Mean over the steps of their 5th percentile over the draws, mm.
    pub robust_mean_min_wall_distance_mm: f64,
    /// The worst step's 5th percentile, mm.
    pub robust_worst_min_wall_distance_mm: f64,
    /// The smallest wall distance of any step in any draw, mm.
    pub worst_min_wall_distance_mm: f64,
    /// Share of draws in which some equilibrium did not converge to a stable state.
    pub unsound_share: f64,
}

/// `check.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckFile {
    /// Always [`CHECK_FORMAT`].
    pub format: String,
    /// The plan checked, as given.
    pub plan: String,
    /// Draws made.
    pub draws: usize,
    /// Their seed.
    pub seed: u64,
    /// The robot's radius: within it of a wall the robot touches, mm.
    pub robot_radius_mm: f64,
    /// The set drawn from.
    pub uncertainty: Uncertainty,
    /// Per step, in order.
    pub steps: Vec<CheckItem>,
    /// Per move, in order.
    pub moves: Vec<CheckItem>,
    /// Over the plan.
    pub summary: CheckSummary,
    /// Wall-clock time of the check, s.
    pub time_s: f64,
}

impl CheckRuns {
    /// The verdict as `check.json` holds it; `steps` are the plan's, which the runs ran
    /// (they name each step by its plan.json index and carry its per-depth bound).
    pub fn to_file(
        &self,
        plan: &Path,
        steps: &[RunStep],
        set: &Uncertainty,
        settings: &CheckSettings,
        time_s: f64,
    ) -> CheckFile {
        let r = self.robot_radius;
        let item = |k: usize, bound: Option<f64>, of: &dyn Fn(&RunOutcome) -> f64| {
            let values: Vec<f64> = self.draws.iter().map(of).collect();
            CheckItem {
                step: steps[k].index,
                nominal_min_wall_distance_mm: of(&self.nominal) * 1e3,
                bound_min_wall_distance_mm: bound,
                min_wall_distance_mm: Spread::of(&values),
                touching_share: share(values.iter().map(|&v| v < r)),
            }
        };
        let moves: Vec<CheckItem> = (0..self.nominal.moves.len())
            .map(|k| item(k, None, &|o: &RunOutcome| o.moves[k]))
            .collect();
        let steps: Vec<CheckItem> = (0..self.nominal.steps.len())
            .map(|k| item(k, steps[k].bound_mm, &|o: &RunOutcome| o.steps[k]))
            .collect();
        let mean = |f: &dyn Fn(&CheckItem) -> f64| {
            steps.iter().map(f).sum::<f64>() / steps.len().max(1) as f64
        };
        let touches = |v: &[f64]| v.iter().any(|&c| c < r);
        let summary = CheckSummary {
            touching_share: share(
                self.draws
                    .iter()
                    .map(|d| touches(&d.steps) || touches(&d.moves)),
            ),
            steps_touching_share: share(self.draws.iter().map(|d| touches(&d.steps))),
            nominal_mean_min_wall_distance_mm: mean(&|s| s.nominal_min_wall_distance_mm),
            median_mean_min_wall_distance_mm: mean(&|s| s.min_wall_distance_mm.median),
            robust_mean_min_wall_distance_mm: mean(&|s| s.min_wall_distance_mm.p5),
            robust_worst_min_wall_distance_mm: steps
                .iter()
                .map(|s| s.min_wall_distance_mm.p5)
                .fold(f64::INFINITY, f64::min),
            worst_min_wall_distance_mm: steps
                .iter()
                .map(|s| s.min_wall_distance_mm.min)
                .fold(f64::INFINITY, f64::min),
            unsound_share: share(self.draws.iter().map(|d| d.unsound > 0)),
        };
        CheckFile {
            format: CHECK_FORMAT.into(),
            plan: plan.display().to_string(),
            draws: settings.draws,
            seed: settings.seed,
            robot_radius_mm: r * 1e3,
            uncertainty: set.clone(),
            steps,
            moves,
            summary,
            time_s,
        }
    }
}

fn share(flags: impl Iterator<Item = bool>) -> f64 {
    let (mut yes, mut n) = (0usize, 0usize);
    for f in flags {
        yes += usize::from(f);
        n += 1;
    }
    if n == 0 { 0.0 } else { yes as f64 / n as f64 }
}

impl CheckFile {
    /// As pretty JSON (every number at full precision).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("check values serialise")
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_between_order_statistics() {
        let v: Vec<f64> = (0..=20).map(f64::from).collect();
        assert_eq!(quantile(&v, 0.5), 10.0);
        assert_eq!(quantile(&v, 0.05), 1.0);
        assert_eq!(quantile(&[3.0], 0.05), 3.0);
        assert!((quantile(&[0.0, 1.0], 0.05) - 0.05).abs() < 1e-15);
        let s = Spread::of(&[2e-3, 1e-3, 3e-3]);
        assert_eq!((s.min, s.median), (1.0, 2.0));
        assert!((s.p5 - 1.1).abs() < 1e-12);
    }

    /// A step named `index` with per-depth bound `bound_mm` (what the verdict reads of it).
    pub(crate) fn step(index: usize, bound_mm: Option<f64>) -> RunStep {
        RunStep {
            index,
            condition: crate::plan::Condition::none(),
            poses: Vec::new(),
            legs: Vec::new(),
            made: super::super::run::Made::Move,
            bound_mm,
        }
    }

    /// A run whose steps and moves keep these smallest wall distances, m.
    pub(crate) fn run(steps: &[f64], moves: &[f64]) -> RunOutcome {
        RunOutcome {
            steps: steps.to_vec(),
            moves: moves.to_vec(),
            unsound: 0,
        }
    }

    #[test]
    fn the_verdict_counts_touching_draws_per_item_and_over_the_plan() {
        let runs = CheckRuns {
            nominal: run(&[2e-3, 1e-3], &[1.5e-3]),
            draws: vec![
                run(&[2e-3, 0.2e-3], &[1e-3]),
                run(&[1e-3, 1e-3], &[0.1e-3]),
                run(&[1e-3, 1e-3], &[1e-3]),
                run(&[1e-3, 1e-3], &[1e-3]),
            ],
            robot_radius: 0.3e-3,
        };
        let f = runs.to_file(
            Path::new("p.json"),
            &[step(1, Some(2.5)), step(2, None)],
            &Uncertainty::default(),
            &CheckSettings::default(),
            0.0,
        );
        assert_eq!(f.steps[1].touching_share, 0.25);
        assert_eq!(f.moves[0].touching_share, 0.25);
        assert_eq!(f.summary.touching_share, 0.5);
        assert_eq!(f.summary.steps_touching_share, 0.25);
        assert_eq!(f.summary.nominal_mean_min_wall_distance_mm, 1.5);
        assert!((f.summary.worst_min_wall_distance_mm - 0.2).abs() < 1e-12);
        assert_eq!(f.steps[1].step, 2);
        assert_eq!(f.steps[0].bound_min_wall_distance_mm, Some(2.5));
        assert_eq!(f.steps[1].bound_min_wall_distance_mm, None);
        assert_eq!(f.moves[0].bound_min_wall_distance_mm, None);
        let back: CheckFile = serde_json::from_str(&f.to_json()).unwrap();
        assert_eq!(back, f);
    }
}

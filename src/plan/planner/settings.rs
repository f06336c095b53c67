//! The planner's settings and the evaluators they make.

use super::super::bound::BoundSettings;
use super::super::condition::Strategy;
use super::super::continuous::ContinuousSettings;
use super::super::evaluate::Evaluator;
use super::super::evolve::EvolveSettings;
use super::super::insertion::Lumen;
use super::super::objective::{Objective, RobustScoring};
use super::super::path_move::PathSettings;
use super::super::refine::RefineSettings;
use super::super::search::{SampledSeedSettings, WindowSearchSettings};
use super::super::segment::StepMean;
use super::super::transition::TransitionSettings;
use crate::field::FieldModel;
use crate::rig::Rig;
use crate::robust::Uncertainty;
use crate::rod::{Discretisation, Robot, SolverSettings};

/// Settings of [`super::plan`] (lengths in m).
#[derive(Debug, Clone, PartialEq)]
pub struct PlanSettings {
    /// Which sources to use.
    pub strategy: Strategy,
    /// What the search, the segmentation, the refinement and the final pass's ranking
    /// maximise: the robust clearance over [`PlanSettings::uncertainty`] (default, SPEC §7)
    /// or the nominal clearance. The samples plan.json reports are nominal either way.
    pub objective: Objective,
    /// The uncertainty set (SPEC §8): its known background field enters every evaluator's
    /// field under both objectives; the set scores samples under [`Objective::Robust`].
    pub uncertainty: Uncertainty,
    /// At most this many steps.
    pub max_steps: usize,
    /// How the segmentation's second objective averages the steps (after the worst step):
    /// by the share of the insertion each covers (default), or each step once.
    pub step_mean: StepMean,
    /// First insertion depth planned, m.
    pub start_depth: f64,
    /// Largest spacing of samples, m (SPEC: at most 1 mm).
    pub sample_spacing: f64,
    /// Steps start and end every this many samples.
    pub breakpoint_every: usize,
    /// A global search is seeded every this many samples.
    pub anchor_every: usize,
    /// Each seed is tried this many samples either side of its anchor.
    pub window: usize,
    /// The global search at each anchor.
    pub seeds: SampledSeedSettings,
    /// Rod solver for the global search and the segmentation.
    pub coarse_solver: SolverSettings,
    /// Field model for the global search's sampling.
    pub search_model: FieldModel,
    /// Rod solver for refinement.
    pub refine_solver: SolverSettings,
    /// Field model of the segmentation, the refinement, the tracking and the moves: the
    /// exact field's table, which is within 1e-6 of it and a few times faster. The samples
    /// and the per-depth bound that plan.json reports are solved with the exact field.
    pub refine_model: FieldModel,
    /// Rod solver of the final pass (what plan.json reports).
    pub final_solver: SolverSettings,
    /// Pool conditions refined per step (at the segmentation's fidelity) before the
    /// best is refined finely.
    pub step_seeds: usize,
    /// That multi-start refinement.
    pub step_search: RefineSettings,
    /// How many of its best results are refined finely.
    pub fine_candidates: usize,
    /// How many of a step's candidates (best first) the final pass tries, besides holding
    /// the previous step's condition and that condition refined from the robot's state
    /// (with [`PlanSettings::refine`]).
    pub final_candidates: usize,
    /// Refinement.
    pub refine: RefineSettings,
    /// The short refinement of each anchor's best seeds.
    pub anchor_refine: RefineSettings,
    /// How many of each anchor's best seeds get that refinement.
    pub anchor_refine_count: usize,
    /// Samples either side of an anchor in that refinement.
    pub anchor_refine_half_window: usize,
    /// The global search over a step's own samples, whose best join the step's
    /// multi-start refinement, for steps that the pool holds below `window_search_below`.
    pub step_window_search: WindowSearchSettings,
    /// Steps whose best pool condition holds less than this get that search, m.
    pub window_search_below: f64,
    /// The evolutionary search over a step's conditions ([`crate::plan::evolve`]), whose kept
    /// members join the step's candidates, and with it every candidate's move ranked both
    /// straight in and lifted: off by default (about 2 minutes on the serpentine, not
    /// seconds).
    pub evolve: Option<EvolveSettings>,
    /// Transitions.
    pub transition: TransitionSettings,
    /// Waypoints a transition may pass through when the direct move is not clean.
    pub transition_waypoints: usize,
    /// Moves planned as paths of optimised nodes ([`crate::plan::path_move`]) where the
    /// straight, lifted and waypoint moves are not clean (`None`: never).
    pub path_move: Option<PathSettings>,
    /// Where the kept candidate's move is safe but touches a wall, at most this many more
    /// candidates (within `safe_move_tolerance` of it) are made, for a clean move.
    pub clean_move_attempts: usize,
    /// A step's candidate this close to the best step clearance may be taken for a
    /// cleaner move into it, m.
    pub transition_tolerance: f64,
    /// Of the refinement's best candidates for a step, this many are also refined from the
    /// robot's state at the step's start in the final pass (as the previous step's
    /// condition always is): the refinement starts from the centred shape, the robot does
    /// not.
    pub continued_candidates: usize,
    /// Partial plans the final pass carries from step to step (1: greedy, each step
    /// takes its best candidate; more: runners-up are made too and the best plans kept,
    /// by broken moves, then samples on walls something holds clear, then the sum of
    /// step minima, at about this many times the pass's cost).
    pub final_beam: usize,
    /// Most samples the final pass moves a step's boundary by to keep the robot off a
    /// wall that something holds it clear of (the final pass, `plan::final_pass`): a handoff (the next
    /// step made from up to this many samples earlier, where a step ends on such a wall)
    /// or a hold (the step held up to this many samples longer, where the move into the
    /// next puts the robot on one). 0: neither.
    pub max_boundary_shift: usize,
    /// A kept candidate whose step, made for real after its move, falls further than this
    /// below its ranking gives way to the next candidate, m.
    pub final_tolerance: f64,
    /// A kept candidate whose move has an increment that did not converge gives way to one
    /// with a safe move that ranks at most this much lower, m. (One whose move snaps
    /// through gives way to any candidate that passes.)
    pub safe_move_tolerance: f64,
    /// The per-depth bound ([`crate::plan::bound`]).
    pub bound: BoundSettings,
    /// Gap kept beyond the rig's minimum while sampling with the search's field model, m
    /// (where the dipole is a poor model of the cylinder, close to the magnet).
    pub search_extra_gap: f64,
    /// Margin inside the electromagnet sphere required of the centred free part before
    /// the electromagnet is considered for a step, m.
    pub em_margin: f64,
    /// Plan a condition per sample instead of held steps ([`crate::plan::continuous`]; `None`,
    /// the default: steps). The segmentation's, the steps' and the final pass's settings
    /// then do not apply.
    pub continuous: Option<ContinuousSettings>,
}

impl Default for PlanSettings {
    fn default() -> Self {
        let solver = |h: f64, tol: f64| SolverSettings {
            discretisation: Discretisation {
                max_element_length_m: h,
                min_elements: 4,
            },
            tolerance_rad: tol,
            ..SolverSettings::default()
        };
        Self {
            strategy: Strategy::Hybrid,
            objective: Objective::Robust,
            uncertainty: Uncertainty::default(),
            max_steps: 20,
            step_mean: StepMean::ByLength,
            start_depth: 2e-3,
            sample_spacing: 1e-3,
            breakpoint_every: 2,
            anchor_every: 4,
            window: 12,
            seeds: SampledSeedSettings::default(),
            coarse_solver: SolverSettings {
                continuation: false,
                max_iterations: 40,
                ..solver(2e-3, 1e-7)
            },
            search_model: FieldModel::Dipole,
            refine_solver: SolverSettings {
                max_iterations: 60,
                ..solver(1e-3, 1e-8)
            },
            refine_model: FieldModel::Tabulated,
            // No load-stepping restart from the straight rod: that would leave the robot's
            // branch; a warm start that fails to converge is reported as such.
            final_solver: SolverSettings {
                continuation: false,
                max_iterations: 40,
                ..SolverSettings::default()
            },
            step_seeds: 4,
            fine_candidates: 2,
            final_candidates: 4,
            step_search: RefineSettings {
                max_iterations: 4,
                ..RefineSettings::default()
            },
            refine: RefineSettings::default(),
            anchor_refine: RefineSettings {
                max_iterations: 4,
                ..RefineSettings::default()
            },
            anchor_refine_count: 4,
            anchor_refine_half_window: 1,
            step_window_search: WindowSearchSettings::default(),
            window_search_below: 1.5e-3,
            evolve: None,
            transition: TransitionSettings::default(),
            transition_waypoints: 3,
            path_move: Some(PathSettings::default()),
            clean_move_attempts: 3,
            transition_tolerance: 0.15e-3,
            continued_candidates: 1,
            final_beam: 1,
            max_boundary_shift: 3,
            final_tolerance: 0.3e-3,
            safe_move_tolerance: 0.3e-3,
            bound: BoundSettings::default(),
            em_margin: 1e-3,
            search_extra_gap: 1e-3,
            continuous: None,
        }
    }
}

impl PlanSettings {
    /// The evaluator the global search samples with: its rod, its field model and its
    /// extra gap.
    pub fn sampler<'a>(
        &self,
        robot: &'a Robot,
        rig: &'a Rig,
        lumen: &'a dyn Lumen,
    ) -> Evaluator<'a> {
        Evaluator {
            extra_gap: self.search_extra_gap,
            background: self.uncertainty.background_field(),
            ..Evaluator::new(robot, rig, lumen, self.coarse_solver, self.search_model)
        }
    }

    /// The planner's evaluator of `robot` in `lumen` on `rig` with `solver` and `model`:
    /// the known background field in every field, samples scored by `scoring` (`None`:
    /// nominal).
    pub fn evaluator<'a>(
        &self,
        robot: &'a Robot,
        rig: &'a Rig,
        lumen: &'a dyn Lumen,
        scoring: Option<&'a RobustScoring>,
        solver: SolverSettings,
        model: FieldModel,
    ) -> Evaluator<'a> {
        Evaluator {
            background: self.uncertainty.background_field(),
            robust: scoring,
            ..Evaluator::new(robot, rig, lumen, solver, model)
        }
    }

    /// The planner's evaluator of the moves between steps: the search's rod and the
    /// refinement's field model, the walls pushing back, scored nominally whatever the
    /// objective (moves are simulated and reported nominally).
    pub fn mover<'a>(&self, robot: &'a Robot, rig: &'a Rig, lumen: &'a dyn Lumen) -> Evaluator<'a> {
        Evaluator {
            walls: true,
            ..self.evaluator(
                robot,
                rig,
                lumen,
                None,
                self.coarse_solver,
                self.refine_model,
            )
        }
    }

    /// How the planner's evaluators score samples: `Some` under [`Objective::Robust`].
    pub fn robust_scoring(&self) -> Option<RobustScoring> {
        (self.objective == Objective::Robust).then(|| RobustScoring {
            uncertainty: self.uncertainty.clone(),
            estimate: Default::default(),
            resolve: Default::default(),
        })
    }
}

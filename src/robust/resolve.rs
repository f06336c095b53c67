//! Re-solving one sample under a perturbation, as the robot would follow it: the
//! parameters stepped from nominal to the perturbed values, each step warm-started from the
//! last, so the robot stays on its branch until that branch ends at a fold and then jumps.
//!
//! Each step solves with the ordinary solver (no load-stepping from the straight rod,
//! which could land on another branch). A step that fails to converge, or moves a node by
//! more than [`ResolveSettings::max_node_move_m`], is halved, up to
//! [`ResolveSettings::max_halvings`] times. On a branch the move shrinks with the step;
//! when it does not (the smallest step still moves a node that far, to a stable
//! equilibrium), the branch has ended inside the step: that is a jump, accepted and
//! recorded, and the continuation goes on from where the robot landed.

use super::model::{Parameter, SampleModel, SensitivityError};
use crate::rod::{
    DiscreteRod, Equilibrium, RodProblem, SolverSettings, Start, Walls, solve_discrete,
};

/// How a perturbed sample is followed (lengths in m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResolveSettings {
    /// Equal continuation steps from nominal to the perturbation (default 4).
    pub steps: usize,
    /// Largest node move accepted in one step before it is halved, m (default 0.5 mm).
    pub max_node_move_m: f64,
    /// Halvings of a step before a large move counts as a jump (default 6: 1/256 of the
    /// perturbation with 4 steps).
    pub max_halvings: usize,
}

impl Default for ResolveSettings {
    fn default() -> Self {
        Self {
            steps: 4,
            max_node_move_m: 0.5e-3,
            max_halvings: 6,
        }
    }
}

/// A perturbed sample, followed from nominal.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    /// The equilibrium reached (the last attempt when the continuation stopped short).
    pub eq: Equilibrium,
    /// Its clearance (minimum node wall distance), m.
    pub clearance_m: f64,
    /// Fraction of the perturbation reached (1 when the continuation completed).
    pub reached: f64,
    /// Whether the robot jumped on the way (a fold).
    pub jumped: bool,
    /// The fraction of the perturbation at which it first jumped.
    pub jump_at: Option<f64>,
    /// Largest node move of one accepted step, m.
    pub largest_move_m: f64,
    /// Rod solves made.
    pub solves: usize,
}

impl Resolved {
    /// Whether the whole perturbation was followed to a converged, stable equilibrium.
    pub fn is_sound(&self) -> bool {
        self.reached >= 1.0 && self.eq.converged && self.eq.stable
    }
}

/// Follows `nominal`, an equilibrium of `model`, to the perturbation `shifts` (see the
/// module documentation), with the walls pushing back when [`SampleModel::contact`] says
/// so; the clearance is measured against `walls`.
pub fn resolve(
    model: &SampleModel,
    nominal: &Equilibrium,
    shifts: &[(Parameter, f64)],
    walls: &dyn Walls,
    settings: &ResolveSettings,
) -> Result<Resolved, SensitivityError> {
    let solver = SolverSettings {
        continuation: false,
        ..model.solver
    };
    let full = 1.0 / settings.steps.max(1) as f64;
    let smallest = full / 2f64.powi(settings.max_halvings as i32);
    let (mut reached, mut step) = (0.0, full);
    let mut current = nominal.clone();
    let mut out = Resolved {
        eq: nominal.clone(),
        clearance_m: 0.0,
        reached: 0.0,
        jumped: false,
        jump_at: None,
        largest_move_m: 0.0,
        solves: 0,
    };
    while reached < 1.0 {
        let target = (reached + step).min(1.0);
        let scaled: Vec<(Parameter, f64)> = shifts.iter().map(|&(p, d)| (p, d * target)).collect();
        let (robot, field) = model.perturbed(&scaled)?;
        let rod = DiscreteRod::new(&robot, &solver.discretisation);
        let problem = RodProblem {
            robot: &robot,
            base: model.base,
            field: &field,
            contact: model.contact,
        };
        let eq = solve_discrete(&rod, &problem, &solver, Start::Angles(&current.theta));
        out.solves += 1;
        let moved = eq.largest_node_distance(&current);
        let sound = eq.converged && eq.stable;
        let at_smallest = step <= smallest * (1.0 + 1e-9);
        if sound && (moved <= settings.max_node_move_m || at_smallest) {
            if moved > settings.max_node_move_m {
                out.jumped = true;
                out.jump_at.get_or_insert(target);
            }
            out.largest_move_m = out.largest_move_m.max(moved);
            reached = target;
            current = eq;
            step = (2.0 * step).min(full);
        } else if !at_smallest {
            step *= 0.5;
        } else {
            // The smallest step found no stable equilibrium: stop here.
            out.eq = eq;
            out.reached = reached;
            out.clearance_m = clearance(walls, &out.eq);
            return Ok(out);
        }
    }
    out.clearance_m = clearance(walls, &current);
    out.eq = current;
    out.reached = 1.0;
    Ok(out)
}

/// The minimum node wall distance, m.
fn clearance(walls: &dyn Walls, eq: &Equilibrium) -> f64 {
    eq.centerline
        .iter()
        .map(|p| walls.wall_distance(p))
        .fold(f64::INFINITY, f64::min)
}

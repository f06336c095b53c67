//! The move into a step's kept candidate, made in full ([`super::super::full_move`]) with
//! waypoints from the pool.

use super::super::condition::Condition;
use super::super::evaluate::SampleState;
use super::super::full_move::MoveSite;
use super::super::planner::PlannedStep;
use super::super::transition::TransitionResult;
use super::FinalPass;
use super::making::Making;

impl Making<'_, '_> {
    /// The move into `cond` in full at the step's first depth, from the robot's state at
    /// the step before's end ([`MoveSite::full_move`], on the route it was ranked on:
    /// lifted over the robot or straight), through this step's [`Making::waypoints`].
    pub(super) fn full_move(
        &self,
        (prev, start): (&PlannedStep, &SampleState),
        cond: &Condition,
        lifted: bool,
    ) -> TransitionResult {
        let site = MoveSite {
            ev: self.pass.mover,
            pose: &self.range[0],
            start,
            em_allowed: self.cands.allowed,
            settings: self.pass.settings,
        };
        site.full_move(&prev.condition, cond, lifted, &|| self.waypoints())
    }

    /// The pool's conditions that hold the robot best at the step's first depth: the
    /// waypoints of a split move and the relay's helpers, best first
    /// ([`PlanSettings::transition_waypoints`](super::super::planner::PlanSettings) of them).
    fn waypoints(&self) -> Vec<Condition> {
        let FinalPass {
            settings,
            rows,
            pool,
            ..
        } = self.pass;
        let k = self.iv.start;
        let mut via: Vec<(f64, usize)> = rows
            .iter()
            .enumerate()
            .filter(|(_, row)| row[k] > f64::NEG_INFINITY)
            .map(|(ci, row)| (row[k], ci))
            .collect();
        via.sort_by(|a, b| b.0.total_cmp(&a.0));
        via.iter()
            .take(settings.transition_waypoints)
            .map(|&(_, ci)| pool[ci].clone())
            .collect()
    }
}

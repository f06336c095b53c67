//! The stages of extending a partial plan by one step ([`FinalPass::expand`]) that are the
//! step's own: its candidates tried, the runners-up a beam keeps, and each made step as a
//! child of the beam.

use rayon::prelude::*;

use super::super::condition::Condition;
use super::super::planner::PlannedStep;
use super::beam::{Child, avoidable_in};
use super::choice::{Made, Tried, fallback_order};
use super::making::Making;

impl Making<'_, '_> {
    /// Every candidate of the step previewed: the refinement's best
    /// [`PlanSettings::final_candidates`](super::super::planner::PlanSettings) and the
    /// previous condition, on each of [`Making::routes`]; the previous condition and the
    /// refinement's best `continued_candidates`, each refined over this step from the
    /// robot's state at its start ([`Making::continued`]); and the evolution's, when on.
    pub(super) fn candidates(&self) -> Vec<Tried> {
        let settings = self.pass.settings;
        let (prev, cands) = (self.prev, self.cands);
        let mut options: Vec<(Condition, Option<f64>)> = cands
            .list
            .iter()
            .take(settings.final_candidates.max(1))
            .map(|(c, score)| (c.clone(), Some(*score)))
            .collect();
        if let Some((p, _)) = prev
            && !options.iter().any(|(c, _)| *c == p.condition)
        {
            options.push((p.condition.clone(), None));
        }
        // The refinement's candidates start centred; refined from the robot's state they
        // follow the branch the robot is really on. The previous condition's move is
        // short; where a candidate's move leaves the robot pinned on a wall, these can
        // still hold it clear.
        let continued_from: Vec<&Condition> = prev
            .map(|(p, _)| {
                let best = cands
                    .list
                    .iter()
                    .map(|(c, _)| c)
                    .filter(|c| **c != p.condition);
                std::iter::once(&p.condition)
                    .chain(best.take(settings.continued_candidates))
                    .collect()
            })
            .unwrap_or_default();
        let routes = self.routes();
        let (mut tried, (continued, evolved)): (Vec<Tried>, _) = rayon::join(
            || {
                options
                    .into_par_iter()
                    .flat_map_iter(|o| routes.iter().map(move |&l| self.preview(o.clone(), l)))
                    .collect()
            },
            || {
                let continued: Vec<Tried> = continued_from
                    .par_iter()
                    .filter_map(|c| self.continued(c).map(|o| self.preview(o, false)))
                    .collect();
                (continued, self.evolved())
            },
        );
        tried.extend(continued);
        tried.extend(evolved.into_iter().flatten());
        tried
    }

    /// With a beam, the runners-up beside the step `made` of `tried`: the next candidates
    /// by step clearance ([`fallback_order`]), each made and lifted off as the chosen one
    /// ([`Making::make`], [`Making::lift_off`] with the step's `clear_at`), kept where it
    /// passes as the chosen one must.
    pub(super) fn runners(&self, tried: &[Tried], clear_at: &[f64], made: &Made) -> Vec<Made> {
        let settings = self.pass.settings;
        let runners: Vec<usize> = fallback_order(tried, made.pick)
            .into_iter()
            .skip(1)
            .filter(|&i| !tried[..i].iter().any(|t| t.condition == tried[i].condition))
            .filter(|&i| tried[i].condition != tried[made.pick].condition)
            .take(settings.final_beam.saturating_sub(1))
            .collect();
        runners
            .into_par_iter()
            .map(|i| self.lift_off(tried, clear_at, self.make(&tried[i], i)))
            .filter(|a| {
                a.limits
                    && a.sound
                    && !a.snaps
                    && a.min_clearance >= tried[a.pick].nominal - settings.final_tolerance
            })
            .collect()
    }

    /// The step `made` (of `tried`) as a child of the beam: its condition (the lift-off's
    /// where there is one), samples and the move into it, and what it leaves on walls
    /// something holds clear of (`clear_at`).
    pub(super) fn child(&self, tried: &[Tried], clear_at: &[f64], made: Made) -> Child {
        let (iv, cands, ideal) = (self.iv, self.cands, self.pass.ideal);
        let (condition, refined_score) = match made.lift_off.clone() {
            Some((c, score)) => (c, Some(score)),
            None => (
                tried[made.pick].condition.clone(),
                tried[made.pick].refined_score,
            ),
        };
        let releases = self.releases(clear_at, &made);
        Child {
            ok: made.limits && !made.snaps,
            avoidable: avoidable_in(&made.samples, clear_at) + usize::from(releases),
            releases,
            into: made.transition,
            step: PlannedStep {
                range: (iv.start, iv.end),
                condition,
                samples: made.samples,
                min_clearance: made.min_clearance,
                ideal_min_clearance: ideal[iv.start..=iv.end]
                    .iter()
                    .copied()
                    .fold(f64::INFINITY, f64::min),
                coarse_score: cands.coarse_score,
                refined_score,
                em_allowed: cands.allowed,
                transition: None,
                bound: Vec::new(),
            },
        }
    }
}

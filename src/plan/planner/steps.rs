//! The steps' refinement (stage 5 of [`super::plan_with_seeder`]): each step's candidate
//! conditions, a few of the pool's best refined at the segmentation's fidelity and the best
//! of those refined finely.

use rayon::prelude::*;

use super::super::condition::Condition;
use super::super::final_pass::StepCandidates;
use super::super::refine::refine;
use super::super::search::{SampledSeeder, window_search};
use super::super::segment::Interval;
use super::Planning;
use super::pool::PoolScores;

impl Planning<'_> {
    /// Stage 5: refines each of `steps`: a few candidates, the best of them refined finely.
    pub(super) fn refine_steps(
        &self,
        rows: &[Vec<f64>],
        scores: &PoolScores,
        steps: &[Interval],
    ) -> Vec<StepCandidates> {
        self.progress.stage("refinement", steps.len() as u64);
        steps
            .par_iter()
            .map(|iv| self.refine_step(rows, scores, iv))
            .collect()
    }

    /// The candidates of step `iv`, best first.
    fn refine_step(&self, rows: &[Vec<f64>], scores: &PoolScores, iv: &Interval) -> StepCandidates {
        let (settings, work) = (self.settings, self.work);
        let (coarse_score, _) = scores.get(*iv).expect("chosen steps have scores");
        let allowed = work.em_ok[iv.start..=iv.end].iter().all(|&x| x);
        let range = &work.poses[iv.start..=iv.end];
        let mut seeds = pool_starts(rows, scores, iv, settings.step_seeds);
        // And the depths' own optima at the step's start, middle and end.
        for k in [iv.start, (iv.start + iv.end) / 2, iv.end] {
            if let Some(c) = &work.tracked[k]
                && !seeds.contains(&c)
            {
                seeds.push(c);
            }
        }
        let found = if coarse_score < settings.window_search_below {
            let window_seeder = SampledSeeder {
                settings: settings.seeds.clone(),
            };
            window_search(
                &self.ev.sampler,
                &window_seeder,
                settings.strategy,
                range,
                allowed,
                &settings.step_window_search,
            )
        } else {
            Vec::new()
        };
        seeds.extend(found.iter().map(|c| &c.condition));
        let mut starts: Vec<(Condition, f64)> = seeds
            .into_iter()
            .map(|seed| {
                let r = refine(&self.ev.coarse, seed, range, allowed, &settings.step_search);
                (r.condition, r.min_clearance)
            })
            .collect();
        starts.sort_by(|a, b| b.1.total_cmp(&a.1));
        let mut list: Vec<(Condition, f64)> = starts
            .iter()
            .take(settings.fine_candidates.max(1))
            .map(|(c, _)| {
                let r = refine(&self.ev.fine, c, range, allowed, &settings.refine);
                (r.condition, r.min_clearance)
            })
            .collect();
        list.sort_by(|a, b| b.1.total_cmp(&a.1));
        list.extend(starts.into_iter().skip(settings.fine_candidates.max(1)));
        self.progress.tick();
        StepCandidates {
            list,
            coarse_score,
            allowed,
        }
    }
}

/// Multi-start: the pool's best `count` (at least one) conditions over step `iv`, by their
/// coarse minimum over its samples.
fn pool_starts<'p>(
    rows: &[Vec<f64>],
    scores: &'p PoolScores,
    iv: &Interval,
    count: usize,
) -> Vec<&'p Condition> {
    let mut order: Vec<(f64, usize)> = rows
        .iter()
        .enumerate()
        .map(|(ci, row)| {
            let m = row[iv.start..=iv.end]
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min);
            (m, ci)
        })
        .filter(|(m, _)| *m > f64::NEG_INFINITY)
        .collect();
    order.sort_by(|a, b| b.0.total_cmp(&a.0));
    order
        .iter()
        .take(count.max(1))
        .map(|&(_, ci)| &scores.pool[ci])
        .collect()
}

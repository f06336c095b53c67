//! The pool of conditions (stages 3 and 4 of [`super::plan_with_seeder`]): every seed
//! followed over a window of samples, and the segmentation of the insertion into steps by
//! the pool's coarse scores.

use rayon::prelude::*;

use super::super::condition::Condition;
use super::super::search::feasible;
use super::super::segment::{Interval, SegmentSettings, Segmentation, StepScores, segment};
use super::{PlanError, Planning};

/// The pool's conditions and each one's row: its coarse clearance at every sample (−∞
/// where infeasible or outside its window).
pub(super) struct Pool {
    /// Per condition, its clearance at every sample, m.
    pub(super) rows: Vec<Vec<f64>>,
    /// The conditions, in the rows' order.
    pub(super) conditions: Vec<Condition>,
}

impl Planning<'_> {
    /// Stage 3: each seed over a window of samples (continuation along the insertion), and
    /// the condition with no sources over the whole insertion, so that every stretch has a
    /// fallback. Errs where some sample has no usable condition.
    pub(super) fn pool(&self, seeds: Vec<Vec<Condition>>) -> Result<Pool, PlanError> {
        let (settings, work, progress) = (self.settings, self.work, self.progress);
        let n = work.poses.len();
        let mut jobs: Vec<(usize, Condition)> = work
            .anchors
            .iter()
            .zip(seeds)
            .flat_map(|(&a, cs)| cs.into_iter().map(move |c| (a, c)))
            .collect();
        // No sources at all, over the whole insertion: every stretch has a fallback.
        jobs.push((usize::MAX, Condition::none()));
        progress.stage("segmentation", jobs.len() as u64);
        let w = settings.window;
        // A condition's clearance at every sample from `lo` to `hi`, followed along the
        // insertion from the centred shape (−∞ where infeasible or outside).
        let row_of = |cond: &Condition, lo: usize, hi: usize| {
            let states = self.ev.coarse.run(cond, &work.poses[lo..=hi], None);
            let mut row = vec![f64::NEG_INFINITY; n];
            for (k, s) in states.iter().enumerate() {
                if feasible(s, cond, work.em_ok[lo + k]) {
                    row[lo + k] = s.clearance;
                }
            }
            row
        };
        let rows: Vec<Vec<f64>> = jobs
            .par_iter()
            .map(|(a, cond)| {
                let (lo, hi) = if *a == usize::MAX {
                    (0, n - 1)
                } else {
                    (a.saturating_sub(w), (a + w).min(n - 1))
                };
                let row = row_of(cond, lo, hi);
                progress.tick();
                row
            })
            .collect();
        let conditions: Vec<Condition> = jobs.into_iter().map(|(_, c)| c).collect();

        if let Some(k) = (0..n).find(|&k| rows.iter().all(|r| r[k] == f64::NEG_INFINITY)) {
            return Err(PlanError::NoUsableCondition {
                strategy: settings.strategy.to_string(),
                insertion_mm: work.depths[k] * 1e3,
            });
        }
        Ok(Pool { rows, conditions })
    }

    /// Stage 4: segmentation over breakpoints, by the coarse scores of the pool's `rows` of
    /// `conditions`: those scores and the steps.
    pub(super) fn segmentation(
        &self,
        rows: &[Vec<f64>],
        conditions: Vec<Condition>,
    ) -> Result<(PoolScores, Segmentation), PlanError> {
        let settings = self.settings;
        let n = self.work.poses.len();
        let mut breakpoints: Vec<usize> =
            (0..n).step_by(settings.breakpoint_every.max(1)).collect();
        if *breakpoints.last().unwrap() != n - 1 {
            breakpoints.push(n - 1);
        }
        let seg_settings = SegmentSettings {
            max_steps: settings.max_steps,
            mean: settings.step_mean,
            ..SegmentSettings::default()
        };
        let scores = PoolScores {
            best: best_table(rows, &breakpoints),
            breakpoints: breakpoints.clone(),
            pool: conditions,
        };
        let seg = segment(&scores, &breakpoints, &seg_settings)?;
        Ok((scores, seg))
    }
}

/// For every pair of breakpoints (row-major, `b × b`), the best minimum over the samples
/// between them of any pool condition's row, with that condition's index.
fn best_table(rows: &[Vec<f64>], breakpoints: &[usize]) -> Vec<Option<(f64, usize)>> {
    let b = breakpoints.len();
    let mut best = vec![None; b * b];
    for (ci, row) in rows.iter().enumerate() {
        for i in 0..b {
            let mut m = f64::INFINITY;
            let mut k = breakpoints[i];
            for j in i + 1..b {
                while k <= breakpoints[j] {
                    m = m.min(row[k]);
                    k += 1;
                }
                if m == f64::NEG_INFINITY {
                    break;
                }
                let cell: &mut Option<(f64, usize)> = &mut best[i * b + j];
                if cell.is_none_or(|(v, _)| m > v) {
                    *cell = Some((m, ci));
                }
            }
        }
    }
    best
}

/// Coarse scores of every candidate step, with the condition that achieves each.
pub(super) struct PoolScores {
    breakpoints: Vec<usize>,
    best: Vec<Option<(f64, usize)>>,
    /// The pool's conditions.
    pub(super) pool: Vec<Condition>,
}

impl PoolScores {
    fn idx(&self, sample: usize) -> usize {
        self.breakpoints
            .binary_search(&sample)
            .expect("a breakpoint")
    }
    /// The best score of step `iv` and the index of the condition that achieves it.
    pub(super) fn get(&self, iv: Interval) -> Option<(f64, usize)> {
        let b = self.breakpoints.len();
        self.best[self.idx(iv.start) * b + self.idx(iv.end)]
    }
}

impl StepScores for PoolScores {
    fn score(&self, iv: Interval) -> Option<f64> {
        self.get(iv).map(|(s, _)| s * 1e3)
    }
    fn travel(&self, a: Interval, b: Interval) -> f64 {
        match (self.get(a), self.get(b)) {
            (Some((_, ca)), Some((_, cb))) => self.pool[ca].travel_to(&self.pool[cb]) * 1e3,
            _ => 0.0,
        }
    }
}

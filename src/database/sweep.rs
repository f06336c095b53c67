//! The sweep engine: chains of conditions solved by continuation, chains in parallel.
//!
//! A *chain* is a list of conditions ordered so that each is a neighbour of the one before
//! (see [`serpentine`](super::serpentine)); its solves run one after the other, each
//! warm-started from the last accepted equilibrium, so the chain follows one branch as the
//! magnets move in from afar, as they do on the rig. Chains are independent and run on
//! all cores with rayon. The split into chains depends only on the inputs, never on the
//! thread count or timing, and results are gathered in chain order, so the same inputs
//! give the same outputs, bit for bit.
//!
//! The engine is generic over the solve (`Fn(&condition, Option<&warm>) -> Step`), so it
//! is tested here with a synthetic solve and used by [`build`](super::build) with the rod
//! model.

use indicatif::ProgressBar;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Why a condition gave no entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Rejection {
    /// A magnet is closer to the robot than the rig's minimum gap (before or after the
    /// robot deforms), where the real robot would snap onto it.
    Gap,
    /// The equilibrium solve did not converge.
    NotConverged,
    /// The solver ended on a configuration that is not a local minimum of the energy.
    Unstable,
    /// The condition is outside the rig's limits (e.g. electromagnet field too strong) or
    /// its shape could not be described.
    Invalid,
}

/// What one solve returns: the new warm start (if any) and the entry or why not.
#[derive(Debug, Clone)]
pub struct Step<W, E> {
    /// The state the next condition of the chain starts from; `None` keeps the previous.
    pub warm: Option<W>,
    /// The entry, or why the condition was kept out.
    pub outcome: Result<E, Rejection>,
}

/// Counts of kept-out conditions, by reason.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RejectionCounts {
    /// Broke the minimum magnet-robot gap.
    pub gap: u64,
    /// Did not converge.
    pub not_converged: u64,
    /// Converged to an unstable equilibrium.
    pub unstable: u64,
    /// Outside the rig's limits or undescribable.
    pub invalid: u64,
}

impl RejectionCounts {
    /// Counts one rejection.
    pub fn add(&mut self, r: Rejection) {
        match r {
            Rejection::Gap => self.gap += 1,
            Rejection::NotConverged => self.not_converged += 1,
            Rejection::Unstable => self.unstable += 1,
            Rejection::Invalid => self.invalid += 1,
        }
    }

    /// All rejections.
    pub fn total(&self) -> u64 {
        self.gap + self.not_converged + self.unstable + self.invalid
    }
}

/// Solves every chain (in parallel across chains, sequentially within one), calling
/// `solve(condition, warm)` with the last warm state of the chain (`None` at its start),
/// and returns the outcomes in chain order. `progress` advances by one per condition.
///
/// ```
/// use magplan::database::{Step, run_chains};
/// // A "solver" that counts how many conditions it has warm-started through.
/// let chains = vec![vec![1, 2, 3], vec![10, 20]];
/// let out = run_chains(&chains, None, |c: &i32, warm: Option<&i32>| {
///     let w = warm.copied().unwrap_or(0) + 1;
///     Step { warm: Some(w), outcome: Ok((*c, w)) }
/// });
/// assert_eq!(out[0], vec![Ok((1, 1)), Ok((2, 2)), Ok((3, 3))]);
/// assert_eq!(out[1], vec![Ok((10, 1)), Ok((20, 2))]);
/// ```
pub fn run_chains<C, W, E, F>(
    chains: &[Vec<C>],
    progress: Option<&ProgressBar>,
    solve: F,
) -> Vec<Vec<Result<E, super::Rejection>>>
where
    C: Sync,
    W: Send,
    E: Send,
    F: Fn(&C, Option<&W>) -> Step<W, E> + Sync,
{
    chains
        .par_iter()
        .map(|chain| {
            let mut warm: Option<W> = None;
            let mut out = Vec::with_capacity(chain.len());
            for condition in chain {
                let step = solve(condition, warm.as_ref());
                if step.warm.is_some() {
                    warm = step.warm;
                }
                out.push(step.outcome);
                if let Some(p) = progress {
                    p.inc(1);
                }
            }
            out
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic bistable "solver": the state follows the load by continuation and
    /// jumps branch only when its branch ends (a hysteresis loop), like a snap-through.
    fn hysteretic(load: &f64, warm: Option<&f64>) -> Step<f64, f64> {
        let branch = warm.copied().unwrap_or(-1.0).signum();
        let next = if branch < 0.0 && *load > 1.0 {
            1.0
        } else if branch > 0.0 && *load < -1.0 {
            -1.0
        } else {
            branch
        };
        Step {
            warm: Some(next),
            outcome: if load.abs() > 2.5 {
                Err(Rejection::Gap)
            } else {
                Ok(next)
            },
        }
    }

    #[test]
    fn continuation_follows_the_branch_and_keeps_warm_state_over_rejections() {
        let up: Vec<f64> = (-4..=4).map(|i| i as f64 * 0.75).collect();
        let down: Vec<f64> = up.iter().rev().copied().collect();
        let out = run_chains(&[up.clone(), down], None, hysteretic);
        // Going up the robot stays on −1 until the load passes 1; going down on +1 until −1.
        let at = |chain: &Vec<Result<f64, Rejection>>, i: usize| chain[i];
        assert_eq!(at(&out[0], 4), Ok(-1.0)); // load 0 on the way up
        assert_eq!(at(&out[1], 4), Ok(1.0)); // load 0 on the way down
        assert_eq!(at(&out[0], 0), Err(Rejection::Gap));
        let mut counts = RejectionCounts::default();
        out.iter()
            .flatten()
            .filter_map(|r| r.err())
            .for_each(|r| counts.add(r));
        assert_eq!(counts.gap, 4);
        assert_eq!(counts.total(), 4);
    }

    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        let chains: Vec<Vec<f64>> = (0..40)
            .map(|c| {
                (0..50)
                    .map(|i| ((c * 50 + i) as f64 * 0.37).sin() * 3.0)
                    .collect()
            })
            .collect();
        let serial = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| run_chains(&chains, None, hysteretic));
        let parallel = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap()
            .install(|| run_chains(&chains, None, hysteretic));
        assert_eq!(serial, parallel);
    }
}

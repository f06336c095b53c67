//! The path through the pools: the Viterbi pass and the coordinate refinement.

use std::collections::HashMap;

use rayon::prelude::*;

use super::pools::{Node, score};
use super::{ContinuousSettings, LOAD_TOLERANCE, between};
use crate::plan::condition::Condition;
use crate::plan::evaluate::Evaluator;
use crate::plan::planner::Groundwork;
use crate::plan::refine::refine;

/// A path's standing: infeasible samples, then the summed utility less
/// [`ContinuousSettings::broken_link_cost`] for each link over the limit or between
/// different arms. Larger is better.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Standing {
    broken: usize,
    utility: f64,
}

impl Standing {
    fn better_than(&self, other: &Standing) -> bool {
        self.broken < other.broken || (self.broken == other.broken && self.utility > other.utility)
    }
}

/// What a link from node `j` at depth `k - 1` to node `i` at depth `k` costs beyond its
/// load, m of summed utility, keyed `(k, j, i)`: learnt from the links the rig's run
/// made ([`super::plan_continuous`]'s follow rounds).
pub(super) type LinkPenalties = HashMap<(usize, usize, usize), f64>;

/// The Viterbi path over the pools: one node index per depth, each link costing its
/// penalty in `penalties` as well.
pub(super) fn best_path(
    pools: &[Vec<Node>],
    depths: &[f64],
    settings: &ContinuousSettings,
    penalties: &LinkPenalties,
) -> Vec<usize> {
    let node_standing = |node: &Node| match node.clearance {
        Some(c) => Standing {
            broken: 0,
            utility: settings.utility(c),
        },
        None => Standing {
            broken: 1,
            utility: 0.0,
        },
    };
    let mut value: Vec<Standing> = pools[0].iter().map(node_standing).collect();
    let mut back: Vec<Vec<usize>> = vec![vec![0; pools[0].len()]];
    for k in 1..pools.len() {
        let advance = depths[k] - depths[k - 1];
        let (row, from): (Vec<Standing>, Vec<usize>) = pools[k]
            .par_iter()
            .enumerate()
            .map(|(i, node)| {
                let own = node_standing(node);
                let mut best: Option<(Standing, usize)> = None;
                for (j, prev) in pools[k - 1].iter().enumerate() {
                    let load = settings.link_load(&prev.condition, &node.condition, advance);
                    let link_broken = load.is_none_or(|l| l > 1.0 + LOAD_TOLERANCE);
                    let cost = if link_broken {
                        settings.broken_link_cost
                    } else {
                        0.0
                    } + penalties.get(&(k, j, i)).copied().unwrap_or(0.0);
                    let s = Standing {
                        broken: value[j].broken + own.broken,
                        utility: value[j].utility + own.utility - cost,
                    };
                    if best.as_ref().is_none_or(|(b, _)| s.better_than(b)) {
                        best = Some((s, j));
                    }
                }
                best.expect("every pool holds no sources at all")
            })
            .unzip();
        value = row;
        back.push(from);
    }
    let mut i = (0..value.len())
        .reduce(|a, b| {
            if value[b].better_than(&value[a]) {
                b
            } else {
                a
            }
        })
        .expect("a pool");
    let mut path = vec![0; pools.len()];
    for k in (0..pools.len()).rev() {
        path[k] = i;
        i = back[k][i];
    }
    path
}

/// Coordinate passes: each depth's condition refined at that depth alone, the change taken
/// in full, half or a quarter, whichever first keeps both its links within the limit (or
/// no further over it than before) and holds the robot further out. Even depths first,
/// then odd ones, so that each half's changes are independent.
pub(super) fn refine_path(
    ev: &Evaluator,
    work: &Groundwork,
    path: &mut [(Condition, Option<f64>)],
    settings: &ContinuousSettings,
    park_height: f64,
) {
    let n = path.len();
    let depths = &work.depths;
    for _ in 0..settings.passes {
        for parity in [0, 1] {
            let updates: Vec<(usize, Condition, f64)> = (parity..n)
                .step_by(2)
                .collect::<Vec<_>>()
                .into_par_iter()
                .filter_map(|k| {
                    let (cond, clear) = &path[k];
                    let r = refine(
                        ev,
                        cond,
                        &work.poses[k..=k],
                        work.em_ok[k],
                        &settings.refine,
                    );
                    let current = clear.unwrap_or(f64::NEG_INFINITY);
                    let keeps_links = |c: &Condition| {
                        let ok = |j: usize, a: &Condition, b: &Condition| {
                            let advance = (depths[j + 1] - depths[j]).abs();
                            let before = settings.link_load(&path[j].0, &path[j + 1].0, advance);
                            let after = settings.link_load(a, b, advance);
                            match (before, after) {
                                (_, None) => false,
                                (b, Some(a)) => a <= b.unwrap_or(1.0).max(1.0),
                            }
                        };
                        (k == 0 || ok(k - 1, &path[k - 1].0, c))
                            && (k + 1 == n || ok(k, c, &path[k + 1].0))
                    };
                    [1.0, 0.5, 0.25].into_iter().find_map(|t| {
                        let c = between(cond, &r.condition, t, park_height);
                        if !keeps_links(&c) {
                            return None;
                        }
                        let s = score(ev, &c, &work.poses[k], work.em_ok[k])?;
                        (s > current).then_some((k, c, s))
                    })
                })
                .collect();
            for (k, c, s) in updates {
                path[k] = (c, Some(s));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three depths of two candidates each (no sources, so every link is within the
    /// limit): `a` clear by `clear_a` mm, `b` by 1 mm.
    fn pools(clear_a: f64) -> Vec<Vec<Node>> {
        let node = |mm: f64| Node {
            condition: Condition::none(),
            clearance: Some(mm * 1e-3),
        };
        (0..3).map(|_| vec![node(clear_a), node(1.0)]).collect()
    }

    #[test]
    fn the_viterbi_pass_takes_the_clearest_path_unless_its_links_cost_more() {
        let settings = ContinuousSettings::default();
        let depths = [0.0, 1e-3, 2e-3];
        let p = pools(2.0);
        assert_eq!(
            best_path(&p, &depths, &settings, &LinkPenalties::new()),
            [0, 0, 0]
        );
        // The links into `a` at the last depth cost more than `a` gains there (1 mm):
        // the path ends on `b`.
        let mut penalties = LinkPenalties::new();
        penalties.insert((2, 0, 0), 1.5e-3);
        penalties.insert((2, 1, 0), 1.5e-3);
        assert_eq!(best_path(&p, &depths, &settings, &penalties), [0, 0, 1]);
        // Costing less than the gain, they are taken.
        penalties.insert((2, 0, 0), 0.5e-3);
        penalties.insert((2, 1, 0), 0.5e-3);
        assert_eq!(best_path(&p, &depths, &settings, &penalties), [0, 0, 0]);
    }
}

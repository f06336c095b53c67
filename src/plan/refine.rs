//! Refinement of one step's condition by sequential convex programming: linearise the
//! clearances of the step's samples in the condition's parameters (warm-started finite
//! differences), solve the convex subproblem ([`super::convex`]) with clarabel, and accept
//! the step only if the true minimum clearance improves (a backtracking line search).

use nalgebra::{Point2, Vector3};

use super::condition::{Condition, Parameter, Parametrisation};
use super::convex::{LinearConstraint, NormLimit, Subproblem, solve};
use super::evaluate::{Evaluator, SampleState};
use super::insertion::SamplePose;
use super::search::feasible;
use crate::rod::Equilibrium;

/// Settings of [`refine`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineSettings {
    /// Most SCP iterations.
    pub max_iterations: usize,
    /// Halvings of a rejected step before the trust region shrinks.
    pub line_search_halvings: usize,
    /// Clearance rows per sample: its smallest local minima along the rod.
    pub rows_per_sample: usize,
    /// Stop when the trust region has shrunk by this factor.
    pub min_trust_fraction: f64,
    /// Proximal weight of the subproblem (per scaled unit²).
    pub proximal_weight: f64,
}

impl Default for RefineSettings {
    fn default() -> Self {
        Self {
            max_iterations: 8,
            line_search_halvings: 2,
            rows_per_sample: 3,
            min_trust_fraction: 0.05,
            proximal_weight: 1e-4,
        }
    }
}

/// The refined condition and its history.
#[derive(Debug, Clone, PartialEq)]
pub struct Refined {
    /// The best condition found.
    pub condition: Condition,
    /// Its samples.
    pub samples: Vec<SampleState>,
    /// Its minimum clearance over the samples, m.
    pub min_clearance: f64,
    /// The seed's minimum clearance, m.
    pub seed_min_clearance: f64,
    /// SCP iterations taken.
    pub iterations: usize,
    /// Accepted steps.
    pub accepted: usize,
}

/// Minimum clearance of a step's samples, −∞ if any is infeasible.
pub fn step_score(samples: &[SampleState], cond: &Condition, em_allowed: bool) -> f64 {
    if samples.iter().all(|s| feasible(s, cond, em_allowed)) {
        samples
            .iter()
            .map(|s| s.clearance)
            .fold(f64::INFINITY, f64::min)
    } else {
        f64::NEG_INFINITY
    }
}

/// Local minima of the wall distance along the rod (node indices), smallest first.
fn critical_nodes(s: &SampleState, count: usize) -> Vec<usize> {
    let c = &s.node_clearance;
    let mut idx: Vec<usize> = (0..c.len())
        .filter(|&i| (i == 0 || c[i] <= c[i - 1]) && (i + 1 == c.len() || c[i] <= c[i + 1]))
        .collect();
    idx.sort_by(|&a, &b| c[a].total_cmp(&c[b]));
    idx.truncate(count);
    idx
}

/// Samples under `cond`, each warm-started from the matching sample of `from`.
fn resolve(
    ev: &Evaluator,
    cond: &Condition,
    poses: &[SamplePose],
    from: &[SampleState],
) -> Vec<SampleState> {
    let sources = cond.sources(ev.rig, ev.model);
    poses
        .iter()
        .zip(from)
        .map(|(p, f)| ev.sample(cond, &sources, p, Some(&f.eq)))
        .collect()
}

/// Refines `seed` over the samples at `poses`. `em_allowed` says whether the electromagnet
/// may be on in this step (the whole free part inside its sphere).
pub fn refine(
    ev: &Evaluator,
    seed: &Condition,
    poses: &[SamplePose],
    em_allowed: bool,
    settings: &RefineSettings,
) -> Refined {
    refine_from(ev, seed, poses, None, em_allowed, settings)
}

/// [`refine`] with the first sample continued from `first`, the robot's state, instead of
/// from the centred shape: the refinement then follows the branch the robot is on.
pub fn refine_from(
    ev: &Evaluator,
    seed: &Condition,
    poses: &[SamplePose],
    first: Option<&Equilibrium>,
    em_allowed: bool,
    settings: &RefineSettings,
) -> Refined {
    let params = Parametrisation::for_condition(
        seed,
        ev.rig,
        em_allowed && ev.rig.electromagnet.max_field_mt > 0.0,
    );
    let list = params.parameters();
    let scales = params.scales();
    let mut cond = seed.clone();
    if !params.em_free {
        cond.em = nalgebra::Vector2::zeros();
    }
    let mut samples = ev.run(&cond, poses, first);
    let mut best = step_score(&samples, &cond, em_allowed);
    let seed_min = best;
    let mut trust: Vec<f64> = scales.iter().map(|s| s.1).collect();
    let mut iterations = 0;
    let mut accepted = 0;
    // An infeasible seed or nothing to move: the seed as it is.
    let max_iterations = if best == f64::NEG_INFINITY || list.is_empty() {
        0
    } else {
        settings.max_iterations
    };
    while iterations < max_iterations {
        iterations += 1;
        let x = params.to_vector(&cond);
        // Rows: the critical nodes of each sample.
        let rows: Vec<(usize, usize)> = samples
            .iter()
            .enumerate()
            .flat_map(|(k, s)| {
                critical_nodes(s, settings.rows_per_sample)
                    .into_iter()
                    .map(move |i| (k, i))
            })
            .collect();
        let g: Vec<f64> = rows
            .iter()
            .map(|&(k, i)| samples[k].node_clearance[i] * 1e3)
            .collect();
        let gap0 = samples
            .iter()
            .map(|s| s.gap_margin)
            .fold(f64::INFINITY, f64::min);
        let mut jac = vec![vec![0.0; list.len()]; rows.len()];
        let mut gap_grad = vec![0.0; list.len()];
        for (p, (h, _)) in scales.iter().enumerate() {
            let mut xp = x.clone();
            xp[p] += h;
            let cp = params.apply(&cond, &xp);
            let sp = resolve(ev, &cp, poses, &samples);
            for (r, &(k, i)) in rows.iter().enumerate() {
                let v = sp[k]
                    .node_clearance
                    .get(i)
                    .copied()
                    .unwrap_or(samples[k].node_clearance[i]);
                jac[r][p] = (v - samples[k].node_clearance[i]) * 1e3 / h;
            }
            let gp = sp
                .iter()
                .map(|s| s.gap_margin)
                .fold(f64::INFINITY, f64::min);
            if gp.is_finite() && gap0.is_finite() {
                gap_grad[p] = (gp - gap0) * 1e3 / h;
            }
        }
        let mut sub = Subproblem {
            clearance: g,
            jacobian: jac,
            trust_radius: trust.clone(),
            lower: vec![f64::NEG_INFINITY; list.len()],
            upper: vec![f64::INFINITY; list.len()],
            proximal_weight: settings.proximal_weight,
            ..Default::default()
        };
        if gap0.is_finite() {
            // gap0 + ∇gap·Δ ≥ 0.
            sub.linear.push(LinearConstraint {
                a: gap_grad.iter().map(|v| -v).collect(),
                b: gap0 * 1e3,
            });
        }
        for (k, m) in cond.magnets.iter().enumerate() {
            // Reach: lo ≤ |c − base| ≤ hi, linearised in the magnet's x, y (mm).
            let arm = &ev.rig.arms[m.arm];
            let d = m.center - arm.base();
            let dist = d.norm();
            let (lo, hi) = arm.reach();
            let mut a = vec![0.0; list.len()];
            for (p, par) in list.iter().enumerate() {
                match *par {
                    Parameter::X(j) if j == k => a[p] = d.x / dist,
                    Parameter::Y(j) if j == k => a[p] = d.y / dist,
                    _ => {}
                }
            }
            sub.linear.push(LinearConstraint {
                a: a.clone(),
                b: (hi - dist) * 1e3,
            });
            sub.linear.push(LinearConstraint {
                a: a.iter().map(|v| -v).collect(),
                b: (dist - lo) * 1e3,
            });
        }
        if params.em_free {
            let ib = list
                .iter()
                .position(|p| *p == Parameter::Bx)
                .expect("em parameters");
            sub.norms.push(NormLimit {
                indices: vec![ib, ib + 1],
                centre: vec![x[ib], x[ib + 1]],
                radius: ev.rig.electromagnet.max_field_mt,
            });
        }
        let Ok(sol) = solve(&sub) else { break };
        if !sol.is_usable() {
            break;
        }
        let mut step = sol.step.clone();
        let mut improved = false;
        for _ in 0..=settings.line_search_halvings {
            let xn: Vec<f64> = x.iter().zip(&step).map(|(a, b)| a + b).collect();
            let mut cn = params.apply(&cond, &xn);
            clamp_to_rig(ev, &mut cn);
            let sn = resolve(ev, &cn, poses, &samples);
            let score = step_score(&sn, &cn, em_allowed);
            if score > best + 1e-7 {
                best = score;
                cond = cn;
                samples = sn;
                improved = true;
                accepted += 1;
                break;
            }
            step.iter_mut().for_each(|v| *v *= 0.5);
        }
        if !improved {
            trust.iter_mut().for_each(|t| *t *= 0.25);
            if trust
                .iter()
                .zip(&scales)
                .all(|(t, s)| *t < s.1 * settings.min_trust_fraction)
            {
                break;
            }
        }
    }
    Refined {
        condition: cond,
        samples,
        min_clearance: best,
        seed_min_clearance: seed_min,
        iterations,
        accepted,
    }
}

/// Pulls a condition back inside hard rig limits the linearisation may overshoot: the
/// electromagnet magnitude and the allowed orientations.
pub fn clamp_to_rig(ev: &Evaluator, cond: &mut Condition) {
    let b = ev
        .rig
        .electromagnet
        .clamp_field(&Vector3::new(cond.em.x, cond.em.y, 0.0));
    cond.em = b.xy();
    for m in &mut cond.magnets {
        m.angle = ev.rig.arms[m.arm].nearest_orientation(m.angle);
        m.center = ev.rig.magnet_center(Point2::new(m.center.x, m.center.y));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refining_from_the_robots_state_scores_the_branch_it_is_on() {
        let bench = crate::plan::test_lumen::ChannelBench::new(0.0);
        let (free, walled) = bench.free_and_walled(1e-3);
        let poses = [free.pose(0.050), free.pose(0.051)];
        // Pressed on the wall: the robot's state the refinement starts from.
        let pull = crate::plan::test_lumen::pull_through_wall();
        let pressed = walled.sample(
            &pull,
            &pull.sources(&bench.rig, free.model),
            &poses[0],
            None,
        );
        assert!(pressed.wall_force > 0.0, "the robot must start on the wall");
        let settings = RefineSettings::default();
        let r = refine_from(&free, &pull, &poses, Some(&pressed.eq), false, &settings);
        // The seed, continued from the pressed state without walls, crosses the wall; the
        // refined condition holds the robot clear of it.
        assert!(r.seed_min_clearance < 0.0, "seed {}", r.seed_min_clearance);
        assert!(
            r.min_clearance > free.robot_radius(),
            "refined {}",
            r.min_clearance
        );
        // Its score is that of the samples continued from the robot's state (to the
        // solver's tolerance: the refinement warm-starts each sample from its last iterate).
        let again = free.run(&r.condition, &poses, Some(&pressed.eq));
        let score = step_score(&again, &r.condition, false);
        assert!(
            (score - r.min_clearance).abs() < 1e-6,
            "{score} vs {}",
            r.min_clearance
        );
    }
}

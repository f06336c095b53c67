//! Refinement of one step's condition by sequential convex programming: linearise the
//! clearances of the step's samples in the condition's parameters (warm-started finite
//! differences), solve the convex subproblem ([`super::convex`]) with clarabel, and accept
//! the step only if the true minimum clearance improves (a backtracking line search).
//!
//! With the walls modelled, a sample pressed on a wall has a clearance held flat at the
//! robot's radius by the penalty contact, so the objective also charges each sample its
//! wall reaction ([`RefineSettings::contact_compliance`]): that is what tells the
//! linearisation which way lifts the robot off. And samples that no condition holds clear
//! can be left out of the objective ([`StepSamples::counted`]), so that they do not pin
//! the minimum at the wall for the others.

use nalgebra::Vector3;

use super::condition::{Condition, Parameter, Parametrisation};
use super::convex::{LinearConstraint, NormLimit, Subproblem, solve};
use super::evaluate::{Evaluator, SampleState};
use super::insertion::SamplePose;
use super::keep_out;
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
    /// Distance the objective charges a sample per newton of wall reaction, m/N: a
    /// pressed sample's clearance otherwise stays at the robot's radius whatever the
    /// condition does. Of the order of the default tip's bending compliance ℓ³/3EI at
    /// 6.6 mm from the clamp (100 m/N); it changes nothing where the walls are not
    /// modelled (no reaction).
    pub contact_compliance: f64,
}

impl Default for RefineSettings {
    fn default() -> Self {
        Self {
            max_iterations: 8,
            line_search_halvings: 2,
            rows_per_sample: 3,
            min_trust_fraction: 0.05,
            proximal_weight: 1e-4,
            contact_compliance: 100.0,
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
    /// What the refinement maximised, m: the minimum over the counted samples of the
    /// clearance less the charged wall reaction. Without walls and with every sample
    /// counted, `min_clearance`.
    pub score: f64,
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

/// The samples a refinement holds one condition over.
#[derive(Debug, Clone, Copy)]
pub struct StepSamples<'a> {
    /// Their poses, in insertion order.
    pub poses: &'a [SamplePose],
    /// The robot's state the first sample continues from (`None`: the centred shape).
    pub first: Option<&'a Equilibrium>,
    /// Whether the electromagnet may be on (the whole free part inside its sphere).
    pub em_allowed: bool,
    /// Which samples count in the objective (`None`, or none counted: all). Every sample
    /// must still keep the rig's limits.
    pub counted: Option<&'a [bool]>,
}

impl StepSamples<'_> {
    fn counts(&self, k: usize) -> bool {
        self.counted
            .is_none_or(|c| !c.iter().any(|&x| x) || c.get(k).copied().unwrap_or(true))
    }
}

/// The refinement's objective for one sample's node `i` (or its minimum): its clearance
/// less the charged wall reaction, m.
fn charged(s: &SampleState, clearance: f64, settings: &RefineSettings) -> f64 {
    clearance - settings.contact_compliance * s.wall_force
}

/// The refinement's objective over a step: the minimum over its counted samples of
/// [`charged`] clearance, −∞ if any sample is infeasible.
fn objective(
    samples: &[SampleState],
    cond: &Condition,
    step: &StepSamples,
    settings: &RefineSettings,
) -> f64 {
    if samples.iter().all(|s| feasible(s, cond, step.em_allowed)) {
        samples
            .iter()
            .enumerate()
            .filter(|(k, _)| step.counts(*k))
            .map(|(_, s)| charged(s, s.clearance, settings))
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
    let placed = ev.place(cond);
    poses
        .iter()
        .zip(from)
        .map(|(p, f)| ev.sample_placed(cond, &placed, p, Some(&f.eq)))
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
    let step = StepSamples {
        poses,
        first,
        em_allowed,
        counted: None,
    };
    refine_over(ev, seed, &step, settings)
}

/// [`refine`] over `step`: its samples, where the first continues from, and which count.
pub fn refine_over(
    ev: &Evaluator,
    seed: &Condition,
    step: &StepSamples,
    settings: &RefineSettings,
) -> Refined {
    refine_within(ev, seed, step, None, settings)
}

/// Bounds on the parameters of a refinement, in the scaled units of
/// [`Parametrisation::to_vector`] (mm, rad, mT), one per parameter of the seed.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterBounds {
    /// Lower bounds.
    pub lower: Vec<f64>,
    /// Upper bounds.
    pub upper: Vec<f64>,
}

/// [`refine_over`] with every parameter kept within `bounds` (a condition that must stay
/// near a place, as the nodes of a move's path do, [`super::path_move`]).
pub fn refine_within(
    ev: &Evaluator,
    seed: &Condition,
    step: &StepSamples,
    bounds: Option<&ParameterBounds>,
    settings: &RefineSettings,
) -> Refined {
    let StepSamples {
        poses,
        first,
        em_allowed,
        ..
    } = *step;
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
    let mut best = objective(&samples, &cond, step, settings);
    let seed_min = step_score(&samples, &cond, em_allowed);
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
        let at = Iterate {
            params: &params,
            cond: &cond,
            x: &x,
            samples: &samples,
        };
        let lin = linearise(ev, &at, step, settings);
        let sub = subproblem(ev, &at, lin, &trust, bounds, settings);
        let Ok(sol) = solve(&sub) else { break };
        if !sol.is_usable() {
            break;
        }
        if let Some((score, cn, sn)) = line_search(ev, &at, sol.step.clone(), best, step, settings)
        {
            best = score;
            cond = cn;
            samples = sn;
            accepted += 1;
        } else {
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
        min_clearance: step_score(&samples, &cond, em_allowed),
        condition: cond,
        samples,
        seed_min_clearance: seed_min,
        score: best,
        iterations,
        accepted,
    }
}

/// A step's clearances linearised in its condition's parameters (forward differences,
/// each re-solve warm-started from the current samples), mm and mm per scaled unit.
struct Linearised {
    /// The charged clearance of each row (the critical nodes of each counted sample).
    clearance: Vec<f64>,
    /// Its gradient, one row per clearance.
    jacobian: Vec<Vec<f64>>,
    /// The smallest magnet gap margin and its gradient (not finite: no gap to keep).
    gap: (f64, Vec<f64>),
    /// The magnets' keep-out margin from the lumen and its gradient, where it is near
    /// enough to matter (and exact: [`keep_out::MARGIN_CAP`]).
    lumen: Option<(f64, Vec<f64>)>,
}

fn linearise(
    ev: &Evaluator,
    at: &Iterate,
    step: &StepSamples,
    settings: &RefineSettings,
) -> Linearised {
    let Iterate {
        params,
        cond,
        x,
        samples,
    } = *at;
    let n = params.parameters().len();
    let rows: Vec<(usize, usize)> = samples
        .iter()
        .enumerate()
        .filter(|(k, _)| step.counts(*k))
        .flat_map(|(k, s)| {
            critical_nodes(s, settings.rows_per_sample)
                .into_iter()
                .map(move |i| (k, i))
        })
        .collect();
    let clearance: Vec<f64> = rows
        .iter()
        .map(|&(k, i)| charged(&samples[k], samples[k].node_clearance[i], settings) * 1e3)
        .collect();
    let min_gap = |ss: &[SampleState]| {
        ss.iter()
            .map(|s| s.gap_margin)
            .fold(f64::INFINITY, f64::min)
    };
    let gap0 = min_gap(samples);
    let mut jacobian = vec![vec![0.0; n]; rows.len()];
    let mut gap_grad = vec![0.0; n];
    let lumen0 = ev.lumen_margin(cond);
    let lumen_active = lumen0 < 0.5 * keep_out::MARGIN_CAP;
    let mut lumen_grad = vec![0.0; n];
    for (p, (h, _)) in params.scales().iter().enumerate() {
        let mut xp = x.to_vec();
        xp[p] += h;
        let cp = params.apply(cond, &xp);
        if lumen_active {
            lumen_grad[p] = (ev.lumen_margin(&cp) - lumen0) * 1e3 / h;
        }
        let sp = resolve(ev, &cp, step.poses, samples);
        for (r, &(k, i)) in rows.iter().enumerate() {
            let v = sp[k]
                .node_clearance
                .get(i)
                .copied()
                .unwrap_or(samples[k].node_clearance[i]);
            let base = charged(&samples[k], samples[k].node_clearance[i], settings);
            jacobian[r][p] = (charged(&sp[k], v, settings) - base) * 1e3 / h;
        }
        let gp = min_gap(&sp);
        if gp.is_finite() && gap0.is_finite() {
            gap_grad[p] = (gp - gap0) * 1e3 / h;
        }
    }
    Linearised {
        clearance,
        jacobian,
        gap: (gap0, gap_grad),
        lumen: lumen_active.then_some((lumen0, lumen_grad)),
    }
}

/// The convex subproblem of one SCP iteration at `x`: the linearised clearances within the
/// trust region and `bounds`, the gap and keep-out kept, the arms' reach linearised, the
/// electromagnet within its magnitude.
fn subproblem(
    ev: &Evaluator,
    at: &Iterate,
    lin: Linearised,
    trust: &[f64],
    bounds: Option<&ParameterBounds>,
    settings: &RefineSettings,
) -> Subproblem {
    let Iterate {
        params, cond, x, ..
    } = *at;
    let list = params.parameters();
    let mut sub = Subproblem {
        clearance: lin.clearance,
        jacobian: lin.jacobian,
        trust_radius: trust.to_vec(),
        lower: bounds.map_or_else(
            || vec![f64::NEG_INFINITY; list.len()],
            |b| {
                b.lower
                    .iter()
                    .zip(x)
                    .map(|(l, v)| (l - v).min(0.0))
                    .collect()
            },
        ),
        upper: bounds.map_or_else(
            || vec![f64::INFINITY; list.len()],
            |b| {
                b.upper
                    .iter()
                    .zip(x)
                    .map(|(u, v)| (u - v).max(0.0))
                    .collect()
            },
        ),
        proximal_weight: settings.proximal_weight,
        ..Default::default()
    };
    let (gap0, gap_grad) = lin.gap;
    if gap0.is_finite() {
        // gap0 + ∇gap·Δ ≥ 0.
        sub.linear.push(LinearConstraint {
            a: gap_grad.iter().map(|v| -v).collect(),
            b: gap0 * 1e3,
        });
    }
    if let Some((lumen0, lumen_grad)) = lin.lumen {
        // lumen0 + ∇lumen·Δ ≥ 0.
        sub.linear.push(LinearConstraint {
            a: lumen_grad.iter().map(|v| -v).collect(),
            b: lumen0 * 1e3,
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
    sub
}

/// Where one SCP iteration starts from: the condition, its parameter vector (scaled
/// units) and its samples.
#[derive(Clone, Copy)]
struct Iterate<'a> {
    params: &'a Parametrisation,
    cond: &'a Condition,
    x: &'a [f64],
    samples: &'a [SampleState],
}

/// Backtracking along `delta`: the first of it and its halvings whose re-solved objective
/// beats `best`, with its condition and samples; `None` if none does.
fn line_search(
    ev: &Evaluator,
    at: &Iterate,
    mut delta: Vec<f64>,
    best: f64,
    step: &StepSamples,
    settings: &RefineSettings,
) -> Option<(f64, Condition, Vec<SampleState>)> {
    for _ in 0..=settings.line_search_halvings {
        let xn: Vec<f64> = at.x.iter().zip(&delta).map(|(a, b)| a + b).collect();
        let mut cn = at.params.apply(at.cond, &xn);
        clamp_to_rig(ev, &mut cn);
        let sn = resolve(ev, &cn, step.poses, at.samples);
        let score = objective(&sn, &cn, step, settings);
        if score > best + 1e-7 {
            return Some((score, cn, sn));
        }
        delta.iter_mut().for_each(|v| *v *= 0.5);
    }
    None
}

/// Pulls a condition back inside hard rig limits the linearisation may overshoot: the
/// electromagnet magnitude and the allowed orientations. A magnet keeps its height: the
/// nodes of a move's path may hold one lifted above its place.
pub fn clamp_to_rig(ev: &Evaluator, cond: &mut Condition) {
    let b = ev
        .rig
        .electromagnet
        .clamp_field(&Vector3::new(cond.em.x, cond.em.y, 0.0));
    cond.em = b.xy();
    for m in &mut cond.magnets {
        m.angle = ev.rig.arms[m.arm].nearest_orientation(m.angle);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two samples 50 and 51 mm in, and the magnet that pulls the free part through the
    /// wall there ([`crate::plan::test_lumen::pull_through_wall`]).
    fn pulled_at_50_mm(ev: &Evaluator) -> ([SamplePose; 2], Condition) {
        (
            [ev.pose(0.050), ev.pose(0.051)],
            crate::plan::test_lumen::pull_through_wall(),
        )
    }

    /// `poses` from the centred shape, the electromagnet off, every sample counted.
    fn over(poses: &[SamplePose]) -> StepSamples<'_> {
        StepSamples {
            poses,
            first: None,
            em_allowed: false,
            counted: None,
        }
    }

    #[test]
    fn refining_from_the_robots_state_scores_the_branch_it_is_on() {
        let bench = crate::plan::test_lumen::ChannelBench::new(0.0);
        let (free, walled) = bench.free_and_walled(1e-3);
        let (poses, pull) = pulled_at_50_mm(&free);
        // Pressed on the wall: the robot's state the refinement starts from.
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

    /// The walls hold a pressed sample's clearance flat at the robot's radius; charged
    /// with its wall reaction, a refinement with the walls finds the way off the wall.
    #[test]
    fn charging_the_wall_reaction_lifts_a_pressed_robot_off_the_wall() {
        let bench = crate::plan::test_lumen::ChannelBench::new(0.0);
        let (free, walled) = bench.free_and_walled(1e-3);
        let (poses, pull) = pulled_at_50_mm(&free);
        let step = over(&poses);
        let radius = walled.robot_radius();
        let lift = |compliance: f64| {
            let settings = RefineSettings {
                contact_compliance: compliance,
                ..RefineSettings::default()
            };
            refine_over(&walled, &pull, &step, &settings)
        };
        let charged = lift(RefineSettings::default().contact_compliance);
        let flat = lift(0.0);
        assert!(
            (charged.seed_min_clearance - radius).abs() < 0.01e-3,
            "the seed rests on the wall: {}",
            charged.seed_min_clearance
        );
        assert!(
            charged.samples.iter().all(|s| s.wall_force == 0.0),
            "{:?}",
            charged
                .samples
                .iter()
                .map(|s| s.wall_force)
                .collect::<Vec<_>>()
        );
        assert!(
            charged.min_clearance > radius + 0.5e-3,
            "{}",
            charged.min_clearance
        );
        // Off the wall, the objective is the clearance itself.
        assert_eq!(charged.score, charged.min_clearance);
        // Uncharged, the linearisation sees the clearance flat and stays on the wall.
        assert!(
            flat.min_clearance < radius + 0.05e-3,
            "{}",
            flat.min_clearance
        );
    }

    /// A sample left out of the objective does not limit it; it must still keep the rig's
    /// limits.
    #[test]
    fn a_sample_left_out_does_not_hold_the_others() {
        let bench = crate::plan::test_lumen::ChannelBench::new(0.0);
        let (free, _) = bench.free_and_walled(1e-3);
        let (poses, pull) = pulled_at_50_mm(&free);
        let counted = [false, true];
        let step = StepSamples {
            counted: Some(&counted),
            ..over(&poses)
        };
        let settings = RefineSettings {
            max_iterations: 0,
            ..RefineSettings::default()
        };
        let r = refine_over(&free, &pull, &step, &settings);
        let (c0, c1) = (r.samples[0].clearance, r.samples[1].clearance);
        assert!(
            c0 < c1,
            "the seed pulls the first sample further: {c0} {c1}"
        );
        assert_eq!((r.score, r.min_clearance), (c1, c0));
        let none = [false, false];
        let all = StepSamples {
            counted: Some(&none),
            ..step
        };
        assert_eq!(refine_over(&free, &pull, &all, &settings).score, c0);
    }
}

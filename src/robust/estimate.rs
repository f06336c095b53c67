//! The first-order robust clearance of one sample: the worst case of its clearance over
//! the uncertainty set by the linearised equilibrium, and the margin to the nearest fold
//! that says whether the linearisation can be trusted there.
//!
//! The clearance c = min_i d(x_i) is the smallest wall distance over the rod's nodes (as
//! [`crate::plan::evaluate::SampleState`] measures it). Each node's is smooth, with
//! ∂d_i/∂p = ∇d(x_i)·∂x_i/∂p ([`Sensitivity`]), and the linearised worst case of a min
//! is the min of the nodes' worst cases, each exact for a box and a disc:
//!
//! c_rob = min_i [ d_i − Σ_box |∂d_i/∂p_k| h_k − r ‖∂d_i/∂b_bg‖ ],
//!
//! h_k the box's half-ranges and r the background disc's radius. Only nodes that can be
//! the minimum are asked for their wall normal: node i is skipped when d_i less its largest
//! first-order move (|∇d| = 1) still exceeds the nominal minimum. The worst case is the
//! vertex −sign(∂d_i/∂p_k)·h_k of the worst node, the background −r ∇d_i/‖∇d_i‖ on its disc.
//!
//! **Fold margin.** Where H nears singular the sensitivities blow up and a first-order
//! answer is not to be trusted: the robot may jump to another branch inside the set. The
//! smallest eigenvalue λ of the element-scaled Hessian (the same elastic-diagonal scaling
//! for both) is taken at the nominal equilibrium (λ₀) and at the first-order worst case
//! (λ₁: the predicted angles θ* + dθ/dp·δ in the perturbed model, the smaller of δ's and of
//! its mirror −δ's, which the symmetric set holds too); linearly interpolated,
//! it reaches zero at the fraction λ₀/(λ₀ − λ₁) of the worst case. The sample is
//! [`FoldMargin::near_fold`] when that fraction is below [`EstimateSettings::fold_safety`]
//! (a fold's λ falls like the square root of the distance to it, faster than linearly
//! near it, so the linear fraction overestimates the margin: hence the safety factor) or
//! the predicted worst case turns an element by more than
//! [`EstimateSettings::trust_rotation_rad`]. Such a sample must score as what happens after
//! the jump: re-solve its worst case with [`super::resolve`].

use nalgebra::DVector;

use super::Uncertainty;
use super::model::{Parameter, SampleModel, SensitivityError};
use super::sensitivity::{Sensitivity, smallest_scaled_eigenvalue};
use crate::rod::{DiscreteRod, Equilibrium, Loading, Walls};

/// How the estimate judges its own trust (dimensionless unless named).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimateSettings {
    /// Near a fold when the linearly extrapolated smallest eigenvalue reaches zero within
    /// this many times the worst-case perturbation (default 2).
    pub fold_safety: f64,
    /// Near a fold (beyond the linearisation) when the first-order worst case turns any
    /// element by more than this, rad (default 0.5).
    pub trust_rotation_rad: f64,
    /// The planner's robust score ([`crate::plan::objective::RobustScoring`], not [`estimate`]
    /// itself): the weight of each node's nominal wall distance beside its robust one
    /// (0: the robust distance alone; default 0.15). Where every condition's worst case
    /// reaches a wall, the robust distances tie at the wall and the nominal one decides.
    pub score_nominal_weight: f64,
    /// The planner's robust score where the walls are not modelled (the search and the
    /// refinement): the slope at which a robust wall distance counts below the robot's
    /// radius, where the worst case would press it on the wall (default 0.1; 1: as
    /// predicted; where the walls push back, 0). The walls stop the robot there, so a linear prediction far
    /// through a wall is no worse a fact than one just at it, and a robot pressed on the
    /// wall nominally (which the walls hold still) must not outscore one that is clear.
    pub score_beyond_contact_slope: f64,
}

impl Default for EstimateSettings {
    fn default() -> Self {
        Self {
            fold_safety: 2.0,
            trust_rotation_rad: 0.5,
            score_nominal_weight: 0.15,
            score_beyond_contact_slope: 0.1,
        }
    }
}

/// How far the sample is from a fold, along its worst case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FoldMargin {
    /// Smallest eigenvalue of the element-scaled Hessian at the nominal equilibrium.
    pub nominal_eigenvalue: f64,
    /// The smaller of the same at the first-order worst case and at its mirror (≤ 0: beyond
    /// a fold there).
    pub worst_case_eigenvalue: f64,
    /// Fraction of the worst-case perturbation at which the linear interpolation of the
    /// two reaches zero (+∞ when it does not fall).
    pub fold_fraction: f64,
    /// Largest element rotation of the first-order worst case, rad.
    pub worst_rotation_rad: f64,
    /// Whether the worst case lies beyond the linearisation's trust (see the module
    /// documentation): re-solve it.
    pub near_fold: bool,
}

/// The first-order worst case of one sample's clearance over an uncertainty set.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustEstimate {
    /// The nominal clearance (minimum node wall distance), m.
    pub nominal_clearance_m: f64,
    /// Its first-order worst case over the set, m.
    pub robust_clearance_m: f64,
    /// The node (0 is the clamp) whose worst case is the smallest.
    pub worst_node: usize,
    /// Each node's first-order worst-case wall distance, m: exact (to first order) for the
    /// candidates, for the others the lower bound that ruled them out.
    pub node_clearance_m: Vec<f64>,
    /// How many nodes were candidates for the minimum (asked for their wall normal).
    pub candidates: usize,
    /// ∂d/∂p of the worst node, one per parameter of [`RobustEstimate::sensitivity`],
    /// m per unit delta.
    pub clearance_gradient: Vec<f64>,
    /// The worst-case perturbation (a vertex of the box, a point on the background's
    /// circle), one delta per uncertain parameter: give it to [`super::resolve`].
    pub worst_case: Vec<(Parameter, f64)>,
    /// The margin to the nearest fold along the worst case.
    pub fold: FoldMargin,
    /// The sensitivities it was made from (the uncertain parameters only).
    pub sensitivity: Sensitivity,
}

/// The first-order robust clearance of `eq`, a converged stable equilibrium of `model`,
/// over `set`, measured against `walls` (they push back in the model only if
/// [`SampleModel::contact`] says so).
///
/// Cost: one Hessian and its factorisation, one gradient per analytic parameter and two
/// per magnet-pose parameter, and two Hessians in perturbed models (the worst case and its
/// mirror) for the fold margin.
pub fn estimate(
    model: &SampleModel,
    eq: &Equilibrium,
    walls: &dyn Walls,
    set: &Uncertainty,
    settings: &EstimateSettings,
) -> Result<RobustEstimate, SensitivityError> {
    let parameters = model.uncertain_parameters(set);
    let sensitivity = Sensitivity::compute(model, eq, &parameters)?;
    let half: Vec<f64> = parameters.iter().map(|p| p.half_range(set)).collect();
    let worst = worst_clearance(&sensitivity, walls, &half);
    let fold = fold_margin(model, &sensitivity, &worst.delta, settings)?;
    Ok(RobustEstimate {
        nominal_clearance_m: worst.nominal,
        robust_clearance_m: worst.robust,
        worst_node: worst.node,
        node_clearance_m: worst.nodes,
        candidates: worst.candidates,
        clearance_gradient: worst.gradient,
        worst_case: parameters.iter().copied().zip(worst.delta).collect(),
        fold,
        sensitivity,
    })
}

/// The linearised worst case of the node minimum.
struct Worst {
    nominal: f64,
    robust: f64,
    node: usize,
    nodes: Vec<f64>,
    candidates: usize,
    gradient: Vec<f64>,
    delta: Vec<f64>,
}

/// See the module documentation; `half[k]` is parameter k's half-range (the background's
/// disc radius for its two components).
fn worst_clearance(sens: &Sensitivity, walls: &dyn Walls, half: &[f64]) -> Worst {
    let params = &sens.parameters;
    let distance: Vec<f64> = sens.nodes.iter().map(|p| walls.wall_distance(p)).collect();
    let nominal = distance.iter().copied().fold(f64::INFINITY, f64::min);
    let background: Vec<usize> = (0..params.len())
        .filter(|&k| params[k].is_background())
        .collect();
    let radius = background.first().map_or(0.0, |&k| half[k]);
    // The worst case of a linear function J·δ over the set (box and disc), and its δ.
    let worst_of = |j: &dyn Fn(usize) -> f64| -> (f64, Vec<f64>) {
        let mut drop = 0.0;
        let mut delta = vec![0.0; params.len()];
        for k in (0..params.len()).filter(|k| !params[*k].is_background()) {
            let v = j(k);
            drop += v.abs() * half[k];
            delta[k] = -v.signum() * half[k];
        }
        let norm = background.iter().map(|&k| j(k).powi(2)).sum::<f64>().sqrt();
        drop += radius * norm;
        if norm > 0.0 {
            for &k in &background {
                delta[k] = -radius * j(k) / norm;
            }
        }
        (drop, delta)
    };
    let mut best = Worst {
        nominal,
        robust: f64::INFINITY,
        node: 0,
        nodes: Vec::with_capacity(distance.len()),
        candidates: 0,
        gradient: vec![0.0; params.len()],
        delta: vec![0.0; params.len()],
    };
    for (i, (p, d)) in sens.nodes.iter().zip(&distance).enumerate() {
        let (bound, _) = worst_of(&|k| sens.node_sensitivity(i, k).norm());
        if d - bound > nominal {
            best.nodes.push(d - bound);
            continue;
        }
        best.candidates += 1;
        let normal = walls.wall_normal(p);
        let gradient: Vec<f64> = (0..params.len())
            .map(|k| normal.dot(&sens.node_sensitivity(i, k)))
            .collect();
        let (drop, delta) = worst_of(&|k| gradient[k]);
        best.nodes.push(d - drop);
        if d - drop < best.robust {
            best = Worst {
                robust: d - drop,
                node: i,
                gradient,
                delta,
                ..best
            };
        }
    }
    best
}

/// The margin to the nearest fold along the worst case `delta` (see the module
/// documentation).
fn fold_margin(
    model: &SampleModel,
    sens: &Sensitivity,
    delta: &[f64],
    settings: &EstimateSettings,
) -> Result<FoldMargin, SensitivityError> {
    let nominal_eigenvalue = sens.min_scaled_eigenvalue;
    let predicted = sens.predicted_angles(delta);
    let worst_rotation_rad = predicted
        .iter()
        .zip(&sens.theta)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    if delta.iter().all(|d| *d == 0.0) {
        return Ok(FoldMargin {
            nominal_eigenvalue,
            worst_case_eigenvalue: nominal_eigenvalue,
            fold_fraction: f64::INFINITY,
            worst_rotation_rad,
            near_fold: false,
        });
    }
    let disc = &model.solver.discretisation;
    let diag = DVector::from_vec(DiscreteRod::new(model.robot, disc).elastic_diagonal());
    // The set is symmetric, so the mirror −δ is in it too: a fold on either side of the
    // line through the worst case is found (a linear prediction turns elements as far
    // both ways, and the fold may lie where the clearance improves to first order).
    let eigenvalue_at = |sign: f64| -> Result<f64, SensitivityError> {
        let shifts: Vec<(Parameter, f64)> = sens
            .parameters
            .iter()
            .copied()
            .zip(delta.iter().map(|d| sign * d))
            .collect();
        let signed: Vec<f64> = delta.iter().map(|d| sign * d).collect();
        let (robot, field) = model.perturbed(&shifts)?;
        let rod = DiscreteRod::new(&robot, disc);
        let load = Loading {
            field: &field,
            base: model.base,
            load_scale: 1.0,
            contact: model.contact.as_ref(),
        };
        let hessian = rod
            .evaluate(
                &load,
                &sens.predicted_angles(&signed),
                Some(model.solver.hessian_fd_step_m),
            )
            .hessian;
        Ok(smallest_scaled_eigenvalue(&hessian, &diag))
    };
    let worst_case_eigenvalue = eigenvalue_at(1.0)?.min(eigenvalue_at(-1.0)?);
    let fold_fraction = if worst_case_eigenvalue < nominal_eigenvalue {
        nominal_eigenvalue / (nominal_eigenvalue - worst_case_eigenvalue)
    } else {
        f64::INFINITY
    };
    Ok(FoldMargin {
        nominal_eigenvalue,
        worst_case_eigenvalue,
        fold_fraction,
        worst_rotation_rad,
        near_fold: fold_fraction < settings.fold_safety
            || worst_rotation_rad > settings.trust_rotation_rad,
    })
}

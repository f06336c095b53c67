//! What the planner maximises (SPEC §8): the nominal clearance, or the robust clearance
//! over the uncertainty set.

use nalgebra::Vector3;

use super::insertion::{Lumen, SamplePose};
use crate::field::Sources;
use crate::robust::{
    EstimateSettings, ResolveSettings, SampleModel, Uncertainty, estimate, resolve,
};
use crate::rod::{BasePose, Contact, Equilibrium, Robot, SolverSettings};

/// The clearance the planner ranks and optimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Objective {
    /// The nominal model's clearance (the plans made before the uncertainty set existed,
    /// bit for bit): faster, and clearer in the model, but a clearance the rig's errors
    /// undo more often.
    Nominal,
    /// The first-order robust clearance over the uncertainty set
    /// ([`crate::robust::estimate`]); a sample whose worst case lies near a fold scores
    /// the smaller of that and its worst case re-solved by continuation
    /// ([`crate::robust::resolve`]), the clearance after the jump. Each node's is counted
    /// at a small slope below the robot's radius (the walls stop it there) and mixed with
    /// its nominal distance ([`RobustScoring::blend`]), so that where the worst case
    /// reaches a wall whatever the condition, the nominal clearance decides. The default
    /// (SPEC §7).
    #[default]
    Robust,
}

impl Objective {
    /// The name the command line takes: `nominal` or `robust`.
    pub fn name(self) -> &'static str {
        match self {
            Objective::Nominal => "nominal",
            Objective::Robust => "robust",
        }
    }
}

impl std::str::FromStr for Objective {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        [Objective::Nominal, Objective::Robust]
            .into_iter()
            .find(|m| m.name() == s.trim())
            .ok_or_else(|| format!("unknown objective `{s}`; use nominal or robust"))
    }
}

impl std::fmt::Display for Objective {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// How an evaluator scores a sample's robust clearance.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustScoring {
    /// The set.
    pub uncertainty: Uncertainty,
    /// The first-order estimate's trust.
    pub estimate: EstimateSettings,
    /// The re-solve of near-fold samples.
    pub resolve: ResolveSettings,
}

/// One sample's robust score.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustScore {
    /// Per node: its first-order worst-case wall distance (for the nodes that cannot be the
    /// minimum, a lower bound of it), and near a fold no more than the re-solved worst
    /// case's, blended with its nominal one ([`RobustScoring::blend`]), m.
    pub node_clearance: Vec<f64>,
    /// Their minimum, m.
    pub clearance: f64,
    /// Whether the worst case lay near a fold (and was re-solved).
    pub near_fold: bool,
}

/// What a sample was solved in, for [`RobustScoring::score`].
pub struct SampleContext<'a> {
    /// The free part.
    pub robot: &'a Robot,
    /// The pose.
    pub pose: &'a SamplePose,
    /// The condition's sources, background included.
    pub sources: &'a Sources,
    /// The walls' contact as solved.
    pub contact: Option<Contact<'a>>,
    /// The solver.
    pub solver: SolverSettings,
}

impl RobustScoring {
    /// The robust score of `eq` (converged and stable), or `None` when the estimate cannot
    /// be made (then the nominal clearance stands).
    pub fn score(
        &self,
        at: &SampleContext,
        lumen: &dyn Lumen,
        eq: &Equilibrium,
    ) -> Option<RobustScore> {
        let model = SampleModel {
            robot: at.robot,
            base: BasePose::new(at.pose.base, at.pose.heading),
            sources: at.sources,
            background: Vector3::zeros(),
            contact: at.contact,
            solver: at.solver,
        };
        let est = estimate(&model, eq, lumen, &self.uncertainty, &self.estimate).ok()?;
        let mut node_clearance = est.node_clearance_m.clone();
        if est.fold.near_fold {
            let r = resolve(&model, eq, &est.worst_case, lumen, &self.resolve).ok()?;
            // Where the robot went, whether or not the continuation reached the end.
            for (c, p) in node_clearance.iter_mut().zip(&r.eq.centerline) {
                *c = c.min(lumen.wall_distance(p));
            }
        }
        let radius = at
            .robot
            .sections
            .last()
            .map_or(0.0, |s| s.diameter_mm * 0.5e-3);
        // Where the walls push back they stop the worst case at the wall: a prediction
        // through it counts as the wall.
        let slope = if at.contact.is_some() {
            0.0
        } else {
            self.estimate.score_beyond_contact_slope
        };
        for (c, p) in node_clearance.iter_mut().zip(&eq.centerline) {
            *c = self.blend(*c, lumen.wall_distance(p), radius, slope);
        }
        let clearance = node_clearance.iter().copied().fold(f64::INFINITY, f64::min);
        Some(RobustScore {
            node_clearance,
            clearance,
            near_fold: est.fold.near_fold,
        })
    }
}

impl RobustScoring {
    /// One node's score from its robust and nominal wall distances (m) and the robot's
    /// radius (m): the robust distance, counted at `slope` below the radius (the
    /// score uses [`EstimateSettings::score_beyond_contact_slope`] where the walls are not
    /// modelled, 0 where they push back) and never above the nominal one, mixed with the
    /// nominal distance by [`EstimateSettings::score_nominal_weight`]. Equal to the nominal
    /// distance where the robust one is; never above it.
    pub fn blend(&self, robust: f64, nominal: f64, radius: f64, slope: f64) -> f64 {
        let w = self.estimate.score_nominal_weight;
        let r = if robust < radius {
            radius - slope * (radius - robust)
        } else {
            robust
        };
        let r = r.min(nominal);
        r + w * (nominal - r)
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector2;

    use super::*;
    use crate::field::FieldModel;
    use crate::plan::condition::Condition;
    use crate::plan::test_lumen::{ChannelBench, solver_with_elements_of};

    /// A free part of 25 mm bent toward the channel's upper wall by the electromagnet.
    fn bent(
        bench: &ChannelBench,
        robust: Option<&RobustScoring>,
    ) -> crate::plan::evaluate::SampleState {
        let ev = crate::plan::evaluate::Evaluator {
            robust,
            walls: true,
            ..bench.evaluator(solver_with_elements_of(1e-3), FieldModel::Exact)
        };
        let cond = Condition {
            magnets: Vec::new(),
            em: Vector2::new(0.0, 0.05e-3),
        };
        let s = ev.sample(&cond, &ev.sources(&cond), &ev.pose(0.025), None);
        assert!(s.is_sound());
        s
    }

    fn scoring(uncertainty: Uncertainty) -> RobustScoring {
        RobustScoring {
            uncertainty,
            estimate: Default::default(),
            resolve: Default::default(),
        }
    }

    #[test]
    fn the_robust_score_lies_below_the_nominal_one_and_equals_it_for_an_empty_set() {
        let bench = ChannelBench::new(0.0);
        let nominal = bent(&bench, None);
        assert_eq!(nominal.clearance, nominal.nominal_clearance);
        let set = scoring(Uncertainty::default());
        let robust = bent(&bench, Some(&set));
        // The same equilibrium, nominally measured the same, scored lower.
        assert_eq!(robust.eq, nominal.eq);
        assert_eq!(robust.nominal_clearance, nominal.clearance);
        assert!(
            robust.clearance < nominal.clearance - 0.1e-3,
            "{} vs {}",
            robust.clearance,
            nominal.clearance
        );
        for (r, n) in robust.node_clearance.iter().zip(&nominal.node_clearance) {
            assert!(r <= n);
        }
        let empty = scoring(Uncertainty::none());
        let none = bent(&bench, Some(&empty));
        assert_eq!(none.clearance, nominal.clearance);
        assert_eq!(none.node_clearance, nominal.node_clearance);
    }

    #[test]
    fn a_robot_clear_of_the_walls_outscores_one_they_hold_still() {
        let set = scoring(Uncertainty::default());
        let (radius, slope) = (0.3e-3, set.estimate.score_beyond_contact_slope);
        // Pressed on the wall nominally: the walls keep it there in every case.
        let pressed = set.blend(0.29e-3, 0.3e-3, radius, slope);
        // 2 mm clear nominally, its worst case predicted 2 mm through the wall.
        let clear = set.blend(-2e-3, 2e-3, radius, slope);
        assert!(clear > pressed + 0.05e-3, "{clear} vs {pressed}");
        // Of two conditions whose worst cases reach the wall, the nominally clearer wins.
        for s in [slope, 0.0] {
            assert!(set.blend(-1e-3, 2.5e-3, radius, s) > set.blend(-1e-3, 1.5e-3, radius, s));
        }
        // Above the radius the robust distance counts in full, and never above nominal.
        let a = set.blend(1.0e-3, 2.0e-3, radius, slope);
        let b = set.blend(1.2e-3, 2.0e-3, radius, slope);
        let w = set.estimate.score_nominal_weight;
        assert!((b - a - (1.0 - w) * 0.2e-3).abs() < 1e-12);
        for (r, n) in [
            (1e-3, 1e-3),
            (0.5e-3, 0.2e-3),
            (-3e-3, 0.1e-3),
            (0.4e-3, 3e-3),
        ] {
            let v = set.blend(r, n, radius, slope);
            assert!(v <= n + 1e-15, "{v} above {n}");
        }
        assert_eq!(set.blend(1.5e-3, 1.5e-3, radius, slope), 1.5e-3);
    }

    /// The free part of 25 mm under a uniform field `by` (T) across the channel, the walls
    /// pushing back, scored by `set`.
    fn across(bench: &ChannelBench, set: &RobustScoring, by: f64) -> (f64, f64, f64) {
        let ev = crate::plan::evaluate::Evaluator {
            robust: Some(set),
            walls: true,
            ..bench.evaluator(solver_with_elements_of(1e-3), FieldModel::Exact)
        };
        let cond = Condition {
            magnets: Vec::new(),
            em: Vector2::new(0.0, by),
        };
        let s = ev.sample(&cond, &ev.sources(&cond), &ev.pose(0.025), None);
        assert!(s.is_sound());
        (s.nominal_clearance, s.clearance, s.wall_force)
    }

    #[test]
    fn with_the_walls_a_robot_they_hold_still_does_not_outscore_a_clear_one() {
        // The first-order worst case alone ranks them the other way: measured here, a
        // robot 2.7 mm clear (0.01 mT) is predicted 1.2 mm through the wall, while one
        // pressed on it (0.3 mT) stays at the wall (0.30 mm), the walls holding it still.
        let bench = ChannelBench::new(0.0);
        let set = scoring(Uncertainty::default());
        let (n_pressed, pressed, force) = across(&bench, &set, 0.3e-3);
        assert!(force > 0.0 && n_pressed < 0.31e-3, "{n_pressed} {force}");
        for by_mt in [0.01, 0.04, 0.08] {
            let (n, b, f) = across(&bench, &set, by_mt * 1e-3);
            assert!(f == 0.0 && n > 0.9e-3, "{by_mt} mT: {n} {f}");
            assert!(b > pressed + 0.05e-3, "{by_mt} mT: {b} vs {pressed}");
        }
    }

    #[test]
    fn objectives_parse_and_print() {
        for o in [Objective::Nominal, Objective::Robust] {
            assert_eq!(o.to_string().parse::<Objective>(), Ok(o));
        }
        assert!(
            "worst"
                .parse::<Objective>()
                .unwrap_err()
                .contains("nominal or robust")
        );
    }
}

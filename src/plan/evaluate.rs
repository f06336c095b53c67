//! Evaluating a condition: equilibria along the insertion (continuation), their clearance
//! to the walls and the rig limits they meet.

use nalgebra::{Point2, Vector3};

use super::condition::Condition;
use super::insertion::{InsertionModel, Lumen, SamplePose};
use super::objective::{RobustScoring, SampleContext};
use crate::field::{FieldModel, Sources};
use crate::rig::Rig;
use crate::rod::{
    BasePose, Contact, DEFAULT_CONTACT_STIFFNESS_N_PER_M2, DiscreteRod, Equilibrium, Robot,
    RodProblem, SolverSettings, Start, solve_discrete,
};

/// How far beyond the route's half-width a node inside the lumen may lie before it counts
/// as being in another branch, m (the half-width estimate's error with margin).
pub const ROUTE_TOLERANCE: f64 = 0.5e-3;

/// One predicted equilibrium and what it means for the plan.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleState {
    /// Where the free part is clamped.
    pub pose: SamplePose,
    /// The equilibrium.
    pub eq: Equilibrium,
    /// Wall distance of each centerline node, m: under the robust objective
    /// ([`Evaluator::robust`]), each node's robust wall distance.
    pub node_clearance: Vec<f64>,
    /// Their minimum, m: the clearance the planner ranks and optimises.
    pub clearance: f64,
    /// The nominal equilibrium's clearance (minimum node wall distance), m: what plan.json
    /// reports; equal to [`SampleState::clearance`] under the nominal objective.
    pub nominal_clearance: f64,
    /// Smallest magnet-surface-to-robot distance minus the rig's minimum gap, m (≥ 0 is
    /// allowed; +∞ without magnets).
    pub gap_margin: f64,
    /// The magnets' keep-out margin from the lumen ([`super::keep_out::lumen_margin`]),
    /// m: ≥ 0 is allowed; +∞ without magnets that must keep out.
    pub lumen_margin: f64,
    /// Whether every node lies inside the electromagnet's uniform sphere.
    pub inside_em: bool,
    /// Whether a node inside the lumen lies off the planned route: in a branch that does
    /// not lead to the target ([`Evaluator::off_route`]).
    pub off_route: bool,
    /// The walls' total reaction on the robot, N (0 where the walls are not modelled,
    /// [`Evaluator::walls`]).
    pub wall_force: f64,
}

impl SampleState {
    /// Whether the solver's answer can be used (converged to a stable equilibrium).
    pub fn is_sound(&self) -> bool {
        self.eq.converged && self.eq.stable
    }
}

/// Everything needed to evaluate conditions on one phantom.
#[derive(Clone, Copy)]
pub struct Evaluator<'a> {
    /// The whole robot.
    pub robot: &'a Robot,
    /// The rig.
    pub rig: &'a Rig,
    /// The phantom.
    pub lumen: &'a dyn Lumen,
    /// Where the free part is clamped.
    pub insertion: InsertionModel,
    /// Rod solver settings.
    pub solver: SolverSettings,
    /// Magnet field model.
    pub model: FieldModel,
    /// Gap kept beyond the rig's minimum while searching, m (keeps magnets where the
    /// cheap dipole model the search uses is accurate; 0 for the reported pass).
    pub extra_gap: f64,
    /// Whether the lumen's walls push back ([`Contact`], the default stiffness), as they do
    /// on the rig: what the reported moves and samples are solved with. Without it the rod
    /// passes through walls, which suits the optimiser (the clearance it maximises keeps
    /// its gradient beyond contact) and costs less.
    pub walls: bool,
    /// The known uniform background field added to every condition's sources, T
    /// ([`crate::robust::Uncertainty::background_field`]; zero by default).
    pub background: Vector3<f64>,
    /// Score samples by their robust clearance over this set ([`super::Objective::Robust`];
    /// `None`, the default: the nominal clearance).
    pub robust: Option<&'a RobustScoring>,
}

impl std::fmt::Debug for Evaluator<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Evaluator")
            .field("insertion", &self.insertion)
            .finish_non_exhaustive()
    }
}

impl<'a> Evaluator<'a> {
    /// An evaluator of `robot` in `lumen` on `rig`, inserted as [`InsertionModel`] says,
    /// with no gap beyond the rig's.
    pub fn new(
        robot: &'a Robot,
        rig: &'a Rig,
        lumen: &'a dyn Lumen,
        solver: SolverSettings,
        model: FieldModel,
    ) -> Self {
        Self {
            robot,
            rig,
            lumen,
            insertion: InsertionModel::new(robot, lumen.centerline()),
            solver,
            model,
            extra_gap: 0.0,
            walls: false,
            background: Vector3::zeros(),
            robust: None,
        }
    }

    /// The superposed field of `cond` on the rig in this evaluator's magnet model, with the
    /// known background ([`Evaluator::background`]).
    pub fn sources(&self, cond: &Condition) -> Sources {
        let s = cond.sources(self.rig, self.model);
        if self.background == Vector3::zeros() {
            s
        } else {
            s.with_background(self.background)
        }
    }

    /// The walls' contact, when [`Evaluator::walls`] says they push back.
    pub fn contact(&self) -> Option<Contact<'a>> {
        self.walls.then(|| Contact {
            walls: self.lumen,
            radius_m: self.robot_radius(),
            stiffness_n_per_m2: DEFAULT_CONTACT_STIFFNESS_N_PER_M2,
        })
    }

    /// The clamp at depth `d` (m).
    pub fn pose(&self, d: f64) -> SamplePose {
        self.insertion.pose(self.lumen.centerline(), d)
    }

    /// The discretised free part at a pose.
    pub fn rod(&self, pose: &SamplePose) -> (Robot, DiscreteRod) {
        let free = self
            .robot
            .free_part(pose.free_length)
            .expect("free length within the robot");
        let rod = DiscreteRod::new(&free, &self.solver.discretisation);
        (free, rod)
    }

    /// Element angles of the free part lying on the centerline (unwrapped from the base
    /// heading): the centred start.
    pub fn centred_angles(&self, pose: &SamplePose, rod: &DiscreteRod) -> Vec<f64> {
        let c = self.lumen.centerline();
        let mut prev = pose.heading;
        rod.element_midpoints_s()
            .iter()
            .map(|s| {
                let h = c.heading_at((pose.base_s + s).min(c.length()));
                let d = (h - prev + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI;
                prev += d;
                prev
            })
            .collect()
    }

    /// What `cond` puts on the rig, for solving many samples under it
    /// ([`Evaluator::sample_placed`]).
    pub fn place(&self, cond: &Condition) -> Placed {
        Placed {
            sources: self.sources(cond),
            lumen_margin: self.lumen_margin(cond),
        }
    }

    /// Solves one equilibrium and measures it. `start = None` starts centred.
    pub fn sample(
        &self,
        cond: &Condition,
        sources: &Sources,
        pose: &SamplePose,
        start: Option<&Equilibrium>,
    ) -> SampleState {
        let eq = self.solve(sources, pose, start);
        self.measure(cond, pose, eq)
    }

    /// [`Evaluator::sample`] under a condition placed once ([`Evaluator::place`]): its
    /// keep-out margin, a walk round every magnet's footprint, is not found again for
    /// each sample.
    pub fn sample_placed(
        &self,
        cond: &Condition,
        placed: &Placed,
        pose: &SamplePose,
        start: Option<&Equilibrium>,
    ) -> SampleState {
        let eq = self.solve(&placed.sources, pose, start);
        self.measure_placed(cond, placed.lumen_margin, pose, eq)
    }

    /// The equilibrium at `pose` under `sources`, from `start` (centred where `None`).
    fn solve(
        &self,
        sources: &Sources,
        pose: &SamplePose,
        start: Option<&Equilibrium>,
    ) -> Equilibrium {
        let (free, rod) = self.rod(pose);
        let problem = RodProblem {
            robot: &free,
            base: BasePose::new(pose.base, pose.heading),
            field: sources,
            contact: self.contact(),
        };
        match start {
            Some(e) => solve_discrete(&rod, &problem, &self.solver, Start::Warm(e)),
            None => {
                let a = self.centred_angles(pose, &rod);
                solve_discrete(&rod, &problem, &self.solver, Start::Angles(&a))
            }
        }
    }

    /// Clearance, gap and EM-sphere facts of an equilibrium.
    pub fn measure(&self, cond: &Condition, pose: &SamplePose, eq: Equilibrium) -> SampleState {
        self.measure_placed(cond, self.lumen_margin(cond), pose, eq)
    }

    /// [`Evaluator::measure`] with the condition's keep-out margin known (m).
    fn measure_placed(
        &self,
        cond: &Condition,
        lumen_margin: f64,
        pose: &SamplePose,
        eq: Equilibrium,
    ) -> SampleState {
        let mut node_clearance: Vec<f64> = eq
            .centerline
            .iter()
            .map(|p| self.lumen.wall_distance(p))
            .collect();
        let nominal_clearance = node_clearance.iter().copied().fold(f64::INFINITY, f64::min);
        let mut clearance = nominal_clearance;
        if let Some(score) = self.robust_score(cond, pose, &eq) {
            node_clearance = score.node_clearance;
            clearance = score.clearance;
        }
        let gap_margin = self.gap_margin(cond, pose, &eq.centerline);
        let inside_em = self.rig.electromagnet.contains_all(&eq.centerline);
        let off_route = self.off_route(pose, &eq.centerline, &node_clearance);
        let wall_force = self
            .contact()
            .map_or(0.0, |c| c.total_reaction(&eq.centerline));
        SampleState {
            wall_force,
            pose: *pose,
            eq,
            node_clearance,
            clearance,
            nominal_clearance,
            gap_margin,
            lumen_margin,
            inside_em,
            off_route,
        }
    }

    /// The robust score of a sound equilibrium under [`Evaluator::robust`].
    fn robust_score(
        &self,
        cond: &Condition,
        pose: &SamplePose,
        eq: &Equilibrium,
    ) -> Option<super::objective::RobustScore> {
        let scoring = self.robust?;
        if !(eq.converged && eq.stable) {
            return None;
        }
        let (free, _) = self.rod(pose);
        let sources = self.sources(cond);
        let at = SampleContext {
            robot: &free,
            pose,
            sources: &sources,
            contact: self.contact(),
            solver: self.solver,
        };
        scoring.score(&at, self.lumen, eq)
    }

    /// Whether a node inside the lumen (`clearance > 0`) lies farther from the route than
    /// the route's half-width plus [`ROUTE_TOLERANCE`]: it is in another branch. The route
    /// is the centerline from entry to target, near the free part (from 2 mm behind its
    /// clamp to 5 mm past its tip), so a path that passes close to itself is not mistaken
    /// for a branch. Nodes outside the lumen are the wall distance's business.
    pub fn off_route(&self, pose: &SamplePose, nodes: &[Point2<f64>], clearance: &[f64]) -> bool {
        let c = self.lumen.centerline();
        let stretch = c.stretch(pose.base_s - 2e-3, pose.base_s + pose.free_length + 5e-3);
        nodes.iter().zip(clearance).any(|(p, &w)| {
            w > 0.0 && {
                let (s, d) = c.project_onto_stretch(p, stretch);
                d > c.half_width_at(s) + ROUTE_TOLERANCE
            }
        })
    }

    /// The robot's radius at its tip, m.
    pub fn robot_radius(&self) -> f64 {
        self.robot
            .sections
            .last()
            .map_or(0.0, |s| s.diameter_mm * 0.5e-3)
    }

    /// Smallest magnet-robot surface distance minus the minimum gap, m, over the free part
    /// and the last 40 mm of body behind it (on the centerline).
    pub fn gap_margin(&self, cond: &Condition, pose: &SamplePose, free: &[Point2<f64>]) -> f64 {
        if cond.magnets.is_empty() {
            return f64::INFINITY;
        }
        let c = self.lumen.centerline();
        let body_from = (pose.base_s - 0.04).max(0.0);
        let n = ((pose.base_s - body_from) / 1e-3).ceil() as usize;
        let body: Vec<Point2<f64>> = (0..n)
            .map(|i| c.point_at(body_from + i as f64 * 1e-3))
            .collect();
        let mut g = f64::INFINITY;
        for m in &cond.magnets {
            let body_cyl = m.body(&self.rig.arms[m.arm]);
            g = g
                .min(self.rig.gap_margin(&body_cyl, free))
                .min(self.rig.gap_margin(&body_cyl, &body));
        }
        // The gap is to the robot's skin: its radius off the centerline.
        g - self.robot_radius() - self.extra_gap
    }

    /// The condition's keep-out margin from the lumen, m
    /// ([`super::keep_out::lumen_margin`]).
    pub fn lumen_margin(&self, cond: &Condition) -> f64 {
        super::keep_out::lumen_margin(self.rig, self.lumen, cond)
    }

    /// One placed magnet's keep-out margin from the lumen, m
    /// ([`super::keep_out::magnet_margin`]).
    pub fn magnet_margin(&self, magnet: &super::condition::PlacedMagnet) -> f64 {
        super::keep_out::magnet_margin(self.rig, self.lumen, magnet)
    }

    /// Equilibria at `poses` in insertion order under one condition, each warm-started from
    /// the one before (continuation along the insertion); the first from `first` or centred.
    pub fn run(
        &self,
        cond: &Condition,
        poses: &[SamplePose],
        first: Option<&Equilibrium>,
    ) -> Vec<SampleState> {
        self.follow(cond, poses, first, false)
    }

    /// [`Evaluator::run`] with the walls' say: where the continued equilibrium crosses a
    /// wall (negative clearance; without [`Evaluator::walls`] nothing stops it) or is not
    /// sound, the equilibrium reached from the centred shape is taken if it lies deeper in
    /// the lumen.
    pub fn run_in_lumen(
        &self,
        cond: &Condition,
        poses: &[SamplePose],
        first: Option<&Equilibrium>,
    ) -> Vec<SampleState> {
        self.follow(cond, poses, first, true)
    }

    fn follow(
        &self,
        cond: &Condition,
        poses: &[SamplePose],
        first: Option<&Equilibrium>,
        walls: bool,
    ) -> Vec<SampleState> {
        let placed = self.place(cond);
        let mut out: Vec<SampleState> = Vec::with_capacity(poses.len());
        for pose in poses {
            let start = out.last().map(|s| &s.eq).or(first);
            let mut s = self.sample_placed(cond, &placed, pose, start);
            if walls && (s.clearance < 0.0 || !s.is_sound()) {
                let c = self.sample_placed(cond, &placed, pose, None);
                if c.is_sound() && (c.clearance > s.clearance || !s.is_sound()) {
                    s = c;
                }
            }
            out.push(s);
        }
        out
    }
}

/// What a condition puts on the rig, found once for every sample solved under it
/// ([`Evaluator::place`]).
pub struct Placed {
    /// Its field, with the evaluator's background.
    pub sources: Sources,
    /// Its keep-out margin from the lumen, m ([`super::keep_out::lumen_margin`]).
    pub lumen_margin: f64,
}

//! A plan.json made runnable: its steps and moves in order, as a rig run goes, each
//! equilibrium followed from the one before (continuation) with the walls pushing back,
//! under whatever the rig and robot really are ([`Draw`]).
//!
//! The run is the planner's own final pass made from the file alone: the samples with the
//! plan's solver in the exact field, the moves along their recorded legs with the moves'
//! rod; the first sample starts from the centred shape. A continuous plan's links are made
//! as the file says: every axis linear with the insertion, or with the insertion held at
//! a depth between its two samples ([`Made`]); the equilibrium a link reaches is the next
//! sample, as in the planner's run.

use std::path::Path;

use nalgebra::{Point3, Vector2, Vector3};

use super::draw::Draw;
use crate::field::FieldModel;
use crate::phantom::{Phantom, PhantomOverrides, builtin};
use crate::plan::continuous::advancing_link;
use crate::plan::evaluate::{Evaluator, SampleState};
use crate::plan::insertion::SamplePose;
use crate::plan::transition::{
    Leg, Mover, TransitionResult, TransitionSettings, chain, replay_to, simulate,
};
use crate::plan::{Condition, PlacedMagnet, PlanSettings};
use crate::report::{PlanFile, PlanMagnet, PlanStep};
use crate::rig::Rig;
use crate::rod::Robot;
use crate::units::{mm_to_m, mt_to_t};

/// Why a plan cannot be run.
#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    /// The phantom image cannot be found or loaded.
    #[error(
        "{plan}: phantom.image `{image}`: {message}; run check from the directory the plan \
         was made in, or give the image's path in phantom.image"
    )]
    Phantom {
        /// The plan file.
        plan: String,
        /// The image as the plan names it.
        image: String,
        /// What went wrong.
        message: String,
    },
    /// The embedded robot or rig is not valid.
    #[error("{plan}: `{key}`: {message}")]
    Model {
        /// The plan file.
        plan: String,
        /// `robot` or `rig`.
        key: &'static str,
        /// What is wrong.
        message: String,
    },
    /// A step cannot be made on this rig and phantom.
    #[error("{plan}: steps[{step}]: {message}")]
    Step {
        /// The plan file.
        plan: String,
        /// 0-based index in `steps`.
        step: usize,
        /// What is wrong and how to fix it.
        message: String,
    },
    /// No steps at all.
    #[error("{plan}: `steps` is empty; a plan needs at least one step to check")]
    Empty {
        /// The plan file.
        plan: String,
    },
}

/// One step of the run: the condition the rig places and the depths it holds it over.
#[derive(Debug, Clone, PartialEq)]
pub struct RunStep {
    /// The step's `index` in plan.json.
    pub index: usize,
    /// The nominal condition.
    pub condition: Condition,
    /// The clamps of its samples, in insertion order.
    pub poses: Vec<SamplePose>,
    /// The move to the next step, as recorded (empty: all sources together, straight).
    pub legs: Vec<Leg>,
    /// Where and how the move to the next step is made.
    pub made: Made,
    /// The per-depth bound's smallest value over the step's samples (plan.json's
    /// `best_possible_min_wall_distance_mm`: the clearance the best condition found for
    /// each depth alone reaches), mm; `None` where the plan has none.
    pub bound_mm: Option<f64>,
}

/// Where and how the rig makes the move from a step to the next. A step plan's moves are
/// run with the moves' rod, a continuous plan's links with the plan's own solver (as the
/// planner reports each).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Made {
    /// A step plan's move: at the step's last depth, the next step's depths then reached
    /// under the new condition.
    Move,
    /// A continuous plan's link held at this insertion depth (m), from the sample's to
    /// the next's: the insertion advanced there under the step's condition, the legs
    /// made there, then the insertion advanced to the next sample under the new one.
    Held(f64),
    /// A continuous plan's link made while the robot advances, every axis linear with
    /// the insertion ([`advancing_link`]).
    Advancing,
}

/// What one run shows (m).
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutcome {
    /// Each step's smallest wall distance over its samples.
    pub steps: Vec<f64>,
    /// Each move's smallest wall distance (the move after step k is `moves[k]`).
    pub moves: Vec<f64>,
    /// Equilibria that did not converge to a stable state (samples and moves).
    pub unsound: usize,
}

/// A plan ready to run: the robot, rig and phantom it names and its steps.
pub struct PlanRun {
    /// The robot (plan.json's, or one given instead).
    pub robot: Robot,
    /// The rig.
    pub rig: Rig,
    /// The phantom.
    pub phantom: Phantom,
    /// The steps in order.
    pub steps: Vec<RunStep>,
    /// The planner's settings whose solvers and move increments the run uses.
    pub settings: PlanSettings,
}

impl std::fmt::Debug for PlanRun {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PlanRun")
            .field("steps", &self.steps.len())
            .finish_non_exhaustive()
    }
}

impl PlanRun {
    /// The run of `file` (read from `path`, which names it in errors and locates a relative
    /// phantom image that is not found from the working directory), with plan.json's robot
    /// and rig unless others are given.
    pub fn new(
        file: &PlanFile,
        path: &Path,
        robot: Option<Robot>,
        rig: Option<Rig>,
    ) -> Result<Self, CheckError> {
        let plan = path.display().to_string();
        let model = |key: &'static str, message: String| CheckError::Model {
            plan: plan.clone(),
            key,
            message,
        };
        let robot = match robot {
            Some(r) => r,
            None => Robot::from_json_str(&file.robot.to_string())
                .map_err(|e| model("robot", e.to_string()))?,
        };
        let rig = match rig {
            Some(r) => r,
            None => Rig::from_json_str(&file.rig.to_string(), "rig")
                .map_err(|e| model("rig", e.to_string()))?,
        };
        let phantom = load_phantom(file, path)?;
        if file.steps.is_empty() {
            return Err(CheckError::Empty { plan });
        }
        let mut run = Self {
            robot,
            rig,
            phantom,
            steps: Vec::new(),
            settings: PlanSettings::default(),
        };
        run.steps = run.steps_of(file, path)?;
        Ok(run)
    }

    /// The steps of `file` (read from `path`, which names it in errors) on this run's
    /// robot, rig and phantom: e.g. the plan `magplan follow` re-planned from this one.
    pub fn steps_of(&self, file: &PlanFile, path: &Path) -> Result<Vec<RunStep>, CheckError> {
        let continuous = file.summary.settings.as_ref().is_some_and(|s| s.continuous);
        file.steps
            .iter()
            .enumerate()
            .map(|(k, step)| {
                self.step(step, continuous)
                    .map_err(|message| CheckError::Step {
                        plan: path.display().to_string(),
                        step: k,
                        message,
                    })
            })
            .collect()
    }

    /// One step from plan.json (of a `continuous` plan or not), or what is wrong with it.
    fn step(&self, step: &PlanStep, continuous: bool) -> Result<RunStep, String> {
        let condition = plan_condition(&self.rig, &step.magnets, step.em_field_mt)?;
        let path_mm = self.phantom.centerline().length() * 1e3;
        let mut depths: Vec<f64> = step.samples.iter().map(|s| s.insertion_mm).collect();
        if depths.is_empty() {
            let [a, b] = step.insertion_mm;
            // At most 1 mm apart, as plan.json's samples are.
            let n = (b - a).ceil().max(1.0) as usize;
            depths = (0..=n).map(|i| a + (b - a) * i as f64 / n as f64).collect();
        }
        if let Some(d) = depths
            .iter()
            .find(|d| !(d.is_finite() && **d > 0.0 && **d <= path_mm + 1e-6))
        {
            return Err(format!(
                "insertion depth {d} mm lies outside the phantom's path (0, {path_mm:.3}] mm; \
                 give depths along the path"
            ));
        }
        if depths.windows(2).any(|w| w[1] < w[0]) {
            return Err("samples are not in insertion order; sort them by insertion_mm".into());
        }
        let ev = self.evaluator(&self.robot, &self.rig, false);
        let poses = depths.iter().map(|&d| ev.pose(mm_to_m(d))).collect();
        let legs = match &step.transition {
            None => Vec::new(),
            Some(t) => t
                .legs
                .iter()
                .enumerate()
                .map(|(i, l)| {
                    let to = plan_condition(&self.rig, &l.magnets, l.em_field_mt)
                        .map_err(|m| format!("transition.legs[{i}]: {m}"))?;
                    let order = match &l.order {
                        None => None,
                        Some(o) => Some(
                            o.iter()
                                .map(|name| mover(&self.rig, name))
                                .collect::<Result<Vec<_>, _>>()
                                .map_err(|m| format!("transition.legs[{i}].order: {m}"))?,
                        ),
                    };
                    let lift = mm_to_m(l.lift_mm.unwrap_or(0.0));
                    if !(lift.is_finite() && lift >= 0.0) {
                        return Err(format!(
                            "transition.legs[{i}].lift_mm {lift} is not a height; give mm >= 0"
                        ));
                    }
                    Ok(Leg { to, order, lift })
                })
                .collect::<Result<Vec<_>, String>>()?,
        };
        let bound_mm = step
            .samples
            .iter()
            .filter_map(|s| s.best_possible_min_wall_distance_mm)
            .reduce(f64::min);
        let last_mm = depths.last().copied().unwrap_or(0.0);
        let made = match step.transition.as_ref().map(|t| t.insertion_held_at_mm) {
            _ if !continuous => Made::Move,
            Some(Some(d)) if d.is_finite() && d >= last_mm - 1e-9 => Made::Held(mm_to_m(d)),
            Some(Some(d)) => {
                return Err(format!(
                    "transition.insertion_held_at_mm {d} lies before the sample's depth \
                     {last_mm} mm; give a depth from this sample's to the next's"
                ));
            }
            _ => Made::Advancing,
        };
        Ok(RunStep {
            index: step.index,
            condition,
            poses,
            legs,
            made,
            bound_mm,
        })
    }

    /// The evaluator of the plan's samples (`moves = false`: the plan's solver) or of its
    /// moves (the moves' rod), exact field, walls pushing back.
    fn evaluator<'a>(&'a self, robot: &'a Robot, rig: &'a Rig, moves: bool) -> Evaluator<'a> {
        let solver = if moves {
            self.settings.coarse_solver
        } else {
            self.settings.final_solver
        };
        Evaluator {
            walls: true,
            ..Evaluator::new(robot, rig, &self.phantom, solver, FieldModel::Exact)
        }
    }

    /// How many placements a run makes: one per step (a move's waypoints lie between two,
    /// [`super::Placement::between`]).
    pub fn placements(&self) -> usize {
        self.steps.len()
    }

    /// The robot's radius at its tip, m: within it of a wall the robot touches.
    pub fn robot_radius(&self) -> f64 {
        self.robot
            .sections
            .last()
            .map_or(0.0, |s| s.diameter_mm * 0.5e-3)
    }

    /// Runs the plan once as `draw` makes the rig and robot.
    pub fn run(&self, draw: &Draw) -> RunOutcome {
        let robot = draw.robot(&self.robot);
        let rig = draw.rig(&self.rig);
        let fin = self.evaluator(&robot, &rig, false);
        let mover = self.evaluator(&robot, &rig, true);
        let placements = &draw.placements;
        let mut out = RunOutcome {
            steps: Vec::with_capacity(self.steps.len()),
            moves: Vec::with_capacity(self.steps.len().saturating_sub(1)),
            unsound: 0,
        };
        let mut cond = placements[0].apply(&self.steps[0].condition, draw.background);
        let mut states = fin.run_in_lumen(&cond, &self.steps[0].poses, None);
        for (k, step) in self.steps.iter().enumerate() {
            out.unsound += states.iter().filter(|s| !s.is_sound()).count();
            out.steps.push(min_clearance(&states));
            let Some(next) = self.steps.get(k + 1) else {
                break;
            };
            let last = states.last().expect("a step has samples");
            // The move's waypoints lie between this step's placement and the next's; its
            // last leg ends at the next step's condition as placed.
            let (here, there) = (&placements[k], &placements[k + 1]);
            let mut legs: Vec<Leg> = step.legs.clone();
            let n = legs.len();
            for (j, leg) in legs.iter_mut().enumerate().take(n.saturating_sub(1)) {
                let t = (j + 1) as f64 / n as f64;
                leg.to = here.between(there, t).apply(&leg.to, draw.background);
            }
            let to = there.apply(&next.condition, draw.background);
            let ev = if step.made == Made::Move {
                &mover
            } else {
                &fin
            };
            let moved = self.make_link(ev, (&cond, &to), legs, (last, &next.poses[0]), step.made);
            out.unsound += usize::from(!moved.sound);
            out.moves.push(moved.min_clearance);
            states = if step.made != Made::Move && moved.end.pose == next.poses[0] {
                // A continuous plan's link (advancing, or held and then advanced) ends at
                // the next step's first sample with the plan's own solver: that
                // equilibrium is the sample, as in the planner's run, never solved afresh.
                let rest = &next.poses[1..];
                let mut reached = vec![moved.end.clone()];
                if !rest.is_empty() {
                    reached.extend(fin.run_in_lumen(&to, rest, Some(&moved.end.eq)));
                }
                reached
            } else {
                fin.run_in_lumen(&to, &next.poses, Some(&moved.end.eq))
            };
            cond = to;
        }
        out
    }

    /// The move from `from` to `to` with the robot in `start` to the next step, whose
    /// first pose is `next`, made as `made` says: along `legs` at a depth (the last leg
    /// re-aimed at `to`; straight when the plan records none), or with every axis linear
    /// with the insertion (lifted as the first leg is).
    fn make_link(
        &self,
        ev: &Evaluator,
        (from, to): (&Condition, &Condition),
        legs: Vec<Leg>,
        (start, next): (&SampleState, &SamplePose),
        made: Made,
    ) -> TransitionResult {
        let ts = &self.settings.transition;
        let increment = self.settings.continuous.unwrap_or_default().link_increment;
        // Every axis linear with the insertion from `s` at `a` to `b`, from `c` to `d`.
        let advance = |s: &SampleState, (a, b): (&SamplePose, &SamplePose), (c, d), lift| {
            let ts = TransitionSettings { lift, ..*ts };
            advancing_link(ev, (c, d), (a, b), s, &ts, increment)
        };
        match made {
            Made::Move => self.make_move(ev, from, to, legs, start, ts),
            Made::Held(depth) => {
                // Between the two depths (`max`/`min`, not `clamp`: a hand-edited plan may
                // give the next step a shallower depth, and that must not panic).
                let at = ev.pose(depth.min(next.insertion).max(start.pose.insertion));
                let there = (at.insertion > start.pose.insertion)
                    .then(|| advance(start, (&start.pose, &at), (from, from), 0.0));
                let begin = there.as_ref().map_or(start, |t| &t.end);
                let moved = self.make_move(ev, from, to, legs, begin, ts);
                let link = match there {
                    Some(t) => chain(t, moved),
                    None => moved,
                };
                if next.insertion > at.insertion {
                    let on = advance(&link.end, (&at, next), (to, to), 0.0);
                    chain(link, on)
                } else {
                    link
                }
            }
            Made::Advancing => {
                let lift = legs.first().map_or(0.0, |l| l.lift);
                advance(start, (&start.pose, next), (from, to), lift)
            }
        }
    }

    /// The move from `from` to `to` with the robot in `start`: along `legs` (the last one
    /// re-aimed at `to`), or straight when the plan records none.
    fn make_move(
        &self,
        mover: &Evaluator,
        from: &Condition,
        to: &Condition,
        legs: Vec<Leg>,
        start: &SampleState,
        ts: &crate::plan::transition::TransitionSettings,
    ) -> TransitionResult {
        replay_to(mover, from, &legs, to, start, ts)
            .unwrap_or_else(|| simulate(mover, from, to, &start.pose, start, ts))
    }
}

fn min_clearance(states: &[SampleState]) -> f64 {
    states
        .iter()
        .map(|s| s.clearance)
        .fold(f64::INFINITY, f64::min)
}

/// The phantom plan.json names, at its scale, entry and target.
fn load_phantom(file: &PlanFile, path: &Path) -> Result<Phantom, CheckError> {
    let image = Path::new(&file.phantom.image);
    let beside = path.parent().map(|d| d.join(image));
    let found = match beside {
        Some(b) if !image.exists() && image.is_relative() && b.exists() => b,
        _ => image.to_path_buf(),
    };
    // The planner's own load (the image's sidecar or defaults at the plan's scale) gives
    // the plan's entry and target; a plan edited to others gets them as overrides (the
    // snapped points of a plan may lie just outside the image, so they are not given
    // when they are not needed).
    let scale = PhantomOverrides {
        mm_per_px: Some(file.phantom.mm_per_px),
        ..PhantomOverrides::default()
    };
    let near = |at: nalgebra::Point2<f64>, mm: [f64; 2]| {
        (at.x * 1e3 - mm[0]).hypot(at.y * 1e3 - mm[1]) <= 0.5
    };
    let is_planned = |p: &Phantom| {
        let c = p.centerline();
        near(c.point_at(0.0), file.phantom.entry_mm)
            && near(c.point_at(c.length()), file.phantom.target_mm)
    };
    if let Ok(p) = Phantom::load(&found, &scale)
        && is_planned(&p)
    {
        return Ok(p);
    }
    // A plan of the built-in phantom (`magplan plan` with no image) names it, but no such
    // file need exist: where none is found, the built-in is taken if it is the plan's
    // (the same scale, entry, target and path length).
    if !found.exists()
        && file.phantom.image == builtin::NAME
        && let Ok(p) = builtin::load(&scale)
        && is_planned(&p)
        && (p.centerline().length() * 1e3 - file.phantom.path_length_mm).abs() <= 0.5
    {
        return Ok(p);
    }
    let overrides = PhantomOverrides {
        entry_mm: Some(file.phantom.entry_mm),
        target_mm: Some(file.phantom.target_mm),
        ..scale
    };
    Phantom::load(&found, &overrides).map_err(|e| CheckError::Phantom {
        plan: path.display().to_string(),
        image: file.phantom.image.clone(),
        message: e.to_string(),
    })
}

/// A condition from plan.json: magnets by arm name, in the plane; or what is wrong.
pub fn plan_condition(
    rig: &Rig,
    magnets: &[PlanMagnet],
    em_field_mt: [f64; 3],
) -> Result<Condition, String> {
    let mut placed = Vec::with_capacity(magnets.len());
    for (i, m) in magnets.iter().enumerate() {
        let arm = rig
            .arms
            .iter()
            .position(|a| a.name == m.arm)
            .ok_or_else(|| {
                format!(
                    "magnets[{i}].arm `{}` is not an arm of the rig; use one of {:?}",
                    m.arm,
                    rig.arms.iter().map(|a| a.name.as_str()).collect::<Vec<_>>()
                )
            })?;
        let numbers = m.center_mm.iter().chain(&m.direction[..2]);
        if numbers.clone().any(|v| !v.is_finite()) || m.direction[0].hypot(m.direction[1]) == 0.0 {
            return Err(format!(
                "magnets[{i}]: center_mm and direction must be finite, the direction in the plane"
            ));
        }
        if placed.iter().any(|p: &PlacedMagnet| p.arm == arm) {
            return Err(format!("magnets[{i}]: arm `{}` holds two magnets", m.arm));
        }
        placed.push(PlacedMagnet {
            arm,
            center: Point3::from(Vector3::from(m.center_mm.map(mm_to_m))),
            angle: m.direction[1].atan2(m.direction[0]),
        });
    }
    if em_field_mt.iter().any(|v| !v.is_finite()) {
        return Err("em_field_mT must be three finite numbers".into());
    }
    Ok(Condition {
        magnets: placed,
        em: Vector2::new(mt_to_t(em_field_mt[0]), mt_to_t(em_field_mt[1])),
    })
}

/// A mover named in a leg's order.
fn mover(rig: &Rig, name: &str) -> Result<Mover, String> {
    if name == "electromagnet" {
        return Ok(Mover::Electromagnet);
    }
    rig.arms
        .iter()
        .position(|a| a.name == name)
        .map(Mover::Arm)
        .ok_or_else(|| format!("`{name}` is neither an arm of the rig nor `electromagnet`"))
}

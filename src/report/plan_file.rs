//! `plan.json`, format `magplan.plan/1` (SPEC §6): the serde model, writer and reader.
//!
//! Everything in the file is in the file's units (mm, mT, degrees); the robot and rig are
//! kept as the JSON objects of `robot.json` and `rig.json`, so a plan can be re-read and
//! re-solved without the files it was made from.

use std::path::Path;

use serde::{Deserialize, Serialize};

/// The format tag of this version.
pub const PLAN_FORMAT: &str = "magplan.plan/1";

/// A whole plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanFile {
    /// Always [`PLAN_FORMAT`].
    pub format: String,
    /// The phantom planned on.
    pub phantom: PlanPhantom,
    /// The robot as in `robot.json`, every section spelled out.
    pub robot: serde_json::Value,
    /// The rig as in `rig.json`.
    pub rig: serde_json::Value,
    /// `em`, `pm1`, `pm2` or `hybrid`.
    pub strategy: String,
    /// The steps, in insertion order.
    pub steps: Vec<PlanStep>,
    /// Summary figures.
    pub summary: PlanSummary,
}

/// The phantom a plan was made on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanPhantom {
    /// The image path as given.
    pub image: String,
    /// Scale.
    pub mm_per_px: f64,
    /// Entry, snapped to the centerline.
    pub entry_mm: [f64; 2],
    /// Target, snapped to the centerline.
    pub target_mm: [f64; 2],
    /// Centerline length from entry to target.
    pub path_length_mm: f64,
}

/// A magnet as placed in a step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanMagnet {
    /// The arm holding it (a name from the rig).
    pub arm: String,
    /// Centre in the phantom frame.
    pub center_mm: [f64; 3],
    /// Magnetisation direction (unit vector, south to north).
    pub direction: [f64; 3],
    /// Diameter.
    pub diameter_mm: f64,
    /// Length.
    pub length_mm: f64,
    /// Remanence.
    #[serde(rename = "remanence_T")]
    pub remanence_t: f64,
    /// Signed distance of the magnet's footprint in the plane from the lumen (negative:
    /// how deep it reaches in), where the rig's keep-out rule holds it (its lowest point
    /// below `phantom_top_mm`), mm; the rule asks for at least `wall_thickness_mm`. Absent
    /// above the phantom, and in files that do not say.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub magnet_lumen_clearance_mm: Option<f64>,
}

/// One predicted equilibrium.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanSample {
    /// Insertion depth.
    pub insertion_mm: f64,
    /// Clamp point of the free part.
    pub base_mm: [f64; 2],
    /// Clamp heading.
    pub base_heading_deg: f64,
    /// Length of the free part.
    pub free_length_mm: f64,
    /// Free-part centerline, base to tip, points at most 1 mm apart.
    pub centerline_mm: Vec<[f64; 2]>,
    /// Tip tangent angle in the base frame.
    pub tip_angle_deg: f64,
    /// Tip deflection angle (seed eq. 17) in the base frame.
    pub tda_deg: f64,
    /// Body-shape class 1..=10 (SPEC §5).
    pub shape_class: u8,
    /// Minimum distance from the centerline to the wall.
    pub min_wall_distance_mm: f64,
    /// Whether the equilibrium solve converged.
    pub converged: bool,
    /// Whether the equilibrium is stable.
    pub stable: bool,
    /// Whether part of the robot lies in a branch that does not lead to the target (only
    /// written when true: the planner avoids it wherever any condition it found can).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub off_route: bool,
    /// The walls' total reaction on the robot, where it touches them (absent: no contact,
    /// or a file that does not say).
    #[serde(
        rename = "wall_force_mN",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub wall_force_mn: Option<f64>,
    /// The best minimum wall distance a global search over conditions found at this
    /// insertion depth alone (no step around it): a plan cannot beat it; absent when not
    /// computed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub best_possible_min_wall_distance_mm: Option<f64>,
    /// The condition that reaches `best_possible_min_wall_distance_mm` and its equilibrium
    /// (solved from the free part lying on the lumen's centerline, with the solver of the
    /// samples); absent when this sample is itself the best witness.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub best_possible_witness: Option<PlanWitness>,
    /// Where the robot touches a wall that `best_possible_min_wall_distance_mm` holds it
    /// clear of, the bound's condition reached from where the robot is one depth earlier:
    /// moved into there, then followed to this depth (the bound is solved from the centred
    /// shape; the robot's branch depends on its history); absent elsewhere.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub best_possible_from_robot: Option<PlanFromRobot>,
    /// The robust clearance (SPEC §8): the smallest minimum wall distance over the
    /// uncertainty set (`summary.uncertainty`), each case re-solved with the walls pushing
    /// back and followed along the step ([`crate::plan::robustness`]); absent where the
    /// nominal equilibrium is not sound, and in files that do not say.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robust_min_wall_distance_mm: Option<f64>,
    /// The case that gives `robust_min_wall_distance_mm`: each perturbed parameter's delta
    /// from the nominal model, keyed by name with its unit ([`crate::robust::Parameter`]'s
    /// names): `stiffness_rel`, `magnetization_rel` (relative change of every magnetised
    /// section's bending stiffness and magnetisation), `magnet<k>_remanence_rel`,
    /// `magnet<k>_x_mm`, `magnet<k>_y_mm`, `magnet<k>_angle_deg` (magnet k of the step's
    /// `magnets`, counted from 1: its remanence's relative change, its centre's offset in
    /// the phantom frame, its direction turned counter-clockwise in the plane), `em_x_mT`,
    /// `em_y_mT` (the electromagnet's error) and `background_x_mT`, `background_y_mT` (the
    /// background beyond the known `background_field_mT`); both field errors act as
    /// uniform fields. Parameters absent are at nominal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robust_worst_case: Option<std::collections::BTreeMap<String, f64>>,
    /// Whether the robot jumps at a fold on the way to that case (its distance is where it
    /// lands); written only when true.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub robust_jumped: bool,
    /// That case's equilibrium: its centerline, base to tip (the step pictures draw them
    /// as the envelope of the worst cases' shapes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robust_centerline_mm: Option<Vec<[f64; 2]>>,
}

/// The per-depth bound's condition reached from the plan's robot one depth earlier: whether
/// the robot could have left the wall from its own state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanFromRobot {
    /// The insertion depth of the plan's sample it was reached from (the last one there);
    /// absent at the first depth, solved from the centred shape.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from_insertion_mm: Option<f64>,
    /// Magnets placed.
    pub magnets: Vec<PlanMagnet>,
    /// Electromagnet field.
    #[serde(rename = "em_field_mT")]
    pub em_field_mt: [f64; 3],
    /// The equilibrium's centerline at this sample's clamp, base to tip.
    pub centerline_mm: Vec<[f64; 2]>,
    /// Its minimum distance to the wall.
    pub min_wall_distance_mm: f64,
    /// Whether it converged, is stable and keeps the rig's limits, and the move into it
    /// keeps them and does not snap through (otherwise its distance does not count).
    pub feasible: bool,
    /// The move into the condition at `from_insertion_mm`, from the plan's last sample
    /// there (absent at the first depth).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transition: Option<PlanTransition>,
}

/// A magnetic condition and the equilibrium it gives at one sample's clamp.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanWitness {
    /// Magnets placed.
    pub magnets: Vec<PlanMagnet>,
    /// Electromagnet field.
    #[serde(rename = "em_field_mT")]
    pub em_field_mt: [f64; 3],
    /// The equilibrium's centerline, base to tip.
    pub centerline_mm: Vec<[f64; 2]>,
}

/// What happens while the magnets move to the next step's condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanTransition {
    /// Minimum wall distance during the move.
    pub min_wall_distance_mm: f64,
    /// Largest jump of any robot point between simulated increments.
    pub max_jump_mm: f64,
    /// Smallest magnet-to-robot gap during the move minus the rig's minimum gap (negative:
    /// a magnet comes close enough for the robot to snap to it); absent without magnets or
    /// in files that do not say.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_gap_margin_mm: Option<f64>,
    /// Largest total reaction of the walls on the robot during the move (the robot is
    /// simulated touching them, as on the rig); absent in files that do not say.
    #[serde(
        rename = "max_wall_force_mN",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub max_wall_force_mn: Option<f64>,
    /// The smallest footprint distance from the lumen of any magnet the keep-out rule
    /// holds, at any point of the magnets' paths during the move, mm (exact up to 2 mm
    /// beyond `wall_thickness_mm`, a lower bound beyond); absent when no magnet is below
    /// the phantom's top, and in files that do not say.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_magnet_lumen_clearance_mm: Option<f64>,
    /// How the rig makes the move: one leg, or two through a waypoint; the last leg ends
    /// at the next step's condition. Absent in files that do not say.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub legs: Vec<PlanLeg>,
    /// Continuous plans: the legs are made with the insertion held at this depth, mm,
    /// from this sample's to the next's: the insertion advances there under this step's
    /// condition, the legs are made, and the insertion advances on to the next sample
    /// under the next condition. Absent: every axis moves linearly with the insertion to
    /// the next sample. Step plans' moves are always made at the step's last depth, and do
    /// not say.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub insertion_held_at_mm: Option<f64>,
}

impl PlanTransition {
    /// Whether the robot touches a wall during the move: the walls push on it, or, where
    /// the file does not give the force, its minimum wall distance is below `radius_mm`
    /// (the robot's radius).
    pub fn touches_wall(&self, radius_mm: f64) -> bool {
        match self.max_wall_force_mn {
            Some(f) => f > 0.0,
            None => self.min_wall_distance_mm < radius_mm,
        }
    }
}

/// One leg of a move: where the sources go and in which order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanLeg {
    /// Magnets at the end of the leg.
    pub magnets: Vec<PlanMagnet>,
    /// Electromagnet field at the end of the leg.
    #[serde(rename = "em_field_mT")]
    pub em_field_mt: [f64; 3],
    /// Sources moved one at a time in this order (arm names, `"electromagnet"`), each in
    /// straight-line increments; absent: all together.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub order: Option<Vec<String>>,
    /// The magnets rise this far above their start, move across at that height and come
    /// down; absent: straight lines.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lift_mm: Option<f64>,
}

/// One step: one magnetic condition over a range of insertion depths.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanStep {
    /// 1-based.
    pub index: usize,
    /// Insertion range covered.
    pub insertion_mm: [f64; 2],
    /// Magnets placed (none for the electromagnet alone).
    pub magnets: Vec<PlanMagnet>,
    /// Electromagnet field.
    #[serde(rename = "em_field_mT")]
    pub em_field_mt: [f64; 3],
    /// Predicted equilibria at depths at most 1 mm apart.
    pub samples: Vec<PlanSample>,
    /// Minimum over the samples.
    pub min_wall_distance_mm: f64,
    /// The move to the next step (`null` on the last step).
    pub transition: Option<PlanTransition>,
    /// The smallest `robust_min_wall_distance_mm` of the samples (SPEC §8); absent when no
    /// sample has one, and in files that do not say.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robust_min_wall_distance_mm: Option<f64>,
}

/// Summary figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanSummary {
    /// Number of steps.
    pub steps: usize,
    /// Mean over steps of the per-step minimum wall distance.
    pub mean_min_wall_distance_mm: f64,
    /// Worst per-step minimum wall distance.
    pub worst_min_wall_distance_mm: f64,
    /// The same mean if the robot lay exactly on the centerline.
    pub ideal_mean_min_wall_distance_mm: f64,
    /// The same mean with each step's minimum over its samples'
    /// `best_possible_min_wall_distance_mm` (what the per-depth search says is reachable).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bound_mean_min_wall_distance_mm: Option<f64>,
    /// The worst of those step minima.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bound_worst_min_wall_distance_mm: Option<f64>,
    /// Wall-clock planning time.
    pub planning_time_s: f64,
    /// The whole run's minimum wall distance: over every sample and every move
    /// ([`PlanFile::run_min_wall_distance_mm`]); absent in files that do not say.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run_min_wall_distance_mm: Option<f64>,
    /// Moves between steps during which the robot touches a wall
    /// ([`PlanFile::moves_touching`]); absent in files that do not say.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub moves_touching: Option<usize>,
    /// The planner's settings that made the plan (SPEC §8); absent in files that do not
    /// say.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settings: Option<PlanFileSettings>,
    /// Mean over the steps of their `robust_min_wall_distance_mm` (SPEC §8); absent in
    /// files that do not say.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robust_mean_min_wall_distance_mm: Option<f64>,
    /// The worst step's `robust_min_wall_distance_mm`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robust_worst_min_wall_distance_mm: Option<f64>,
    /// The uncertainty set the robust figures are over (`uncertainty.json`'s keys); absent
    /// in files that do not say.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty: Option<crate::robust::Uncertainty>,
    /// The closed loop's refit and re-plan (`magplan follow`, SPEC §10); absent in plans
    /// that `magplan plan` made.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub follow: Option<serde_json::Value>,
}

/// The planner's settings a plan was made with, as `summary.settings` records them, so a
/// reader knows what made the plan (the command-line options' names and values).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanFileSettings {
    /// `em`, `pm1`, `pm2` or `hybrid` (`--strategy`).
    pub strategy: String,
    /// What the planner maximised: `nominal` (the clearance in the model as given) or
    /// `robust` (the smallest over the uncertainty set) (`--objective`).
    pub objective: String,
    /// How the step layout's mean weighs the steps: `by-length` or `per-step`
    /// (`--step-mean`).
    pub step_mean: String,
    /// Partial plans carried through the final pass (`--beam`).
    pub beam: usize,
    /// Whether each weak step was also searched by differential evolution (`--thorough`).
    pub thorough: bool,
    /// The largest number of steps allowed (`--max-steps`).
    pub max_steps: usize,
    /// Whether the plan has a condition per sample (`--continuous`): each step is one
    /// sample, its `transition` the link to the next made while the robot advances, and
    /// the rig moves every axis linearly with the insertion from one to the next. Absent:
    /// held steps.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub continuous: bool,
}

/// Failure to read a plan file.
#[derive(Debug, thiserror::Error)]
pub enum PlanFileError {
    /// The file cannot be read.
    #[error("cannot read plan file {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Cause.
        #[source]
        source: std::io::Error,
    },
    /// Not valid JSON for this format.
    #[error("{path}: not a valid magplan.plan/1 file: {source}")]
    Parse {
        /// The file.
        path: String,
        /// Cause (serde names line and column).
        #[source]
        source: serde_json::Error,
    },
    /// Another format tag.
    #[error("{path}: field `format` is {found:?}; this magplan reads {PLAN_FORMAT:?}")]
    Format {
        /// The file.
        path: String,
        /// The tag found.
        found: String,
    },
}

/// A touching sample counts as clear at its depth alone when the per-depth bound there
/// lies at least this much further from the wall, mm (well above the contact solver's
/// spread about the contact distance, about 3 µm).
pub const CLEAR_ALONE_MARGIN_MM: f64 = 0.05;

/// The shortfall below the rig's wall thickness that [`PlanFile::keep_out_violations`]
/// tolerates, mm: the planner's tolerance for moves
/// ([`crate::plan::transition::TransitionSettings::gap_tolerance`], a coarser rod than the
/// steps', whose conditions may sit exactly at the limit).
pub const KEEP_OUT_TOLERANCE_MM: f64 = 0.05;

/// Where a plan's robot rests on a wall: what `magplan plan` warns of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanContact {
    /// Samples with a wall force.
    pub samples: usize,
    /// Insertion depth of the first and the last of them, mm.
    pub first_mm: f64,
    pub last_mm: f64,
    /// The largest wall force among them, mN.
    pub max_force_mn: f64,
    /// Of them, those where the per-depth bound (a condition for that depth alone) is at
    /// least the given margin further from the wall: contact the step's one condition
    /// costs, not the bend.
    pub clear_alone: usize,
    /// Of those, the ones where the bound's condition holds the robot that much further
    /// out from where the robot is one depth earlier too (`best_possible_from_robot`):
    /// contact the robot could have left from its own state.
    pub clear_from_robot: usize,
}

impl PlanFile {
    /// Where the robot touches a wall, counting as `clear_alone` the samples whose
    /// per-depth bound lies at least `margin_mm` further out; `None` where it touches
    /// nowhere.
    pub fn contact(&self, margin_mm: f64) -> Option<PlanContact> {
        let touching: Vec<&PlanSample> = self
            .steps
            .iter()
            .flat_map(|s| &s.samples)
            .filter(|x| x.wall_force_mn.is_some())
            .collect();
        let (first, last) = (touching.first()?, touching.last()?);
        Some(PlanContact {
            samples: touching.len(),
            first_mm: first.insertion_mm,
            last_mm: last.insertion_mm,
            max_force_mn: touching
                .iter()
                .filter_map(|x| x.wall_force_mn)
                .fold(0.0, f64::max),
            clear_alone: touching
                .iter()
                .filter(|x| {
                    x.best_possible_min_wall_distance_mm
                        .is_some_and(|b| b >= x.min_wall_distance_mm + margin_mm)
                })
                .count(),
            clear_from_robot: touching
                .iter()
                .filter(|x| {
                    let holds = |b: f64| b >= x.min_wall_distance_mm + margin_mm;
                    x.best_possible_min_wall_distance_mm.is_some_and(holds)
                        && x.best_possible_from_robot
                            .as_ref()
                            .is_some_and(|f| f.feasible && holds(f.min_wall_distance_mm))
                })
                .count(),
        })
    }

    /// The insertion depths (mm, in order) of the samples whose equilibrium is not a
    /// converged, stable one: shapes and distances there are not to be trusted, and
    /// `magplan plan` says so.
    pub fn unsound_samples_mm(&self) -> Vec<f64> {
        self.steps
            .iter()
            .flat_map(|s| &s.samples)
            .filter(|x| !(x.converged && x.stable))
            .map(|x| x.insertion_mm)
            .collect()
    }

    /// The smallest wall distance of the whole run, mm: over every sample of every step and
    /// every move between steps (`+∞` for a plan with neither).
    pub fn run_min_wall_distance_mm(&self) -> f64 {
        self.steps
            .iter()
            .flat_map(|s| {
                s.samples
                    .iter()
                    .map(|x| x.min_wall_distance_mm)
                    .chain(s.transition.as_ref().map(|t| t.min_wall_distance_mm))
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// How many of the moves between steps put the robot on a wall: by the samples'
    /// criterion, the walls push on it (`max_wall_force_mN` > 0); in a file that does not
    /// give a move's wall force, its minimum wall distance is below the robot's radius
    /// ([`PlanFile::robot_radius_mm`]).
    pub fn moves_touching(&self) -> usize {
        let radius = self.robot_radius_mm();
        self.steps
            .iter()
            .filter_map(|s| s.transition.as_ref())
            .filter(|t| t.touches_wall(radius))
            .count()
    }

    /// Placements that break the rig's keep-out rule by more than `tolerance_mm`: step
    /// magnets whose `magnet_lumen_clearance_mm` is below the rig's `wall_thickness_mm`,
    /// and moves whose `min_magnet_lumen_clearance_mm` is (the rig's default thickness,
    /// 1.5 mm, where the embedded rig does not give it).
    pub fn keep_out_violations(&self, tolerance_mm: f64) -> usize {
        let thickness = self.rig["wall_thickness_mm"].as_f64().unwrap_or(1.5);
        let low = |c: Option<f64>| c.is_some_and(|c| c < thickness - tolerance_mm);
        self.steps
            .iter()
            .map(|s| {
                s.magnets
                    .iter()
                    .filter(|m| low(m.magnet_lumen_clearance_mm))
                    .count()
                    + s.transition
                        .as_ref()
                        .map_or(0, |t| usize::from(low(t.min_magnet_lumen_clearance_mm)))
            })
            .sum()
    }

    /// The radius of the robot's tip section, mm, from the embedded robot (`NaN` when the
    /// file's robot does not give it).
    pub fn robot_radius_mm(&self) -> f64 {
        self.robot["sections"]
            .as_array()
            .and_then(|s| s.last())
            .and_then(|s| s["diameter_mm"].as_f64())
            .map_or(f64::NAN, |d| 0.5 * d)
    }

    /// The plan as pretty JSON (every number at full precision).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("plan values serialise")
    }

    /// Parses a plan; `origin` names the source in errors.
    pub fn from_json(text: &str, origin: &str) -> Result<Self, PlanFileError> {
        let plan: PlanFile = serde_json::from_str(text).map_err(|source| PlanFileError::Parse {
            path: origin.to_string(),
            source,
        })?;
        if plan.format != PLAN_FORMAT {
            return Err(PlanFileError::Format {
                path: origin.to_string(),
                found: plan.format,
            });
        }
        Ok(plan)
    }

    /// Reads a plan file.
    pub fn read(path: &Path) -> Result<Self, PlanFileError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| PlanFileError::Io {
            path: origin.clone(),
            source,
        })?;
        Self::from_json(&text, &origin)
    }

    /// Writes the plan atomically.
    pub fn write(&self, path: &Path) -> Result<(), super::WriteError> {
        super::write_atomic_bytes(path, self.to_json().as_bytes())
    }
}

#[cfg(test)]
#[path = "plan_file_tests.rs"]
pub(crate) mod tests;

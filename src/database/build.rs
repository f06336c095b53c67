//! Simulated entries: an actuation in the base frame → the field of the rig's magnets and
//! electromagnet → the rod's stable equilibrium → shape descriptors → an [`Entry`]; and
//! [`build`], which sweeps the families into a [`Database`].

use indicatif::ProgressBar;
use nalgebra::{Point2, Point3, Unit, Vector3};

use super::entry::{Actuation, CENTERLINE_POINTS, Entry, Family, Provenance, resample_mm};
use super::families::{SweepSettings, SweepSettingsError};
use super::store::{Database, FamilySummary, Header, MODEL_VERSION, ModelSettings};
use super::sweep::{Rejection, RejectionCounts, Step, run_chains};
use crate::field::{CylinderMagnet, FieldModel, Sources, UniformField};
use crate::rig::Rig;
use crate::rod::{
    BasePose, DiscreteRod, Discretisation, Equilibrium, Robot, RobotError, RodProblem,
    SolverSettings, Start, solve_discrete,
};
use crate::units::{mm_to_m, mt_to_t};

/// Everything a build depends on besides the robot and the rig.
#[derive(Debug, Clone, PartialEq)]
pub struct BuildSettings {
    /// What to sweep.
    pub sweep: SweepSettings,
    /// Magnet field model (the seed's: exact cylinder).
    pub field_model: FieldModel,
    /// Rod solver settings (discretisation, tolerance; iteration caps cut failures short).
    pub solver: SolverSettings,
    /// Free length swept, mm (the 25 mm magnetic tip).
    pub free_length_mm: f64,
    /// Straight body behind the base included in the gap check, mm (default 20). The
    /// planner re-checks the gap against the body as it really lies along its path.
    pub body_gap_check_mm: f64,
    /// The room's known uniform background field, mT, in the base frame (the phantom's
    /// frame for a base heading along +x), added to every actuation's field
    /// (`background_field_mT` of `uncertainty.json`, SPEC §8; default none). Not recorded
    /// in the database file.
    pub background_field_mt: [f64; 3],
}

impl Default for BuildSettings {
    fn default() -> Self {
        Self {
            sweep: SweepSettings::default(),
            field_model: FieldModel::Exact,
            // Sweeps meet many conditions with no equilibrium (the robot would snap onto a
            // magnet); a converged solve needs ~4 iterations from its neighbour and ~10
            // cold, so failures are cut short instead of costing hundreds of iterations.
            // 1 mm elements (25 on the tip): 4x faster than the solver's 0.5 mm default,
            // and the TDA moves by less than 0.1° (see BENCHMARKS.md), far below the
            // seed's 6.5° model error; the file records it and the planner refines.
            solver: SolverSettings {
                discretisation: Discretisation {
                    max_element_length_m: 1.0e-3,
                    ..Discretisation::default()
                },
                max_iterations: 30,
                max_load_steps: 12,
                ..SolverSettings::default()
            },
            free_length_mm: 25.0,
            body_gap_check_mm: 20.0,
            background_field_mt: [0.0; 3],
        }
    }
}

impl BuildSettings {
    /// The model settings recorded in (and compared against) a database file.
    pub fn model_settings(&self) -> ModelSettings {
        ModelSettings {
            model_version: MODEL_VERSION,
            field_model: self.field_model.to_string(),
            free_length_mm: self.free_length_mm,
            max_element_mm: self.solver.discretisation.max_element_length_m * 1e3,
            min_elements: self.solver.discretisation.min_elements,
            tolerance_rad: self.solver.tolerance_rad,
            body_gap_check_mm: self.body_gap_check_mm,
        }
    }
}

/// Why a build cannot run.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// A sweep setting is unusable.
    #[error(transparent)]
    Settings(#[from] SweepSettingsError),
    /// The free length does not fit the robot.
    #[error("free length: {0}")]
    Robot(#[from] RobotError),
    /// The rig has fewer arms than a family needs magnets.
    #[error(
        "family `{family}` needs {needed} magnet(s) but the rig has {arms} arm(s); add arms to rig.json or choose another --strategy"
    )]
    TooFewArms {
        /// The family.
        family: Family,
        /// Magnets it needs.
        needed: usize,
        /// Arms the rig has.
        arms: usize,
    },
}

/// Solves actuations for one robot free part on one rig (shared by sweeps, imports and
/// calibration).
pub struct Simulator<'a> {
    free: Robot,
    rod: DiscreteRod,
    rig: &'a Rig,
    settings: &'a BuildSettings,
    /// Strength factor of the magnet in each slot (scales its remanence; default 1).
    magnet_strength: Vec<f64>,
}

impl<'a> Simulator<'a> {
    /// A simulator for the last `settings.free_length_mm` of `robot`.
    pub fn new(
        robot: &Robot,
        rig: &'a Rig,
        settings: &'a BuildSettings,
    ) -> Result<Self, BuildError> {
        let free = robot.free_part(mm_to_m(settings.free_length_mm))?;
        let rod = DiscreteRod::new(&free, &settings.solver.discretisation);
        Ok(Self {
            free,
            rod,
            rig,
            settings,
            magnet_strength: vec![1.0; rig.arms.len()],
        })
    }

    /// Scales the remanence of the magnet in each slot (slot k is held by arm k).
    pub fn with_magnet_strength(mut self, factors: &[f64]) -> Self {
        for (s, f) in self.magnet_strength.iter_mut().zip(factors) {
            *s = *f;
        }
        self
    }

    /// The field sources of an actuation in the base frame (SI), or why it is invalid.
    pub fn sources(&self, actuation: &Actuation) -> Result<Sources, Rejection> {
        let [bx, by] = actuation.em_field_mt;
        if bx.hypot(by) > self.rig.electromagnet.max_field_mt + 1e-9 {
            return Err(Rejection::Invalid);
        }
        let mut magnets = Vec::with_capacity(actuation.magnets.len());
        for (k, pose) in actuation.magnets.iter().enumerate() {
            let arm = self.rig.arms.get(k).ok_or(Rejection::Invalid)?;
            let (s, c) = pose.direction_deg.to_radians().sin_cos();
            let magnet = CylinderMagnet::new(
                self.magnet_center(pose.position_mm),
                Vector3::new(c, s, 0.0),
                arm.magnet.diameter(),
                arm.magnet.length(),
                arm.magnet.remanence() * self.magnet_strength[k],
            )
            .map_err(|_| Rejection::Invalid)?;
            magnets.push(magnet);
        }
        let em = UniformField::everywhere(Vector3::new(mt_to_t(bx), mt_to_t(by), 0.0));
        let background = Vector3::from(self.settings.background_field_mt.map(mt_to_t));
        Ok(Sources::new(magnets, em, self.settings.field_model).with_background(background))
    }

    fn magnet_center(&self, position_mm: [f64; 2]) -> Point3<f64> {
        self.rig.magnet_center(Point2::new(
            mm_to_m(position_mm[0]),
            mm_to_m(position_mm[1]),
        ))
    }

    /// The smallest gap margin (m, negative = too close) of the actuation's magnets to
    /// the free part `centerline` plus the straight body behind the base.
    pub fn gap_margin(&self, actuation: &Actuation, centerline: &[Point2<f64>]) -> f64 {
        let mut robot = Vec::with_capacity(centerline.len() + 1);
        robot.push(Point2::new(-mm_to_m(self.settings.body_gap_check_mm), 0.0));
        robot.extend_from_slice(centerline);
        actuation
            .magnets
            .iter()
            .zip(&self.rig.arms)
            .map(|(pose, arm)| {
                let (s, c) = pose.direction_deg.to_radians().sin_cos();
                let axis = Unit::new_normalize(Vector3::new(c, s, 0.0));
                let body = arm.magnet.body(self.magnet_center(pose.position_mm), axis);
                self.rig.gap_margin(&body, &robot)
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// The equilibrium in `sources`: from `warm` by Newton alone, or (no warm start) from
    /// the straight rod with the solver's load-stepping continuation. Unchecked: see
    /// [`Simulator::step`].
    pub fn equilibrium(&self, sources: &Sources, warm: Option<&Equilibrium>) -> Equilibrium {
        let problem = RodProblem {
            robot: &self.free,
            base: BasePose::new(Point2::origin(), 0.0),
            field: sources,
            contact: None,
        };
        match warm {
            // The sweep's own continuation: a neighbour's equilibrium. When Newton cannot
            // follow it the branch has ended (the real robot snaps through), so no load
            // stepping from the straight rod, which would only find another branch slowly.
            Some(w) => {
                let settings = SolverSettings {
                    continuation: false,
                    ..self.settings.solver
                };
                solve_discrete(&self.rod, &problem, &settings, Start::Warm(w))
            }
            None => solve_discrete(&self.rod, &problem, &self.settings.solver, Start::Straight),
        }
    }

    /// One sweep step: checks the rig's limits and the gap on the straight robot, solves,
    /// keeps out unconverged, unstable or gap-breaking equilibria, and describes the shape.
    pub fn step(
        &self,
        family: Family,
        actuation: &Actuation,
        warm: Option<&Equilibrium>,
    ) -> Step<Equilibrium, Entry> {
        let reject = |r| Step {
            warm: None,
            outcome: Err(r),
        };
        let sources = match self.sources(actuation) {
            Ok(s) => s,
            Err(r) => return reject(r),
        };
        let straight = [
            Point2::origin(),
            Point2::new(mm_to_m(self.settings.free_length_mm), 0.0),
        ];
        if self.gap_margin(actuation, &straight) < 0.0 {
            return reject(Rejection::Gap);
        }
        let eq = self.equilibrium(&sources, warm);
        if !eq.converged {
            return reject(Rejection::NotConverged);
        }
        if !eq.stable {
            return reject(Rejection::Unstable);
        }
        if self.gap_margin(actuation, &eq.centerline) < 0.0 {
            return reject(Rejection::Gap);
        }
        match describe_entry(family, actuation, &eq) {
            Some(entry) => Step {
                warm: Some(eq),
                outcome: Ok(entry),
            },
            None => reject(Rejection::Invalid),
        }
    }
}

/// The entry of an accepted equilibrium (base frame: base at the origin, heading 0).
fn describe_entry(family: Family, actuation: &Actuation, eq: &Equilibrium) -> Option<Entry> {
    let d = crate::shape::describe(&eq.centerline, 0.0).ok()?;
    Some(Entry {
        family,
        actuation: actuation.clone(),
        class: d.class.number(),
        tda_deg: d.tda_rad.to_degrees(),
        tip_angle_deg: d.tip_angle_rad.to_degrees(),
        centerline_mm: resample_mm(&eq.centerline, CENTERLINE_POINTS),
        provenance: Provenance::Simulated,
    })
}

/// Sweeps the families of `settings.sweep.strategy` for `robot` on `rig` into a database.
/// `progress` (if any) gets its length set and advances per condition.
///
/// Deterministic: the same inputs give byte-identical [`Database::to_bytes`].
pub fn build(
    robot: &Robot,
    rig: &Rig,
    settings: &BuildSettings,
    progress: Option<&ProgressBar>,
) -> Result<Database, BuildError> {
    settings.sweep.validate()?;
    let simulator = Simulator::new(robot, rig, settings)?;
    let families = settings.sweep.strategy.families();
    for &family in &families {
        if family.magnet_count() > rig.arms.len() {
            return Err(BuildError::TooFewArms {
                family,
                needed: family.magnet_count(),
                arms: rig.arms.len(),
            });
        }
    }
    let plans: Vec<(Family, Vec<Vec<Actuation>>)> = families
        .iter()
        .map(|&f| (f, settings.sweep.chains(f, settings.free_length_mm)))
        .collect();
    if let Some(p) = progress {
        let total: usize = plans.iter().flat_map(|(_, c)| c.iter().map(Vec::len)).sum();
        p.set_length(total as u64);
    }
    let mut entries = Vec::new();
    let mut summaries = Vec::new();
    for (family, chains) in &plans {
        let outcomes = run_chains(
            chains,
            progress,
            |a: &Actuation, warm: Option<&Equilibrium>| simulator.step(*family, a, warm),
        );
        let mut rejected = RejectionCounts::default();
        let mut accepted = Vec::new();
        for outcome in outcomes.into_iter().flatten() {
            match outcome {
                Ok(e) => accepted.push(e),
                Err(r) => rejected.add(r),
            }
        }
        let mirrors: Vec<Entry> = if settings.sweep.mirror {
            accepted
                .iter()
                .filter(|e| e.actuation.mirrored() != e.actuation)
                .map(Entry::mirrored)
                .collect()
        } else {
            Vec::new()
        };
        summaries.push(FamilySummary {
            family: *family,
            conditions: chains.iter().map(|c| c.len() as u64).sum(),
            accepted: accepted.len() as u64,
            mirrored: mirrors.len() as u64,
            rejected,
        });
        entries.extend(accepted);
        entries.extend(mirrors);
    }
    Ok(Database {
        header: Header {
            magplan_version: env!("CARGO_PKG_VERSION").to_string(),
            robot_json: robot.to_json_string(),
            rig_json: rig_json(rig),
            model: settings.model_settings(),
            sweep: Some(settings.sweep.clone()),
            families: summaries,
        },
        entries,
    })
}

/// The rig as rig.json text (what a database records).
pub fn rig_json(rig: &Rig) -> String {
    serde_json::to_string_pretty(rig).expect("a rig always serialises")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::database::MagnetPose;

    /// A uniform background is, for the robot, the same field added to the electromagnet's:
    /// the sweep's entries agree, and the background does change them.
    #[test]
    fn a_background_is_the_same_field_added_to_the_electromagnet() {
        let (robot, rig) = (Robot::default(), Rig::default());
        let plain = BuildSettings::default();
        let room = BuildSettings {
            background_field_mt: [0.8, -1.2, 0.0],
            ..BuildSettings::default()
        };
        let magnet = MagnetPose {
            position_mm: [12.0, 24.0],
            direction_deg: -90.0,
        };
        let actuation = |em: [f64; 2]| Actuation {
            magnets: vec![magnet],
            em_field_mt: em,
        };
        let with_room = Simulator::new(&robot, &rig, &room).unwrap();
        let without = Simulator::new(&robot, &rig, &plain).unwrap();
        let family = Family::HybridEm0;
        let a = with_room
            .step(family, &actuation([1.0, 2.0]), None)
            .outcome
            .unwrap();
        let b = without
            .step(family, &actuation([1.8, 0.8]), None)
            .outcome
            .unwrap();
        let c = without
            .step(family, &actuation([1.0, 2.0]), None)
            .outcome
            .unwrap();
        assert!(
            (a.tda_deg - b.tda_deg).abs() < 1e-6,
            "{} vs {}",
            a.tda_deg,
            b.tda_deg
        );
        assert!((a.tip_angle_deg - c.tip_angle_deg).abs() > 1.0);
    }
}

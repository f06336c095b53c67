//! The closed loop (`magplan follow`, SPEC §10): after each step the rig's camera frame is
//! measured, added to the run's [`History`], the robot and room are refitted to every frame
//! so far ([`refit`]), the uncertainty set narrowed with the refit's standard errors, and
//! the steps after K re-planned for the refitted robot from its state at K's end
//! ([`replan()`]).
//!
//! - [`history`]: `history.json` (`magplan.history/1`).
//! - [`refit`]: stiffness and magnetisation scales and in-plane background by
//!   Levenberg-Marquardt on measured against re-solved shapes.
//! - [`mod@replan`]: the remaining steps refined and re-solved.
//! - [`follow`]: the three in order, and the plan file they give.

pub mod history;
pub mod refit;
pub mod replan;

use std::time::Instant;

use nalgebra::Vector2;
use serde::Serialize;

pub use history::{HISTORY_FORMAT, History, HistoryError, HistoryFrame, HistoryRefit, plan_id};
pub use refit::{PARAMETERS, Refit, RefitError, RefitFrame, RefitSettings, frame_equilibrium};
pub use replan::{ReplanModel, ReplanSettings, Replanned, replan};

use crate::check::{PlanRun, RunStep, plan_condition};
use crate::field::FieldModel;
use crate::plan::evaluate::Evaluator;
use crate::plan::export::{PhantomInfo, to_plan_file};
use crate::report::PlanFile;
use crate::robust::Uncertainty;

/// Settings of [`follow`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FollowSettings {
    /// The refit.
    pub refit: RefitSettings,
    /// The re-plan.
    pub replan: ReplanSettings,
}

/// Why the loop cannot go on.
#[derive(Debug, thiserror::Error)]
pub enum FollowError {
    /// The step is not among the plan's.
    #[error(
        "step {step} is not a step of the plan followed (its steps are {first}..={last}); give the step the rig just executed"
    )]
    NoStep {
        /// The step asked for.
        step: usize,
        /// The plan's first step index.
        first: usize,
        /// Its last.
        last: usize,
    },
    /// The step is the plan's last: nothing is left to re-plan.
    #[error("step {0} is the plan's last step: nothing is left to follow")]
    LastStep(usize),
    /// A history frame's condition does not fit the rig.
    #[error("history frame {frame}: {message}")]
    Frame {
        /// 0-based frame.
        frame: usize,
        /// What is wrong.
        message: String,
    },
    /// The refit failed.
    #[error(transparent)]
    Refit(#[from] RefitError),
}

/// What one turn of the loop gives.
#[derive(Debug, Clone)]
pub struct Followed {
    /// The refit.
    pub refit: Refit,
    /// The narrowed set.
    pub uncertainty: Uncertainty,
    /// The re-planned steps.
    pub replanned: Replanned,
    /// The re-planned steps as plan.json (indices kept, the refit in `summary.follow`).
    pub file: PlanFile,
    /// The refit's wall-clock time, s.
    pub refit_time_s: f64,
}

/// `summary.follow` of a re-planned plan.json (file units).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FollowSummary {
    /// The step after which the frame was taken.
    pub after_step: usize,
    /// Frames the refit used.
    pub frames: usize,
    /// Tip stiffness over nominal.
    pub stiffness_factor: f64,
    /// Tip magnetisation over nominal.
    pub magnetization_factor: f64,
    /// Magnetisation over stiffness, relative to nominal: what the shapes determine.
    pub magnetization_over_stiffness: f64,
    /// The in-plane background field.
    #[serde(rename = "background_field_mT")]
    pub background_field_mt: [f64; 2],
    /// One standard error each (null where the prior was kept): the factors', the
    /// background components' in mT.
    pub standard_errors: [Option<f64>; 4],
    /// Which of stiffness, magnetization, background_x, background_y kept the prior.
    pub prior_kept: [bool; 4],
    /// The order of the two lists above.
    pub parameters: [&'static str; 4],
    /// Whether the magnetisation was held because the shapes fix only the ratio.
    pub ratio_only: bool,
    /// RMS distance of the measured shapes from the refitted model's.
    pub rms_mm: f64,
    /// The same with the refit's starting parameters.
    pub rms_start_mm: f64,
    /// The narrowed uncertainty set the re-plan used.
    pub uncertainty: Uncertainty,
    /// Steps whose condition the re-plan changed.
    pub changed_steps: Vec<usize>,
    /// Refit time.
    pub refit_time_s: f64,
    /// Re-plan time.
    pub replan_time_s: f64,
}

impl Followed {
    /// The refit and re-plan as `summary.follow` records them.
    pub fn summary(&self, after_step: usize) -> FollowSummary {
        let r = &self.refit;
        let mut se = r.standard_errors;
        for e in se.iter_mut().skip(2).flatten() {
            *e *= 1e3;
        }
        FollowSummary {
            after_step,
            frames: r.frames,
            stiffness_factor: r.stiffness_factor,
            magnetization_factor: r.magnetization_factor,
            magnetization_over_stiffness: r.ratio(),
            background_field_mt: [r.background.x * 1e3, r.background.y * 1e3],
            standard_errors: se,
            prior_kept: r.kept_prior,
            parameters: PARAMETERS,
            ratio_only: r.ratio_only,
            rms_mm: r.rms * 1e3,
            rms_start_mm: r.rms_start * 1e3,
            uncertainty: self.uncertainty.clone(),
            changed_steps: self
                .replanned
                .indices
                .iter()
                .zip(&self.replanned.changed)
                .filter(|(_, c)| **c)
                .map(|(i, _)| *i)
                .collect(),
            refit_time_s: self.refit_time_s,
            replan_time_s: self.replanned.plan.planning_time_s,
        }
    }
}

/// The refit's frames from `history` on `run`'s phantom and rig.
pub fn refit_frames(run: &PlanRun, history: &History) -> Result<Vec<RefitFrame>, FollowError> {
    let ev = Evaluator::new(
        &run.robot,
        &run.rig,
        &run.phantom,
        run.settings.final_solver,
        FieldModel::Exact,
    );
    history
        .frames
        .iter()
        .enumerate()
        .map(|(k, f)| {
            let condition = plan_condition(&run.rig, &f.magnets, f.em_field_mt)
                .map_err(|message| FollowError::Frame { frame: k, message })?;
            Ok(RefitFrame {
                pose: ev.pose(f.insertion_mm * 1e-3),
                condition,
                measured: f.centerline(),
            })
        })
        .collect()
}

/// One turn of the loop: `history` (its last frame the robot after step `step` of
/// `followed`, the steps of `followed_file` on `run`) refitted, the set `prior` narrowed,
/// the steps after `step` re-planned. `history.refit` is updated to the new refit.
pub fn follow(
    run: &PlanRun,
    followed_file: &PlanFile,
    followed: &[RunStep],
    history: &mut History,
    step: usize,
    prior: &Uncertainty,
    settings: &FollowSettings,
) -> Result<Followed, FollowError> {
    let k = followed
        .iter()
        .position(|s| s.index == step)
        .ok_or_else(|| FollowError::NoStep {
            step,
            first: followed.first().map_or(0, |s| s.index),
            last: followed.last().map_or(0, |s| s.index),
        })?;
    let rest = &followed[k + 1..];
    if rest.is_empty() {
        return Err(FollowError::LastStep(step));
    }
    let frames = refit_frames(run, history)?;
    let started = Instant::now();
    let start = history.refit.map(|r| {
        [
            r.stiffness_factor,
            r.magnetization_factor,
            r.background_field_mt[0] * 1e-3,
            r.background_field_mt[1] * 1e-3,
        ]
    });
    let refit = refit::refit(
        &run.robot,
        &run.rig,
        &run.phantom,
        &frames,
        prior,
        start,
        &settings.refit,
    )?;
    let refit_time_s = started.elapsed().as_secs_f64();
    history.refit = Some(HistoryRefit {
        stiffness_factor: refit.stiffness_factor,
        magnetization_factor: refit.magnetization_factor,
        background_field_mt: [refit.background.x * 1e3, refit.background.y * 1e3],
    });
    let set = refit.uncertainty(prior);
    let robot = refit.robot(&run.robot);
    let last = frames.last().ok_or(RefitError::NoFrames)?;
    let eq = frame_equilibrium(
        &robot,
        &run.rig,
        &run.phantom,
        last,
        Vector2::new(refit.background.x, refit.background.y),
        &settings.refit.solver,
    );
    let ps = &settings.replan.plan;
    let model = ReplanModel {
        robot: &robot,
        rig: &run.rig,
        phantom: &run.phantom,
        set: &set,
    };
    let state = model.state(&followed[k].condition, &last.pose, eq, ps);
    let replanned = replan(&model, rest, &followed[k], &state, &settings.replan);
    let info = PhantomInfo::of(&run.phantom, &followed_file.phantom.image);
    let mut file = to_plan_file(&replanned.plan, &info, &robot, &run.rig, ps);
    file.phantom = followed_file.phantom.clone();
    file.strategy = followed_file.strategy.clone();
    file.summary.settings = followed_file.summary.settings.clone();
    for (s, &index) in file.steps.iter_mut().zip(&replanned.indices) {
        s.index = index;
    }
    let mut out = Followed {
        refit,
        uncertainty: set,
        replanned,
        file,
        refit_time_s,
    };
    let summary = out.summary(step);
    out.file.summary.follow = Some(serde_json::to_value(summary).expect("a summary serialises"));
    Ok(out)
}

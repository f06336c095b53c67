//! Benchmarking control strategies across phantoms (`magplan bench`): every phantom of a
//! suite planned with every strategy, in each plan mode (held steps, or a condition per
//! sample as `magplan plan --continuous` plans), in parallel, summarised as `bench.json`
//! (format `magplan.bench/1`), `bench.md` (a markdown table) and `bench.png` (per-step
//! minimum wall distance along the insertion, a panel per phantom, a line per strategy
//! and mode), after seed 000's comparison of strategies on one path (its Fig. 11).
//!
//! In a continuous row each sample is a step and each link between samples a move, as in
//! its plan.json: `steps` counts samples, the mean is the per-sample mean, and the moves'
//! columns (touching, snap-throughs, largest jump) are the links'. Both kinds are checked
//! under the uncertainty set as `magplan check` runs them (a continuous plan's links as
//! the plan makes them: while the robot advances, or with the insertion held).
//!
//! A phantom that cannot be loaded or planned is a row with an `error`; it never stops
//! the others. Everything but the timing fields (`planning_time_s`, `wall_time_s`) is
//! deterministic for a given suite, robot, rig and settings.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{
    CLEAR_ALONE_MARGIN_MM, KEEP_OUT_TOLERANCE_MM, PlanFile, WriteError, write_atomic,
    write_atomic_bytes, write_png,
};
use crate::check::{CheckSettings, CheckSummary, PlanRun, check};
use crate::phantom::{Phantom, PhantomOverrides};
use crate::plan::continuous::ContinuousSettings;
use crate::plan::export::{PhantomInfo, record_lumen_clearances, to_plan_file};
use crate::plan::transition::{TransitionResult, TransitionSettings};
use crate::plan::{Plan, PlanSettings, Progress, Strategy, plan};
use crate::rig::Rig;
use crate::robust::Uncertainty;
use crate::rod::Robot;
use crate::units::{m_to_mm, n_to_mn};

/// The `format` of `bench.json`.
pub const BENCH_FORMAT: &str = "magplan.bench/1";

/// Image extensions a suite directory is searched for (case-insensitive).
const IMAGE_EXTENSIONS: [&str; 3] = ["png", "jpg", "jpeg"];

/// A suite directory that cannot be benchmarked.
#[derive(Debug, thiserror::Error)]
pub enum SuiteError {
    /// The directory cannot be listed.
    #[error(
        "cannot read phantom directory {path}: {source}; give an existing directory of PNG or JPEG phantoms"
    )]
    Read {
        /// The directory.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The directory holds no PNG or JPEG file.
    #[error(
        "{path} holds no phantom image (*.png, *.jpg, *.jpeg); give a directory of phantom images"
    )]
    Empty {
        /// The directory.
        path: PathBuf,
    },
}

/// The phantom images of a suite directory (not recursive), sorted by file name. Sidecars
/// (`.json`) are found by [`Phantom::load`] beside each image.
///
/// ```
/// let dir = tempfile::tempdir().unwrap();
/// std::fs::write(dir.path().join("b.PNG"), b"").unwrap();
/// std::fs::write(dir.path().join("a.jpg"), b"").unwrap();
/// std::fs::write(dir.path().join("a.json"), b"{}").unwrap();
/// let found = magplan::report::bench::find_phantoms(dir.path()).unwrap();
/// let names: Vec<_> = found.iter().map(|p| p.file_name().unwrap().to_owned()).collect();
/// assert_eq!(names, ["a.jpg", "b.PNG"]);
/// ```
pub fn find_phantoms(dir: &Path) -> Result<Vec<PathBuf>, SuiteError> {
    let read_err = |source| SuiteError::Read {
        path: dir.to_path_buf(),
        source,
    };
    let mut images = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(read_err)? {
        let path = entry.map_err(read_err)?.path();
        let is_image = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()));
        if is_image && path.is_file() {
            images.push(path);
        }
    }
    if images.is_empty() {
        return Err(SuiteError::Empty {
            path: dir.to_path_buf(),
        });
    }
    images.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
    Ok(images)
}

/// How a bench job plans: held steps (`magplan plan`) or a condition per sample
/// (`magplan plan --continuous`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlanMode {
    /// Held steps with moves between them.
    Step,
    /// A condition per sample, linked while the robot advances.
    Continuous,
}

impl PlanMode {
    /// The mode's name in bench.json and the table.
    pub fn name(self) -> &'static str {
        match self {
            PlanMode::Step => "step",
            PlanMode::Continuous => "continuous",
        }
    }
}

impl std::str::FromStr for PlanMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "step" => Ok(PlanMode::Step),
            "continuous" => Ok(PlanMode::Continuous),
            other => Err(format!(
                "unknown plan mode `{other}`; give step or continuous"
            )),
        }
    }
}

/// Settings of [`run_bench`].
#[derive(Debug, Clone, PartialEq)]
pub struct BenchSettings {
    /// Strategies, in the order of the table.
    pub strategies: Vec<Strategy>,
    /// Plan modes, in the order of the table (within each strategy).
    pub modes: Vec<PlanMode>,
    /// Planner settings for every job (`strategy` is replaced by each job's; in
    /// continuous jobs `continuous` by [`BenchSettings::continuous`], and the step
    /// options `max_steps`, `beam`, `step_mean` and `evolve` do not apply).
    pub plan: PlanSettings,
    /// The continuous jobs' settings.
    pub continuous: ContinuousSettings,
    /// Each plan checked under draws from an uncertainty set (`magplan check`), or not.
    pub robust: Option<BenchRobust>,
}

/// The check each bench plan gets: its set and draws (fewer than `magplan check`'s 200
/// keep a bench's time sane).
#[derive(Debug, Clone, PartialEq)]
pub struct BenchRobust {
    /// The set drawn from.
    pub uncertainty: Uncertainty,
    /// Draws and seed.
    pub check: CheckSettings,
}

impl Default for BenchSettings {
    fn default() -> Self {
        Self {
            strategies: vec![Strategy::Em, Strategy::Pm1, Strategy::Pm2, Strategy::Hybrid],
            modes: vec![PlanMode::Step],
            plan: PlanSettings::default(),
            continuous: ContinuousSettings::default(),
            robust: None,
        }
    }
}

/// One job of a bench: a phantom planned with a strategy in a mode.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BenchJob {
    /// The phantom's name (its file stem).
    pub phantom: String,
    /// The strategy.
    pub strategy: Strategy,
    /// The plan mode.
    pub mode: PlanMode,
}

impl std::fmt::Display for BenchJob {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.phantom, self.strategy)?;
        if self.mode != PlanMode::Step {
            write!(f, "/{}", self.mode.name())?;
        }
        Ok(())
    }
}

/// Progress callbacks of a bench; called from worker threads.
pub trait BenchProgress: Sync {
    /// A job began (`stage` is "loading" or a planner stage).
    fn stage(&self, job: &BenchJob, stage: &str);
    /// A job ended, planned or failed.
    fn finished(&self, job: &BenchJob);
}

/// Bench progress that goes nowhere.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoBenchProgress;

impl BenchProgress for NoBenchProgress {
    fn stage(&self, _: &BenchJob, _: &str) {}
    fn finished(&self, _: &BenchJob) {}
}

/// One step's result in a bench row (mm).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchStep {
    /// Insertion depths the step covers, mm.
    pub insertion_mm: [f64; 2],
    /// Its minimum wall distance, mm.
    pub min_wall_distance_mm: f64,
    /// The same if the robot lay on the centerline, mm.
    pub ideal_min_wall_distance_mm: f64,
}

/// A phantom × strategy × mode row of `bench.json`. The numbers are `null` when `error`
/// is set. In a continuous row a step is a sample and a move the link to the next sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchRow {
    /// The phantom's name (the image's file stem).
    pub phantom: String,
    /// The image path as found.
    pub image: String,
    /// The strategy's name.
    pub strategy: String,
    /// The plan mode's name, `step` or `continuous` ([`PlanMode::name`]; absent in
    /// bench.json files from before modes: `step`).
    #[serde(default = "step_mode")]
    pub mode: String,
    /// Number of steps (continuous: samples).
    pub steps: Option<usize>,
    /// Mean over steps of the per-step minimum wall distance, mm.
    pub mean_min_wall_distance_mm: Option<f64>,
    /// Worst per-step minimum wall distance, mm.
    pub worst_min_wall_distance_mm: Option<f64>,
    /// The mean if the robot lay on the centerline, mm.
    pub ideal_mean_min_wall_distance_mm: Option<f64>,
    /// `mean / ideal mean` (1 is as good as lying on the centerline).
    pub share_of_ideal: Option<f64>,
    /// Predicted equilibria of the reported pass.
    pub samples: Option<usize>,
    /// Of those, how many did not converge or were not stable (the rod solver's failures).
    pub solver_failures: Option<usize>,
    /// Transitions between steps with an unconverged or unstable increment.
    pub transition_failures: Option<usize>,
    /// Samples where the robot touches a wall (the walls push on it).
    #[serde(default)]
    pub touching_samples: Option<usize>,
    /// Of those, how many lie where the per-depth bound (a condition for that depth
    /// alone) is at least [`CLEAR_ALONE_MARGIN_MM`] further from the wall: contact
    /// that the step's one condition costs, rather than the bend.
    #[serde(default)]
    pub touching_clear_alone: Option<usize>,
    /// Of those, how many the bound's condition holds that far out from where the robot
    /// is one depth earlier too (`best_possible_from_robot` in plan.json): contact the
    /// robot could have left from its own state.
    #[serde(default)]
    pub touching_clear_from_robot: Option<usize>,
    /// The walls' largest total reaction on the robot, over samples and moves, mN.
    #[serde(default, rename = "max_wall_force_mN")]
    pub max_wall_force_mn: Option<f64>,
    /// Moves of the magnets between steps (continuous: links between samples).
    #[serde(default)]
    pub moves: Option<usize>,
    /// Of those, how many snap through: some point of the robot jumps further than the
    /// planner's limit (`TransitionSettings::max_jump`, 1 mm) between two increments.
    #[serde(default)]
    pub snap_throughs: Option<usize>,
    /// The largest jump of any robot point between increments, over all moves, mm.
    #[serde(default)]
    pub largest_jump_mm: Option<f64>,
    /// The whole run's minimum wall distance, over every sample and every move, mm
    /// (`summary.run_min_wall_distance_mm` of plan.json).
    #[serde(default)]
    pub run_min_wall_distance_mm: Option<f64>,
    /// Moves (continuous: links) during which the robot touches a wall
    /// (`summary.moves_touching`).
    #[serde(default)]
    pub moves_touching: Option<usize>,
    /// Placements that break the rig's keep-out rule, at steps and along moves
    /// ([`PlanFile::keep_out_violations`] with [`KEEP_OUT_TOLERANCE_MM`]).
    #[serde(default)]
    pub keep_out_violations: Option<usize>,
    /// Wall-clock planning time, s (jobs run in parallel, so they share the cores).
    pub planning_time_s: Option<f64>,
    /// Every step, in insertion order.
    pub per_step: Vec<BenchStep>,
    /// The plan checked under draws from the uncertainty set ([`BenchSettings::robust`]);
    /// absent when not checked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub check: Option<CheckSummary>,
    /// Why the phantom could not be loaded or planned.
    pub error: Option<String>,
}

/// The mode of rows without one.
fn step_mode() -> String {
    PlanMode::Step.name().into()
}

impl BenchRow {
    fn failed(phantom: &str, image: &str, job: &BenchJob, error: String) -> Self {
        Self {
            phantom: phantom.into(),
            image: image.into(),
            strategy: job.strategy.name().into(),
            mode: job.mode.name().into(),
            steps: None,
            mean_min_wall_distance_mm: None,
            worst_min_wall_distance_mm: None,
            ideal_mean_min_wall_distance_mm: None,
            share_of_ideal: None,
            samples: None,
            solver_failures: None,
            transition_failures: None,
            touching_samples: None,
            touching_clear_alone: None,
            touching_clear_from_robot: None,
            max_wall_force_mn: None,
            moves: None,
            snap_throughs: None,
            largest_jump_mm: None,
            run_min_wall_distance_mm: None,
            moves_touching: None,
            keep_out_violations: None,
            planning_time_s: None,
            per_step: Vec::new(),
            check: None,
            error: Some(error),
        }
    }

    /// The row of a finished plan and its plan file `file`, made with the move settings
    /// `moves` (which say what snaps through); contact is counted as `magplan plan` warns
    /// of it ([`PlanFile::contact`] with [`CLEAR_ALONE_MARGIN_MM`]). Its mode is the
    /// file's (`summary.settings.continuous`).
    pub fn of_plan(
        phantom: &str,
        image: &str,
        p: &Plan,
        file: &PlanFile,
        moves: &TransitionSettings,
    ) -> Self {
        let contact = file.contact(CLEAR_ALONE_MARGIN_MM);
        let mean = m_to_mm(p.mean_min_clearance());
        let ideal = m_to_mm(p.ideal_mean_min_clearance());
        let samples = p.steps.iter().map(|s| s.samples.len()).sum();
        let failures = p
            .steps
            .iter()
            .flat_map(|s| &s.samples)
            .filter(|s| !s.is_sound())
            .count();
        let transition_failures = p
            .steps
            .iter()
            .filter_map(|s| s.transition.as_ref())
            .filter(|t| !t.sound)
            .count();
        let max_force = p
            .steps
            .iter()
            .flat_map(|s| {
                s.samples
                    .iter()
                    .map(|x| x.wall_force)
                    .chain(s.transition.as_ref().map(|t| t.max_wall_force))
            })
            .fold(0.0, f64::max);
        let made: Vec<&TransitionResult> = p
            .steps
            .iter()
            .filter_map(|s| s.transition.as_ref())
            .collect();
        let per_step = p
            .steps
            .iter()
            .map(|s| BenchStep {
                insertion_mm: [m_to_mm(p.depths[s.range.0]), m_to_mm(p.depths[s.range.1])],
                min_wall_distance_mm: m_to_mm(s.min_clearance),
                ideal_min_wall_distance_mm: m_to_mm(s.ideal_min_clearance),
            })
            .collect();
        Self {
            phantom: phantom.into(),
            image: image.into(),
            strategy: p.strategy.name().into(),
            mode: if file.summary.settings.as_ref().is_some_and(|s| s.continuous) {
                PlanMode::Continuous
            } else {
                PlanMode::Step
            }
            .name()
            .into(),
            steps: Some(p.steps.len()),
            mean_min_wall_distance_mm: Some(mean),
            worst_min_wall_distance_mm: Some(m_to_mm(p.worst_min_clearance())),
            ideal_mean_min_wall_distance_mm: Some(ideal),
            share_of_ideal: Some(mean / ideal),
            samples: Some(samples),
            solver_failures: Some(failures),
            transition_failures: Some(transition_failures),
            touching_samples: Some(contact.map_or(0, |c| c.samples)),
            touching_clear_alone: Some(contact.map_or(0, |c| c.clear_alone)),
            touching_clear_from_robot: Some(contact.map_or(0, |c| c.clear_from_robot)),
            max_wall_force_mn: Some(n_to_mn(max_force)),
            moves: Some(made.len()),
            snap_throughs: Some(made.iter().filter(|t| t.snaps_through(moves)).count()),
            largest_jump_mm: Some(m_to_mm(made.iter().map(|t| t.max_jump).fold(0.0, f64::max))),
            run_min_wall_distance_mm: Some(file.run_min_wall_distance_mm()),
            moves_touching: Some(file.moves_touching()),
            keep_out_violations: Some(file.keep_out_violations(KEEP_OUT_TOLERANCE_MM)),
            planning_time_s: Some(p.planning_time_s),
            per_step,
            check: None,
            error: None,
        }
    }
}

/// The modes of reports without them.
fn step_modes() -> Vec<String> {
    vec![step_mode()]
}

/// The whole bench: `bench.json`'s model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchReport {
    /// Always [`BENCH_FORMAT`].
    pub format: String,
    /// Strategy names, in column order.
    pub strategies: Vec<String>,
    /// Plan mode names, in order within each strategy (absent in bench.json files from
    /// before modes: `step`).
    #[serde(default = "step_modes")]
    pub modes: Vec<String>,
    /// One row per phantom × strategy × mode: phantoms in file-name order, then
    /// strategies, then modes.
    pub results: Vec<BenchRow>,
    /// Wall-clock time of the whole bench, s.
    pub wall_time_s: f64,
}

impl BenchReport {
    /// Rows that failed.
    pub fn failures(&self) -> usize {
        self.results.iter().filter(|r| r.error.is_some()).count()
    }

    /// `bench.json`, pretty-printed, numbers at full precision.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a bench report serialises")
    }

    /// Writes `bench.json`, `bench.md` and `bench.png` into `dir`, each atomically
    /// (`bench.json` last: its presence means the whole output is there).
    pub fn write(&self, dir: &Path) -> Result<(), WriteError> {
        write_atomic_bytes(&dir.join("bench.md"), self.to_markdown().as_bytes())?;
        write_png(&dir.join("bench.png"), &bench_picture(self))?;
        write_atomic(&dir.join("bench.json"), |w| {
            w.write_all(self.to_json().as_bytes())?;
            w.write_all(b"\n")
        })
    }
}

/// Plans every image with every strategy and mode of `settings`, in parallel on rayon's pool (the
/// planner's own parallel loops nest on the same pool, so the cores are never
/// oversubscribed). Each phantom is loaded once, with its sidecar.
pub fn run_bench(
    images: &[PathBuf],
    robot: &Robot,
    rig: &Rig,
    settings: &BenchSettings,
    progress: &dyn BenchProgress,
) -> BenchReport {
    let t0 = Instant::now();
    let results: Vec<Vec<BenchRow>> = images
        .par_iter()
        .map(|image| bench_phantom(image, robot, rig, settings, progress))
        .collect();
    BenchReport {
        format: BENCH_FORMAT.into(),
        strategies: settings
            .strategies
            .iter()
            .map(|s| s.name().into())
            .collect(),
        modes: settings.modes.iter().map(|m| m.name().into()).collect(),
        results: results.into_iter().flatten().collect(),
        wall_time_s: t0.elapsed().as_secs_f64(),
    }
}

/// The rows of one phantom, one per strategy and mode (strategies first).
fn bench_phantom(
    image: &Path,
    robot: &Robot,
    rig: &Rig,
    settings: &BenchSettings,
    progress: &dyn BenchProgress,
) -> Vec<BenchRow> {
    let name = image
        .file_stem()
        .map_or("phantom".into(), |s| s.to_string_lossy().into_owned());
    let shown = image.display().to_string();
    let jobs: Vec<BenchJob> = settings
        .strategies
        .iter()
        .flat_map(|&strategy| {
            settings.modes.iter().map({
                let name = name.clone();
                move |&mode| BenchJob {
                    phantom: name.clone(),
                    strategy,
                    mode,
                }
            })
        })
        .collect();
    if let Some(first) = jobs.first() {
        progress.stage(first, "loading");
    }
    let phantom = match Phantom::load(image, &PhantomOverrides::default()) {
        Ok(p) => p,
        Err(e) => {
            return jobs
                .iter()
                .map(|job| {
                    progress.finished(job);
                    BenchRow::failed(&name, &shown, job, e.to_string())
                })
                .collect();
        }
    };
    let input = JobInput {
        phantom: &phantom,
        image,
        shown: &shown,
        robot,
        rig,
    };
    jobs.par_iter()
        .map(|job| {
            let row = bench_job(&input, job, settings, progress);
            progress.finished(job);
            row
        })
        .collect()
}

/// What every job of one phantom shares.
struct JobInput<'a> {
    phantom: &'a Phantom,
    image: &'a Path,
    shown: &'a str,
    robot: &'a Robot,
    rig: &'a Rig,
}

/// One job's row: the phantom planned with the job's strategy in its mode, a step plan
/// checked under the set when `settings.robust` asks for it.
fn bench_job(
    input: &JobInput,
    job: &BenchJob,
    settings: &BenchSettings,
    progress: &dyn BenchProgress,
) -> BenchRow {
    let &JobInput {
        phantom,
        image,
        shown,
        robot,
        rig,
    } = input;
    let name = &job.phantom;
    let plan_settings = match job.mode {
        PlanMode::Step => PlanSettings {
            strategy: job.strategy,
            continuous: None,
            ..settings.plan.clone()
        },
        PlanMode::Continuous => PlanSettings {
            strategy: job.strategy,
            continuous: Some(settings.continuous),
            evolve: None,
            ..settings.plan.clone()
        },
    };
    let stages = JobStages { job, progress };
    // A planner panic is a bug, but one job's bug must not lose the others' results.
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        plan(phantom, robot, rig, &plan_settings, &stages)
    }));
    match outcome {
        Ok(Ok(p)) => {
            let mut file = to_plan_file(
                &p,
                &PhantomInfo::of(phantom, shown),
                robot,
                rig,
                &plan_settings,
            );
            record_lumen_clearances(&mut file, &p, rig, phantom);
            let mut row = BenchRow::of_plan(name, shown, &p, &file, &plan_settings.transition);
            row.check = settings.robust.as_ref().and_then(|r| {
                progress.stage(job, "check");
                robust_check(&file, image, robot, rig, r)
            });
            row
        }
        Ok(Err(e)) => BenchRow::failed(name, shown, job, e.to_string()),
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            BenchRow::failed(
                name,
                shown,
                job,
                format!("internal error: the planner panicked ({what}); please report it"),
            )
        }
    }
}

/// The check's summary of a bench plan (`None` if the plan cannot be run again, which the
/// row's other figures would already show).
fn robust_check(
    file: &PlanFile,
    image: &Path,
    robot: &Robot,
    rig: &Rig,
    robust: &BenchRobust,
) -> Option<CheckSummary> {
    let run = PlanRun::new(file, image, Some(robot.clone()), Some(rig.clone())).ok()?;
    let runs = check(&run, &robust.uncertainty, &robust.check, &|| {});
    let verdict = runs.to_file(image, &run.steps, &robust.uncertainty, &robust.check, 0.0);
    Some(verdict.summary)
}

/// The planner's stage callbacks, forwarded with the job they belong to.
struct JobStages<'a> {
    job: &'a BenchJob,
    progress: &'a dyn BenchProgress,
}

impl Progress for JobStages<'_> {
    fn stage(&self, name: &str, _total: u64) {
        self.progress.stage(self.job, name);
    }
    fn tick(&self) {}
}

mod picture;
mod table;
#[cfg(test)]
mod tests;

pub use picture::bench_picture;

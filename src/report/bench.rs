//! Benchmarking control strategies across phantoms (`magplan bench`): every phantom of a
//! suite planned with every strategy, in parallel, summarised as `bench.json`
//! (format `magplan.bench/1`), `bench.md` (a markdown table) and `bench.png` (per-step
//! minimum wall distance along the insertion, a panel per phantom, a line per strategy),
//! after seed 000's comparison of strategies on one path (its Fig. 11).
//!
//! A phantom that cannot be loaded or planned is a row with an `error`; it never stops
//! the others. Everything but the timing fields (`planning_time_s`, `wall_time_s`) is
//! deterministic for a given suite, robot, rig and settings.

use std::path::{Path, PathBuf};
use std::time::Instant;

use image::{Rgb, RgbImage};
use imageproc::drawing::draw_line_segment_mut;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::pictures::{PALETTE, draw_label, draw_thick_segment, label_size};
use super::{
    CLEAR_ALONE_MARGIN_MM, KEEP_OUT_TOLERANCE_MM, PlanFile, WriteError, write_atomic,
    write_atomic_bytes, write_png,
};
use crate::phantom::{Phantom, PhantomOverrides};
use crate::plan::export::{PhantomInfo, record_lumen_clearances, to_plan_file};
use crate::plan::transition::{TransitionResult, TransitionSettings};
use crate::plan::{Plan, PlanSettings, Progress, Strategy, plan};
use crate::rig::Rig;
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

/// Settings of [`run_bench`].
#[derive(Debug, Clone, PartialEq)]
pub struct BenchSettings {
    /// Strategies, in the order of the table.
    pub strategies: Vec<Strategy>,
    /// Planner settings for every job (`strategy` is replaced by each job's).
    pub plan: PlanSettings,
}

impl Default for BenchSettings {
    fn default() -> Self {
        Self {
            strategies: vec![Strategy::Em, Strategy::Pm1, Strategy::Pm2, Strategy::Hybrid],
            plan: PlanSettings::default(),
        }
    }
}

/// One job of a bench: a phantom planned with a strategy.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BenchJob {
    /// The phantom's name (its file stem).
    pub phantom: String,
    /// The strategy.
    pub strategy: Strategy,
}

impl std::fmt::Display for BenchJob {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.phantom, self.strategy)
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

/// A phantom × strategy row of `bench.json`. The numbers are `null` when `error` is set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchRow {
    /// The phantom's name (the image's file stem).
    pub phantom: String,
    /// The image path as found.
    pub image: String,
    /// The strategy's name.
    pub strategy: String,
    /// Number of steps.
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
    /// Moves of the magnets between steps.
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
    /// Moves during which the robot touches a wall (`summary.moves_touching`).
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
    /// Why the phantom could not be loaded or planned.
    pub error: Option<String>,
}

impl BenchRow {
    fn failed(phantom: &str, image: &str, strategy: Strategy, error: String) -> Self {
        Self {
            phantom: phantom.into(),
            image: image.into(),
            strategy: strategy.name().into(),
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
            error: Some(error),
        }
    }

    /// The row of a finished plan and its plan file `file`, made with the move settings
    /// `moves` (which say what snaps through); contact is counted as `magplan plan` warns
    /// of it ([`PlanFile::contact`] with [`CLEAR_ALONE_MARGIN_MM`]).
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
            error: None,
        }
    }
}

/// The whole bench: `bench.json`'s model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchReport {
    /// Always [`BENCH_FORMAT`].
    pub format: String,
    /// Strategy names, in column order.
    pub strategies: Vec<String>,
    /// One row per phantom × strategy: phantoms in file-name order, then strategies.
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

    /// The table as markdown: one row per phantom × strategy, distances in mm.
    ///
    /// ```
    /// let r = magplan::report::bench::BenchReport {
    ///     format: "magplan.bench/1".into(), strategies: vec!["em".into()],
    ///     results: vec![], wall_time_s: 0.0,
    /// };
    /// assert!(r.to_markdown().starts_with("| phantom | strategy |"));
    /// ```
    pub fn to_markdown(&self) -> String {
        let mut s = String::from(
            "| phantom | strategy | steps | mean min wall distance (mm) | worst (mm) | ideal mean (mm) | share of ideal | solver failures | touching samples (clear at their depth alone, and from the robot's state) | max wall force (mN) | snap-throughs (largest jump mm) | run min, samples and moves (mm) | moves touching | keep-out violations | planning time (s) | error |\n\
             |---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|---|\n",
        );
        let num =
            |v: Option<f64>, digits: usize| v.map_or("–".into(), |x| format!("{x:.digits$}"));
        for r in &self.results {
            let failures = match (r.solver_failures, r.samples, r.transition_failures) {
                (Some(f), Some(n), Some(1)) => format!("{f}/{n} (+1 transition)"),
                (Some(f), Some(n), Some(t)) if t > 1 => format!("{f}/{n} (+{t} transitions)"),
                (Some(f), Some(n), _) => format!("{f}/{n}"),
                _ => "–".into(),
            };
            let error = r
                .error
                .as_deref()
                .unwrap_or("")
                .replace('|', "\\|")
                .replace('\n', " ");
            let touching = match (
                r.touching_samples,
                r.samples,
                r.touching_clear_alone,
                r.touching_clear_from_robot,
            ) {
                (Some(t), Some(n), Some(a), Some(f)) => format!("{t}/{n} ({a}, {f})"),
                (Some(t), Some(n), Some(a), None) => format!("{t}/{n} ({a})"),
                (Some(t), Some(n), None, _) => format!("{t}/{n}"),
                _ => "–".into(),
            };
            let snaps = match (r.snap_throughs, r.moves, r.largest_jump_mm) {
                (Some(k), Some(n), Some(j)) => format!("{k}/{n} ({j:.2})"),
                _ => "–".into(),
            };
            let touching_moves = match (r.moves_touching, r.moves) {
                (Some(k), Some(n)) => format!("{k}/{n}"),
                _ => "–".into(),
            };
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
                r.phantom,
                r.strategy,
                r.steps.map_or("–".into(), |n| n.to_string()),
                num(r.mean_min_wall_distance_mm, 3),
                num(r.worst_min_wall_distance_mm, 3),
                num(r.ideal_mean_min_wall_distance_mm, 3),
                r.share_of_ideal
                    .map_or("–".into(), |x| format!("{:.1}%", 100.0 * x)),
                failures,
                touching,
                num(r.max_wall_force_mn, 3),
                snaps,
                num(r.run_min_wall_distance_mm, 3),
                touching_moves,
                r.keep_out_violations.map_or("–".into(), |n| n.to_string()),
                num(r.planning_time_s, 2),
                error
            ));
        }
        s
    }
}

/// Plans every image with every strategy of `settings`, in parallel on rayon's pool (the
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
        results: results.into_iter().flatten().collect(),
        wall_time_s: t0.elapsed().as_secs_f64(),
    }
}

/// The rows of one phantom, one per strategy.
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
    let job = |strategy| BenchJob {
        phantom: name.clone(),
        strategy,
    };
    if let Some(&first) = settings.strategies.first() {
        progress.stage(&job(first), "loading");
    }
    let phantom = match Phantom::load(image, &PhantomOverrides::default()) {
        Ok(p) => p,
        Err(e) => {
            return settings
                .strategies
                .iter()
                .map(|&s| {
                    progress.finished(&job(s));
                    BenchRow::failed(&name, &shown, s, e.to_string())
                })
                .collect();
        }
    };
    settings
        .strategies
        .par_iter()
        .map(|&strategy| {
            let job = job(strategy);
            let plan_settings = PlanSettings {
                strategy,
                ..settings.plan.clone()
            };
            let stages = JobStages {
                job: &job,
                progress,
            };
            // A planner panic is a bug, but one job's bug must not lose the others' results.
            let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                plan(&phantom, robot, rig, &plan_settings, &stages)
            }));
            let row = match outcome {
                Ok(Ok(p)) => {
                    let mut file = to_plan_file(
                        &p,
                        &PhantomInfo::of(&phantom, &shown),
                        robot,
                        rig,
                        &plan_settings,
                    );
                    record_lumen_clearances(&mut file, &p, rig, &phantom);
                    BenchRow::of_plan(&name, &shown, &p, &file, &plan_settings.transition)
                }
                Ok(Err(e)) => BenchRow::failed(&name, &shown, strategy, e.to_string()),
                Err(panic) => {
                    let what = panic
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| panic.downcast_ref::<String>().cloned())
                        .unwrap_or_default();
                    BenchRow::failed(
                        &name,
                        &shown,
                        strategy,
                        format!("internal error: the planner panicked ({what}); please report it"),
                    )
                }
            };
            progress.finished(&job);
            row
        })
        .collect()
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

const BLACK: Rgb<u8> = Rgb([0, 0, 0]);
const GREY: Rgb<u8> = Rgb([200, 200, 200]);

/// Layout of [`bench_picture`], pixels.
const WIDTH: u32 = 1000;
const PANEL_HEIGHT: u32 = 320;
const LEFT: i32 = 80;
const RIGHT: i32 = 170;
const TOP: i32 = 40;
const BOTTOM: i32 = 50;

/// The bench picture: a panel per phantom of each strategy's per-step minimum wall
/// distance (mm) against insertion depth (mm), a staircase over each step's insertion
/// range; the on-centerline ideal in dashed grey; failed strategies listed in the legend.
pub fn bench_picture(report: &BenchReport) -> RgbImage {
    let mut phantoms: Vec<&str> = Vec::new();
    for r in &report.results {
        if !phantoms.contains(&r.phantom.as_str()) {
            phantoms.push(&r.phantom);
        }
    }
    let height = PANEL_HEIGHT * phantoms.len().max(1) as u32;
    let mut img = RgbImage::from_pixel(WIDTH, height, Rgb([255, 255, 255]));
    for (k, name) in phantoms.iter().enumerate() {
        let rows: Vec<&BenchRow> = report
            .results
            .iter()
            .filter(|r| r.phantom == *name)
            .collect();
        draw_panel(
            &mut img,
            k as i32 * PANEL_HEIGHT as i32,
            name,
            &rows,
            &report.strategies,
        );
    }
    img
}

/// The colour of a strategy: its place in the report's strategy list.
fn strategy_colour(strategies: &[String], name: &str) -> Rgb<u8> {
    let k = strategies.iter().position(|s| s == name).unwrap_or(0);
    PALETTE[k % PALETTE.len()]
}

fn draw_panel(img: &mut RgbImage, y0: i32, name: &str, rows: &[&BenchRow], strategies: &[String]) {
    let steps = || rows.iter().flat_map(|r| &r.per_step);
    let x_max = steps().map(|s| s.insertion_mm[1]).fold(1.0f64, f64::max);
    let x_min = steps()
        .map(|s| s.insertion_mm[0])
        .fold(x_max, f64::min)
        .min(0.0);
    let values = || {
        steps()
            .flat_map(|s| [s.min_wall_distance_mm, s.ideal_min_wall_distance_mm])
            .filter(|v| v.is_finite())
    };
    let y_max = values().fold(1.0f64, f64::max).ceil();
    let y_min = values().fold(0.0f64, f64::min).max(-20.0).floor();
    let (x_right, y_bottom) = (WIDTH as i32 - RIGHT, y0 + PANEL_HEIGHT as i32 - BOTTOM);
    let (pw, ph) = ((x_right - LEFT) as f64, (y_bottom - y0 - TOP) as f64);
    let xp = |x: f64| LEFT as f32 + (pw * (x - x_min) / (x_max - x_min)) as f32;
    let yp = |v: f64| {
        (y0 + TOP) as f32 + (ph * (1.0 - (v.clamp(y_min, y_max) - y_min) / (y_max - y_min))) as f32
    };
    // Grid, ticks and axis labels.
    let y_tick = if y_max - y_min > 6.0 { 2.0 } else { 0.5 };
    let mut v = (y_min / y_tick).ceil() * y_tick;
    while v <= y_max + 1e-9 {
        draw_line_segment_mut(img, (LEFT as f32, yp(v)), (x_right as f32, yp(v)), GREY);
        draw_label(
            img,
            LEFT - 42,
            yp(v) as i32 - 8,
            15.0,
            BLACK,
            &format!("{v:.1}"),
        );
        v += y_tick;
    }
    let x_tick = nice_tick(x_max - x_min);
    let mut x = (x_min / x_tick).ceil() * x_tick;
    while x <= x_max + 1e-9 {
        let px = xp(x);
        draw_line_segment_mut(
            img,
            (px, y_bottom as f32),
            (px, y_bottom as f32 + 5.0),
            BLACK,
        );
        let label = format!("{x:.0}");
        let (lw, _) = label_size(15.0, &label);
        draw_label(
            img,
            px as i32 - lw as i32 / 2,
            y_bottom + 8,
            15.0,
            BLACK,
            &label,
        );
        x += x_tick;
    }
    draw_line_segment_mut(
        img,
        (LEFT as f32, (y0 + TOP) as f32),
        (LEFT as f32, y_bottom as f32),
        BLACK,
    );
    draw_line_segment_mut(
        img,
        (LEFT as f32, yp(0.0)),
        (x_right as f32, yp(0.0)),
        BLACK,
    );
    draw_label(
        img,
        LEFT,
        y0 + 10,
        18.0,
        BLACK,
        &format!("{name}: minimum wall distance per step (mm)"),
    );
    let xlabel = "insertion depth (mm)";
    let (lw, _) = label_size(15.0, xlabel);
    draw_label(
        img,
        (LEFT + x_right) / 2 - lw as i32 / 2,
        y_bottom + 28,
        15.0,
        BLACK,
        xlabel,
    );
    draw_label(img, 6, (y0 + TOP + y_bottom) / 2 - 8, 15.0, BLACK, "mm");

    // One staircase per strategy, the ideal dashed underneath.
    for r in rows {
        for s in &r.per_step {
            let (a, b) = (xp(s.insertion_mm[0]), xp(s.insertion_mm[1]));
            let yi = yp(s.ideal_min_wall_distance_mm);
            let mut t = a;
            while t < b {
                draw_line_segment_mut(img, (t, yi), ((t + 4.0).min(b), yi), Rgb([130, 130, 130]));
                t += 8.0;
            }
        }
    }
    // Earlier strategies drawn wider, so a strategy that matches another stays visible.
    for (k, r) in rows.iter().enumerate() {
        let colour = strategy_colour(strategies, &r.strategy);
        let width = 3.0 + 2.0 * (rows.len() - 1 - k) as f32;
        let mut last: Option<(f32, f32)> = None;
        for s in &r.per_step {
            let y = yp(s.min_wall_distance_mm);
            let (a, b) = (xp(s.insertion_mm[0]), xp(s.insertion_mm[1]));
            if let Some(p) = last {
                draw_thick_segment(img, p, (a, y), colour, 2.0);
            }
            draw_thick_segment(img, (a, y), (b, y), colour, width);
            last = Some((b, y));
        }
    }
    // Legend.
    let lx = x_right + 14;
    for (k, r) in rows.iter().enumerate() {
        let ly = y0 + TOP + 6 + 22 * k as i32;
        let colour = strategy_colour(strategies, &r.strategy);
        draw_thick_segment(
            img,
            (lx as f32, ly as f32 + 8.0),
            (lx as f32 + 26.0, ly as f32 + 8.0),
            colour,
            3.0,
        );
        let text = match (&r.error, r.mean_min_wall_distance_mm) {
            (Some(_), _) => format!("{} failed", r.strategy),
            (None, Some(m)) => format!("{} mean {m:.2}", r.strategy),
            (None, None) => r.strategy.clone(),
        };
        draw_label(img, lx + 32, ly, 15.0, BLACK, &text);
    }
    let ly = y0 + TOP + 6 + 22 * rows.len() as i32;
    let mut t = lx as f32;
    while t < lx as f32 + 26.0 {
        draw_line_segment_mut(
            img,
            (t, ly as f32 + 8.0),
            (t + 4.0, ly as f32 + 8.0),
            Rgb([130, 130, 130]),
        );
        t += 8.0;
    }
    draw_label(img, lx + 32, ly, 15.0, BLACK, "ideal");
    if rows.iter().all(|r| r.error.is_some()) {
        let msg = "not planned (see bench.md)";
        draw_label(
            img,
            LEFT + 20,
            (y0 + TOP + y_bottom) / 2,
            18.0,
            Rgb([214, 39, 40]),
            msg,
        );
    }
}

/// A tick spacing of 1, 2 or 5 × 10^k giving about six ticks over `span`.
fn nice_tick(span: f64) -> f64 {
    let raw = (span / 6.0).max(1e-9);
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&t| t >= raw)
        .unwrap_or(10.0 * p)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(phantom: &str, strategy: &str, steps: &[(f64, f64, f64)]) -> BenchRow {
        BenchRow {
            phantom: phantom.into(),
            image: format!("{phantom}.png"),
            strategy: strategy.into(),
            steps: Some(steps.len()),
            mean_min_wall_distance_mm: Some(2.0),
            worst_min_wall_distance_mm: Some(1.5),
            ideal_mean_min_wall_distance_mm: Some(2.5),
            share_of_ideal: Some(0.8),
            samples: Some(10),
            solver_failures: Some(1),
            transition_failures: Some(0),
            touching_samples: Some(3),
            touching_clear_alone: Some(1),
            touching_clear_from_robot: Some(0),
            max_wall_force_mn: Some(0.02),
            moves: Some(1),
            snap_throughs: Some(0),
            largest_jump_mm: Some(0.4),
            run_min_wall_distance_mm: Some(0.3),
            moves_touching: Some(1),
            keep_out_violations: Some(0),
            planning_time_s: Some(0.5),
            per_step: steps
                .iter()
                .map(|&(a, b, d)| BenchStep {
                    insertion_mm: [a, b],
                    min_wall_distance_mm: d,
                    ideal_min_wall_distance_mm: 2.5,
                })
                .collect(),
            error: None,
        }
    }

    fn report() -> BenchReport {
        let broken = BenchRow::failed(
            "broken",
            "broken.png",
            Strategy::Em,
            "not an image | bad".into(),
        );
        BenchReport {
            format: BENCH_FORMAT.into(),
            strategies: vec!["em".into(), "pm1".into()],
            results: vec![
                row("a", "em", &[(2.0, 10.0, 2.0), (10.0, 30.0, 1.5)]),
                row("a", "pm1", &[(2.0, 30.0, 2.2)]),
                broken,
            ],
            wall_time_s: 1.0,
        }
    }

    #[test]
    fn markdown_has_a_row_per_result_and_escapes_pipes() {
        let md = report().to_markdown();
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines.len(), 2 + 3);
        assert!(lines[2].starts_with(
            "| a | em | 2 | 2.000 | 1.500 | 2.500 | 80.0% | 1/10 | 3/10 (1, 0) | 0.020 | 0/1 (0.40) | 0.300 | 1/1 | 0 | 0.50 |"
        ));
        assert!(lines[4].contains("not an image \\| bad"), "{}", lines[4]);
        // Every row has the header's number of cells.
        let cells = |l: &str| l.matches('|').count() - l.matches("\\|").count();
        assert!(lines.iter().skip(2).all(|l| cells(l) == cells(lines[0])));
    }

    #[test]
    fn json_round_trips() {
        let r = report();
        let back: BenchReport = serde_json::from_str(&r.to_json()).unwrap();
        assert_eq!(back, r);
    }

    #[test]
    fn picture_draws_each_strategy_in_its_colour_in_its_panel() {
        let r = report();
        let img = bench_picture(&r);
        assert_eq!(img.dimensions(), (WIDTH, 2 * PANEL_HEIGHT));
        let count = |colour: Rgb<u8>, rows: std::ops::Range<u32>| {
            rows.flat_map(|y| (0..WIDTH).map(move |x| (x, y)))
                .filter(|&(x, y)| img.get_pixel(x, y) == &colour)
                .count()
        };
        // Panel a: both strategies; panel broken: only the legend's short stroke.
        assert!(count(PALETTE[0], 0..PANEL_HEIGHT) > 1000);
        assert!(count(PALETTE[1], 0..PANEL_HEIGHT) > 1000);
        assert!(count(PALETTE[0], PANEL_HEIGHT..2 * PANEL_HEIGHT) < 200);
        // pm1's 2.2 mm step lies above em's 2.0 mm step at 5 mm of insertion.
        let col = (LEFT as f64 + (WIDTH as i32 - RIGHT - LEFT) as f64 * 5.0 / 30.0) as u32;
        let first = |c: Rgb<u8>| (0..PANEL_HEIGHT).find(|&y| img.get_pixel(col, y) == &c);
        assert!(first(PALETTE[1]).unwrap() < first(PALETTE[0]).unwrap());
    }

    #[test]
    fn ticks_are_round() {
        assert_eq!(nice_tick(120.0), 20.0);
        assert_eq!(nice_tick(30.0), 5.0);
        assert_eq!(nice_tick(6.0), 1.0);
    }

    #[test]
    fn a_directory_without_images_is_named() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("notes.txt"), b"x").unwrap();
        let e = find_phantoms(dir.path()).unwrap_err().to_string();
        assert!(
            e.contains(&dir.path().display().to_string()) && e.contains("no phantom image"),
            "{e}"
        );
        let e = find_phantoms(&dir.path().join("missing"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing"), "{e}");
    }
}

//! `magplan bench`: every phantom of a directory planned with every strategy, in each
//! plan mode, in parallel; writes bench.json, bench.md and bench.png and prints the table.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressStyle};
use magplan::check::CheckSettings;
use magplan::plan::Strategy;
use magplan::report::bench::{
    BenchJob, BenchProgress, BenchRobust, BenchSettings, PlanMode, find_phantoms, run_bench,
};
use magplan::report::{BENCH_FILES, OutputDir, OwnFiles};

use crate::exit::{Failure, bad_input, internal};
use crate::inputs::{PlannerArgs, RobotRigArgs};

/// Arguments of `magplan bench`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Directory of phantom images (PNG or JPEG, each with an optional sidecar .json);
    /// default: the shipped phantoms/.
    dir: Option<PathBuf>,
    /// Strategies to compare, comma-separated, in table order. em steers, and hybrid
    /// differs from pm2, only on phantoms whose path keeps the whole free part inside the
    /// electromagnet's sphere (shipped: phantoms/tortuous.png; see `magplan plan --help`).
    #[arg(long, value_name = "LIST", default_value = "em,pm1,pm2,hybrid", value_parser = parse_strategies)]
    strategies: Strategies,
    /// Plan modes, comma-separated: step (held steps, as `magplan plan`) and continuous
    /// (a condition per sample, as `magplan plan --continuous`, for rigs whose arms move
    /// while the robot advances). Default step: continuous plans add about half again to
    /// the bench's time (the narrowing phantom's take a minute each), and only some rigs
    /// can run them. Continuous rows count samples as steps and links as moves, and ignore
    /// --max-steps, --beam and --step-mean.
    #[arg(long, value_name = "LIST", default_value = "step", value_parser = parse_modes)]
    modes: Modes,
    /// Output directory for bench.json, bench.md and bench.png (default: out/bench/).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// `--robot` and `--rig`.
    #[command(flatten)]
    inputs: RobotRigArgs,
    /// The planner's options; `--uncertainty` is also the set each plan is checked under.
    #[command(flatten)]
    planner: PlannerArgs,
    /// Draws of each plan's check (as `magplan check`, with fewer draws to keep the bench
    /// short); 0: no check.
    #[arg(long, value_name = "N", default_value_t = 20)]
    check_draws: usize,
}

/// A parsed `--strategies` list (clap needs one type per argument).
#[derive(Debug, Clone)]
struct Strategies(Vec<Strategy>);

fn parse_strategies(s: &str) -> Result<Strategies, String> {
    parse_list(s, "strategy", "em,pm1,pm2,hybrid").map(Strategies)
}

/// A parsed `--modes` list.
#[derive(Debug, Clone)]
struct Modes(Vec<PlanMode>);

fn parse_modes(s: &str) -> Result<Modes, String> {
    parse_list(s, "mode", "step,continuous").map(Modes)
}

/// A comma-separated list of `what` names, each parsed once (repeats dropped); `example`
/// is a good list, for the message when a name is empty.
fn parse_list<T>(s: &str, what: &str, example: &str) -> Result<Vec<T>, String>
where
    T: std::str::FromStr<Err = String> + PartialEq,
{
    let mut out = Vec::new();
    for name in s.split(',').map(str::trim) {
        if name.is_empty() {
            return Err(format!(
                "`{s}` has an empty {what} name; write a comma-separated list such as {example}"
            ));
        }
        let item: T = name.parse()?;
        if !out.contains(&item) {
            out.push(item);
        }
    }
    Ok(out)
}

/// The shipped phantoms, looked up in the working directory, then in the source tree.
fn default_dir() -> PathBuf {
    let local = PathBuf::from("phantoms");
    if local.is_dir() {
        return local;
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("phantoms")
}

/// The bar: jobs done of the total, and the jobs running with their planner stage.
struct Bar {
    bar: ProgressBar,
    running: Mutex<BTreeMap<String, String>>,
}

impl Bar {
    fn show(&self, running: &BTreeMap<String, String>) {
        let jobs: Vec<String> = running.iter().map(|(j, s)| format!("{j} ({s})")).collect();
        self.bar.set_message(jobs.join(", "));
    }
}

impl BenchProgress for Bar {
    fn stage(&self, job: &BenchJob, stage: &str) {
        let mut running = self.running.lock().unwrap_or_else(|e| e.into_inner());
        running.insert(job.to_string(), stage.to_string());
        self.show(&running);
    }
    fn finished(&self, job: &BenchJob) {
        let mut running = self.running.lock().unwrap_or_else(|e| e.into_inner());
        running.remove(&job.to_string());
        self.bar.inc(1);
        self.show(&running);
    }
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    let plan = args.planner.settings()?;
    let dir = args.dir.clone().unwrap_or_else(default_dir);
    let images = find_phantoms(&dir).map_err(bad_input)?;
    let robot = args.inputs.robot()?;
    let rig = args.inputs.rig()?;
    let uncertainty = plan.uncertainty.clone();
    let settings = BenchSettings {
        strategies: args.strategies.0.clone(),
        modes: args.modes.0.clone(),
        plan,
        continuous: Default::default(),
        robust: (args.check_draws > 0).then(|| BenchRobust {
            uncertainty,
            check: CheckSettings {
                draws: args.check_draws,
                ..CheckSettings::default()
            },
        }),
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/bench"));
    if out.exists() && !out.is_dir() {
        return Err(bad_input(anyhow!(
            "--out {} is a file; give a directory (it is written as a whole: bench.json, bench.md and bench.png)",
            out.display()
        )));
    }

    let total = (images.len() * settings.strategies.len() * settings.modes.len()) as u64;
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("[{bar:30}] {pos}/{len} jobs {elapsed} {wide_msg}")
            .map_err(|e| internal(anyhow!("progress bar template: {e}")))?
            .progress_chars("=> "),
    );
    let progress = Bar {
        bar,
        running: Mutex::new(BTreeMap::new()),
    };
    let report = run_bench(&images, &robot, &rig, &settings, &progress);
    progress.bar.finish_and_clear();
    // Staged and swapped into place: `out` is either as it was or holds this bench whole.
    let staged = OutputDir::stage(&out, OwnFiles::new(BENCH_FILES)).map_err(internal)?;
    report.write(staged.path()).map_err(internal)?;
    staged.commit().map_err(internal)?;

    print!("{}", report.to_markdown());
    print!("{}", report.robust_markdown());
    let modes: Vec<&str> = settings.modes.iter().map(|m| m.name()).collect();
    println!(
        "{} phantoms x {} strategies x {} ({}) in {:.1} s ({} failed); wrote {}",
        images.len(),
        settings.strategies.len(),
        if modes.len() == 1 {
            "1 mode".to_string()
        } else {
            format!("{} modes", modes.len())
        },
        modes.join(", "),
        report.wall_time_s,
        report.failures(),
        out.display()
    );
    Ok(())
}

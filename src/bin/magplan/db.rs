//! `magplan db`: build, inspect, draw and extend the shape/TDA database.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressStyle};
use magplan::database::{
    BuildSettings, Database, Family, PhaseSettings, Strategy, build, phase_map, read_measurements,
    render_phase,
};
use magplan::field::FieldModel;
use magplan::report::write_png;
use magplan::rig::Rig;
use magplan::rod::Robot;

use crate::exit::{Failure, bad_input, internal};

/// Arguments of `magplan db`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// Sweep the seed's experiment families into a database file.
    Build(BuildArgs),
    /// Print a database's summary as JSON (entries per family, classes, TDA ranges, rejections).
    Info(InfoArgs),
    /// Draw a phase diagram: class by magnet position, with the TDA as a second panel.
    Phase(PhaseArgs),
    /// Add rig measurements (CSV) to a database as measured entries.
    Import(ImportArgs),
}

/// Robot, rig and model options shared by commands that simulate.
#[derive(Debug, clap::Args)]
pub struct ModelArgs {
    /// `--robot` and `--rig`.
    #[command(flatten)]
    pub inputs: crate::inputs::RobotRigArgs,
    /// Magnet field model: `exact` (the cylinder) or `dipole` (faster, poor close to the
    /// magnets).
    #[arg(long, value_name = "MODEL", default_value_t = FieldModel::Exact)]
    pub model: FieldModel,
    /// Free length of the robot's distal part, mm: the magnetised tip by default; longer
    /// takes part of the stiff body into the free part.
    #[arg(long, value_name = "MM", default_value_t = 25.0)]
    pub free_length: f64,
}

impl ModelArgs {
    /// Reads and validates the robot.
    pub fn robot(&self) -> Result<Robot, Failure> {
        self.inputs.robot()
    }

    /// Reads and validates the rig.
    pub fn rig(&self) -> Result<Rig, Failure> {
        self.inputs.rig()
    }

    /// Build settings with this model (sweep settings default).
    pub fn build_settings(&self) -> Result<BuildSettings, Failure> {
        if !(self.free_length.is_finite() && self.free_length > 0.0) {
            return Err(bad_input(anyhow!(
                "--free-length {}: give the free length in mm, > 0",
                self.free_length
            )));
        }
        Ok(BuildSettings {
            field_model: self.model,
            free_length_mm: self.free_length,
            ..BuildSettings::default()
        })
    }
}

#[derive(Debug, clap::Args)]
struct BuildArgs {
    /// Families to sweep: em, pm1, pm2 or hybrid (all).
    #[arg(long, default_value = "hybrid")]
    strategy: Strategy,
    /// Magnet position grid step, mm: smaller gives more entries and a longer build.
    #[arg(long, value_name = "MM", default_value_t = 5.0)]
    grid: f64,
    /// Output database file.
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    #[command(flatten)]
    model: ModelArgs,
}

#[derive(Debug, clap::Args)]
struct InfoArgs {
    /// The database file.
    file: PathBuf,
}

#[derive(Debug, clap::Args)]
struct PhaseArgs {
    /// The database file.
    file: PathBuf,
    /// Output PNG.
    #[arg(long, value_name = "PNG")]
    out: PathBuf,
    /// Family to draw (one-magnet-pull, one-magnet-push, push-pull, pull-pull, push-push,
    /// hybrid-em0, hybrid-em90).
    #[arg(long, default_value = "one-magnet-pull", value_parser = parse_family)]
    family: Family,
    /// Electromagnet magnitude of the slice (hybrid families), mT.
    #[arg(long = "em-mT", value_name = "MT", default_value_t = 0.0)]
    em_mt: f64,
    /// Position of the fixed first magnet (two-magnet families), base frame, mm.
    #[arg(long, value_name = "X,Y", value_parser = parse_pair)]
    fixed: Option<[f64; 2]>,
}

#[derive(Debug, clap::Args)]
struct ImportArgs {
    /// Measurements CSV (see `magplan::database::import` for the columns).
    csv: PathBuf,
    /// Database to add them to.
    #[arg(long, value_name = "FILE")]
    db: PathBuf,
    /// Where to write the result (default: over --db).
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// The poses in the CSV are in the phantom frame, measured with the robot's base at
    /// X,Y (mm) and heading HEADING (degrees); move them into the base frame.
    #[arg(long, value_name = "X,Y,HEADING_DEG", value_parser = parse_triple)]
    base: Option<[f64; 3]>,
}

fn parse_family(s: &str) -> Result<Family, String> {
    Family::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = Family::ALL.iter().map(|f| f.name()).collect();
        format!("unknown family `{s}`; use one of {}", names.join(", "))
    })
}

fn parse_numbers<const N: usize>(s: &str) -> Result<[f64; N], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("`{s}` is not {N} comma-separated numbers"))?;
    let arr: [f64; N] = v
        .try_into()
        .map_err(|_| format!("`{s}` is not {N} comma-separated numbers"))?;
    if arr.iter().all(|x| x.is_finite()) {
        Ok(arr)
    } else {
        Err(format!("`{s}` has a non-finite number"))
    }
}

fn parse_pair(s: &str) -> Result<[f64; 2], String> {
    parse_numbers::<2>(s)
}

fn parse_triple(s: &str) -> Result<[f64; 3], String> {
    parse_numbers::<3>(s)
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    match args.command {
        Command::Build(a) => run_build(a),
        Command::Info(a) => run_info(a),
        Command::Phase(a) => run_phase(a),
        Command::Import(a) => run_import(a),
    }
}

fn run_build(args: BuildArgs) -> Result<(), Failure> {
    let robot = args.model.robot()?;
    let rig = args.model.rig()?;
    let mut settings = args.model.build_settings()?;
    settings.sweep.strategy = args.strategy;
    settings.sweep.grid_mm = args.grid;
    settings
        .sweep
        .validate()
        .map_err(|e| bad_input(anyhow!("--grid/--strategy: {e}")))?;
    let progress = ProgressBar::new(0);
    progress.set_style(
        ProgressStyle::with_template(
            "{spinner} sweeping {bar:40} {pos}/{len} equilibria, {per_sec}, eta {eta}",
        )
        .expect("valid template"),
    );
    let started = Instant::now();
    let db = build(&robot, &rig, &settings, Some(&progress)).map_err(bad_input)?;
    progress.finish_and_clear();
    let solved: u64 = db.header.families.iter().map(|f| f.conditions).sum();
    db.save(&args.out).map_err(internal)?;
    eprintln!(
        "{} entries from {solved} conditions in {:.1} s -> {}",
        db.entries.len(),
        started.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(())
}

/// Loads a database, classifying failures (a missing or wrong file is bad input).
pub fn load(path: &Path) -> Result<Database, Failure> {
    Database::load(path).map_err(bad_input)
}

fn run_info(args: InfoArgs) -> Result<(), Failure> {
    let db = load(&args.file)?;
    let text = serde_json::to_string_pretty(&db.info()).map_err(internal)?;
    println!("{text}");
    Ok(())
}

fn run_phase(args: PhaseArgs) -> Result<(), Failure> {
    let db = load(&args.file)?;
    let settings = PhaseSettings {
        family: args.family,
        em_mt: args.em_mt,
        fixed_mm: args.fixed,
        ..PhaseSettings::default()
    };
    let map = phase_map(&db, &settings)
        .map_err(|e| bad_input(anyhow!("{}: {e}", args.file.display())))?;
    let img = render_phase(&map, settings.cell_px);
    write_png(&args.out, &img).map_err(internal)?;
    Ok(())
}

fn run_import(args: ImportArgs) -> Result<(), Failure> {
    let mut db = load(&args.db)?;
    let measurements = read_measurements(&args.csv).map_err(bad_input)?;
    let added = measurements.len();
    db.entries
        .extend(measurements.into_iter().map(|m| match args.base {
            Some([x, y, h]) => m.into_base_frame([x, y], h).to_entry(),
            None => m.to_entry(),
        }));
    let out = args.out.as_ref().unwrap_or(&args.db);
    db.save(out).map_err(internal)?;
    eprintln!("added {added} measured entries -> {}", out.display());
    Ok(())
}

//! `magplan shape` (SPEC §7): the equilibrium shape of the robot's free part, clamped at a
//! base pose, under the sources of a plan step, with its tip angle, TDA and body-shape
//! class, printed as JSON.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use magplan::field::{FieldModel, Sources, SourcesSpec, SourcesSpecError};
use magplan::rod::seed::{SeedModel, seed_shape};
use magplan::rod::{BasePose, Discretisation, RodProblem, SolverSettings, Start, solve};
use magplan::shape::describe;
use magplan::units::{m_to_mm, mm_to_m};
use nalgebra::{Point2, Point3};
use serde_json::json;

use crate::exit::{Failure, bad_input, internal};
use crate::inputs::read_robot;

/// Which model predicts the shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Model {
    /// The full planar Kirchhoff rod with magnetic torque and force (energy minimisation).
    Rod,
    /// The seed's eq. 16 in the field at the middle of the straight free part.
    SeedClosedForm,
    /// The seed's segment superposition (eq. 16 per segment, angles added).
    SeedSuperposition,
}

/// Arguments of `magplan shape`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Sources JSON: {"magnets": [...], "em_field_mT": [x, y, z]}, as in a plan step.
    #[arg(long, value_name = "FILE")]
    sources: PathBuf,
    /// Base (clamp) pose of the free part: x and y in mm (phantom frame) and the heading
    /// of its tangent in degrees, counter-clockwise from +x.
    #[arg(long, value_name = "X,Y,HEADING_DEG", allow_hyphen_values = true)]
    base: String,
    /// Free length: the last MM millimetres of the robot stick out past the base.
    #[arg(long, value_name = "MM", allow_hyphen_values = true)]
    free_length: String,
    /// Robot description (robot.json, docs/formats.md); the built-in robot when omitted.
    #[arg(long, value_name = "FILE")]
    robot: Option<PathBuf>,
    /// Shape model. The seed models do not minimise the energy: for them `energy_J` and
    /// `stable` are null and `iterations` is 0.
    #[arg(long, value_enum, default_value_t = Model::Rod)]
    model: Model,
}

/// Segments per section for `seed-superposition`.
const SEED_SEGMENTS_PER_SECTION: usize = 10;

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    let base = parse_base(&args.base)?;
    let free_length_mm = parse_free_length(&args.free_length)?;
    let robot = read_robot(args.robot.as_deref())?;
    let free = robot
        .free_part(mm_to_m(free_length_mm))
        .map_err(|e| bad_input(anyhow!("--free-length {}: {e}", args.free_length)))?;
    let sources = read_sources(&args.sources)?;
    check_base_outside_magnets(&sources, &base)?;

    let (centerline, energy, converged, stable, iterations, extra) = match args.model {
        Model::Rod => {
            let problem = RodProblem {
                robot: &free,
                base,
                field: &sources,
                contact: None,
            };
            let settings = SolverSettings {
                discretisation: Discretisation::single_shape(),
                ..SolverSettings::default()
            };
            let eq = solve(&problem, &settings, Start::Straight);
            if !eq.converged {
                eprintln!(
                    "warning: the rod solver did not converge (residual {:e} rad after {} \
                     iterations); the shape printed is the last iterate",
                    eq.residual_rad, eq.iterations
                );
            } else if !eq.stable {
                eprintln!("warning: the equilibrium found is not stable");
            }
            let extra = json!({"residual_rad": eq.residual_rad, "load_steps": eq.load_steps});
            (
                eq.centerline,
                json!(eq.energy_j),
                eq.converged,
                json!(eq.stable),
                eq.iterations,
                extra,
            )
        }
        Model::SeedClosedForm | Model::SeedSuperposition => {
            let model = if args.model == Model::SeedClosedForm {
                SeedModel::ClosedForm
            } else {
                SeedModel::Superposition {
                    segments_per_section: SEED_SEGMENTS_PER_SECTION,
                }
            };
            let shape = seed_shape(&free, &base, &sources, model);
            let converged = shape.tip_angle_rad.is_finite();
            (
                shape.centerline,
                json!(null),
                converged,
                json!(null),
                0,
                json!({}),
            )
        }
    };
    warn_outside_field_model(&sources, &centerline);

    let descriptors = describe(&centerline, base.heading_rad)
        .map_err(|e| internal(anyhow!("shape descriptors of the solved centerline: {e}")))?;
    let centerline_mm: Vec<[f64; 2]> = centerline
        .iter()
        .map(|p| [m_to_mm(p.x), m_to_mm(p.y)])
        .collect();
    let mut out = json!({
        "model": model_name(args.model),
        "free_length_mm": free_length_mm,
        "base_mm": [m_to_mm(base.position.x), m_to_mm(base.position.y)],
        "base_heading_deg": base.heading_rad.to_degrees(),
        "centerline_mm": centerline_mm,
        "tip_angle_deg": descriptors.tip_angle_rad.to_degrees(),
        "tda_deg": descriptors.tda_rad.to_degrees(),
        "shape_class": descriptors.class.number(),
        "shape_pattern": descriptors.pattern(),
        "energy_J": energy,
        "converged": converged,
        "stable": stable,
        "iterations": iterations,
    });
    if let (Some(o), Some(e)) = (out.as_object_mut(), extra.as_object()) {
        o.extend(e.clone());
    }
    let text = serde_json::to_string_pretty(&out).map_err(internal)?;
    println!("{text}");
    Ok(())
}

fn model_name(model: Model) -> &'static str {
    match model {
        Model::Rod => "rod",
        Model::SeedClosedForm => "seed-closed-form",
        Model::SeedSuperposition => "seed-superposition",
    }
}

/// `X,Y,HEADING_DEG` in mm and degrees → a base pose in SI.
fn parse_base(text: &str) -> Result<BasePose, Failure> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let numbers: Option<Vec<f64>> = parts
        .iter()
        .map(|p| p.parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect();
    match numbers.as_deref() {
        Some(&[x, y, heading_deg]) => Ok(BasePose::new(
            Point2::new(mm_to_m(x), mm_to_m(y)),
            heading_deg.to_radians(),
        )),
        _ => Err(bad_input(anyhow!(
            "--base `{text}` is not a base pose: give three finite numbers X,Y,HEADING_DEG \
             (mm, mm, degrees), e.g. --base -35.1,0,0"
        ))),
    }
}

fn parse_free_length(text: &str) -> Result<f64, Failure> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(bad_input(anyhow!(
            "--free-length `{text}` is not a length: give a positive number of millimetres, \
             at most the robot's length (125 mm for the default robot)"
        ))),
    }
}

fn read_sources(path: &Path) -> Result<Sources, Failure> {
    SourcesSpec::read(path)
        .and_then(|spec| spec.to_sources(FieldModel::Exact))
        .map_err(|e| match e {
            SourcesSpecError::Io { .. } => bad_input(e),
            other => bad_input(anyhow!("sources file {}: {other}", path.display())),
        })
}

/// A base inside a magnet is bad input no solver can fix.
fn check_base_outside_magnets(sources: &Sources, base: &BasePose) -> Result<(), Failure> {
    let p = Point3::new(base.position.x, base.position.y, 0.0);
    match sources
        .magnets()
        .iter()
        .position(|m| m.surface_distance(&p) <= 0.0)
    {
        Some(i) => Err(bad_input(anyhow!(
            "--base ({}, {}) mm lies inside magnets[{i}] of the sources file; move the base              or the magnet",
            m_to_mm(base.position.x),
            m_to_mm(base.position.y)
        ))),
        None => Ok(()),
    }
}

/// Warns when the shape reaches into a magnet, where the energy is meaningless.
fn warn_outside_field_model(sources: &Sources, centerline: &[Point2<f64>]) {
    let inside = centerline.iter().any(|p| {
        let q = Point3::new(p.x, p.y, 0.0);
        sources
            .magnets()
            .iter()
            .any(|m| m.surface_distance(&q) <= 0.0)
    });
    if inside {
        eprintln!(
            "warning: the robot reaches into a magnet (it would snap to it); move the magnets \
             away or shorten the free length"
        );
    }
}

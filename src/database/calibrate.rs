//! Calibration: fit the robot's tip stiffness and magnetisation (and optionally a strength
//! factor per magnet) to TDAs measured on the rig, by least squares on the TDA residuals.
//!
//! Physics note: the rod's energy is EI/2·∫θ'² − A·M·∫m̂·B, so scaling the stiffness and
//! the magnetisation of the free part by the same factor leaves every equilibrium
//! unchanged. From shapes alone only their ratio is identifiable unless the free part
//! includes sections whose stiffness is not fitted (the body) *and* bends appreciably.
//! When the fit finds the two not separately identifiable it holds the magnetisation at
//! its nominal value (it comes from the NdFeB fraction, seed 001) and says so; the fitted
//! stiffness factor then carries the ratio. Per-magnet factors are identifiable against
//! the electromagnet, whose field is known, so give some electromagnet-only measurements.

use rayon::prelude::*;
use serde::Serialize;

use super::build::{BuildError, BuildSettings, Simulator};
use super::entry::normalise_deg;
use super::fit::{FitError, FitSettings, least_squares};
use super::import::Measurement;
use crate::rig::Rig;
use crate::robust::Uncertainty;
use crate::rod::{Magnetization, Robot, Stiffness};

/// What to fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationSettings {
    /// Fit a factor on the magnetised sections' bending stiffness.
    pub stiffness: bool,
    /// Fit a factor on their magnetisation.
    pub magnetization: bool,
    /// Fit a remanence factor per magnet slot (arm).
    pub magnet_strength: bool,
    /// Least-squares settings (parameters are natural logs of the factors).
    pub fit: FitSettings,
    /// Relative singular value under which parameters count as not separately identifiable
    /// (default 1e-3).
    pub identifiability_ratio: f64,
}

impl Default for CalibrationSettings {
    fn default() -> Self {
        Self {
            stiffness: true,
            magnetization: true,
            magnet_strength: false,
            fit: FitSettings::default(),
            identifiability_ratio: 1e-3,
        }
    }
}

/// The outcome of a calibration (printed as JSON by `magplan calibrate`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalibrationReport {
    /// Measurements used.
    pub measurements: usize,
    /// Factor on the magnetised sections' bending stiffness.
    pub stiffness_factor: f64,
    /// Factor on their magnetisation.
    pub magnetization_factor: f64,
    /// Remanence factor per magnet slot (1 where not fitted).
    pub magnet_strength: Vec<f64>,
    /// TDA RMSE with the nominal parameters, degrees (the seed's model: 6.5°).
    pub rmse_before_deg: f64,
    /// TDA RMSE after the fit, degrees.
    pub rmse_after_deg: f64,
    /// Least-squares iterations.
    pub iterations: usize,
    /// Whether the fit converged.
    pub converged: bool,
    /// Residual (model − measured TDA, degrees) per measurement, in input order.
    pub residuals_deg: Vec<f64>,
    /// What the fit could not determine, and what it did about it.
    pub notes: Vec<String>,
    /// One standard error of the fitted stiffness factor (absent where not fitted).
    pub stiffness_factor_se: Option<f64>,
    /// One standard error of the fitted magnetisation factor (absent where not fitted or
    /// held at its nominal value).
    pub magnetization_factor_se: Option<f64>,
    /// One standard error of each magnet slot's fitted factor (absent where not fitted).
    pub magnet_strength_se: Vec<Option<f64>>,
    /// Whether the magnetisation was held because only the stiffness-to-magnetisation
    /// ratio is identifiable (the stiffness factor and its error then carry the ratio).
    pub ratio_only: bool,
    /// The calibrated robot.
    #[serde(skip)]
    pub robot: Robot,
}

impl CalibrationReport {
    /// The uncertainty set this calibration leaves (SPEC §8): two standard errors of each
    /// fitted factor as its relative half-range, the defaults where a parameter was not
    /// fitted. Where only the ratio was identifiable its two standard errors are shared
    /// evenly by stiffness and magnetisation (their set's corners span the ratio's
    /// range). Every half-range stays below 1.
    pub fn uncertainty(&self) -> Uncertainty {
        let default = Uncertainty::default();
        let rel = |se: f64| (2.0 * se).clamp(0.0, MAX_REL);
        let mut set = default.clone();
        match (self.stiffness_factor_se, self.magnetization_factor_se) {
            (Some(k), _) if self.ratio_only => {
                set.stiffness_rel = rel(k / self.stiffness_factor / 2.0);
                set.magnetization_rel = set.stiffness_rel;
            }
            (k, m) => {
                if let Some(k) = k {
                    set.stiffness_rel = rel(k / self.stiffness_factor);
                }
                if let Some(m) = m {
                    set.magnetization_rel = rel(m / self.magnetization_factor);
                }
            }
        }
        let fitted: Vec<f64> = self
            .magnet_strength_se
            .iter()
            .zip(&self.magnet_strength)
            .filter_map(|(se, f)| se.map(|se| se / f))
            .collect();
        if !fitted.is_empty() {
            set.remanence_rel = rel(fitted.iter().copied().fold(0.0, f64::max));
        }
        set
    }
}

/// The largest relative half-range written (a fit too poor to bound a factor below 100%
/// is written as this, still a valid set).
const MAX_REL: f64 = 0.95;

/// Why a calibration cannot run.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    /// The robot, free length or rig cannot be simulated.
    #[error(transparent)]
    Build(#[from] BuildError),
    /// The least-squares problem cannot start.
    #[error("calibration: {0}")]
    Fit(#[from] FitError),
    /// Nothing to fit.
    #[error("nothing to fit: ask for stiffness, magnetization or magnet-strength")]
    NothingToFit,
    /// A measured condition has no converged, stable equilibrium at the nominal parameters.
    #[error(
        "measurement on line {line}: the model finds no stable equilibrium for that condition; check its magnet poses and field, or leave it out"
    )]
    Unsolvable {
        /// Line of the measurement.
        line: usize,
    },
}

/// `robot` with the stiffness and magnetisation of its magnetised sections scaled.
pub fn scaled_robot(robot: &Robot, stiffness_factor: f64, magnetization_factor: f64) -> Robot {
    let mut out = robot.clone();
    for s in &mut out.sections {
        if s.magnetization_a_per_m() <= 0.0 {
            continue;
        }
        s.stiffness = match s.stiffness {
            Stiffness::YoungsModulusKpa(e) => Stiffness::YoungsModulusKpa(e * stiffness_factor),
            Stiffness::BendingStiffnessNm2(ei) => {
                Stiffness::BendingStiffnessNm2(ei * stiffness_factor)
            }
        };
        s.magnetization = match s.magnetization {
            Magnetization::KiloAmperePerMetre(m) => {
                Magnetization::KiloAmperePerMetre(m * magnetization_factor)
            }
            Magnetization::NdfebVolumeFraction(phi) => {
                Magnetization::NdfebVolumeFraction(phi * magnetization_factor)
            }
        };
    }
    out
}

/// The factors a parameter vector stands for.
#[derive(Debug, Clone, Copy)]
struct Layout {
    stiffness: bool,
    magnetization: bool,
    magnets: usize,
}

impl Layout {
    fn len(&self) -> usize {
        usize::from(self.stiffness) + usize::from(self.magnetization) + self.magnets
    }

    /// (stiffness, magnetisation, magnet factors) from log-parameters.
    fn factors(&self, p: &[f64], slots: usize) -> (f64, f64, Vec<f64>) {
        let mut it = p.iter().map(|x| x.exp());
        let k = if self.stiffness {
            it.next().unwrap_or(1.0)
        } else {
            1.0
        };
        let m = if self.magnetization {
            it.next().unwrap_or(1.0)
        } else {
            1.0
        };
        let mut magnets: Vec<f64> = it.collect();
        magnets.resize(slots, 1.0);
        (k, m, magnets)
    }
}

/// Model TDAs (degrees) of every measurement under the given factors, or the line of the
/// first one without a stable converged equilibrium.
pub fn predicted_tdas(
    robot: &Robot,
    rig: &Rig,
    build: &BuildSettings,
    measurements: &[Measurement],
    magnet_strength: &[f64],
) -> Result<Vec<f64>, CalibrationError> {
    let mut lengths: Vec<f64> = measurements
        .iter()
        .map(|m| m.free_length_mm.unwrap_or(build.free_length_mm))
        .collect();
    lengths.sort_by(f64::total_cmp);
    lengths.dedup();
    let settings: Vec<BuildSettings> = lengths
        .iter()
        .map(|&l| BuildSettings {
            free_length_mm: l,
            ..build.clone()
        })
        .collect();
    let simulators = settings
        .iter()
        .map(|s| Ok(Simulator::new(robot, rig, s)?.with_magnet_strength(magnet_strength)))
        .collect::<Result<Vec<_>, BuildError>>()?;
    measurements
        .par_iter()
        .map(|m| {
            let l = m.free_length_mm.unwrap_or(build.free_length_mm);
            let k = lengths.iter().position(|x| *x == l).expect("length listed");
            let sim = &simulators[k];
            let unsolvable = || CalibrationError::Unsolvable { line: m.line };
            let sources = sim.sources(&m.actuation).map_err(|_| unsolvable())?;
            let eq = sim.equilibrium(&sources, None);
            if !(eq.converged && eq.stable) {
                return Err(unsolvable());
            }
            let d = crate::shape::describe(&eq.centerline, 0.0).map_err(|_| unsolvable())?;
            Ok(d.tda_rad.to_degrees())
        })
        .collect()
}

/// Fits the factors `settings` asks for to `measurements` (see the module docs).
pub fn calibrate(
    robot: &Robot,
    rig: &Rig,
    build: &BuildSettings,
    measurements: &[Measurement],
    settings: &CalibrationSettings,
) -> Result<CalibrationReport, CalibrationError> {
    let slots = rig.arms.len();
    let used_slots = measurements
        .iter()
        .map(|m| m.actuation.magnets.len())
        .max()
        .unwrap_or(0)
        .min(slots);
    let mut layout = Layout {
        stiffness: settings.stiffness,
        magnetization: settings.magnetization,
        magnets: if settings.magnet_strength {
            used_slots
        } else {
            0
        },
    };
    if layout.len() == 0 {
        return Err(CalibrationError::NothingToFit);
    }
    let mut notes = Vec::new();
    let mut ratio_only = false;
    let residuals_for = |layout: Layout| {
        move |p: &[f64]| -> Option<Vec<f64>> {
            let (k, m, magnets) = layout.factors(p, slots);
            let scaled = scaled_robot(robot, k, m);
            let tdas = predicted_tdas(&scaled, rig, build, measurements, &magnets).ok()?;
            Some(
                tdas.iter()
                    .zip(measurements)
                    .map(|(t, meas)| normalise_deg(t - meas.tda_deg))
                    .collect(),
            )
        }
    };
    // The nominal model must solve every measurement; name the first that it cannot.
    predicted_tdas(robot, rig, build, measurements, &vec![1.0; slots])?;
    let mut report = least_squares(
        residuals_for(layout),
        &vec![0.0; layout.len()],
        &settings.fit,
    )?;
    if !report.identifiable(settings.identifiability_ratio)
        && layout.stiffness
        && layout.magnetization
    {
        notes.push(
            "stiffness and magnetisation are not separately identifiable from these measurements (the equilibrium depends on their ratio); magnetisation held at its nominal value, the stiffness factor carries the ratio".into(),
        );
        layout.magnetization = false;
        ratio_only = layout.stiffness;
        report = least_squares(
            residuals_for(layout),
            &vec![0.0; layout.len()],
            &settings.fit,
        )?;
    }
    if !report.identifiable(settings.identifiability_ratio) {
        notes.push("some fitted factors are poorly determined by these measurements (near-singular Jacobian); add electromagnet-only and single-magnet conditions".into());
    }
    let (k, m, magnet_strength) = layout.factors(&report.params, slots);
    // The parameters are log-factors: a factor's standard error is the factor times its
    // log's.
    let mut se = report
        .standard_errors
        .iter()
        .zip(&report.params)
        .map(|(e, p)| e * p.exp());
    let stiffness_factor_se = layout.stiffness.then(|| se.next()).flatten();
    let magnetization_factor_se = layout.magnetization.then(|| se.next()).flatten();
    let mut magnet_strength_se: Vec<Option<f64>> = se.map(Some).collect();
    magnet_strength_se.resize(slots, None);
    Ok(CalibrationReport {
        stiffness_factor_se,
        magnetization_factor_se,
        magnet_strength_se,
        ratio_only,
        measurements: measurements.len(),
        stiffness_factor: k,
        magnetization_factor: m,
        magnet_strength,
        rmse_before_deg: report.rmse_start,
        rmse_after_deg: report.rmse,
        iterations: report.iterations,
        converged: report.converged,
        residuals_deg: report.residuals,
        notes,
        robot: scaled_robot(robot, k, m),
    })
}

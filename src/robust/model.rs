//! One sample's nominal model (the free part, its clamp, the condition's sources and the
//! known background) and the uncertain parameters of SPEC §8 that perturb it.
//!
//! A [`Parameter`] is one coordinate of the uncertainty set; a perturbation is a list of
//! `(Parameter, delta)` pairs in SI, each delta measured from the nominal model:
//!
//! | parameter | delta | half-range in the set |
//! |---|---|---|
//! | [`Parameter::Stiffness`] | relative change of the tip's EI | `stiffness_rel` |
//! | [`Parameter::Magnetization`] | relative change of the tip's M | `magnetization_rel` |
//! | [`Parameter::Remanence`]`(k)` | relative change of magnet k's B_r | `remanence_rel` |
//! | [`Parameter::MagnetX`]`(k)`, [`Parameter::MagnetY`]`(k)` | magnet k's centre, m | `magnet_position_mm` |
//! | [`Parameter::MagnetAngle`]`(k)` | magnet k's in-plane direction, rad | `magnet_angle_deg` |
//! | [`Parameter::ElectromagnetX`], [`Parameter::ElectromagnetY`] | the electromagnet's field, T | `em_field_mT` (0 while it is off) |
//! | [`Parameter::BackgroundX`], [`Parameter::BackgroundY`] | the background field, T | the disc `background_uncertainty_mT` |
//!
//! "The tip" is every magnetised section, as [`crate::database::scaled_robot`] scales it.

use nalgebra::{Vector2, Vector3};

use super::Uncertainty;
use crate::database::scaled_robot;
use crate::field::{CylinderMagnet, MagnetError, Sources, UniformField};
use crate::rod::{BasePose, Contact, Robot, SolverSettings};

/// One uncertain parameter of a sample (see the module documentation for its delta's unit).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Parameter {
    /// Relative change of the tip's bending stiffness.
    Stiffness,
    /// Relative change of the tip's magnetisation.
    Magnetization,
    /// Relative change of magnet k's remanence.
    Remanence(usize),
    /// Magnet k's centre x, m.
    MagnetX(usize),
    /// Magnet k's centre y, m.
    MagnetY(usize),
    /// Magnet k's in-plane direction angle, rad (counter-clockwise).
    MagnetAngle(usize),
    /// The electromagnet's field x, T.
    ElectromagnetX,
    /// The electromagnet's field y, T.
    ElectromagnetY,
    /// The background field x, T.
    BackgroundX,
    /// The background field y, T.
    BackgroundY,
}

impl Parameter {
    /// The half-range of this parameter in `set` (SI, as the delta): for the background
    /// components, the radius of its disc.
    pub fn half_range(&self, set: &Uncertainty) -> f64 {
        match self {
            Self::Stiffness => set.stiffness_rel,
            Self::Magnetization => set.magnetization_rel,
            Self::Remanence(_) => set.remanence_rel,
            Self::MagnetX(_) | Self::MagnetY(_) => set.magnet_position(),
            Self::MagnetAngle(_) => set.magnet_angle(),
            Self::ElectromagnetX | Self::ElectromagnetY => set.em_field(),
            Self::BackgroundX | Self::BackgroundY => set.background_uncertainty(),
        }
    }

    /// Whether this is a component of the background (whose set is a disc, not a box).
    pub fn is_background(&self) -> bool {
        matches!(self, Self::BackgroundX | Self::BackgroundY)
    }

    /// A delta in file units (relative stays relative; m → mm, rad → degrees, T → mT).
    pub fn to_file_units(&self, delta: f64) -> f64 {
        match self {
            Self::Stiffness | Self::Magnetization | Self::Remanence(_) => delta,
            Self::MagnetX(_) | Self::MagnetY(_) => crate::units::m_to_mm(delta),
            Self::MagnetAngle(_) => delta.to_degrees(),
            _ => crate::units::t_to_mt(delta),
        }
    }
}

impl std::fmt::Display for Parameter {
    /// The key a report uses, with its file unit: `stiffness_rel`, `magnet1_x_mm`, ...
    /// (magnets counted from 1).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Stiffness => write!(f, "stiffness_rel"),
            Self::Magnetization => write!(f, "magnetization_rel"),
            Self::Remanence(k) => write!(f, "magnet{}_remanence_rel", k + 1),
            Self::MagnetX(k) => write!(f, "magnet{}_x_mm", k + 1),
            Self::MagnetY(k) => write!(f, "magnet{}_y_mm", k + 1),
            Self::MagnetAngle(k) => write!(f, "magnet{}_angle_deg", k + 1),
            Self::ElectromagnetX => write!(f, "em_x_mT"),
            Self::ElectromagnetY => write!(f, "em_y_mT"),
            Self::BackgroundX => write!(f, "background_x_mT"),
            Self::BackgroundY => write!(f, "background_y_mT"),
        }
    }
}

/// Why a sensitivity, estimate or re-solve cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensitivityError {
    /// The equilibrium is not a converged, stable one: there is no branch to linearise.
    #[error(
        "the equilibrium is not converged and stable; sensitivities need a strict local minimum"
    )]
    NotStable,
    /// The equilibrium has another number of elements than the model's discretisation.
    #[error(
        "the equilibrium has {found} elements, the model's rod {expected}: solve it with the model's settings"
    )]
    Elements {
        /// The model's elements.
        expected: usize,
        /// The equilibrium's.
        found: usize,
    },
    /// The equilibrium does not balance the model's loads (another field or robot).
    #[error(
        "the equilibrium is not one of this model: its residual is {residual_rad} rad (more than {limit_rad}); solve it in the model's field, background included"
    )]
    NotAnEquilibrium {
        /// [`crate::rod::DiscreteRod::residual_rad`] in the model, rad.
        residual_rad: f64,
        /// The most allowed, rad.
        limit_rad: f64,
    },
    /// The Hessian at a stable equilibrium could not be factorised (it is at a fold).
    #[error("the Hessian at the equilibrium is singular: the equilibrium sits on a fold")]
    Singular,
    /// A parameter names a magnet the condition does not have.
    #[error("{parameter}: the condition has {magnets} magnet(s)")]
    NoMagnet {
        /// The parameter.
        parameter: Parameter,
        /// How many there are.
        magnets: usize,
    },
    /// A perturbation makes an impossible robot or magnet (a scale of −100% or less).
    #[error("{parameter}: the perturbation {delta} makes {what} non-positive")]
    Impossible {
        /// The parameter.
        parameter: Parameter,
        /// Its delta.
        delta: f64,
        /// What it breaks.
        what: &'static str,
    },
    /// A perturbed magnet is invalid.
    #[error("perturbed magnet: {0}")]
    Magnet(#[from] MagnetError),
}

/// Equilibria within this residual (rad) of the model's loads are taken as its own
/// ([`SensitivityError::NotAnEquilibrium`]): a hundred times the solver's default tolerance,
/// far below what a forgotten 0.05 mT background leaves (~0.1 rad).
pub const RESIDUAL_LIMIT_RAD: f64 = 1e-4;

/// One sample's nominal model: what its equilibrium was solved in.
#[derive(Debug, Clone, Copy)]
pub struct SampleModel<'a> {
    /// The free part, base first ([`Robot::free_part`]).
    pub robot: &'a Robot,
    /// The clamp.
    pub base: BasePose,
    /// The condition's magnets and electromagnet, without the background
    /// ([`crate::plan::Condition::sources`]).
    pub sources: &'a Sources,
    /// A known background field added to `sources`' own, T ([`Uncertainty::background_field`];
    /// zero when `sources` already carry it).
    pub background: Vector3<f64>,
    /// Walls that push back, as in the nominal solve (`None`: the rod passes through them).
    pub contact: Option<Contact<'a>>,
    /// The solver settings the equilibrium was solved with (discretisation, Hessian step).
    pub solver: SolverSettings,
}

impl SampleModel<'_> {
    /// Whether the electromagnet is on (its field is then uncertain).
    pub fn electromagnet_on(&self) -> bool {
        self.sources.electromagnet().b != Vector3::zeros()
    }

    /// Every uncertain parameter of this sample, in a fixed order: stiffness,
    /// magnetisation, each magnet's remanence, x, y and angle, the electromagnet's x and y
    /// (while it is on), the background's x and y.
    pub fn parameters(&self) -> Vec<Parameter> {
        let mut p = vec![Parameter::Stiffness, Parameter::Magnetization];
        for k in 0..self.sources.magnets().len() {
            p.extend([
                Parameter::Remanence(k),
                Parameter::MagnetX(k),
                Parameter::MagnetY(k),
                Parameter::MagnetAngle(k),
            ]);
        }
        if self.electromagnet_on() {
            p.extend([Parameter::ElectromagnetX, Parameter::ElectromagnetY]);
        }
        p.extend([Parameter::BackgroundX, Parameter::BackgroundY]);
        p
    }

    /// [`SampleModel::parameters`] with a non-zero half-range in `set`.
    pub fn uncertain_parameters(&self, set: &Uncertainty) -> Vec<Parameter> {
        self.parameters()
            .into_iter()
            .filter(|p| p.half_range(set) > 0.0)
            .collect()
    }

    /// The nominal field: the sources with [`SampleModel::background`] added to their own
    /// background ([`Sources::with_background`]).
    pub fn field(&self) -> Sources {
        self.field_with(self.sources.magnets().to_vec(), Vector3::zeros())
    }

    /// The sources with `magnets` instead of theirs and `uniform_delta` (T) added: to the
    /// background, which acts everywhere, so the electromagnet's sphere and whether it is
    /// on stay as they were.
    fn field_with(&self, magnets: Vec<CylinderMagnet>, uniform_delta: Vector3<f64>) -> Sources {
        Sources::new(magnets, *self.sources.electromagnet(), self.sources.model())
            .with_background(self.sources.background() + self.background + uniform_delta)
    }

    /// Magnet `k` alone (no electromagnet, no background), in the sources' model.
    pub(crate) fn magnet_alone(&self, magnet: CylinderMagnet) -> Sources {
        Sources::new(
            vec![magnet],
            UniformField::everywhere(Vector3::zeros()),
            self.sources.model(),
        )
    }

    /// Magnet `k` of the condition, or the error naming `parameter`.
    pub(crate) fn magnet(
        &self,
        k: usize,
        parameter: Parameter,
    ) -> Result<&CylinderMagnet, SensitivityError> {
        let magnets = self.sources.magnets();
        magnets.get(k).ok_or(SensitivityError::NoMagnet {
            parameter,
            magnets: magnets.len(),
        })
    }

    /// The free part and the field with `shifts` applied (deltas add up per parameter).
    pub fn perturbed(
        &self,
        shifts: &[(Parameter, f64)],
    ) -> Result<(Robot, Sources), SensitivityError> {
        let mut stiffness = 1.0;
        let mut magnetization = 1.0;
        let n = self.sources.magnets().len();
        let mut remanence = vec![1.0; n];
        let mut offset = vec![Vector2::zeros(); n];
        let mut turn = vec![0.0; n];
        let mut uniform = Vector3::zeros();
        for &(p, d) in shifts {
            if let Parameter::Remanence(k)
            | Parameter::MagnetX(k)
            | Parameter::MagnetY(k)
            | Parameter::MagnetAngle(k) = p
            {
                self.magnet(k, p)?;
            }
            match p {
                Parameter::Stiffness => stiffness += d,
                Parameter::Magnetization => magnetization += d,
                Parameter::Remanence(k) => remanence[k] += d,
                Parameter::MagnetX(k) => offset[k].x += d,
                Parameter::MagnetY(k) => offset[k].y += d,
                Parameter::MagnetAngle(k) => turn[k] += d,
                Parameter::ElectromagnetX | Parameter::BackgroundX => uniform.x += d,
                Parameter::ElectromagnetY | Parameter::BackgroundY => uniform.y += d,
            }
        }
        let impossible = |parameter, what| {
            let delta = shifts
                .iter()
                .filter(|(q, _)| *q == parameter)
                .map(|(_, d)| d)
                .sum();
            SensitivityError::Impossible {
                parameter,
                delta,
                what,
            }
        };
        if !is_positive(stiffness) {
            return Err(impossible(Parameter::Stiffness, "the tip's stiffness"));
        }
        if !is_positive(magnetization) {
            return Err(impossible(
                Parameter::Magnetization,
                "the tip's magnetisation",
            ));
        }
        let mut magnets = Vec::with_capacity(n);
        for (k, m) in self.sources.magnets().iter().enumerate() {
            if !is_positive(remanence[k]) {
                return Err(impossible(Parameter::Remanence(k), "the remanence"));
            }
            magnets.push(moved_magnet(m, offset[k], turn[k], remanence[k])?);
        }
        let robot = scaled_robot(self.robot, stiffness, magnetization);
        Ok((robot, self.field_with(magnets, uniform)))
    }
}

/// Whether `x` is a number above zero (NaN is not).
fn is_positive(x: f64) -> bool {
    x > 0.0
}

/// `m` moved by `offset` in the plane, turned by `turn` (rad) about the vertical through its
/// centre, its remanence times `remanence_factor`.
pub(crate) fn moved_magnet(
    m: &CylinderMagnet,
    offset: Vector2<f64>,
    turn: f64,
    remanence_factor: f64,
) -> Result<CylinderMagnet, MagnetError> {
    let d = m.direction();
    let (s, c) = turn.sin_cos();
    let direction = Vector3::new(c * d.x - s * d.y, s * d.x + c * d.y, d.z);
    let center = m.center() + Vector3::new(offset.x, offset.y, 0.0);
    CylinderMagnet::new(
        center,
        direction,
        m.diameter(),
        m.length(),
        m.remanence() * remanence_factor,
    )
}

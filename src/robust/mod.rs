//! Robust clearance (SPEC §8): the uncertainty set a plan must survive, and what the
//! robot does under it.
//!
//! - [`Uncertainty`]: the set (`uncertainty.json`).
//! - [`SampleModel`], [`Parameter`]: one sample's nominal model and the set's coordinates.
//! - [`Sensitivity`]: dθ/dp of an equilibrium by the implicit function theorem.
//! - [`estimate`]: the first-order worst-case clearance over the set and the margin to the
//!   nearest fold ([`RobustEstimate`]).
//! - [`resolve`]: one perturbed sample re-solved by continuation from nominal, jumps
//!   included ([`Resolved`]).

mod estimate;
mod model;
mod resolve;
mod sensitivity;
mod uncertainty;

pub use estimate::{EstimateSettings, FoldMargin, RobustEstimate, estimate};
pub use model::{Parameter, RESIDUAL_LIMIT_RAD, SampleModel, SensitivityError};
pub use resolve::{ResolveSettings, Resolved, resolve};
pub use sensitivity::{ANGLE_STEP_RAD, POSITION_STEP_M, Sensitivity};
pub use uncertainty::{Uncertainty, UncertaintyError};

//! Robust clearance (SPEC §8): the uncertainty set a plan must survive, and what the
//! robot does under it.

mod uncertainty;

pub use uncertainty::{Uncertainty, UncertaintyError};

//! The robot (sections of stiffness and magnetisation) and its planar magnetic-rod
//! equilibrium under the rig's fields.
//!
//! - [`Robot`]: `robot.json` (SPEC §3), validation, the free part at an insertion depth.
//! - [`DiscreteRod`]: the free part cut into elements; energy, exact gradient, Hessian.
//! - [`Contact`]: the walls' reaction, a one-sided penalty on the rod's nodes.
//! - [`solve`]: Newton energy minimisation to a stable [`Equilibrium`] (warm start,
//!   saddle escape, load-stepping continuation), configured by [`SolverSettings`].
//! - [`seed`]: the seed paper's own tip-angle models, for comparison.

mod contact;
mod discrete;
mod robot;
pub mod seed;
mod solver;

pub use contact::{CONTACT_SCREEN_M, Contact, DEFAULT_CONTACT_STIFFNESS_N_PER_M2, Walls};
pub use discrete::{BasePose, DiscreteRod, Discretisation, Evaluation, Loading};
pub use robot::{
    Magnetization, REMANENCE_PER_VOLUME_FRACTION_T, Robot, RobotError, Section, Stiffness,
};
pub use solver::{Equilibrium, RodProblem, SolverSettings, Start, solve, solve_discrete};

//! Magnetic fields of the rig's sources, in SI (positions in m, fields in T, gradients in
//! T/m), in the phantom frame.
//!
//! Every source implements [`FieldSource`]: the field `B` and its exact gradient
//! `∂B_i/∂x_j` at a point. Magnetic torque and force on a moment follow from those in
//! [`torque`] and [`force`].

mod source;
mod uniform;

pub use source::{FieldSample, FieldSource, force, torque};
pub use uniform::UniformField;

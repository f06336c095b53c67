//! Magnetic fields of the rig's sources, in SI (positions in m, fields in T, gradients in
//! T/m), in the phantom frame.
//!
//! Every source implements [`FieldSource`]: the field `B` and its exact gradient
//! `∂B_i/∂x_j` at a point. Magnetic torque and force on a moment follow from those in
//! [`torque`] and [`force`].

mod cel;
mod cylinder;
mod dipole;
mod dual;
mod local;
mod source;
mod sources;
mod spec;
mod table;
mod uniform;

pub use cylinder::{CylinderMagnet, MagnetError};
pub use dipole::{Dipole, DipoleError};
pub use local::{LocalFieldSource, axial_frame};
pub use source::{FieldSample, FieldSource, force, torque};
pub use sources::{FieldModel, Sources};
pub use spec::{MagnetSpec, SourcesSpec, SourcesSpecError};
pub use table::{CylinderTable, TabulatedCylinder};
pub use uniform::UniformField;

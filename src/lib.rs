//! magplan plans contact-minimising navigation for fully soft continuum magnetic (FSCM)
//! robots: a magnetic tip pushed through a planar vessel phantom and shaped by arm-held
//! permanent magnets and a uniform electromagnet field.
//!
//! The modules follow the pipeline:
//!
//! | stage | what it does |
//! |---|---|
//! | [`phantom`] | image → lumen → centerline, half-width and walls |
//! | [`field`] | magnetic field and gradient of magnets and the electromagnet |
//! | [`rod`] | the robot and its planar magnetic-rod equilibrium |
//! | [`shape`] | shape descriptors: tip angle, TDA, body-shape class |
//! | [`database`] | sweeps of achievable shapes and queries over them |
//! | [`rig`] | arms, magnets and the electromagnet the plan must respect |
//! | [`plan`] | insertion model, steps and the clearance optimiser |
//! | [`robust`] | the uncertainty set and the clearance that survives it |
//! | [`check`] | a plan run again under random draws from the uncertainty set |
//! | [`measure`] | camera frames → measured robot centerline, TDA, class, wall distance |
//! | [`report`] | plan files, CSV, pictures, full-precision output |
//!
//! Inside the library every quantity is SI (m, T, A/m, N, N·m, rad). Files and the
//! command line use mm, mT and degrees; values that cross that boundary carry the unit in
//! their name (`length_mm`, `field_mT`). See [`units`].

pub mod check;
pub mod database;
pub mod field;
pub mod measure;
pub mod phantom;
pub mod plan;
pub mod report;
pub mod rig;
pub mod robust;
pub mod rod;
pub mod shape;
pub mod units;

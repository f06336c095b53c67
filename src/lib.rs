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
//! | [`follow`] | the closed loop: frames → refitted robot → the remaining steps re-planned |
//! | [`report`] | plan files, CSV, pictures, full-precision output |
//!
//! # Example
//!
//! Plan the shipped bifurcation phantom with the default robot and rig, then write the
//! plan file (`magplan.plan/1`) that `magplan plan` writes:
//!
//! ```
//! use std::path::Path;
//!
//! use magplan::phantom::{Phantom, PhantomOverrides};
//! use magplan::plan::export::{PhantomInfo, to_plan_file};
//! use magplan::plan::{NoProgress, PlanSettings, Strategy, plan};
//! use magplan::rig::Rig;
//! use magplan::rod::Robot;
//!
//! let image = Path::new(env!("CARGO_MANIFEST_DIR")).join("phantoms/bifurcation.png");
//! // The image, its sidecar (scale, entry, target), lumen, walls and centerline.
//! let phantom = Phantom::load(&image, &PhantomOverrides::default())?;
//! let (robot, rig) = (Robot::default(), Rig::default());
//! let settings = PlanSettings {
//!     strategy: Strategy::Pm2,
//!     max_steps: 8,
//!     ..PlanSettings::default()
//! };
//! let planned = plan(&phantom, &robot, &rig, &settings, &NoProgress)?;
//!
//! assert!(!planned.steps.is_empty() && planned.steps.len() <= 8);
//! // Clearances are in m inside the library; the robot's radius is 0.3 mm, so a robot
//! // resting on a wall reads about 0.3e-3.
//! assert!(planned.worst_min_clearance() > 0.25e-3);
//! println!(
//!     "{} steps, mean {:.2} mm, worst {:.2} mm",
//!     planned.steps.len(),
//!     planned.mean_min_clearance() * 1e3,
//!     planned.worst_min_clearance() * 1e3
//! );
//!
//! // plan.json, in mm and degrees (docs/formats.md describes every key).
//! let info = PhantomInfo::of(&phantom, &image.display().to_string());
//! let file = to_plan_file(&planned, &info, &robot, &rig, &settings);
//! let out = std::env::temp_dir().join("magplan_doc_plan.json");
//! file.write(&out)?;
//! # std::fs::remove_file(&out).ok();
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Inside the library every quantity is SI (m, T, A/m, N, N·m, rad). Files and the
//! command line use mm, mT and degrees; values that cross that boundary carry the unit in
//! their name (`length_mm`, `field_mT`). See [`units`].

pub mod check;
pub mod database;
pub mod field;
pub mod follow;
pub mod measure;
pub mod phantom;
pub mod plan;
pub mod report;
pub mod rig;
pub mod robust;
pub mod rod;
pub mod shape;
pub mod units;

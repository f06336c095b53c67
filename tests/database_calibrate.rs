//! Calibration recovers known parameters from noisy synthetic measurements.

use calibration_support::{conditions, synthetic, synthetic_with_noise};
use magplan::database::{
    BuildSettings, CalibrationSettings, calibrate, predicted_tdas, scaled_robot,
};
use magplan::rig::Rig;
use magplan::rod::Robot;

#[path = "calibration_support/mod.rs"]
mod calibration_support;

#[test]
fn recovers_stiffness_and_magnet_strength_within_two_percent() {
    let measurements = synthetic(1.3, 0.9);
    let settings = CalibrationSettings {
        stiffness: true,
        magnetization: false,
        magnet_strength: true,
        ..CalibrationSettings::default()
    };
    let report = calibrate(
        &Robot::default(),
        &Rig::default(),
        &BuildSettings::default(),
        &measurements,
        &settings,
    )
    .unwrap();
    eprintln!("calibration: {}", serde_json::to_string(&report).unwrap());
    assert!(report.converged, "{report:?}");
    assert!(
        (report.stiffness_factor / 1.3 - 1.0).abs() < 0.02,
        "{report:?}"
    );
    assert!(
        (report.magnet_strength[0] / 0.9 - 1.0).abs() < 0.02,
        "{report:?}"
    );
    assert_eq!(report.magnet_strength[1], 1.0);
    // The fit explains the data down to its noise; the nominal model did not.
    assert!(
        report.rmse_after_deg < 0.45 && report.rmse_before_deg > 1.0,
        "{report:?}"
    );
    assert!(report.notes.is_empty(), "{:?}", report.notes);
}

#[test]
fn stiffness_and_magnetisation_alone_are_a_ratio_and_the_fit_says_so() {
    // Scaling both by the same factor changes no equilibrium (the physics behind the note).
    let m = conditions();
    let (rig, build) = (Rig::default(), BuildSettings::default());
    let nominal = predicted_tdas(&Robot::default(), &rig, &build, &m, &[1.0, 1.0]).unwrap();
    let both = predicted_tdas(
        &scaled_robot(&Robot::default(), 1.7, 1.7),
        &rig,
        &build,
        &m,
        &[1.0, 1.0],
    )
    .unwrap();
    for (a, b) in nominal.iter().zip(&both) {
        assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    }
    let measurements = synthetic(1.25, 1.0);
    let report = calibrate(
        &Robot::default(),
        &rig,
        &build,
        &measurements,
        &CalibrationSettings::default(),
    )
    .unwrap();
    assert!(
        report
            .notes
            .iter()
            .any(|n| n.contains("not separately identifiable")),
        "{:?}",
        report.notes
    );
    eprintln!("calibration: {}", serde_json::to_string(&report).unwrap());
    let ratio = report.stiffness_factor / report.magnetization_factor;
    assert!((ratio / 1.25 - 1.0).abs() < 0.02, "{report:?}");
}

/// A robot 10% stiffer than nominal: the fitted factor lies within two of its standard
/// errors of the truth; those errors match the spread of fits over independent noise
/// draws; and the uncertainty set the calibration writes is narrower than the default.
#[test]
fn a_stiffer_robot_is_found_within_its_standard_errors_and_narrows_the_set() {
    let (robot, rig, build) = (Robot::default(), Rig::default(), BuildSettings::default());
    let only_stiffness = CalibrationSettings {
        magnetization: false,
        ..CalibrationSettings::default()
    };
    let fits: Vec<(f64, f64)> = (1..=6u64)
        .map(|seed| {
            let m = synthetic_with_noise(1.1, 1.0, seed.wrapping_mul(0x2545_F491_4F6C_DD1D));
            let r = calibrate(&robot, &rig, &build, &m, &only_stiffness).unwrap();
            (r.stiffness_factor, r.stiffness_factor_se.expect("fitted"))
        })
        .collect();
    eprintln!("stiffness fits (factor, standard error): {fits:?}");
    for &(k, se) in &fits {
        assert!(se > 0.0 && se < 0.02, "{k} ± {se}");
        assert!((k - 1.1).abs() <= 2.0 * se + 1e-4, "{k} ± {se} misses 1.1");
    }
    let n = fits.len() as f64;
    let mean = fits.iter().map(|f| f.0).sum::<f64>() / n;
    let spread = (fits.iter().map(|f| (f.0 - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let se = fits.iter().map(|f| f.1).sum::<f64>() / n;
    assert!(
        spread < 2.5 * se && spread > se / 2.5,
        "spread of the fits {spread} vs their standard error {se}"
    );

    // The default fit (stiffness and magnetisation: only their ratio is identifiable).
    let m = synthetic(1.1, 1.0);
    let report = calibrate(&robot, &rig, &build, &m, &CalibrationSettings::default()).unwrap();
    assert!(report.ratio_only, "{report:?}");
    let set = report.uncertainty();
    let default = magplan::robust::Uncertainty::default();
    eprintln!("calibrated set: {}", serde_json::to_string(&set).unwrap());
    assert!(set.stiffness_rel < default.stiffness_rel / 3.0, "{set:?}");
    assert!(
        set.magnetization_rel < default.magnetization_rel / 3.0,
        "{set:?}"
    );
    assert_eq!(set.remanence_rel, default.remanence_rel);
    assert_eq!(set.magnet_position_mm, default.magnet_position_mm);
    set.validate().unwrap();
    // The ratio's corners span its two standard errors.
    let ratio_se = report.stiffness_factor_se.unwrap() / report.stiffness_factor;
    let corner = (1.0 + set.stiffness_rel) / (1.0 - set.magnetization_rel) - 1.0;
    assert!(
        (corner - 2.0 * ratio_se).abs() < 0.1 * 2.0 * ratio_se,
        "{corner} vs {ratio_se}"
    );
}

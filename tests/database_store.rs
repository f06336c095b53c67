//! A built database is deterministic, round-trips byte for byte, and refuses to be used
//! with another robot or model.

use magplan::database::{BuildSettings, Database, DatabaseError, Strategy, build, rig_json};
use magplan::field::FieldModel;
use magplan::rig::Rig;
use magplan::rod::{Robot, Stiffness};

fn small() -> BuildSettings {
    let mut s = BuildSettings::default();
    s.sweep.strategy = Strategy::Pm2;
    s.sweep.grid_mm = 10.0;
    s
}

#[test]
fn same_inputs_give_the_same_bytes_on_any_thread_count_and_round_trip() {
    let (robot, rig, settings) = (Robot::default(), Rig::default(), small());
    let in_pool = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| build(&robot, &rig, &settings, None).unwrap())
    };
    let one = in_pool(1);
    let two = in_pool(2);
    assert!(one.entries.len() > 100, "{}", one.entries.len());
    let bytes = one.to_bytes();
    assert_eq!(bytes, two.to_bytes());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("shapes.db");
    one.save(&path).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), bytes);
    let back = Database::load_for(
        &path,
        &robot.to_json_string(),
        &rig_json(&rig),
        &settings.model_settings(),
    )
    .unwrap();
    assert_eq!(back, one);
    assert_eq!(back.to_bytes(), bytes);
}

#[test]
fn another_robot_or_model_is_refused() {
    let (robot, rig) = (Robot::default(), Rig::default());
    let mut settings = small();
    settings.sweep.strategy = Strategy::Em;
    let db = build(&robot, &rig, &settings, None).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("em.db");
    db.save(&path).unwrap();

    let mut stiffer = robot.clone();
    stiffer.sections[1].stiffness = Stiffness::YoungsModulusKpa(300.0);
    let err = Database::load_for(
        &path,
        &stiffer.to_json_string(),
        &rig_json(&rig),
        &settings.model_settings(),
    )
    .unwrap_err();
    assert!(matches!(err, DatabaseError::RobotMismatch { .. }), "{err}");
    let text = err.to_string();
    assert!(
        text.contains("youngs_modulus_kPa") && text.contains("300"),
        "{text}"
    );
    assert!(text.contains("em.db"), "{text}");

    let dipole = BuildSettings {
        field_model: FieldModel::Dipole,
        ..settings.clone()
    };
    let err = Database::load_for(
        &path,
        &robot.to_json_string(),
        &rig_json(&rig),
        &dipole.model_settings(),
    )
    .unwrap_err();
    assert!(matches!(err, DatabaseError::ModelMismatch { .. }), "{err}");
    assert!(
        err.to_string()
            .contains("field_model: file has \"exact\", expected \"dipole\""),
        "{err}"
    );

    let mut finer = settings.clone();
    finer.solver.discretisation.max_element_length_m = 0.25e-3;
    let err = Database::load_for(
        &path,
        &robot.to_json_string(),
        &rig_json(&rig),
        &finer.model_settings(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("max_element_mm"), "{err}");
}

#[test]
fn another_rig_is_refused_but_moved_arms_are_not() {
    let (robot, rig) = (Robot::default(), Rig::default());
    let mut settings = small();
    settings.sweep.strategy = Strategy::Pm1;
    settings.sweep.grid_mm = 20.0;
    let db = build(&robot, &rig, &settings, None).unwrap();
    let path = std::path::Path::new("pm1.db");
    db.check_rig(path, &rig_json(&rig)).unwrap();
    let mut moved = rig.clone();
    moved.arms[0].base_mm[0] += 10.0;
    db.check_rig(path, &rig_json(&moved)).unwrap();
    let mut weaker = rig.clone();
    weaker.arms[0].magnet.remanence_t = 1.2;
    let err = db.check_rig(path, &rig_json(&weaker)).unwrap_err();
    assert!(matches!(err, DatabaseError::RigMismatch { .. }), "{err}");
    assert!(err.to_string().contains("remanence_T"), "{err}");
    let mut wider_gap = rig;
    wider_gap.min_magnet_gap_mm = 4.0;
    let err = db.check_rig(path, &rig_json(&wider_gap)).unwrap_err();
    assert!(err.to_string().contains("min_magnet_gap_mm"), "{err}");
}

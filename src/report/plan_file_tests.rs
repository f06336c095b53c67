//! Tests of `plan.json`'s model ([`super`]), and the example plan other report tests use.

use super::*;

/// A small plan with awkward numbers (used by the CSV tests too).
pub(crate) fn example() -> PlanFile {
    let sample = PlanSample {
        insertion_mm: 25.0,
        base_mm: [-35.1, 0.1 + 0.2],
        base_heading_deg: 1.0 / 3.0,
        free_length_mm: 25.0,
        centerline_mm: vec![[-35.1, 0.0], [-34.1, 0.01], [-33.1, 1e-17]],
        tip_angle_deg: 3.2,
        tda_deg: -1.1,
        shape_class: 1,
        min_wall_distance_mm: 2.71,
        converged: true,
        stable: true,
        off_route: false,
        wall_force_mn: Some(0.25),
        best_possible_min_wall_distance_mm: Some(2.9),
        best_possible_witness: Some(PlanWitness {
            magnets: vec![],
            em_field_mt: [0.1, 0.2, 0.0],
            centerline_mm: vec![[-35.1, 0.0], [-34.1, 0.0]],
        }),
        best_possible_from_robot: Some(PlanFromRobot {
            from_insertion_mm: Some(24.0),
            magnets: vec![],
            em_field_mt: [0.1, 0.2, 0.0],
            centerline_mm: vec![[-35.1, 0.0], [-34.1, 0.05]],
            min_wall_distance_mm: 2.8,
            feasible: true,
            transition: Some(PlanTransition {
                min_wall_distance_mm: 0.3,
                max_jump_mm: 1.5,
                min_gap_margin_mm: Some(-0.25),
                max_wall_force_mn: Some(0.01),
                min_magnet_lumen_clearance_mm: None,
                legs: vec![],
                insertion_held_at_mm: None,
            }),
        }),
        robust_min_wall_distance_mm: Some(1.25),
        robust_worst_case: Some(
            [
                ("stiffness_rel".to_string(), 0.15),
                ("em_x_mT".into(), -0.1),
            ]
            .into(),
        ),
        robust_jumped: true,
        robust_centerline_mm: Some(vec![[-35.1, 0.0], [-34.1, 0.4]]),
    };
    PlanFile {
        format: PLAN_FORMAT.into(),
        phantom: PlanPhantom {
            image: "phantoms/serpentine.png".into(),
            mm_per_px: 0.1,
            entry_mm: [-59.9, 0.0],
            target_mm: [59.9, 0.0],
            path_length_mm: 144.8,
        },
        robot: serde_json::json!({"sections": [{"length_mm": 25.0}]}),
        rig: serde_json::json!({"arms": [{"name": "arm1"}, {"name": "arm2"}]}),
        strategy: "hybrid".into(),
        steps: vec![
            PlanStep {
                index: 1,
                insertion_mm: [25.0, 33.0],
                magnets: vec![PlanMagnet {
                    arm: "arm2".into(),
                    center_mm: [10.0, -20.0, 0.0],
                    direction: [0.6, 0.8, 0.0],
                    diameter_mm: 3.5,
                    length_mm: 7.0,
                    remanence_t: 1.42,
                    magnet_lumen_clearance_mm: Some(9.5),
                }],
                em_field_mt: [2.0, 0.0, 0.0],
                samples: vec![sample.clone()],
                min_wall_distance_mm: 2.64,
                robust_min_wall_distance_mm: Some(1.25),
                transition: Some(PlanTransition {
                    min_wall_distance_mm: 2.5,
                    max_jump_mm: 0.12,
                    min_gap_margin_mm: Some(4.5),
                    max_wall_force_mn: Some(1.0 / 3.0),
                    min_magnet_lumen_clearance_mm: Some(1.25),
                    legs: vec![PlanLeg {
                        magnets: vec![],
                        em_field_mt: [0.0, 0.0, 0.0],
                        order: Some(vec!["arm2".into(), "electromagnet".into()]),
                        lift_mm: Some(15.0),
                    }],
                    insertion_held_at_mm: None,
                }),
            },
            PlanStep {
                index: 2,
                insertion_mm: [33.0, 40.0],
                magnets: vec![],
                em_field_mt: [0.0, 0.0, 0.0],
                samples: vec![sample],
                min_wall_distance_mm: 2.7,
                transition: None,
                robust_min_wall_distance_mm: Some(1.25),
            },
        ],
        summary: PlanSummary {
            steps: 2,
            mean_min_wall_distance_mm: 2.67,
            worst_min_wall_distance_mm: 2.64,
            ideal_mean_min_wall_distance_mm: 3.0,
            bound_mean_min_wall_distance_mm: Some(2.8),
            bound_worst_min_wall_distance_mm: Some(2.7),
            planning_time_s: 1.9,
            run_min_wall_distance_mm: Some(2.5),
            moves_touching: Some(1),
            settings: Some(PlanFileSettings {
                strategy: "hybrid".into(),
                objective: "nominal".into(),
                step_mean: "by-length".into(),
                beam: 1,
                thorough: false,
                max_steps: 20,
                continuous: false,
            }),
            robust_mean_min_wall_distance_mm: Some(1.25),
            robust_worst_min_wall_distance_mm: Some(1.25),
            uncertainty: Some(crate::robust::Uncertainty::default()),
            follow: None,
        },
    }
}

#[test]
fn contact_counts_touching_samples_those_clear_at_their_depth_alone_and_from_the_robot() {
    let mut plan = example();
    // The example's two samples touch (0.25 mN) at 2.71 mm; their bound is 2.9 mm.
    // Reached from the robot's state one depth earlier, the bound's condition holds it
    // at 2.8 mm.
    let c = plan.contact(0.05).expect("it touches");
    assert_eq!((c.samples, c.clear_alone, c.clear_from_robot), (2, 2, 2));
    assert_eq!((c.first_mm, c.last_mm, c.max_force_mn), (25.0, 25.0, 0.25));
    // A margin beyond the bound's lead counts none; a bound at the sample's own
    // distance is not clear.
    let c = plan.contact(0.1).expect("it touches");
    assert_eq!((c.clear_alone, c.clear_from_robot), (2, 0));
    assert_eq!(plan.contact(0.2).map(|c| c.clear_alone), Some(0));
    plan.steps[1].samples[0].best_possible_min_wall_distance_mm = Some(2.71);
    plan.steps[1].samples[0].wall_force_mn = Some(0.5);
    let c = plan.contact(0.05).expect("it touches");
    assert_eq!((c.clear_alone, c.max_force_mn), (1, 0.5));
    // Only a bound that holds the robot clear counts from the robot's state; a
    // reach that breaks a rig limit does not count.
    assert_eq!(c.clear_from_robot, 1);
    let from = plan.steps[0].samples[0].best_possible_from_robot.as_mut();
    from.unwrap().feasible = false;
    assert_eq!(plan.contact(0.05).map(|c| c.clear_from_robot), Some(0));
    for s in &mut plan.steps {
        s.samples[0].wall_force_mn = None;
    }
    assert_eq!(plan.contact(0.05), None);
}

#[test]
fn samples_not_converged_or_not_stable_are_listed_by_depth() {
    let mut plan = example();
    assert!(plan.unsound_samples_mm().is_empty());
    plan.steps[1].samples[0].stable = false;
    assert_eq!(plan.unsound_samples_mm(), vec![25.0]);
    plan.steps[0].samples[0].converged = false;
    assert_eq!(plan.unsound_samples_mm(), vec![25.0, 25.0]);
}

#[test]
fn the_run_minimum_covers_samples_and_moves_and_touching_moves_are_counted() {
    let mut plan = example();
    // Samples at 2.71 mm, the one move at 2.5 mm pressing on a wall (1/3 mN).
    assert_eq!(plan.run_min_wall_distance_mm(), 2.5);
    assert_eq!(plan.moves_touching(), 1);
    assert!(
        plan.robot_radius_mm().is_nan(),
        "the example robot gives no diameter"
    );
    let t = plan.steps[0].transition.as_mut().unwrap();
    t.max_wall_force_mn = Some(0.0);
    t.min_wall_distance_mm = 2.9;
    assert_eq!(
        (plan.run_min_wall_distance_mm(), plan.moves_touching()),
        (2.71, 0)
    );
    // A file without the force: the distance against the robot's radius decides.
    plan.robot = serde_json::json!({"sections": [{"diameter_mm": 0.6}]});
    assert_eq!(plan.robot_radius_mm(), 0.3);
    let t = plan.steps[0].transition.as_mut().unwrap();
    t.max_wall_force_mn = None;
    t.min_wall_distance_mm = 0.29;
    assert_eq!(
        (plan.run_min_wall_distance_mm(), plan.moves_touching()),
        (0.29, 1)
    );
    plan.steps[0]
        .transition
        .as_mut()
        .unwrap()
        .min_wall_distance_mm = 0.31;
    assert_eq!(plan.moves_touching(), 0);
}

#[test]
fn keep_out_violations_count_placements_and_moves_below_the_wall() {
    let mut plan = example();
    plan.rig = serde_json::json!({"wall_thickness_mm": 2.0});
    // The step's magnet at 9.5 mm, the move's closest at 1.25 mm.
    assert_eq!(plan.keep_out_violations(0.05), 1);
    assert_eq!(plan.keep_out_violations(0.8), 0);
    plan.steps[0].magnets[0].magnet_lumen_clearance_mm = Some(-0.4);
    assert_eq!(plan.keep_out_violations(0.05), 2);
    // Above the phantom (absent): no rule.
    plan.steps[0].magnets[0].magnet_lumen_clearance_mm = None;
    plan.steps[0]
        .transition
        .as_mut()
        .unwrap()
        .min_magnet_lumen_clearance_mm = None;
    assert_eq!(plan.keep_out_violations(0.05), 0);
    // Without the rig's thickness, the default 1.5 mm.
    plan.rig = serde_json::json!({});
    plan.steps[0].magnets[0].magnet_lumen_clearance_mm = Some(1.4);
    assert_eq!(plan.keep_out_violations(0.05), 1);
}

#[test]
fn round_trips_bit_for_bit() {
    let plan = example();
    let back = PlanFile::from_json(&plan.to_json(), "test").unwrap();
    assert_eq!(back, plan);
    assert_eq!(
        back.steps[0].samples[0].base_mm[1].to_bits(),
        (0.1f64 + 0.2).to_bits()
    );
}

#[test]
fn keys_are_the_specs() {
    let v: serde_json::Value = serde_json::from_str(&example().to_json()).unwrap();
    let keys = |v: &serde_json::Value| {
        let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
        k.sort();
        k
    };
    assert_eq!(
        keys(&v),
        [
            "format", "phantom", "rig", "robot", "steps", "strategy", "summary"
        ]
    );
    let step = &v["steps"][0];
    assert_eq!(
        keys(step),
        [
            "em_field_mT",
            "index",
            "insertion_mm",
            "magnets",
            "min_wall_distance_mm",
            "robust_min_wall_distance_mm",
            "samples",
            "transition"
        ]
    );
    assert_eq!(
        keys(&step["magnets"][0]),
        [
            "arm",
            "center_mm",
            "diameter_mm",
            "direction",
            "length_mm",
            "magnet_lumen_clearance_mm",
            "remanence_T"
        ]
    );
    assert_eq!(
        keys(&step["samples"][0]),
        [
            "base_heading_deg",
            "base_mm",
            "best_possible_from_robot",
            "best_possible_min_wall_distance_mm",
            "best_possible_witness",
            "centerline_mm",
            "converged",
            "free_length_mm",
            "insertion_mm",
            "min_wall_distance_mm",
            "robust_centerline_mm",
            "robust_jumped",
            "robust_min_wall_distance_mm",
            "robust_worst_case",
            "shape_class",
            "stable",
            "tda_deg",
            "tip_angle_deg",
            "wall_force_mN"
        ]
    );
    assert_eq!(
        keys(&step["transition"]),
        [
            "legs",
            "max_jump_mm",
            "max_wall_force_mN",
            "min_gap_margin_mm",
            "min_magnet_lumen_clearance_mm",
            "min_wall_distance_mm"
        ]
    );
    assert_eq!(
        keys(&step["transition"]["legs"][0]),
        ["em_field_mT", "lift_mm", "magnets", "order"]
    );
    assert_eq!(
        keys(&step["samples"][0]["best_possible_witness"]),
        ["centerline_mm", "em_field_mT", "magnets"]
    );
    assert_eq!(
        keys(&step["samples"][0]["best_possible_from_robot"]),
        [
            "centerline_mm",
            "em_field_mT",
            "feasible",
            "from_insertion_mm",
            "magnets",
            "min_wall_distance_mm",
            "transition"
        ]
    );
    assert_eq!(
        keys(&v["summary"]),
        [
            "bound_mean_min_wall_distance_mm",
            "bound_worst_min_wall_distance_mm",
            "ideal_mean_min_wall_distance_mm",
            "mean_min_wall_distance_mm",
            "moves_touching",
            "planning_time_s",
            "robust_mean_min_wall_distance_mm",
            "robust_worst_min_wall_distance_mm",
            "run_min_wall_distance_mm",
            "settings",
            "steps",
            "uncertainty",
            "worst_min_wall_distance_mm"
        ]
    );
    assert_eq!(
        keys(&v["summary"]["settings"]),
        [
            "beam",
            "max_steps",
            "objective",
            "step_mean",
            "strategy",
            "thorough"
        ]
    );
    assert_eq!(
        keys(&v["phantom"]),
        [
            "entry_mm",
            "image",
            "mm_per_px",
            "path_length_mm",
            "target_mm"
        ]
    );
    assert!(v["steps"][1]["transition"].is_null());
    // `off_route` is written only when true, and reads back.
    let mut off = example();
    off.steps[0].samples[0].off_route = true;
    let w: serde_json::Value = serde_json::from_str(&off.to_json()).unwrap();
    assert_eq!(w["steps"][0]["samples"][0]["off_route"], true);
    assert_eq!(PlanFile::from_json(&off.to_json(), "t").unwrap(), off);
}

#[test]
fn the_robust_keys_have_units_and_old_files_without_them_still_read() {
    let v: serde_json::Value = serde_json::from_str(&example().to_json()).unwrap();
    let case = &v["steps"][0]["samples"][0]["robust_worst_case"];
    assert_eq!(case["stiffness_rel"], 0.15);
    assert_eq!(case["em_x_mT"], -0.1);
    assert_eq!(v["summary"]["uncertainty"]["magnet_position_mm"], 0.2);
    // A plan written before the robust figures (or edited by hand without them).
    let mut old = v.clone();
    for step in old["steps"].as_array_mut().unwrap() {
        step.as_object_mut()
            .unwrap()
            .remove("robust_min_wall_distance_mm");
        for x in step["samples"].as_array_mut().unwrap() {
            let x = x.as_object_mut().unwrap();
            x.retain(|k, _| !k.starts_with("robust_"));
        }
    }
    let summary = old["summary"].as_object_mut().unwrap();
    summary.retain(|k, _| !k.starts_with("robust_") && k != "uncertainty" && k != "settings");
    let back = PlanFile::from_json(&old.to_string(), "old.json").unwrap();
    let sample = &back.steps[0].samples[0];
    assert_eq!(sample.robust_min_wall_distance_mm, None);
    assert_eq!(
        (sample.robust_worst_case.as_ref(), sample.robust_jumped),
        (None, false)
    );
    assert_eq!(back.steps[1].robust_min_wall_distance_mm, None);
    assert_eq!(back.summary.uncertainty, None);
    assert_eq!(back.summary.robust_mean_min_wall_distance_mm, None);
}

#[test]
fn another_format_is_refused_by_name() {
    let text = example().to_json().replace(PLAN_FORMAT, "magplan.plan/9");
    let err = PlanFile::from_json(&text, "old.json").unwrap_err();
    assert!(err.to_string().contains("old.json") && err.to_string().contains("plan/9"));
}

#[test]
fn writes_atomically_and_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("plan.json");
    example().write(&path).unwrap();
    assert_eq!(PlanFile::read(&path).unwrap(), example());
}

//! A frame whose Newton solve from the measured shape stalls short of the refit's tight
//! tolerance: `frame_equilibrium` still gives the frame's converged, stable equilibrium, on
//! the branch the measured shape is on, so one stalled frame does not abort a refit (and
//! with it `magplan follow`).
//!
//! The frame (`tests/data/follow_stalled_frame.json`) was captured from the closed-loop
//! example (`cargo run --release --example follow_run`) on the default serpentine, in a
//! room 12% off the nominal robot, at the refitted values where `follow` used to fail with
//! "the model cannot be evaluated at the starting parameters": the robot 1.9 mm from the
//! walls, the stalled solve within 0.05 µm of the equilibrium with a residual of
//! 6.7·10⁻⁹ rad against the refit's 10⁻⁹.

use magplan::database::scaled_robot;
use magplan::field::FieldModel;
use magplan::follow::RefitSettings;
use magplan::follow::refit::{RefitFrame, frame_equilibrium};
use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::plan::Condition;
use magplan::plan::condition::PlacedMagnet;
use magplan::plan::evaluate::Evaluator;
use magplan::rig::Rig;
use magplan::rod::Robot;
use nalgebra::{Point2, Point3, Vector2, Vector3};
use serde_json::Value;

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

#[test]
fn a_frame_whose_solve_stalls_in_round_off_is_solved_on_its_branch() {
    let root = env!("CARGO_MANIFEST_DIR");
    let text = std::fs::read_to_string(format!("{root}/tests/data/follow_stalled_frame.json"))
        .expect("the fixture");
    let d: Value = serde_json::from_str(&text).expect("JSON");
    let phantom = Phantom::load(
        std::path::Path::new(&format!("{root}/phantoms/serpentine.png")),
        &PhantomOverrides::default(),
    )
    .expect("the shipped serpentine");
    let rig = Rig::default();
    let robot = scaled_robot(
        &Robot::default(),
        d["stiffness_factor"].as_f64().unwrap(),
        d["magnetization_factor"].as_f64().unwrap(),
    );
    let solver = RefitSettings::default().solver;
    let b = numbers(&d["background_t"]);
    let background = Vector2::new(b[0], b[1]);
    let ev = Evaluator {
        walls: true,
        background: Vector3::new(b[0], b[1], 0.0),
        ..Evaluator::new(&robot, &rig, &phantom, solver, FieldModel::Exact)
    };
    let magnets = d["magnets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            let c = numbers(&m["center_m"]);
            PlacedMagnet {
                arm: m["arm"].as_u64().unwrap() as usize,
                center: Point3::new(c[0], c[1], c[2]),
                angle: m["angle_rad"].as_f64().unwrap(),
            }
        })
        .collect();
    let em = numbers(&d["em_t"]);
    let frame = RefitFrame {
        pose: ev.pose(d["insertion_m"].as_f64().unwrap()),
        condition: Condition {
            magnets,
            em: Vector2::new(em[0], em[1]),
        },
        measured: d["measured_m"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| {
                let p = numbers(p);
                Point2::new(p[0], p[1])
            })
            .collect(),
    };

    let eq = frame_equilibrium(&robot, &rig, &phantom, &frame, background, &solver);
    assert!(
        eq.converged && eq.stable && eq.residual_rad < solver.tolerance_rad,
        "converged {} stable {} residual {:e} rad (tolerance {:e})",
        eq.converged,
        eq.stable,
        eq.residual_rad,
        solver.tolerance_rad
    );
    // On the measured branch: the answer is an equilibrium near the measured shape (the
    // measurement's noise and the misfit of these early-fit values apart, 0.24 mm), not another
    // one across the 6 mm lumen.
    let off = frame
        .measured
        .iter()
        .map(|p| {
            eq.centerline
                .iter()
                .map(|q| (p - q).norm())
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max);
    eprintln!(
        "frame equilibrium: {} iterations, residual {:e} rad; measured shape within {:.3} mm",
        eq.iterations,
        eq.residual_rad,
        off * 1e3
    );
    assert!(
        off < 0.5e-3,
        "measured shape {:.3} mm from the equilibrium",
        off * 1e3
    );
}

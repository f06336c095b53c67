//! The rod solver against the uniform-field magnetic elastica solved independently by
//! shooting (tests/rod_support), its convergence order, the tip-magnet formula and the
//! antiparallel buckling load.

mod common;
mod rod_support;

use std::f64::consts::PI;

use magplan::field::UniformField;
use magplan::rod::{BasePose, Robot, RodProblem, SolverSettings, Start, seed, solve};
use nalgebra::{Point2, Vector3};
use rod_support::{elastica_tip_angle, fine as settings, section, uniform_rod};

const B: f64 = 0.01;

fn field_at(phi: f64) -> UniformField {
    UniformField::everywhere(Vector3::new(B * phi.cos(), B * phi.sin(), 0.0))
}

fn solve_uniform(robot: &Robot, phi: f64, elements: usize) -> magplan::rod::Equilibrium {
    let field = field_at(phi);
    let problem = RodProblem {
        robot,
        base: BasePose::new(Point2::new(0.01, -0.02), 0.0),
        field: &field,
        contact: None,
    };
    solve(&problem, &settings(elements), Start::Straight)
}

#[test]
fn tip_angles_match_the_shooting_reference_to_a_hundredth_of_a_degree() {
    for &q in &[0.3, 2.0, 8.0, 25.0] {
        for &phi_deg in &[30.0, 90.0, 135.0, 175.0] {
            let phi = f64::to_radians(phi_deg);
            let reference = elastica_tip_angle(q, phi);
            let eq = solve_uniform(&uniform_rod(q, B), phi, 300);
            assert!(eq.converged && eq.stable, "q={q} phi={phi_deg}: {eq:?}");
            let err = (eq.tip_angle_rad() - reference).to_degrees().abs();
            assert!(err < 0.01, "q={q} phi={phi_deg}: off by {err} deg");
        }
    }
}

#[test]
fn tip_angle_error_falls_at_second_order() {
    let (q, phi) = (6.0, 2.0);
    let reference = elastica_tip_angle(q, phi);
    let robot = uniform_rod(q, B);
    let errors: Vec<f64> = [20, 40, 80, 160]
        .iter()
        .map(|&n| (solve_uniform(&robot, phi, n).tip_angle_rad() - reference).abs())
        .collect();
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(
            (1.8..2.3).contains(&order),
            "errors {errors:?}, order {order}"
        );
    }
}

#[test]
fn straight_heading_and_base_position_do_not_matter_in_a_uniform_field() {
    // Rotating the base and the field together rotates the solution.
    let (q, phi) = (4.0, 1.0);
    let robot = uniform_rod(q, B);
    let base_angle = 2.5;
    let field = field_at(phi + base_angle);
    let problem = RodProblem {
        robot: &robot,
        base: BasePose::new(Point2::new(-0.03, 0.04), base_angle),
        field: &field,
        contact: None,
    };
    let eq = solve(&problem, &settings(100), Start::Straight);
    let plain = solve_uniform(&robot, phi, 100);
    assert!((eq.tip_angle_rad() - plain.tip_angle_rad()).abs() < 1e-9);
}

#[test]
fn strong_fields_up_to_q_1000_converge_to_stable_shapes() {
    for &q in &[100.0, 1000.0] {
        for &phi_deg in &[45.0, 120.0, 170.0, -90.0] {
            let phi = f64::to_radians(phi_deg);
            let eq = solve_uniform(&uniform_rod(q, B), phi, 200);
            assert!(eq.converged && eq.stable, "q={q} phi={phi_deg}: {eq:?}");
            // Eq. 16 solved by quadrature: an independent check of the same continuum.
            let closed = seed::closed_form_tip_angle(q, phi);
            let err = (eq.tip_angle_rad() - closed).to_degrees().abs();
            assert!(err < 0.05, "q={q} phi={phi_deg}: {err} deg from eq. 16");
        }
    }
}

#[test]
fn tip_magnet_bends_the_body_into_an_arc_with_kl_equal_qt_sin_phi_minus_kl() {
    // A soft body and a short rigid magnetic tip: the body carries a constant moment.
    let (l, ei, eps) = (0.02, 1e-9, 0.2e-3);
    for &(qt, phi_deg) in &[(0.5f64, 90.0f64), (3.0, 60.0), (20.0, 150.0)] {
        let phi = phi_deg.to_radians();
        // qt = m B L / EI with m = (A M) eps.
        let robot = Robot {
            sections: vec![
                section(l, ei, 0.0),
                section(eps, ei * 1e6, qt * ei / (B * l * eps)),
            ],
        };
        let eq = solve_uniform(&robot, phi, 100);
        assert!(eq.converged && eq.stable);
        // κL = qt sin(φ − κL) by bisection on (0, φ).
        let (mut lo, mut hi) = (0.0, phi);
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if mid < qt * (phi - mid).sin() {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let err = (eq.tip_angle_rad() - lo).to_degrees().abs();
        assert!(err < 0.01, "qt={qt}: off by {err} deg");
    }
}

#[test]
fn antiparallel_field_buckles_above_pi_squared_over_four() {
    let q_crit = PI * PI / 4.0;
    let no_escape = SolverSettings {
        escape_saddles: false,
        ..settings(100)
    };
    let field = field_at(PI);
    let base = BasePose::new(Point2::origin(), 0.0);
    let perturbed: Vec<f64> = (0..100).map(|j| 0.02 * (j as f64 + 0.5) / 100.0).collect();

    // Below: straight is stable, and a perturbed start comes back to it.
    let robot = uniform_rod(0.9 * q_crit, B);
    let problem = RodProblem {
        robot: &robot,
        base,
        field: &field,
        contact: None,
    };
    let eq = solve(&problem, &no_escape, Start::Straight);
    assert!(eq.converged && eq.stable && eq.tip_angle_rad() == 0.0);
    let back = solve(&problem, &no_escape, Start::Angles(&perturbed));
    assert!(back.converged && back.stable && back.tip_angle_rad().abs() < 1e-8);

    // Above: straight is an equilibrium but unstable; perturbed, the solver buckles.
    let q = 1.5 * q_crit;
    let robot = uniform_rod(q, B);
    let problem = RodProblem {
        robot: &robot,
        base,
        field: &field,
        contact: None,
    };
    let straight = solve(&problem, &no_escape, Start::Straight);
    assert!(straight.converged && !straight.stable && straight.tip_angle_rad() == 0.0);
    let buckled = solve(&problem, &no_escape, Start::Angles(&perturbed));
    assert!(buckled.converged && buckled.stable);
    assert!(buckled.energy_j < straight.energy_j);
    let reference = elastica_tip_angle(q, PI);
    assert!((buckled.tip_angle_rad() - reference).to_degrees().abs() < 0.05);
    // With saddle escape on (the default) the straight start buckles by itself.
    let escaped = solve(&problem, &settings(100), Start::Straight);
    assert!(escaped.converged && escaped.stable && escaped.saddle_escapes >= 1);
    assert!(
        (escaped.tip_angle_rad().abs() - buckled.tip_angle_rad()).abs() < 1e-6,
        "{} vs {} (reference {reference})",
        escaped.tip_angle_rad(),
        buckled.tip_angle_rad()
    );
}

#[test]
fn energy_never_increases_along_accepted_steps() {
    let eq = solve_uniform(&uniform_rod(300.0, B), 3.0, 100);
    assert!(eq.converged);
    assert!(eq.energy_history_j.len() > 3);
    // Non-increasing up to the energy sum's round-off (the solver's 1e-12 relative).
    for w in eq.energy_history_j.windows(2) {
        assert!(w[1] <= w[0] + 1e-12 * w[0].abs(), "energy rose: {:?}", w);
    }
    let (first, last) = (eq.energy_history_j[0], *eq.energy_history_j.last().unwrap());
    assert!(last < first);
}

#[test]
fn shape_reports_the_elastica_tip_angle_to_a_hundredth_of_a_degree_at_its_default() {
    // `magplan shape` as a user runs it (its default discretisation), on a uniform 25 mm
    // rod in a uniform 10 mT field at φ to the base tangent; the tip angle it reports,
    // measured on its centerline, against the shooting reference.
    let dir = common::Dir::new();
    let mut worst = (0.0f64, 0.0, 0.0);
    for &q in &[0.3, 2.0, 8.0, 25.0, 60.0] {
        let robot = dir.file(
            "robot.json",
            &serde_json::to_string(&uniform_rod(q, B)).unwrap(),
        );
        for &phi_deg in &[30.0f64, 90.0, 135.0, 175.0] {
            let phi = phi_deg.to_radians();
            let sources = dir.file(
                "sources.json",
                &format!(
                    r#"{{"magnets": [], "em_field_mT": [{}, {}, 0.0]}}"#,
                    B * 1e3 * phi.cos(),
                    B * 1e3 * phi.sin()
                ),
            );
            let out = std::process::Command::new(env!("CARGO_BIN_EXE_magplan"))
                .args(["shape", "--base", "10,-20,0", "--free-length", "25"])
                .arg("--sources")
                .arg(&sources)
                .arg("--robot")
                .arg(&robot)
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
            assert_eq!(v["converged"], true);
            assert_eq!(v["stable"], true);
            let got = v["tip_angle_deg"].as_f64().unwrap();
            let err = (got - elastica_tip_angle(q, phi).to_degrees()).abs();
            if err > worst.0 {
                worst = (err, q, phi_deg);
            }
        }
    }
    eprintln!(
        "worst tip-angle error {:.4} deg at q = {}, phi = {} deg",
        worst.0, worst.1, worst.2
    );
    assert!(worst.0 <= 0.01, "off by {worst:?}");
}

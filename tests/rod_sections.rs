//! Multi-section bodies against an independent piecewise shooting solution, warm starts,
//! continuation, and solves near permanent magnets.

mod rod_support;

use magplan::field::UniformField;
use magplan::rod::{BasePose, Equilibrium, Robot, RodProblem, SolverSettings, Start, solve};
use nalgebra::{Point2, Point3, Vector3};
use rod_support::{Dipole, Sum, fine, section};

/// Integrates θ' = μ/EI, μ' = −AM|B| sin(ψ − θ − α) section by section (RK4, 4000 steps
/// each) from θ(0) = 0, μ(0) = mu0 in a uniform field at angle psi; returns (θ(L), μ(L)).
fn shoot(robot: &Robot, b: f64, psi: f64, mu0: f64) -> (f64, f64) {
    let mut y = [0.0f64, mu0];
    for s in &robot.sections {
        let (ei, am, alpha) = (
            s.bending_stiffness_nm2(),
            s.moment_per_length_am(),
            s.magnetization_angle_rad(),
        );
        let f = |y: [f64; 2]| [y[1] / ei, -am * b * (psi - y[0] - alpha).sin()];
        let steps = 4000;
        let h = s.length_m() / steps as f64;
        for _ in 0..steps {
            let k1 = f(y);
            let k2 = f([y[0] + 0.5 * h * k1[0], y[1] + 0.5 * h * k1[1]]);
            let k3 = f([y[0] + 0.5 * h * k2[0], y[1] + 0.5 * h * k2[1]]);
            let k4 = f([y[0] + h * k3[0], y[1] + h * k3[1]]);
            for i in 0..2 {
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
    }
    (y[0], y[1])
}

#[test]
fn several_magnetised_sections_on_a_stiff_body_match_piecewise_shooting() {
    // A stiff unmagnetised body, then two magnetised sections of opposite polarity
    // (seed 002's multi-magnet bodies), in a uniform 10 mT field at 60°.
    let mut reversed = section(0.007, 0.5e-9, 4e-3);
    reversed.magnetization_angle_deg = 180.0;
    let robot = Robot {
        sections: vec![
            section(0.010, 2e-8, 0.0),
            section(0.008, 1e-9, 4e-3),
            reversed,
        ],
    };
    let (b, psi) = (0.01, 60f64.to_radians());
    let field = UniformField::everywhere(Vector3::new(b * psi.cos(), b * psi.sin(), 0.0));
    let problem = RodProblem {
        robot: &robot,
        base: BasePose::new(Point2::origin(), 0.0),
        field: &field,
        contact: None,
    };
    let eq = solve(&problem, &fine(500), Start::Straight);
    assert!(eq.converged && eq.stable);
    // Refine the base moment by secant on μ(L) = 0, from the solver's estimate.
    let h0 = 2.0 * eq.s_m[0];
    let mut m0 = 2e-8 * eq.theta[0] / (h0 / 2.0);
    let mut m1 = m0 * 1.01;
    let (mut r0, mut r1) = (shoot(&robot, b, psi, m0).1, shoot(&robot, b, psi, m1).1);
    for _ in 0..30 {
        if r1 == r0 {
            break;
        }
        let m2 = m1 - r1 * (m1 - m0) / (r1 - r0);
        (m0, r0, m1) = (m1, r1, m2);
        r1 = shoot(&robot, b, psi, m1).1;
    }
    let (tip, tip_moment) = shoot(&robot, b, psi, m1);
    assert!(tip_moment.abs() < 1e-6 * m1.abs());
    let err = (eq.tip_angle_rad() - tip).to_degrees().abs();
    assert!(
        err < 0.01,
        "tip {} vs shooting {tip}: {err} deg",
        eq.tip_angle_rad()
    );
}

/// Two N50 3.5 x 7 mm magnets as dipoles, out of the tip's reach (≥ 5 mm from any point
/// it can take), and a 5 mT electromagnet field.
fn rig_field(offset: f64) -> Sum {
    Sum(vec![
        Box::new(Dipole {
            at: Point3::new(0.012 + offset, 0.028, 0.0),
            m: Vector3::new(0.0, -0.076, 0.0),
        }),
        Box::new(Dipole {
            at: Point3::new(0.030, -0.018, 0.0),
            m: Vector3::new(0.076, 0.0, 0.0),
        }),
        Box::new(UniformField::everywhere(Vector3::new(0.0, 0.005, 0.0))),
    ])
}

fn tip_problem<'a>(robot: &'a Robot, field: &'a Sum) -> RodProblem<'a> {
    RodProblem {
        robot,
        base: BasePose::new(Point2::new(0.0, 0.0), 0.0),
        field,
        contact: None,
    }
}

#[test]
fn warm_start_follows_a_moving_magnet_in_few_iterations() {
    let robot = Robot::default().free_part(0.025).unwrap();
    let settings = SolverSettings::default();
    let field = rig_field(0.0);
    let mut prev: Equilibrium = solve(&tip_problem(&robot, &field), &settings, Start::Straight);
    assert!(prev.converged && prev.stable, "{prev:?}");
    for step in 1..=5 {
        let field = rig_field(0.0004 * step as f64);
        let problem = tip_problem(&robot, &field);
        let warm = solve(&problem, &settings, Start::Warm(&prev));
        let cold = solve(&problem, &settings, Start::Straight);
        assert!(warm.converged && warm.stable);
        assert!(
            warm.iterations <= 4,
            "warm start took {} iterations",
            warm.iterations
        );
        assert!(warm.iterations < cold.iterations);
        assert!((warm.tip_angle_rad() - cold.tip_angle_rad()).abs() < 2e-6); // 2 x tolerance
        prev = warm;
    }
}

#[test]
fn warm_start_carries_over_a_longer_free_part() {
    let settings = SolverSettings::default();
    let field = rig_field(0.0);
    let short = Robot::default().free_part(0.025).unwrap();
    let eq = solve(&tip_problem(&short, &field), &settings, Start::Straight);
    let long = Robot::default().free_part(0.027).unwrap();
    let problem = tip_problem(&long, &field);
    let warm = solve(&problem, &settings, Start::Warm(&eq));
    let cold = solve(&problem, &settings, Start::Straight);
    assert!(warm.converged && warm.stable && warm.theta.len() > eq.theta.len());
    assert!((warm.tip_angle_rad() - cold.tip_angle_rad()).abs() < 2e-6);
}

#[test]
fn continuation_rescues_a_solve_that_fails_directly() {
    // A strong field nearly opposite the tip: too few Newton iterations for a direct solve.
    let robot = Robot {
        sections: vec![section(0.025, 1e-9, 500.0 * 1e-9 / (0.01 * 0.025 * 0.025))],
    };
    let psi = 175f64.to_radians();
    let field = UniformField::everywhere(Vector3::new(0.01 * psi.cos(), 0.01 * psi.sin(), 0.0));
    let problem = RodProblem {
        robot: &robot,
        base: BasePose::new(Point2::origin(), 0.0),
        field: &field,
        contact: None,
    };
    let tight = SolverSettings {
        max_iterations: 6,
        ..SolverSettings::default()
    };
    let direct = solve(
        &problem,
        &SolverSettings {
            continuation: false,
            ..tight
        },
        Start::Straight,
    );
    assert!(
        !direct.converged,
        "the direct solve should need more than 6 iterations"
    );
    let eq = solve(&problem, &tight, Start::Straight);
    assert!(eq.converged && eq.stable && eq.load_steps > 0, "{eq:?}");
    let closed = magplan::rod::seed::closed_form_tip_angle(500.0, psi);
    assert!((eq.tip_angle_rad() - closed).to_degrees().abs() < 0.5);
}

#[test]
fn the_clamp_balances_magnetic_torques_and_the_moments_of_magnetic_forces() {
    // Statics of the whole free part about the base: clamp moment = Σ τ_i + (p_i − x0) × F_i.
    // The forces' share is checked to matter, so the balance shows they are in the model.
    use magplan::field::FieldSource;
    let robot = Robot::default().free_part(0.025).unwrap();
    let field = rig_field(0.0);
    let eq = solve(&tip_problem(&robot, &field), &fine(50), Start::Straight);
    assert!(eq.converged && eq.stable);
    let arc: f64 = eq.centerline.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    assert!((arc - 0.025).abs() < 1e-12, "inextensible");

    let tip = &robot.sections[0];
    let n = eq.theta.len();
    let h = 0.025 / n as f64;
    let (mut torques, mut force_moments) = (0.0, 0.0);
    for (j, th) in eq.theta.iter().enumerate() {
        let mid = eq.centerline[j] + 0.5 * h * nalgebra::Vector2::new(th.cos(), th.sin());
        let m = tip.moment_per_length_am() * h * Vector3::new(th.cos(), th.sin(), 0.0);
        let s = field.field_and_gradient(&Point3::new(mid.x, mid.y, 0.0));
        let r = Vector3::new(mid.x, mid.y, 0.0);
        torques += magplan::field::torque(&m, &s.b).z;
        force_moments += r.cross(&magplan::field::force(&m, &s.gradient)).z;
    }
    let ei = tip.bending_stiffness_nm2();
    let clamp = 2.0 * ei / h * eq.theta[0]; // the spring from the clamp to element 0
    assert!(
        force_moments.abs() > 0.01 * torques.abs(),
        "{force_moments} vs {torques}"
    );
    let total = torques + force_moments;
    assert!(
        (clamp - total).abs() < 1e-8 * total.abs(),
        "{clamp} vs {total}"
    );
}

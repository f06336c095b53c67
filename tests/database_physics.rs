//! Small sweeps give the shapes and TDA trends the physics predicts.

use magplan::database::{
    Actuation, BuildSettings, Entry, Family, MagnetPose, Rejection, Simulator, Strategy, build,
};
use magplan::rig::Rig;
use magplan::rod::Robot;

fn magnet(x: f64, y: f64, direction_deg: f64) -> MagnetPose {
    MagnetPose {
        position_mm: [x, y],
        direction_deg,
    }
}

fn solve(sim: &Simulator, family: Family, actuation: Actuation) -> Result<Entry, Rejection> {
    sim.step(family, &actuation, None).outcome
}

fn one(m: MagnetPose, em: [f64; 2]) -> Actuation {
    Actuation {
        magnets: vec![m],
        em_field_mt: em,
    }
}

#[test]
fn a_pull_magnet_bends_the_tip_toward_itself_and_a_push_magnet_away() {
    let (robot, rig, settings) = (Robot::default(), Rig::default(), BuildSettings::default());
    let sim = Simulator::new(&robot, &rig, &settings).unwrap();
    for (x, y) in [(15.0, -30.0), (25.0, -25.0), (30.0, -35.0)] {
        let pull = solve(
            &sim,
            Family::OneMagnetPull,
            one(magnet(x, y, -90.0), [0.0, 0.0]),
        )
        .unwrap();
        let push = solve(
            &sim,
            Family::OneMagnetPush,
            one(magnet(x, y, 90.0), [0.0, 0.0]),
        )
        .unwrap();
        let tip_y = |e: &Entry| e.centerline_mm.last().unwrap()[1];
        assert!(
            tip_y(&pull) < -0.1 && pull.tda_deg < 0.0,
            "pull at ({x},{y}): {pull:?}"
        );
        assert!(
            tip_y(&push) > 0.1 && push.tda_deg > 0.0,
            "push at ({x},{y}): {push:?}"
        );
    }
    // Farther away (in the far field) the pull bends less.
    let tda = |y| {
        solve(
            &sim,
            Family::OneMagnetPull,
            one(magnet(25.0, y, -90.0), [0.0, 0.0]),
        )
        .unwrap()
        .tda_deg
    };
    let (near, mid, far) = (tda(-40.0), tda(-55.0), tda(-70.0));
    assert!(near < mid && mid < far && far < 0.0, "{near} {mid} {far}");
    // Too close to the robot: kept out by the rig's 3 mm gap.
    let close = solve(
        &sim,
        Family::OneMagnetPull,
        one(magnet(10.0, -5.0, -90.0), [0.0, 0.0]),
    );
    assert_eq!(close, Err(Rejection::Gap));
}

#[test]
fn an_electromagnet_field_along_the_robot_straightens_it() {
    let (robot, rig, settings) = (Robot::default(), Rig::default(), BuildSettings::default());
    let sim = Simulator::new(&robot, &rig, &settings).unwrap();
    let tdas: Vec<f64> = [0.0, 1.0, 3.0, 6.0, 12.0]
        .iter()
        .map(|&b| {
            solve(
                &sim,
                Family::HybridEm0,
                one(magnet(25.0, -25.0, -90.0), [b, 0.0]),
            )
            .unwrap()
            .tda_deg
            .abs()
        })
        .collect();
    assert!(tdas.windows(2).all(|w| w[1] < w[0]), "{tdas:?}");
    assert!(tdas[4] < 0.35 * tdas[0], "{tdas:?}");
}

/// Independent reference: the uniform-field elastica θ'' = −q/L² sin(φ − θ), θ(0) = 0,
/// θ'(L) = 0, by shooting on θ(L) with RK4 (seed eq. 13-16).
fn elastica_tip_angle(q: f64, phi: f64) -> f64 {
    let end_moment = |theta_tip: f64| {
        // Integrate from the tip (θ = θ_tip, θ' = 0) back to the base, return θ(0).
        let n = 4000;
        let h = 1.0 / n as f64;
        let (mut t, mut w) = (theta_tip, 0.0);
        let f = |t: f64| q * (phi - t).sin();
        for _ in 0..n {
            // Backward in s: dθ/ds = w, dw/ds = −q sin(φ − θ); step −h.
            let k1 = (w, -f(t));
            let k2 = (w - 0.5 * h * k1.1, -f(t - 0.5 * h * k1.0));
            let k3 = (w - 0.5 * h * k2.1, -f(t - 0.5 * h * k2.0));
            let k4 = (w - h * k3.1, -f(t - h * k3.0));
            t -= h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
            w -= h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        }
        t
    };
    let (mut lo, mut hi) = (0.0, phi);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if end_moment(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn more_field_bends_more_but_sub_linearly_as_the_elastica_says() {
    let (robot, rig) = (Robot::default(), Rig::default());
    let mut settings = BuildSettings::default();
    // The solver's fine default (0.5 mm) for a 0.05° comparison; sweeps use 1 mm.
    settings.solver.discretisation = magplan::rod::Discretisation::default();
    let sim = Simulator::new(&robot, &rig, &settings).unwrap();
    let tip = robot.free_part(0.025).unwrap();
    let s = &tip.sections[0];
    let q_per_tesla =
        s.magnetization_a_per_m() * s.area_m2() * 0.025f64.powi(2) / s.bending_stiffness_nm2();
    let mut last = 0.0;
    let mut previous_b = 0.0;
    for b_mt in [1.0, 2.0, 4.0, 8.0, 16.0] {
        let e = solve(
            &sim,
            Family::EmOnly,
            Actuation {
                magnets: vec![],
                em_field_mt: [0.0, b_mt],
            },
        )
        .unwrap();
        let reference = elastica_tip_angle(q_per_tesla * b_mt * 1e-3, std::f64::consts::FRAC_PI_2);
        assert!(
            (e.tip_angle_deg - reference.to_degrees()).abs() < 0.05,
            "{b_mt} mT: {} vs {}",
            e.tip_angle_deg,
            reference.to_degrees()
        );
        assert!(e.tda_deg > last, "{b_mt} mT");
        if previous_b > 0.0 {
            // Doubling the field less than doubles the bending (seed 001, Table 2).
            assert!(e.tda_deg < 2.0 * last, "{b_mt} mT: {} vs {last}", e.tda_deg);
        }
        last = e.tda_deg;
        previous_b = b_mt;
    }
}

#[test]
fn a_small_sweep_reaches_bent_classes_and_mirrors_exactly() {
    let (robot, rig) = (Robot::default(), Rig::default());
    let mut settings = BuildSettings::default();
    settings.sweep.strategy = Strategy::Pm1;
    settings.sweep.grid_mm = 10.0;
    let db = build(&robot, &rig, &settings, None).unwrap();
    let info = db.info();
    let pull = info
        .families
        .iter()
        .find(|f| f.family == Family::OneMagnetPull)
        .unwrap();
    assert!(
        pull.simulated > 10 && pull.mirrored == pull.simulated,
        "{pull:?}"
    );
    assert!(pull.rejected.gap > 0, "{pull:?}");
    assert!(pull.classes.len() >= 2, "{pull:?}");
    assert!(pull.classes.iter().any(|c| *c != 1), "{pull:?}");
    // A mirror entry equals the direct solve of the mirrored condition.
    let sim = Simulator::new(&robot, &rig, &settings).unwrap();
    let mirrored = db
        .entries
        .iter()
        .find(|e| e.provenance == magplan::database::Provenance::SimulatedMirror)
        .unwrap();
    let direct = solve(&sim, mirrored.family, mirrored.actuation.clone()).unwrap();
    assert_eq!(direct.class, mirrored.class);
    assert!(
        (direct.tda_deg - mirrored.tda_deg).abs() < 1e-6,
        "{direct:?} vs {mirrored:?}"
    );
    for (p, q) in direct.centerline_mm.iter().zip(&mirrored.centerline_mm) {
        assert!((p[0] - q[0]).abs() < 1e-4 && (p[1] - q[1]).abs() < 1e-4);
    }
}

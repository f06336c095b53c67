//! The walls' reaction ([`Contact`]) against Euler–Bernoulli beam theory: a cantilever bent
//! by a small uniform field perpendicular to it, its tip stopped by a flat wall.
//!
//! A distributed moment q (N, = m_l·B) alone deflects the tip by q L³ / (3 EI). Stopped at
//! δ below that, the tip carries a reaction F with M(s) = (q − F)(L − s) ≥ 0, so the beam
//! touches at the tip only and δ = (q − F) L³ / (3 EI): F = q − 3 EI δ / L³.

use magplan::field::UniformField;
use magplan::rod::{
    BasePose, Contact, Discretisation, Robot, RodProblem, SolverSettings, Start, Walls, solve,
};
use nalgebra::{Point2, Vector3};

/// Solid above y = `at`.
struct Ceiling {
    at: f64,
}

impl Walls for Ceiling {
    fn wall_distance(&self, p: &Point2<f64>) -> f64 {
        self.at - p.y
    }
}

const L: f64 = 0.025;
const RADIUS: f64 = 0.3e-3;

fn settings() -> SolverSettings {
    SolverSettings {
        discretisation: Discretisation {
            max_element_length_m: 0.25e-3,
            min_elements: 4,
        },
        tolerance_rad: 1e-10,
        ..SolverSettings::default()
    }
}

/// The tip's deflection and the wall's reaction on it, for a free deflection of `free_m`
/// and the wall's centerline stop at `stop_m`.
fn stopped(free_m: f64, stop_m: f64, stiffness: f64) -> (f64, f64, bool) {
    let tip = Robot::default().free_part(L).unwrap();
    let s = &tip.sections[0];
    let (ei, ml) = (s.bending_stiffness_nm2(), s.moment_per_length_am());
    let q = 3.0 * ei * free_m / L.powi(3);
    let field = UniformField::everywhere(Vector3::new(0.0, q / ml, 0.0));
    let walls = Ceiling {
        at: stop_m + RADIUS,
    };
    let contact = Contact {
        walls: &walls,
        radius_m: RADIUS,
        stiffness_n_per_m2: stiffness,
    };
    let problem = RodProblem {
        robot: &tip,
        base: BasePose::new(Point2::origin(), 0.0),
        field: &field,
        contact: Some(contact),
    };
    let eq = solve(&problem, &settings(), Start::Straight);
    let y = eq.tip().y;
    // The tip node stands for half an element.
    let h = L / eq.theta.len() as f64;
    let reaction = stiffness * 0.5 * h * (RADIUS - walls.wall_distance(&eq.tip())).max(0.0);
    (y, reaction, eq.converged && eq.stable)
}

#[test]
fn a_stopped_cantilever_carries_the_beam_theory_tip_reaction() {
    let tip = Robot::default().free_part(L).unwrap();
    let ei = tip.sections[0].bending_stiffness_nm2();
    for (free, stop) in [(1.0e-3, 0.5e-3), (0.6e-3, 0.2e-3), (0.4e-3, 0.35e-3)] {
        let q = 3.0 * ei * free / L.powi(3);
        let expect = q - 3.0 * ei * stop / L.powi(3);
        let (y, reaction, ok) = stopped(free, stop, 1e6);
        assert!(ok, "free {free} stop {stop}: not a stable equilibrium");
        // Stopped within the penetration the stiffness allows (F / k_tip ≈ 0.4 µm here).
        assert!((y - stop).abs() < 2e-6, "tip at {y} m, wall stop {stop} m");
        let err = (reaction - expect).abs() / expect;
        // Small deflection: beam theory's own error is O(slope²) ≈ 1e-3.
        assert!(
            err < 0.01,
            "free {free} stop {stop}: reaction {reaction} N vs {expect} N ({err:.2e})"
        );
    }
}

#[test]
fn the_penetration_falls_as_one_over_the_stiffness_and_a_free_rod_is_untouched() {
    let (y1, f1, _) = stopped(1.0e-3, 0.5e-3, 1e5);
    let (y2, f2, _) = stopped(1.0e-3, 0.5e-3, 1e6);
    let (p1, p2) = (y1 - 0.5e-3, y2 - 0.5e-3);
    assert!(p1 > 0.0 && p2 > 0.0);
    assert!((p1 / p2 - 10.0).abs() < 0.2, "penetration {p1} -> {p2}");
    assert!((f1 - f2).abs() < 0.01 * f2);
    // A wall beyond the free deflection does nothing.
    let (y, f, ok) = stopped(0.3e-3, 0.5e-3, 1e6);
    assert!(ok && f == 0.0);
    assert!((y - 0.3e-3).abs() < 3e-6, "free tip at {y}");
}

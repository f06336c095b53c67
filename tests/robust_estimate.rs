//! The first-order robust clearance (`magplan::robust`) against re-solved perturbed
//! equilibria, which share no code path with the estimate: each perturbed model is built
//! here (its robot scaled, its magnet moved, its uniform field shifted) and solved from
//! the nominal equilibrium by the ordinary Newton solver, tightly.
//!
//! - dθ/dp by the implicit function theorem against central differences of re-solved
//!   equilibria, for every parameter kind;
//! - the first-order worst-case clearance of a 1% set against the clearance re-solved at
//!   the worst case it names (within 0.05 mm, the bar, and 10% of the drop);
//! - next to a fold (a tip in a near-antiparallel uniform field, on the branch that
//!   disappears when the field tilts), the margin flags the sample and the continuation
//!   reports the jump; away from it, neither.

use magplan::database::scaled_robot;
use magplan::field::{CylinderMagnet, FieldModel, Sources, UniformField};
use magplan::robust::{
    EstimateSettings, Parameter, ResolveSettings, SampleModel, Sensitivity, Uncertainty, estimate,
    resolve,
};
use magplan::rod::{
    BasePose, DiscreteRod, Discretisation, Equilibrium, Robot, RodProblem, SolverSettings, Start,
    Walls, solve,
};
use nalgebra::{Point2, Point3, Vector3};

/// A straight channel along x between y = `low` and y = `high` (m).
struct Channel {
    low: f64,
    high: f64,
}

impl Walls for Channel {
    fn wall_distance(&self, p: &Point2<f64>) -> f64 {
        (p.y - self.low).min(self.high - p.y)
    }
}

const TIP_M: f64 = 0.025;

fn solver() -> SolverSettings {
    SolverSettings {
        discretisation: Discretisation {
            max_element_length_m: 0.5e-3,
            min_elements: 8,
        },
        tolerance_rad: 1e-11,
        ..SolverSettings::default()
    }
}

fn tip() -> Robot {
    Robot::default().free_part(TIP_M).unwrap()
}

fn base() -> BasePose {
    BasePose::new(Point2::origin(), 0.0)
}

/// The magnet of the smooth case: 45 mm below the route, its field along +y there.
fn magnet(offset_x: f64, offset_y: f64, turn: f64, remanence: f64) -> CylinderMagnet {
    let (s, c) = turn.sin_cos();
    CylinderMagnet::new(
        Point3::new(0.012 + offset_x, -0.045 + offset_y, 0.0),
        Vector3::new(-s, c, 0.0),
        3.5e-3,
        7e-3,
        1.42 * remanence,
    )
    .unwrap()
}

fn uniform(b: Vector3<f64>) -> UniformField {
    UniformField::everywhere(b)
}

/// The smooth case's nominal field (without the background) and its background.
const EM_T: [f64; 3] = [0.0, 0.04e-3, 0.0];
const BACKGROUND_T: [f64; 3] = [0.01e-3, 0.0, 0.0];

/// The smooth case's field built by hand, every parameter's delta applied here.
#[derive(Default, Clone, Copy)]
struct Perturbation {
    stiffness: f64,
    magnetization: f64,
    remanence: f64,
    x: f64,
    y: f64,
    turn: f64,
    em: [f64; 2],
    background: [f64; 2],
}

impl Perturbation {
    fn of(p: Parameter, d: f64) -> Self {
        let mut out = Self::default();
        out.add(p, d);
        out
    }

    fn add(&mut self, p: Parameter, d: f64) {
        match p {
            Parameter::Stiffness => self.stiffness += d,
            Parameter::Magnetization => self.magnetization += d,
            Parameter::Remanence(_) => self.remanence += d,
            Parameter::MagnetX(_) => self.x += d,
            Parameter::MagnetY(_) => self.y += d,
            Parameter::MagnetAngle(_) => self.turn += d,
            Parameter::ElectromagnetX => self.em[0] += d,
            Parameter::ElectromagnetY => self.em[1] += d,
            Parameter::BackgroundX => self.background[0] += d,
            Parameter::BackgroundY => self.background[1] += d,
        }
    }

    /// The re-solved equilibrium of the smooth case under this perturbation, followed from
    /// `from` (no walls).
    fn solve(&self, from: &Equilibrium) -> Equilibrium {
        let robot = scaled_robot(&tip(), 1.0 + self.stiffness, 1.0 + self.magnetization);
        let b = Vector3::new(
            EM_T[0] + BACKGROUND_T[0] + self.em[0] + self.background[0],
            EM_T[1] + BACKGROUND_T[1] + self.em[1] + self.background[1],
            0.0,
        );
        let m = magnet(self.x, self.y, self.turn, 1.0 + self.remanence);
        let field = Sources::new(vec![m], uniform(b), FieldModel::Exact);
        let problem = RodProblem {
            robot: &robot,
            base: base(),
            field: &field,
            contact: None,
        };
        let eq = solve(&problem, &solver(), Start::Warm(from));
        assert!(eq.converged && eq.stable, "re-solve failed");
        eq
    }
}

/// The smooth case: the tip bent about 0.3 rad toward +y by a far magnet and a weak
/// electromagnet field, in a channel whose upper wall is nearest its tip.
struct Smooth {
    robot: Robot,
    sources: Sources,
    walls: Channel,
    nominal: Equilibrium,
}

impl Smooth {
    fn new() -> Self {
        let robot = tip();
        let sources = Sources::new(
            vec![magnet(0.0, 0.0, 0.0, 1.0)],
            uniform(Vector3::from(EM_T)),
            FieldModel::Exact,
        );
        let nominal = Perturbation::default().solve(&straight());
        Self {
            robot,
            sources,
            walls: Channel {
                low: -0.012,
                high: nominal.tip().y + 2.5e-3,
            },
            nominal,
        }
    }

    fn model(&self) -> SampleModel<'_> {
        SampleModel {
            robot: &self.robot,
            base: base(),
            sources: &self.sources,
            background: Vector3::from(BACKGROUND_T),
            contact: None,
            solver: solver(),
        }
    }

    fn clearance(&self, eq: &Equilibrium) -> f64 {
        eq.centerline
            .iter()
            .map(|p| self.walls.wall_distance(p))
            .fold(f64::INFINITY, f64::min)
    }
}

/// A straight rod to warm-start the first solve from.
fn straight() -> Equilibrium {
    let robot = tip();
    let field = uniform(Vector3::zeros());
    let problem = RodProblem {
        robot: &robot,
        base: base(),
        field: &field,
        contact: None,
    };
    solve(&problem, &solver(), Start::Straight)
}

/// Central-difference step of each parameter kind.
fn step(p: Parameter) -> f64 {
    match p {
        Parameter::Stiffness | Parameter::Magnetization | Parameter::Remanence(_) => 1e-4,
        Parameter::MagnetX(_) | Parameter::MagnetY(_) => 1e-6,
        Parameter::MagnetAngle(_) => 1e-4,
        _ => 1e-8,
    }
}

#[test]
fn sensitivities_match_central_differences_of_re_solved_equilibria() {
    let case = Smooth::new();
    let model = case.model();
    let tip_angle = case.nominal.tip_angle_rad();
    assert!(
        (0.1..0.8).contains(&tip_angle),
        "the case should bend moderately, tip angle {tip_angle} rad"
    );
    let parameters = model.parameters();
    let sens = Sensitivity::compute(&model, &case.nominal, &parameters).unwrap();
    for (i, &p) in parameters.iter().enumerate() {
        let h = step(p);
        let plus = Perturbation::of(p, h).solve(&case.nominal);
        let minus = Perturbation::of(p, -h).solve(&case.nominal);
        let column: Vec<f64> = (0..plus.theta.len())
            .map(|j| (plus.theta[j] - minus.theta[j]) / (2.0 * h))
            .collect();
        let scale = column.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let err = (0..column.len())
            .map(|j| (sens.dtheta[(j, i)] - column[j]).abs())
            .fold(0.0, f64::max);
        println!("{p}: |dθ/dp| {scale:.4e}, error {err:.3e}");
        assert!(scale > 0.0, "{p}: no response");
        assert!(
            err <= 2e-3 * scale,
            "{p}: dθ/dp off by {err:e} of {scale:e}"
        );
    }
}

#[test]
fn first_order_clearance_matches_the_re_solved_worst_case_for_one_percent() {
    let case = Smooth::new();
    let model = case.model();
    // The default set scaled so that stiffness and magnetisation are ±1%.
    let set = Uncertainty::default().scaled(1.0 / 15.0);
    let est = estimate(
        &model,
        &case.nominal,
        &case.walls,
        &set,
        &EstimateSettings::default(),
    )
    .unwrap();
    assert!(!est.fold.near_fold, "a smooth case: {:?}", est.fold);
    let mut shifted = Perturbation::default();
    for &(p, d) in &est.worst_case {
        shifted.add(p, d);
    }
    let truth = case.clearance(&shifted.solve(&case.nominal));
    let nominal = case.clearance(&case.nominal);
    let drop = nominal - truth;
    let err = (est.robust_clearance_m - truth).abs();
    println!(
        "nominal {:.4} mm, first-order {:.4} mm, re-solved {:.4} mm",
        nominal * 1e3,
        est.robust_clearance_m * 1e3,
        truth * 1e3
    );
    assert!((est.nominal_clearance_m - nominal).abs() < 1e-12);
    assert!(drop > 20e-6, "the 1% set should move the tip: {drop:e} m");
    assert!(err < 0.05e-3, "first-order off by {err:e} m");
    assert!(err < 0.1 * drop, "first-order off by {err:e} m of {drop:e}");
    // The module's own re-solve (continuation) agrees with the independent one.
    let again = resolve(
        &model,
        &case.nominal,
        &est.worst_case,
        &case.walls,
        &ResolveSettings::default(),
    )
    .unwrap();
    assert!(again.is_sound() && !again.jumped);
    assert!((again.clearance_m - truth).abs() < 1e-6);
}

/// The fold case: a tip in a uniform field of `b` T nearly antiparallel to its clamp, above
/// the buckling load, bent toward −y; a field component along +y tilts it toward the
/// other side, where the branch ends.
struct Fold {
    robot: Robot,
    b: f64,
}

impl Fold {
    fn new() -> Self {
        let robot = tip();
        let s = &robot.sections[0];
        // Buckling of a clamped-free magnetic rod in an antiparallel field:
        // m_l B L² / EI = (π/2)².
        let critical = (std::f64::consts::FRAC_PI_2 / TIP_M).powi(2) * s.bending_stiffness_nm2()
            / s.moment_per_length_am();
        Self {
            robot,
            b: 1.5 * critical,
        }
    }

    fn sources(&self, by: f64) -> Sources {
        Sources::new(
            Vec::new(),
            uniform(Vector3::new(-self.b, by, 0.0)),
            FieldModel::Exact,
        )
    }

    fn solve(&self, by: f64, start: Start) -> Equilibrium {
        let field = self.sources(by);
        let problem = RodProblem {
            robot: &self.robot,
            base: base(),
            field: &field,
            contact: None,
        };
        solve(&problem, &solver(), start)
    }
}

#[test]
fn the_fold_margin_flags_a_sample_next_to_a_fold_and_the_re_solve_jumps() {
    let fold = Fold::new();
    let walls = Channel {
        low: -0.03,
        high: 0.012,
    };
    // Onto the lower branch from a shape bent toward −y, then along it as B_y grows until
    // the robot jumps (its tip crosses to +y): the fold, found by re-solving alone.
    let n = DiscreteRod::new(&fold.robot, &solver().discretisation).elements();
    let bent: Vec<f64> = (0..n).map(|j| -1.5 * (j as f64 + 1.0) / n as f64).collect();
    let mut eq = fold.solve(0.0, Start::Angles(&bent));
    assert!(
        eq.converged && eq.stable && eq.tip().y < -2e-3,
        "lower branch"
    );
    let db = fold.b * 2e-3;
    let mut by = 0.0;
    let fold_by = loop {
        let next = fold.solve(by + db, Start::Warm(&eq));
        assert!(next.converged && next.stable);
        if next.tip().y > 0.0 {
            break by + db;
        }
        by += db;
        eq = next;
        assert!(by < fold.b, "no fold found");
    };
    println!(
        "fold at B_y = {:.4} mT of B = {:.4} mT",
        fold_by * 1e3,
        fold.b * 1e3
    );
    let case = |by: f64, radius: f64| {
        let sources = fold.sources(0.0);
        let nominal = fold.solve(by, Start::Warm(&eq));
        assert!(nominal.tip().y < 0.0, "still on the lower branch");
        let set = Uncertainty {
            background_uncertainty_mt: radius * 1e3,
            ..Uncertainty::none()
        };
        let model = SampleModel {
            robot: &fold.robot,
            base: base(),
            sources: &sources,
            background: Vector3::new(0.0, by, 0.0),
            contact: None,
            solver: solver(),
        };
        let est = estimate(&model, &nominal, &walls, &set, &EstimateSettings::default()).unwrap();
        // Where the set reaches past the fold, the re-solve toward it must jump.
        let toward = [(Parameter::BackgroundY, radius)];
        let r = resolve(
            &model,
            &nominal,
            &toward,
            &walls,
            &ResolveSettings::default(),
        )
        .unwrap();
        (est, r)
    };
    // Just short of the fold, with a set that reaches 10% of the fold's B_y past it.
    let (near, jump) = case(fold_by - 2.0 * db, 0.1 * fold_by + 2.0 * db);
    println!(
        "near: {:?}; jumped {} at {:?}",
        near.fold, jump.jumped, jump.jump_at
    );
    assert!(near.fold.near_fold, "next to the fold: {:?}", near.fold);
    assert!(jump.jumped && jump.is_sound());
    assert!(jump.eq.tip().y > 0.0, "it lands on the upper branch");
    // Far from it, with a set a tenth of the distance to the fold.
    let (far, stay) = case(0.3 * fold_by, 0.07 * fold_by);
    println!("far: {:?}", far.fold);
    assert!(!far.fold.near_fold, "far from the fold: {:?}", far.fold);
    assert!(!stay.jumped && stay.is_sound());
}

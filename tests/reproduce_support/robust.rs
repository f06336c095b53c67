//! plan.json's robust figures (SPEC §8) re-solved from plan.json alone, by a path that
//! shares no code with the planner's (`magplan::robust`): each reported worst case is
//! applied to the robot, magnets and fields as plan.json writes them (the robot's JSON
//! sections scaled, the magnets moved, turned and re-magnetised in their file form, the
//! field errors added as uniform fields), solved with the walls pushing back, and followed
//! as the robot would meet it: at the step's first sample from the nominal shape by
//! continuation in the parameters (equal fractions of the case), then from sample to sample
//! along the insertion, each solve warm-started one depth earlier.
//!
//! Tolerance 0.05 mm, as for the nominal figures: both paths converge the same equilibrium
//! to the solver's tolerance (residual 1e-6 rad, micrometres of shape) and the walls' penalty
//! contact spreads the distance at a wall by about 3 µm; a path that lands on another branch
//! (the other side of a fold) is off by millimetres, far outside it.

use std::collections::BTreeMap;

use magplan::field::Sources;
use magplan::phantom::Phantom;
use magplan::report::{PlanFile, PlanMagnet, PlanSample, PlanStep};
use magplan::rod::{
    BasePose, Contact, DEFAULT_CONTACT_STIFFNESS_N_PER_M2, Equilibrium, Robot, RodProblem,
    SolverSettings, Start, solve,
};
use nalgebra::{Point2, Vector3};

/// How a test builds the exact field of a step's magnets and electromagnet from plan.json.
pub type FieldOf<'a> = &'a dyn Fn(&[PlanMagnet], [f64; 3]) -> Sources;

/// Equal fractions of a case in the continuation from nominal at a step's first sample.
const RAMP: usize = 16;

/// Agreement asked of a re-solved robust distance or shape, mm (see the module doc).
const TOLERANCE_MM: f64 = 0.05;

/// A worst case as plan.json gives it: delta per named parameter.
type Case = BTreeMap<String, f64>;

/// Re-solves every robust figure of `file`; returns how many sample figures were checked.
pub fn check_robust(file: &PlanFile, phantom: &Phantom, field: FieldOf) -> usize {
    let set = file
        .summary
        .uncertainty
        .as_ref()
        .expect("the set the figures are over");
    let known = Vector3::from(set.background_field_mt) * 1e-3;
    let mut checked = 0;
    for step in &file.steps {
        let min = step
            .samples
            .iter()
            .filter_map(|s| s.robust_min_wall_distance_mm)
            .reduce(f64::min);
        assert_eq!(min, step.robust_min_wall_distance_mm, "step {}", step.index);
        let mut cases: Vec<&Case> = Vec::new();
        for c in step
            .samples
            .iter()
            .filter_map(|s| s.robust_worst_case.as_ref())
        {
            if !cases.contains(&c) {
                cases.push(c);
            }
        }
        for case in cases {
            let reached = follow(file, step, case, known, phantom, field);
            for (s, eq) in step.samples.iter().zip(&reached) {
                if s.robust_worst_case.as_ref() != Some(case) {
                    continue;
                }
                let what = format!("step {} at {} mm", step.index, s.insertion_mm);
                let eq = eq
                    .as_ref()
                    .unwrap_or_else(|| panic!("{what}: case not followed"));
                compare(file, step, s, case, known, eq, phantom, field, &what);
                checked += 1;
            }
        }
    }
    let per_step: Vec<f64> = file
        .steps
        .iter()
        .filter_map(|s| s.robust_min_wall_distance_mm)
        .collect();
    let sm = &file.summary;
    let mean = per_step.iter().sum::<f64>() / per_step.len() as f64;
    assert!((mean - sm.robust_mean_min_wall_distance_mm.unwrap()).abs() < 1e-9);
    let worst = per_step.iter().copied().reduce(f64::min);
    assert_eq!(worst, sm.robust_worst_min_wall_distance_mm);
    checked
}

/// The reported figure against the followed equilibrium `eq`, and the reported shape as an
/// equilibrium of the perturbed model of its own (solved from its angles, it stays).
#[allow(clippy::too_many_arguments)]
fn compare(
    file: &PlanFile,
    step: &PlanStep,
    s: &PlanSample,
    case: &Case,
    known: Vector3<f64>,
    eq: &Equilibrium,
    phantom: &Phantom,
    field: FieldOf,
    what: &str,
) {
    let reported = s.robust_min_wall_distance_mm.expect("a robust distance");
    let wall = min_wall_mm(eq, phantom);
    assert!(
        (wall - reported).abs() <= TOLERANCE_MM,
        "{what}: robust {reported} mm, followed from nominal {wall} mm (case {case:?})"
    );
    let shape = s.robust_centerline_mm.as_ref().expect("the worst shape");
    let (robot, sources) = perturbed(file, step, case, known, 1.0, field);
    let start = angles(shape, s.base_heading_deg.to_radians());
    let again = solve_at(&robot, s, &sources, phantom, Start::Angles(&start));
    assert!(again.converged && again.stable, "{what}: the worst shape");
    let dev = again
        .centerline
        .iter()
        .zip(shape)
        .map(|(a, b)| (a - mm(b)).norm() * 1e3)
        .fold(0.0, f64::max);
    assert!(dev <= TOLERANCE_MM, "{what}: worst shape moves {dev} mm");
    assert!((min_wall_mm(&again, phantom) - reported).abs() <= TOLERANCE_MM);
}

/// The case followed along the step (see the module doc): the equilibrium at each sample,
/// `None` where it was lost and the sample's nominal is not sound to start again from.
fn follow(
    file: &PlanFile,
    step: &PlanStep,
    case: &Case,
    known: Vector3<f64>,
    phantom: &Phantom,
    field: FieldOf,
) -> Vec<Option<Equilibrium>> {
    let (robot, sources) = perturbed(file, step, case, known, 1.0, field);
    let mut out: Vec<Option<Equilibrium>> = Vec::new();
    for s in &step.samples {
        let warm = out.last().and_then(Option::as_ref).and_then(|prev| {
            let eq = solve_at(&robot, s, &sources, phantom, Start::Warm(prev));
            (eq.converged && eq.stable).then_some(eq)
        });
        let eq = warm.or_else(|| {
            (s.converged && s.stable)
                .then(|| ramp(file, step, s, case, known, phantom, field))
                .flatten()
        });
        out.push(eq);
    }
    out
}

/// The case reached at sample `s` from its nominal shape in [`RAMP`] equal fractions.
fn ramp(
    file: &PlanFile,
    step: &PlanStep,
    s: &PlanSample,
    case: &Case,
    known: Vector3<f64>,
    phantom: &Phantom,
    field: FieldOf,
) -> Option<Equilibrium> {
    let mut theta = angles(&s.centerline_mm, s.base_heading_deg.to_radians());
    let mut last = None;
    for i in 1..=RAMP {
        let f = i as f64 / RAMP as f64;
        let (robot, sources) = perturbed(file, step, case, known, f, field);
        let eq = solve_at(&robot, s, &sources, phantom, Start::Angles(&theta));
        if !(eq.converged && eq.stable) {
            return None;
        }
        theta = eq.theta.clone();
        last = Some(eq);
    }
    last
}

/// The robot and the step's field with `fraction` of `case` applied, from plan.json's
/// own forms: the robot's magnetised sections' stiffness and magnetisation keys scaled,
/// each magnet's `center_mm`, `direction` and `remanence_T` changed, the field errors and
/// the known background as a uniform field.
fn perturbed(
    file: &PlanFile,
    step: &PlanStep,
    case: &Case,
    known: Vector3<f64>,
    fraction: f64,
    field: FieldOf,
) -> (Robot, Sources) {
    let d = |key: &str| fraction * case.get(key).copied().unwrap_or(0.0);
    let mut robot = file.robot.clone();
    for section in robot["sections"].as_array_mut().unwrap() {
        let magnetised = ["magnetization_kA_per_m", "ndfeb_volume_fraction"]
            .iter()
            .any(|k| section[*k].as_f64().is_some_and(|m| m > 0.0));
        if !magnetised {
            continue;
        }
        let scale = |section: &mut serde_json::Value, keys: [&str; 2], by: f64| {
            for k in keys {
                if let Some(v) = section[k].as_f64() {
                    section[k] = (v * (1.0 + by)).into();
                }
            }
        };
        scale(
            section,
            ["youngs_modulus_kPa", "bending_stiffness_Nm2"],
            d("stiffness_rel"),
        );
        scale(
            section,
            ["magnetization_kA_per_m", "ndfeb_volume_fraction"],
            d("magnetization_rel"),
        );
    }
    let robot: Robot = serde_json::from_value(robot).unwrap();
    let magnets: Vec<PlanMagnet> = step
        .magnets
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let key = |what: &str| d(&format!("magnet{}_{what}", k + 1));
            let (sin, cos) = key("angle_deg").to_radians().sin_cos();
            let [x, y, z] = m.direction;
            PlanMagnet {
                center_mm: [
                    m.center_mm[0] + key("x_mm"),
                    m.center_mm[1] + key("y_mm"),
                    m.center_mm[2],
                ],
                direction: [cos * x - sin * y, sin * x + cos * y, z],
                remanence_t: m.remanence_t * (1.0 + key("remanence_rel")),
                ..m.clone()
            }
        })
        .collect();
    let uniform = Vector3::new(
        d("em_x_mT") + d("background_x_mT"),
        d("em_y_mT") + d("background_y_mT"),
        0.0,
    ) * 1e-3;
    let sources = field(&magnets, step.em_field_mt).with_background(known + uniform);
    (robot, sources)
}

/// The sample's free part of `robot` in `sources`, touching the walls, from `start`.
fn solve_at(
    robot: &Robot,
    s: &PlanSample,
    sources: &Sources,
    phantom: &Phantom,
    start: Start,
) -> Equilibrium {
    let free = robot.free_part(s.free_length_mm * 1e-3).unwrap();
    let base = BasePose::new(mm(&s.base_mm), s.base_heading_deg.to_radians());
    let contact = Contact {
        walls: phantom,
        radius_m: robot.sections.last().unwrap().diameter_mm * 0.5e-3,
        stiffness_n_per_m2: DEFAULT_CONTACT_STIFFNESS_N_PER_M2,
    };
    let problem = RodProblem {
        robot: &free,
        base,
        field: sources,
        contact: Some(contact),
    };
    let settings = SolverSettings {
        continuation: false,
        ..SolverSettings::default()
    };
    solve(&problem, &settings, start)
}

fn mm(p: &[f64; 2]) -> Point2<f64> {
    Point2::new(p[0] * 1e-3, p[1] * 1e-3)
}

fn min_wall_mm(eq: &Equilibrium, phantom: &Phantom) -> f64 {
    eq.centerline
        .iter()
        .map(|p| phantom.wall_distance(p))
        .fold(f64::INFINITY, f64::min)
        * 1e3
}

/// Element angles of a centerline, unwrapped from the base heading.
fn angles(centerline_mm: &[[f64; 2]], from: f64) -> Vec<f64> {
    let mut prev = from;
    centerline_mm
        .windows(2)
        .map(|w| {
            let a = (w[1][1] - w[0][1]).atan2(w[1][0] - w[0][0]);
            let d = (a - prev + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            prev += d;
            prev
        })
        .collect()
}

//! Every number in plan.json is reproducible from plan.json alone: the field is rebuilt
//! from each step's magnets and electromagnet field (through the `magplan field` sources
//! model), the rod from the embedded robot, the phantom from the image it names; samples
//! are re-solved and their shapes and wall distances compared, and the moves between steps
//! re-made along their recorded legs and their wall distances and jumps compared; the
//! robust figures (SPEC §8) re-solved under their worst cases ([`robust`]).

use std::path::Path;

use magplan::field::{FieldModel, SourcesSpec};
use magplan::phantom::synthetic::{Piece, SyntheticPhantom, Tube};
use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::plan::evaluate::Evaluator;
use magplan::plan::export::{PhantomInfo, record_robustness, to_plan_file};
use magplan::plan::robustness::plan_robustness;
use magplan::plan::transition::{Leg, Mover, replay};
use magplan::plan::{Condition, NoProgress, Objective, PlacedMagnet, PlanSettings, Strategy, plan};
use magplan::report::{CLEAR_ALONE_MARGIN_MM, PlanFile, PlanMagnet, PlanSample};
use magplan::rig::Rig;
use magplan::rod::{
    BasePose, Contact, DEFAULT_CONTACT_STIFFNESS_N_PER_M2, Equilibrium, Robot, RodProblem,
    SolverSettings, Start, solve,
};
use nalgebra::Point2;

mod common;
#[path = "reproduce_support/robust.rs"]
mod robust;

#[test]
fn plan_json_alone_reproduces_shapes_and_wall_distances() {
    // Without moves planned as paths, which keep this phantom's moves off the walls: here
    // some move must press on one, so that the wall-force check is exercised.
    let settings = PlanSettings {
        path_move: None,
        ..common::quick_plan_settings(Strategy::Pm2)
    };
    reproduces(&settings, true, true);
}

/// With moves planned as paths (the default): their many legs replayed from plan.json.
/// Under the nominal objective, whose plan of this phantom has a path move (the robust
/// objective's quick plan has none: its moves are straight or through one waypoint).
#[test]
fn a_plan_with_path_moves_reproduces_too() {
    let settings = PlanSettings {
        objective: Objective::Nominal,
        ..common::quick_plan_settings(Strategy::Pm2)
    };
    let file = reproduces(&settings, false, false);
    let most_legs = file
        .steps
        .iter()
        .filter_map(|s| s.transition.as_ref().map(|t| t.legs.len()))
        .max();
    assert!(
        most_legs > Some(2),
        "no path move was replayed: {most_legs:?}"
    );
}

/// The same with the evolutionary search on every step (`--thorough`), whose candidates
/// are ranked on their moves both straight and lifted, so lifted legs are replayed too
/// (nominal: the legs, not the objective, are under test here).
#[test]
fn a_thorough_plan_reproduces_too() {
    reproduces(
        &PlanSettings {
            objective: Objective::Nominal,
            evolve: Some(magplan::plan::evolve::EvolveSettings {
                population: 12,
                generations: 25,
                runs: 1,
                below: f64::INFINITY,
                ..Default::default()
            }),
            ..common::quick_plan_settings(Strategy::Pm2)
        },
        false,
        false,
    );
}

/// Plans the test phantom with `settings`, writes plan.json, and re-solves every sample,
/// witness and move from plan.json alone; `moves_touch`: at least one move must press on a
/// wall (so that the wall-force check is exercised); `robust`: the robust figures are
/// re-solved over the default set, written and reproduced too.
fn reproduces(settings: &PlanSettings, moves_touch: bool, robust: bool) -> PlanFile {
    let dir = tempfile::tempdir().unwrap();
    let image = common::s_bend_phantom(dir.path());
    let phantom = Phantom::load(&image, &PhantomOverrides::default()).unwrap();
    let robot = Robot::default();
    let rig = Rig::default();
    let planned = plan(&phantom, &robot, &rig, settings, &NoProgress).unwrap();
    let info = PhantomInfo::of(&phantom, &image.display().to_string());
    let path = dir.path().join("plan.json");
    let mut written = to_plan_file(&planned, &info, &robot, &rig, settings);
    if robust {
        let r = plan_robustness(&planned, &phantom, &robot, &rig, settings);
        record_robustness(&mut written, &r, &settings.uncertainty);
    }
    written.write(&path).unwrap();
    drop(phantom);

    // From here on only plan.json is used.
    let file = PlanFile::read(&path).unwrap();
    let robot: Robot = serde_json::from_value(file.robot.clone()).unwrap();
    let phantom = Phantom::load(
        Path::new(&file.phantom.image),
        &PhantomOverrides {
            mm_per_px: Some(file.phantom.mm_per_px),
            ..Default::default()
        },
    )
    .unwrap();
    assert!(!file.steps.is_empty() && file.steps.len() <= 4);
    let mut checked = 0;
    let mut witnesses = 0;
    for step in &file.steps {
        let sources = field(&file, &step.magnets, step.em_field_mt);
        let worst = step
            .samples
            .iter()
            .map(|s| s.min_wall_distance_mm)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(worst, step.min_wall_distance_mm);
        // The per-depth bound is there for every sample, never below what the plan itself
        // reaches there, and its witness (when another condition) re-solves to it.
        for s in &step.samples {
            let b = s
                .best_possible_min_wall_distance_mm
                .expect("a bound per sample");
            assert!(!(s.converged && s.stable) || b >= s.min_wall_distance_mm);
            let Some(w) = &s.best_possible_witness else {
                // The plan's own sample at this depth (a step's last sample is the next
                // one's first) is the witness.
                assert!(
                    file.steps
                        .iter()
                        .flat_map(|t| &t.samples)
                        .any(|o| o.insertion_mm == s.insertion_mm && o.min_wall_distance_mm == b),
                    "no sample at {} mm reaches its bound {b}",
                    s.insertion_mm
                );
                continue;
            };
            let field = field(&file, &w.magnets, w.em_field_mt);
            let wall = resolve_and_compare(&robot, s, &w.centerline_mm, &field, &phantom);
            assert!((wall - b).abs() <= 0.05, "bound {b} re-solves to {wall}");
            witnesses += 1;
        }
        for s in step.samples.iter().step_by(3) {
            let wall = resolve_and_compare(&robot, s, &s.centerline_mm, &sources, &phantom);
            assert!(
                (wall - s.min_wall_distance_mm).abs() <= 0.05,
                "step {} at {} mm: wall distance {wall} vs {}",
                step.index,
                s.insertion_mm,
                s.min_wall_distance_mm
            );
            let pts = &s.centerline_mm;
            // And the spacing promise of SPEC §6.
            assert!(pts.windows(2).all(|w| {
                let d = [w[1][0] - w[0][0], w[1][1] - w[0][1]];
                d[0].hypot(d[1]) <= 1.0 + 1e-9
            }));
            checked += 1;
        }
    }
    assert!(checked >= 5, "{checked}");
    assert!(witnesses >= 1, "no bound witness was checked");

    // The moves: each re-made from the previous step's last shape along its recorded legs,
    // in the exact field (the planner simulated them with its table of it).
    let rig: Rig = serde_json::from_value(file.rig.clone()).unwrap();
    let ev = mover(&robot, &rig, &phantom);
    let mut moves = 0;
    let mut touching = 0;
    for pair in file.steps.windows(2) {
        let (step, next) = (&pair[0], &pair[1]);
        let made = step.transition.as_ref().expect("a move between steps");
        let last = step.samples.last().unwrap();
        let from = condition(&rig, &step.magnets, step.em_field_mt);
        let what = format!("move after step {}", step.index);
        let legs = replays(&ev, &phantom, &from, last, made, &what);
        // The last leg ends at the next step's condition.
        assert_eq!(
            legs.last().unwrap().to,
            condition(&rig, &next.magnets, next.em_field_mt)
        );
        let reported = made.max_wall_force_mn.expect("a move's wall force");
        touching += usize::from(reported > 0.0);
        moves += 1;
    }
    assert!(moves >= 1, "no move was checked");
    eprintln!("{moves} moves, {touching} touching the walls");
    // The wall force is checked where there is one (the quick plan's moves press on a
    // wall; the thorough plan's may all stay clear, where a force replayed is still
    // caught against the 0 reported).
    assert!(
        !moves_touch || touching >= 1,
        "no move touched a wall: the force check proves nothing"
    );
    if robust {
        let field = |m: &[PlanMagnet], em: [f64; 3]| field(&file, m, em);
        let checked = robust::check_robust(&file, &phantom, &field);
        let samples = file.steps.iter().map(|s| s.samples.len()).sum::<usize>();
        eprintln!("{checked} of {samples} samples' robust figures re-solved");
        assert!(checked * 10 >= samples * 9, "{checked} of {samples}");
    }
    // The summary is the steps' own numbers.
    let mean = file
        .steps
        .iter()
        .map(|s| s.min_wall_distance_mm)
        .sum::<f64>()
        / file.steps.len() as f64;
    assert!((mean - file.summary.mean_min_wall_distance_mm).abs() < 1e-9);
    file
}

/// Re-makes the move `made` from plan.json alone: from the sample `last` (re-solved under
/// `from`, the condition it was made in) along the recorded legs, in the exact field, and
/// compares its wall distance, jump and gap margin (0.05 mm) and wall force (2%). Returns
/// the legs.
fn replays(
    ev: &Evaluator,
    phantom: &Phantom,
    from: &Condition,
    last: &PlanSample,
    made: &magplan::report::PlanTransition,
    what: &str,
) -> Vec<Leg> {
    let rig = ev.rig;
    let sources = from.sources(rig, FieldModel::Exact);
    let eq = resolve(ev.robot, last, &last.centerline_mm, &sources, phantom);
    let pose = ev.pose(last.insertion_mm * 1e-3);
    let start = ev.measure(from, &pose, eq);
    let legs: Vec<Leg> = made
        .legs
        .iter()
        .map(|l| Leg {
            to: condition(rig, &l.magnets, l.em_field_mt),
            order: l.order.as_ref().map(|o| {
                o.iter()
                    .map(|name| match rig.arms.iter().position(|a| &a.name == name) {
                        Some(k) => Mover::Arm(k),
                        None => {
                            assert_eq!(name, "electromagnet");
                            Mover::Electromagnet
                        }
                    })
                    .collect()
            }),
            lift: l.lift_mm.unwrap_or(0.0) * 1e-3,
        })
        .collect();
    let transition = PlanSettings::default().transition;
    let again = replay(ev, from, &legs, &pose, &start, &transition).unwrap();
    let (wall, jump) = (again.min_clearance * 1e3, again.max_jump * 1e3);
    assert!(
        (wall - made.min_wall_distance_mm).abs() <= 0.05,
        "{what}: wall distance {wall} vs {}",
        made.min_wall_distance_mm
    );
    assert!(
        (jump - made.max_jump_mm).abs() <= 0.05,
        "{what}: jump {jump} vs {}",
        made.max_jump_mm
    );
    let gap = again
        .gap_margin
        .is_finite()
        .then_some(again.gap_margin * 1e3);
    match (gap, made.min_gap_margin_mm) {
        (Some(a), Some(b)) => assert!((a - b).abs() <= 0.05, "{what}: gap margin {a} vs {b}"),
        (a, b) => assert_eq!(a, b, "{what}: gap margin"),
    }
    let force = again.max_wall_force * 1e3;
    let reported = made.max_wall_force_mn.expect("a move's wall force");
    assert!(
        (force - reported).abs() <= 0.02 * reported.max(0.05),
        "{what}: wall force {force} mN vs {reported} mN"
    );
    legs
}

/// A step's (or leg's) condition from plan.json: magnets by arm name, in the plane.
fn condition(rig: &Rig, magnets: &[PlanMagnet], em_field_mt: [f64; 3]) -> Condition {
    Condition {
        magnets: magnets
            .iter()
            .map(|m| PlacedMagnet {
                arm: rig
                    .arms
                    .iter()
                    .position(|a| a.name == m.arm)
                    .expect("a magnet of a known arm"),
                center: nalgebra::Point3::from(nalgebra::Vector3::from(m.center_mm) * 1e-3),
                angle: m.direction[1].atan2(m.direction[0]),
            })
            .collect(),
        em: nalgebra::Vector2::new(em_field_mt[0], em_field_mt[1]) * 1e-3,
    }
}

/// Re-solves the sample's free part under `field`, starting from the angles of the
/// reported `centerline_mm`; checks the solve converges to that shape (≤ 0.05 mm) and
/// returns its minimum wall distance, mm.
fn resolve_and_compare(
    robot: &Robot,
    s: &PlanSample,
    centerline_mm: &[[f64; 2]],
    field: &magplan::field::Sources,
    phantom: &Phantom,
) -> f64 {
    let eq = resolve(robot, s, centerline_mm, field, phantom);
    // Where the robot touches the walls, their reaction is reported and reproduced too.
    let force_mn = walls(robot, phantom).total_reaction(&eq.centerline) * 1e3;
    let reported = s.wall_force_mn.unwrap_or(0.0);
    assert!(
        (force_mn - reported).abs() <= 0.02 * reported.max(0.05),
        "at {} mm: wall force {force_mn} mN vs {reported} mN",
        s.insertion_mm
    );
    eq.centerline
        .iter()
        .map(|p| phantom.wall_distance(p))
        .fold(f64::INFINITY, f64::min)
        * 1e3
}

/// The phantom's walls as the rod touches them: at the robot's radius, with the solver's
/// default stiffness.
fn walls<'a>(robot: &Robot, phantom: &'a Phantom) -> Contact<'a> {
    Contact {
        walls: phantom,
        radius_m: robot.sections.last().unwrap().diameter_mm * 0.5e-3,
        stiffness_n_per_m2: DEFAULT_CONTACT_STIFFNESS_N_PER_M2,
    }
}

/// The equilibrium of the sample's free part under `field`, touching the phantom's walls,
/// solved from the angles of `centerline_mm`, checked to stay on that shape (≤ 0.05 mm).
fn resolve(
    robot: &Robot,
    s: &PlanSample,
    centerline_mm: &[[f64; 2]],
    field: &magplan::field::Sources,
    phantom: &Phantom,
) -> Equilibrium {
    let free = robot.free_part(s.free_length_mm * 1e-3).unwrap();
    let base = BasePose::new(
        Point2::new(s.base_mm[0] * 1e-3, s.base_mm[1] * 1e-3),
        s.base_heading_deg.to_radians(),
    );
    // Start from the reported shape's angles: the solver must stay there.
    let pts: Vec<Point2<f64>> = centerline_mm
        .iter()
        .map(|p| Point2::new(p[0] * 1e-3, p[1] * 1e-3))
        .collect();
    let angles: Vec<f64> = pts
        .windows(2)
        .map(|w| (w[1].y - w[0].y).atan2(w[1].x - w[0].x))
        .collect();
    let unwrapped = unwrap(&angles, base.heading_rad);
    let eq = solve(
        &RodProblem {
            robot: &free,
            base,
            field,
            contact: Some(walls(robot, phantom)),
        },
        &SolverSettings::default(),
        Start::Angles(&unwrapped),
    );
    assert!(
        eq.converged,
        "the sample at {} mm did not converge",
        s.insertion_mm
    );
    assert_eq!(eq.centerline.len(), pts.len());
    let dev = eq
        .centerline
        .iter()
        .zip(&pts)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    assert!(
        dev * 1e3 <= 0.05,
        "at {} mm: shape differs by {} mm",
        s.insertion_mm,
        dev * 1e3
    );
    eq
}

/// On the shipped narrowing, where the robot must touch over long stretches, the nominal
/// plan rests on a wall only where the robot could not have left it from its own state:
/// wherever the per-depth bound (solved from the centred shape) holds it clear, its
/// condition reached from where the robot is one depth earlier does not. And that reach,
/// recorded in plan.json, re-solves from plan.json alone.
#[test]
fn the_narrowing_touches_only_where_the_robot_cannot_leave_the_wall() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("phantoms/narrowing.png");
    let phantom = Phantom::load(&path, &PhantomOverrides::default()).unwrap();
    let (robot, rig) = (Robot::default(), Rig::default());
    // The claim below is about the clearance the nominal objective maximises.
    let settings = PlanSettings {
        objective: Objective::Nominal,
        ..PlanSettings::default()
    };
    let planned = plan(&phantom, &robot, &rig, &settings, &NoProgress).unwrap();
    let info = PhantomInfo::of(&phantom, &path.display().to_string());
    let file = to_plan_file(&planned, &info, &robot, &rig, &settings);
    let contact = file
        .contact(CLEAR_ALONE_MARGIN_MM)
        .expect("the narrowing's bends are too tight to pass without touching");
    // Since magnets keep out of the lumen and its wall (rig.json `wall_thickness_mm`) and
    // moves are planned as paths (which change the candidates the final pass keeps), 6
    // touching samples have a condition reached from the robot's state that holds them
    // clear but that the plan's step conditions do not take (before both: none). A
    // regression guard until the final pass takes them.
    assert!(contact.clear_from_robot <= 6, "{contact:?}");
    // From here on only plan.json is used.
    let robot: Robot = serde_json::from_value(file.robot.clone()).unwrap();
    let rig: Rig = serde_json::from_value(file.rig.clone()).unwrap();
    let ev = mover(&robot, &rig, &phantom);
    let mut reached = 0;
    for s in file.steps.iter().flat_map(|t| &t.samples) {
        let clear_alone = s.wall_force_mn.is_some()
            && s.best_possible_min_wall_distance_mm
                .is_some_and(|b| b >= s.min_wall_distance_mm + CLEAR_ALONE_MARGIN_MM);
        // Every sample on a wall the bound holds clear of was reached from the robot.
        assert_eq!(
            clear_alone,
            s.best_possible_from_robot.is_some(),
            "at {} mm",
            s.insertion_mm
        );
        let Some(f) = &s.best_possible_from_robot else {
            continue;
        };
        let field = field(&file, &f.magnets, f.em_field_mt);
        let eq = resolve(&robot, s, &f.centerline_mm, &field, &phantom);
        let wall = eq
            .centerline
            .iter()
            .map(|p| phantom.wall_distance(p))
            .fold(f64::INFINITY, f64::min)
            * 1e3;
        assert!(
            (wall - f.min_wall_distance_mm).abs() <= 0.05,
            "at {} mm: {wall} vs {}",
            s.insertion_mm,
            f.min_wall_distance_mm
        );
        // Its move, from the plan's last sample one depth earlier, replays too.
        if let (Some(t), Some(d)) = (&f.transition, f.from_insertion_mm) {
            let (step, before) = file
                .steps
                .iter()
                .flat_map(|t| t.samples.iter().map(move |x| (t, x)))
                .rfind(|(_, x)| x.insertion_mm == d)
                .expect("the plan's sample it was reached from");
            let from = condition(&rig, &step.magnets, step.em_field_mt);
            let what = format!("the reach of {} mm", s.insertion_mm);
            let legs = replays(&ev, &phantom, &from, before, t, &what);
            let to = condition(&rig, &f.magnets, f.em_field_mt);
            assert_eq!(legs.last().map(|l| &l.to), Some(&to), "{what}");
        }
        reached += 1;
    }
    assert_eq!(reached, contact.clear_alone);
}

/// The moves' evaluator as the planner has it (its coarse rod, with the walls), in the
/// exact field.
fn mover<'a>(robot: &'a Robot, rig: &'a Rig, phantom: &'a Phantom) -> Evaluator<'a> {
    Evaluator {
        walls: true,
        ..Evaluator::new(
            robot,
            rig,
            phantom,
            PlanSettings::default().coarse_solver,
            FieldModel::Exact,
        )
    }
}

/// The exact field of `magnets` and the electromagnet's `em_field_mt`, built through the
/// `magplan field` sources model (not the planner's), with the rig's electromagnet sphere
/// from plan.json.
fn field(
    file: &PlanFile,
    magnets: &[PlanMagnet],
    em_field_mt: [f64; 3],
) -> magplan::field::Sources {
    let spec = serde_json::json!({ "magnets": magnets, "em_field_mT": em_field_mt });
    SourcesSpec::from_json(&spec.to_string())
        .unwrap()
        .to_sources(FieldModel::Exact)
        .unwrap()
        .with_electromagnet_region(rig_center(file), rig_radius(file))
}

fn rig_center(file: &PlanFile) -> nalgebra::Point3<f64> {
    let c = &file.rig["electromagnet"]["center_mm"];
    nalgebra::Point3::new(
        c[0].as_f64().unwrap() * 1e-3,
        c[1].as_f64().unwrap() * 1e-3,
        c[2].as_f64().unwrap() * 1e-3,
    )
}

fn rig_radius(file: &PlanFile) -> f64 {
    file.rig["electromagnet"]["radius_mm"].as_f64().unwrap() * 1e-3
}

fn unwrap(a: &[f64], from: f64) -> Vec<f64> {
    let mut prev = from;
    a.iter()
        .map(|&x| {
            let d = (x - prev + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            prev += d;
            prev
        })
        .collect()
}

#[test]
fn a_lumen_narrower_than_the_robot_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let tube = Tube::from_pieces([-43.0, 0.0], 0.0, &[Piece::Straight(86.0)], 0.5);
    let img = SyntheticPhantom {
        width_px: 800,
        height_px: 300,
        mm_per_px: 0.1,
        tubes: vec![tube],
        lumen_bright: true,
    }
    .render();
    let image = dir.path().join("thin.png");
    img.save(&image).unwrap();
    let Ok(phantom) = Phantom::load(&image, &PhantomOverrides::default()) else {
        return; // the phantom stage already refuses it: also a clear error
    };
    let narrowest = phantom
        .centerline()
        .half_width()
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    assert!(
        narrowest < 1.25e-3,
        "the test lumen is {} mm wide",
        2e3 * narrowest
    );
    // A 2.5 mm robot in the 1.5 mm lumen.
    let mut robot = Robot::default();
    for s in &mut robot.sections {
        s.diameter_mm = 2.5;
    }
    let err = plan(
        &phantom,
        &robot,
        &Rig::default(),
        &common::quick_plan_settings(Strategy::Pm1),
        &NoProgress,
    )
    .unwrap_err();
    assert!(err.to_string().contains("narrower than the robot"), "{err}");
}

#[test]
fn a_rig_that_cannot_reach_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let image = common::s_bend_phantom(dir.path());
    let phantom = Phantom::load(&image, &PhantomOverrides::default()).unwrap();
    let mut rig = Rig::default();
    for a in &mut rig.arms {
        a.reach_mm = [0.0, 50.0];
    }
    let err = plan(
        &phantom,
        &Robot::default(),
        &rig,
        &common::quick_plan_settings(Strategy::Pm2),
        &NoProgress,
    )
    .unwrap_err();
    assert!(err.to_string().contains("reaches"), "{err}");
}

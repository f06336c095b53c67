//! program.csv alone makes the plan (SPEC §9): its rows, read back as the rig reads them
//! (arm frames, continuous angles) and simulated in order, linearly between rows
//! (continuation from one equilibrium to the next, the walls pushing back), reproduce
//! plan.json's samples (shapes and wall distances) and its moves' wall distances to
//! 0.05 mm; and the rig's limits (reach, magnet height, the minimum gap, the
//! electromagnet's sphere, the magnet keep-out) hold at every row and between rows. A
//! continuous plan's rows (one per sample, the insertion advancing with every axis)
//! reproduce its samples and links the same way, links made with the insertion held
//! included.

use magplan::check::PlanRun;
use magplan::field::FieldModel;
use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::plan::evaluate::{Evaluator, SampleState};
use magplan::plan::export::{PhantomInfo, record_lumen_clearances, to_plan_file};
use magplan::plan::{Condition, NoProgress, PlacedMagnet, PlanSettings, Strategy, plan};
use magplan::report::program::{ProgramSettings, program_csv};
use magplan::report::{ArmFrame, PlanFile, PlanSample};
use magplan::rig::Rig;
use magplan::rod::Robot;

mod common;

/// One row of program.csv as the rig reads it, back in the phantom frame (m, rad, T).
#[derive(Debug, Clone)]
struct Row {
    insertion: f64,
    /// Per arm: centre and angle, or none.
    magnets: Vec<Option<(nalgebra::Point3<f64>, f64)>>,
    em: nalgebra::Vector2<f64>,
    step: usize,
    kind: String,
}

fn read_rows(text: &str, rig: &Rig) -> Vec<Row> {
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let num = |rec: &csv::StringRecord, name: &str| -> Option<f64> {
        let cell = &rec[col(name)];
        (!cell.is_empty()).then(|| cell.parse().unwrap())
    };
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            let magnets = rig
                .arms
                .iter()
                .map(|arm| {
                    let f = |c: &str| num(&rec, &format!("{}_{c}", arm.name));
                    let (x, y, z, deg) = (f("x_mm")?, f("y_mm")?, f("z_mm")?, f("r_deg")?);
                    // Arm frame to phantom frame: p = base + R(yaw)·q.
                    let (s, c) = arm.base_yaw_deg.to_radians().sin_cos();
                    let b = arm.base_mm;
                    let p = [b[0] + c * x - s * y, b[1] + s * x + c * y, b[2] + z];
                    let center = nalgebra::Point3::new(p[0], p[1], p[2]) * 1e-3;
                    Some((center, (deg + arm.base_yaw_deg).to_radians()))
                })
                .collect();
            Row {
                insertion: num(&rec, "insertion_mm").unwrap() * 1e-3,
                magnets,
                em: nalgebra::Vector2::new(
                    num(&rec, "em_bx_mT").unwrap(),
                    num(&rec, "em_by_mT").unwrap(),
                ) * 1e-3,
                step: rec[col("step")].parse().unwrap(),
                kind: rec[col("kind")].to_string(),
            }
        })
        .collect()
}

/// The rig's state a fraction `f` of the way from row `a` to row `b`: every axis linear;
/// a magnet in only one of the two is not held between them.
fn between(a: &Row, b: &Row, f: f64) -> Condition {
    let magnets = a
        .magnets
        .iter()
        .zip(&b.magnets)
        .enumerate()
        .filter_map(|(arm, (p, q))| {
            let ((ca, aa), (cb, ab)) = ((*p)?, (*q)?);
            Some(PlacedMagnet {
                arm,
                center: ca + (cb - ca) * f,
                angle: aa + (ab - aa) * f,
            })
        })
        .collect();
    Condition {
        magnets,
        em: a.em + (b.em - a.em) * f,
    }
}

/// Increments that move no magnet more than `max_move` (m) or `max_turn` (rad), nor the
/// field more than `max_em` (T), between two rows.
fn increments(a: &Row, b: &Row, max_move: f64, max_turn: f64, max_em: f64) -> usize {
    let mut n = (b.em - a.em).norm() / max_em;
    for (p, q) in a.magnets.iter().zip(&b.magnets) {
        if let (Some((ca, aa)), Some((cb, ab))) = (p, q) {
            n = n
                .max((cb - ca).norm() / max_move)
                .max((ab - aa).abs() / max_turn);
        }
    }
    (n.ceil() as usize).max(1)
}

/// The rig's limits that do not need the robot's shape, along the segment from `a` to
/// `b` in steps that move no footprint point more than 0.05 mm: every magnet within its
/// arm's reach, not below the rig's magnet height, and its body outside the lumen by the
/// wall thickness (less the planner's 0.05 mm tolerance) while below the phantom's top.
fn check_geometry(ev: &Evaluator, rig: &Rig, a: &Row, b: &Row, what: &str) -> f64 {
    let n = increments(a, b, 0.05e-3, 0.05e-3 / 3.9e-3, f64::INFINITY);
    let mut worst = f64::INFINITY;
    for i in 0..=n {
        let c = between(a, b, i as f64 / n as f64);
        for m in &c.magnets {
            let arm = &rig.arms[m.arm];
            assert!(
                arm.reaches(&m.center),
                "{what}: {} out of reach at {:?}",
                arm.name,
                m.center
            );
            assert!(
                m.center.z >= rig.magnet_height() - 1e-9,
                "{what}: {} below the magnet height",
                arm.name
            );
        }
        let margin = ev.lumen_margin(&c);
        worst = worst.min(margin);
        assert!(
            margin >= -0.05e-3,
            "{what}: a magnet {margin} m inside the keep-out"
        );
    }
    worst
}

/// The largest distance between two shapes' nodes, mm.
fn shape_gap(state: &SampleState, sample: &PlanSample) -> f64 {
    assert_eq!(state.eq.centerline.len(), sample.centerline_mm.len());
    state
        .eq
        .centerline
        .iter()
        .zip(&sample.centerline_mm)
        .map(|(p, q)| (p.x * 1e3 - q[0]).hypot(p.y * 1e3 - q[1]))
        .fold(0.0, f64::max)
}

/// The shape and wall distance of `s` are plan.json's `sample`'s to 0.05 mm.
fn check_sample(s: &SampleState, sample: &PlanSample, what: &str) {
    let dev = shape_gap(s, sample);
    assert!(dev <= 0.05, "{what}: the shape is {dev} mm off plan.json's");
    let wall = s.clearance * 1e3;
    assert!(
        (wall - sample.min_wall_distance_mm).abs() <= 0.05,
        "{what}: wall distance {wall} vs {}",
        sample.min_wall_distance_mm
    );
}

/// The limits that need the robot: the gap to every magnet, the electromagnet's sphere
/// around every node while it is on.
fn check_robot(s: &SampleState, cond: &Condition, gap_tolerance: f64, what: &str) {
    assert!(
        s.gap_margin >= -gap_tolerance,
        "{what}: gap margin {}",
        s.gap_margin
    );
    assert!(
        cond.em.norm() == 0.0 || s.inside_em,
        "{what}: the electromagnet is on with the robot outside its sphere"
    );
}

#[test]
fn the_rows_alone_reproduce_the_plan_within_the_rigs_limits() {
    let dir = tempfile::tempdir().unwrap();
    let image = common::s_bend_phantom(dir.path());
    let phantom = Phantom::load(&image, &PhantomOverrides::default()).unwrap();
    let (robot, rig) = (Robot::default(), Rig::default());
    let settings = common::quick_plan_settings(Strategy::Pm2);
    let planned = plan(&phantom, &robot, &rig, &settings, &NoProgress).unwrap();
    let info = PhantomInfo::of(&phantom, &image.display().to_string());
    let mut file = to_plan_file(&planned, &info, &robot, &rig, &settings);
    record_lumen_clearances(&mut file, &planned, &rig, &phantom);
    let arms: Vec<ArmFrame> = rig.arms.iter().map(ArmFrame::from).collect();
    let text = program_csv(&file, &arms, &ProgramSettings::default());
    let json = file.to_json();
    simulate(
        &text,
        &PlanFile::from_json(&json, "plan.json").unwrap(),
        &phantom,
        &settings,
    );
}

/// Walks the rows of `text` in order and compares what the robot does with `file`.
fn simulate(text: &str, file: &PlanFile, phantom: &Phantom, settings: &PlanSettings) {
    let robot: Robot = serde_json::from_value(file.robot.clone()).unwrap();
    let rig: Rig = serde_json::from_value(file.rig.clone()).unwrap();
    let rows = read_rows(text, &rig);
    let walled = |solver| Evaluator {
        walls: true,
        ..Evaluator::new(&robot, &rig, phantom, solver, FieldModel::Exact)
    };
    // The samples at the plan's own rod, the moves at the planner's move rod.
    let (fin, mover) = (
        walled(settings.final_solver),
        walled(settings.coarse_solver),
    );
    let ts = settings.transition;
    let mut state: Option<SampleState> = None;
    let mut checked = (0, 0);
    let mut i = 0;
    while i < rows.len() {
        let row = &rows[i];
        assert_eq!(row.kind, "step", "row {}: a step starts here", i + 1);
        let step = &file.steps[row.step - 1];
        // The step: the insertion advances under the held condition (its `insert` row).
        let end = rows
            .get(i + 1)
            .filter(|r| r.kind == "insert")
            .unwrap_or(row);
        check_geometry(&fin, &rig, row, end, &format!("step {}", step.index));
        for sample in &step.samples {
            let d = sample.insertion_mm * 1e-3;
            assert!(d >= row.insertion - 1e-12 && d <= end.insertion + 1e-12);
            let f = if end.insertion > row.insertion {
                (d - row.insertion) / (end.insertion - row.insertion)
            } else {
                0.0
            };
            let cond = between(row, end, f);
            let s = &fin.run_in_lumen(&cond, &[fin.pose(d)], state.as_ref().map(|s| &s.eq))[0];
            let what = format!("step {} at {:.1} mm", step.index, sample.insertion_mm);
            check_sample(s, sample, &what);
            check_robot(s, &cond, ts.gap_tolerance, &what);
            state = Some(s.clone());
            checked.0 += 1;
        }
        i += if end.kind == "insert" { 2 } else { 1 };
        // The move: every row up to the next step's, at the step's last depth.
        let Some(made) = step.transition.as_ref() else {
            assert_eq!(i, rows.len(), "rows after the last step");
            break;
        };
        let what = format!("move after step {}", step.index);
        let pose = mover.pose(end.insertion);
        let mut prev = rows[i - 1].clone();
        let start = state.take().expect("a state to move from");
        let c0 = between(&prev, &prev, 0.0);
        let mut s = mover.sample(
            &c0,
            &c0.sources(&rig, FieldModel::Exact),
            &pose,
            Some(&start.eq),
        );
        let mut lowest = s.clearance;
        loop {
            let next = rows[i].clone();
            assert_eq!(
                next.insertion, end.insertion,
                "{what}: a move is made at one depth"
            );
            check_geometry(&mover, &rig, &prev, &next, &what);
            // Increments half the planner's, so no bisection is needed.
            let n = increments(
                &prev,
                &next,
                0.5 * ts.max_move,
                0.5 * ts.max_turn,
                0.5 * ts.max_em_change,
            );
            for k in 1..=n {
                let c = between(&prev, &next, k as f64 / n as f64);
                s = mover.sample(&c, &c.sources(&rig, FieldModel::Exact), &pose, Some(&s.eq));
                check_robot(&s, &c, ts.gap_tolerance, &what);
                lowest = lowest.min(s.clearance);
            }
            prev = next;
            if prev.kind == "step" {
                break;
            }
            i += 1;
        }
        assert!(
            (lowest * 1e3 - made.min_wall_distance_mm).abs() <= 0.05,
            "{what}: wall distance {} vs {}",
            lowest * 1e3,
            made.min_wall_distance_mm
        );
        checked.1 += 1;
        state = Some(s);
    }
    eprintln!(
        "{} samples and {} moves reproduced from program.csv",
        checked.0, checked.1
    );
    assert_eq!(
        checked.0,
        file.steps.iter().map(|s| s.samples.len()).sum::<usize>()
    );
    assert_eq!(checked.1, file.steps.len() - 1);
    assert!(checked.1 >= 1, "no move was checked");
}

#[test]
fn a_continuous_plans_rows_alone_reproduce_its_samples_and_links() {
    let dir = tempfile::tempdir().unwrap();
    let image = common::s_bend_phantom(dir.path());
    let phantom = Phantom::load(&image, &PhantomOverrides::default()).unwrap();
    let (robot, rig) = (Robot::default(), Rig::default());
    let settings = common::quick_continuous_settings(Strategy::Pm2);
    let planned = plan(&phantom, &robot, &rig, &settings, &NoProgress).unwrap();
    // A step per sample, at most 1 mm apart, each holding its condition at one depth.
    assert_eq!(planned.steps.len(), planned.depths.len());
    assert!(
        planned
            .depths
            .windows(2)
            .all(|w| w[1] - w[0] <= 1e-3 + 1e-12)
    );
    assert!(planned.steps.iter().all(|s| s.samples.len() == 1));
    let info = PhantomInfo::of(&phantom, &image.display().to_string());
    let mut file = to_plan_file(&planned, &info, &robot, &rig, &settings);
    record_lumen_clearances(&mut file, &planned, &rig, &phantom);
    assert!(file.summary.settings.as_ref().unwrap().continuous);
    let arms: Vec<ArmFrame> = rig.arms.iter().map(ArmFrame::from).collect();
    let text = program_csv(&file, &arms, &ProgramSettings::default());
    let json = file.to_json();
    let back = PlanFile::from_json(&json, "plan.json").unwrap();
    let held = back
        .steps
        .iter()
        .filter_map(|s| s.transition.as_ref())
        .filter(|t| t.insertion_held_at_mm.is_some())
        .count();
    // Links the rig cannot make cleanly while advancing are held: their rows are tested too.
    assert!(
        held >= 1,
        "the test needs a link made with the insertion held"
    );
    simulate_continuous(&text, &back, &phantom, &settings);
    // The same file is a plan `magplan check` runs.
    let path = dir.path().join("plan.json");
    std::fs::write(&path, &json).unwrap();
    assert!(PlanRun::new(&back, &path, None, None).is_ok());
}

/// Walks a continuous plan's rows in order, the insertion and every axis linear between
/// rows, in increments finer than the planner's, and compares each sample and link with
/// `file`.
fn simulate_continuous(text: &str, file: &PlanFile, phantom: &Phantom, settings: &PlanSettings) {
    let robot: Robot = serde_json::from_value(file.robot.clone()).unwrap();
    let rig: Rig = serde_json::from_value(file.rig.clone()).unwrap();
    let rows = read_rows(text, &rig);
    let fin = Evaluator {
        walls: true,
        ..Evaluator::new(
            &robot,
            &rig,
            phantom,
            settings.final_solver,
            FieldModel::Exact,
        )
    };
    let ts = settings.transition;
    let steps = &file.steps;
    assert_eq!(rows[0].kind, "step");
    assert_eq!(
        rows.iter().filter(|r| r.kind == "step").count(),
        steps.len()
    );
    let compare = |s: &SampleState, k: usize| {
        let sample = &steps[k].samples[0];
        let what = format!("sample at {:.2} mm", sample.insertion_mm);
        assert!((s.pose.insertion * 1e3 - sample.insertion_mm).abs() < 1e-9);
        check_sample(s, sample, &what);
        assert!(s.is_sound(), "{what}: not a stable equilibrium");
    };
    let c0 = between(&rows[0], &rows[0], 0.0);
    let mut s = fin.run_in_lumen(&c0, &[fin.pose(rows[0].insertion)], None)[0].clone();
    compare(&s, 0);
    let (mut k, mut lowest) = (0, s.clearance);
    for w in rows.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        check_geometry(&fin, &rig, a, b, &format!("link after step {}", a.step));
        let by_insertion = ((b.insertion - a.insertion) / 0.1e-3).ceil() as usize;
        let n = increments(
            a,
            b,
            0.25 * ts.max_move,
            0.25 * ts.max_turn,
            0.25 * ts.max_em_change,
        )
        .max(by_insertion);
        for j in 1..=n {
            let f = j as f64 / n as f64;
            let c = between(a, b, f);
            let pose = fin.pose(a.insertion + (b.insertion - a.insertion) * f);
            s = fin.sample(&c, &c.sources(&rig, FieldModel::Exact), &pose, Some(&s.eq));
            check_robot(
                &s,
                &c,
                ts.gap_tolerance,
                &format!("link after step {}", a.step),
            );
            lowest = lowest.min(s.clearance);
        }
        if b.kind == "step" {
            let made = steps[k]
                .transition
                .as_ref()
                .expect("a link to the next sample");
            assert!(
                (lowest * 1e3 - made.min_wall_distance_mm).abs() <= 0.05,
                "link after step {}: wall distance {} vs {}",
                k + 1,
                lowest * 1e3,
                made.min_wall_distance_mm
            );
            k += 1;
            assert_eq!(b.step, steps[k].index);
            compare(&s, k);
            lowest = s.clearance;
        }
    }
    assert_eq!(k + 1, steps.len(), "every sample reached");
    eprintln!(
        "{} samples and {k} links reproduced from program.csv",
        k + 1
    );
}

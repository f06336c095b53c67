//! Tests of the program: rows against the planner's moves, and the CSV in arm frames.

use super::*;
use crate::plan::transition::Transition;
use crate::plan::{Condition, PlacedMagnet};
use crate::report::plan_csv::{ArmFrame, wrap_deg};
use crate::report::plan_file::tests::example;
use crate::report::plan_file::{PlanFile, PlanLeg, PlanMagnet};
use crate::report::{PlanStep, PlanTransition};
use crate::rig::Rig;

fn arms() -> Vec<ArmFrame> {
    Rig::default().arms.iter().map(ArmFrame::from).collect()
}

fn magnet(arm: &str, x: f64, y: f64, deg: f64) -> PlanMagnet {
    let (s, c) = deg.to_radians().sin_cos();
    PlanMagnet {
        arm: arm.into(),
        center_mm: [x, y, 0.0],
        direction: [c, s, 0.0],
        diameter_mm: 3.5,
        length_mm: 7.0,
        remanence_t: 1.42,
        magnet_lumen_clearance_mm: None,
    }
}

fn step(index: usize, from: f64, to: f64, magnets: Vec<PlanMagnet>, em: f64) -> PlanStep {
    PlanStep {
        index,
        insertion_mm: [from, to],
        magnets,
        em_field_mt: [em, -0.5 * em, 0.0],
        samples: Vec::new(),
        min_wall_distance_mm: 1.0,
        transition: None,
        robust_min_wall_distance_mm: None,
    }
}

fn leg(s: &PlanStep, order: Option<&[&str]>, lift_mm: Option<f64>) -> PlanLeg {
    PlanLeg {
        magnets: s.magnets.clone(),
        em_field_mt: s.em_field_mt,
        order: order.map(|o| o.iter().map(|n| n.to_string()).collect()),
        lift_mm,
    }
}

/// The planner's condition of a leg's end or a step.
fn condition(magnets: &[PlanMagnet], em: [f64; 3]) -> Condition {
    let rig = Rig::default();
    Condition {
        magnets: magnets
            .iter()
            .map(|m| PlacedMagnet {
                arm: rig.arms.iter().position(|a| a.name == m.arm).unwrap(),
                center: nalgebra::Point3::from(nalgebra::Vector3::from(m.center_mm) * 1e-3),
                angle: m.direction[1].atan2(m.direction[0]),
            })
            .collect(),
        em: nalgebra::Vector2::new(em[0], em[1]) * 1e-3,
    }
}

/// A state as a point: each arm's centre (mm) and angle (tenths of degrees... in
/// units of 10°), or far away when it holds none; the field (mT).
fn point_of_condition(c: &Condition) -> Vec<f64> {
    let mut p = Vec::new();
    for arm in 0..2 {
        match c.magnets.iter().find(|m| m.arm == arm) {
            Some(m) => p.extend([
                m.center.x * 1e3,
                m.center.y * 1e3,
                m.center.z * 1e3,
                m.angle.to_degrees() / 10.0,
            ]),
            None => p.extend([1e6; 4]),
        }
    }
    p.extend([c.em.x * 1e3, c.em.y * 1e3]);
    p
}

fn point_of_row(r: &ProgramRow) -> Vec<f64> {
    let mut p = Vec::new();
    for m in &r.magnets {
        match m {
            Some(m) => {
                p.extend(m.center_mm);
                p.push(m.angle_deg / 10.0);
            }
            None => p.extend([1e6; 4]),
        }
    }
    p.extend([r.em_field_mt[0], r.em_field_mt[1]]);
    p
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Distance from `p` to the polyline through `pts`.
fn to_polyline(p: &[f64], pts: &[Vec<f64>]) -> f64 {
    pts.windows(2)
        .map(|w| {
            let d: Vec<f64> = w[1].iter().zip(&w[0]).map(|(b, a)| b - a).collect();
            let dd: f64 = d.iter().map(|x| x * x).sum();
            let t = if dd > 0.0 {
                let along: f64 = p
                    .iter()
                    .zip(&w[0])
                    .zip(&d)
                    .map(|((p, a), d)| (p - a) * d)
                    .sum();
                (along / dd).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let q: Vec<f64> = w[0].iter().zip(&d).map(|(a, d)| a + d * t).collect();
            dist(p, &q)
        })
        .fold(f64::INFINITY, f64::min)
}

/// The planner's path of a leg, finely: every point of its schedule (all sources
/// together, or one at a time in `order`, indices of the transition's movers).
fn planner_path(tr: &Transition, order: Option<Vec<usize>>) -> Vec<Vec<f64>> {
    let m = tr.movers();
    let n = 400;
    let mut out = Vec::new();
    match order {
        None => {
            for i in 1..n {
                out.push(point_of_condition(&tr.at(&vec![i as f64 / n as f64; m])));
            }
        }
        Some(order) => {
            let mut t = vec![0.0; m];
            for k in order {
                for i in 1..n {
                    t[k] = i as f64 / n as f64;
                    out.push(point_of_condition(&tr.at(&t)));
                }
                t[k] = 1.0;
            }
        }
    }
    out
}

/// A plan with every kind of move: lifted together, one source at a time, a magnet
/// parked and one brought in, through a waypoint.
fn plan() -> PlanFile {
    let mut p = example();
    let s1 = step(
        1,
        0.0,
        10.0,
        vec![
            magnet("arm1", 20.0, -30.0, 170.0),
            magnet("arm2", -25.0, -20.0, 10.0),
        ],
        2.0,
    );
    let s2 = step(
        2,
        10.0,
        18.0,
        vec![
            magnet("arm1", 35.0, -28.0, -150.0),
            magnet("arm2", -10.0, -40.0, 100.0),
        ],
        -3.0,
    );
    let s3 = step(3, 18.0, 25.0, vec![magnet("arm2", 5.0, -35.0, -100.0)], 0.0);
    let s4 = step(4, 25.0, 30.0, vec![magnet("arm1", 10.0, -25.0, 90.0)], 1.0);
    let way = step(
        0,
        0.0,
        0.0,
        vec![
            magnet("arm1", 15.0, -45.0, 0.0),
            magnet("arm2", -30.0, -45.0, 45.0),
        ],
        4.0,
    );
    let s5 = step(
        5,
        30.0,
        30.0,
        vec![
            magnet("arm1", 12.0, -28.0, 60.0),
            magnet("arm2", -12.0, -28.0, 120.0),
        ],
        0.0,
    );
    let legs = [
        vec![leg(&s2, None, Some(25.0))],
        vec![leg(&s3, Some(&["arm2", "electromagnet", "arm1"]), None)],
        vec![leg(&s4, None, None)],
        vec![
            leg(&way, Some(&["arm1", "arm2", "electromagnet"]), Some(10.0)),
            leg(&s5, None, None),
        ],
    ];
    let mut steps = vec![s1, s2, s3, s4, s5];
    for (s, legs) in steps.iter_mut().zip(legs) {
        s.transition = Some(PlanTransition {
            min_wall_distance_mm: 1.0,
            max_jump_mm: 0.1,
            min_gap_margin_mm: None,
            max_wall_force_mn: None,
            min_magnet_lumen_clearance_mm: None,
            legs,
            insertion_held_at_mm: None,
        });
    }
    p.steps = steps;
    p
}

#[test]
fn linear_motion_between_rows_follows_the_planners_moves() {
    let plan = plan();
    let arms = arms();
    let settings = ProgramSettings::default();
    let rows = program_rows(&plan, &arms, &settings);
    let park = settings.park_height_mm * 1e-3;
    let rig = Rig::default();
    let mover = |name: &str, tr: &Transition| {
        let target = rig.arms.iter().position(|a| a.name == name).map_or(
            crate::plan::transition::Mover::Electromagnet,
            crate::plan::transition::Mover::Arm,
        );
        (0..tr.movers()).find(|&k| tr.mover(k) == target).unwrap()
    };
    let mut checked = 0;
    for pair in plan.steps.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        // The rows from this step's `insert` to the next's `step`.
        let first = rows
            .iter()
            .position(|r| r.step == a.index && r.kind == RowKind::Insert)
            .unwrap();
        let last = rows
            .iter()
            .position(|r| r.step == b.index && r.kind == RowKind::Step)
            .unwrap();
        let poly: Vec<Vec<f64>> = rows[first..=last].iter().map(point_of_row).collect();
        assert!(
            rows[first..=last]
                .iter()
                .all(|r| r.insertion_mm == a.insertion_mm[1])
        );
        assert!(
            rows[first + 1..last]
                .iter()
                .all(|r| r.kind == RowKind::Move)
        );
        let mut from = condition(&a.magnets, a.em_field_mt);
        let mut path = vec![point_of_condition(&from)];
        for l in &a.transition.as_ref().unwrap().legs {
            let to = condition(&l.magnets, l.em_field_mt);
            let tr = Transition::new(&from, &to, park).lifted(l.lift_mm.unwrap_or(0.0) * 1e-3);
            let order = l
                .order
                .as_ref()
                .map(|o| o.iter().map(|n| mover(n, &tr)).collect());
            path.extend(planner_path(&tr, order));
            path.push(point_of_condition(&to));
            from = to;
        }
        // The planner's angles taken continuously from the rows' first.
        for arm in 0..2 {
            let Some(mut prev) = poly.iter().map(|p| p[4 * arm + 3]).find(|x| *x < 1e5) else {
                continue;
            };
            for p in &mut path {
                let x = &mut p[4 * arm + 3];
                if *x < 1e5 {
                    *x = prev + ((*x - prev) * 10.0 + 180.0).rem_euclid(360.0) / 10.0 - 18.0;
                    prev = *x;
                }
            }
        }
        // Every point of the planner's path lies on the rows' polyline…
        for p in &path[1..] {
            let d = to_polyline(p, &poly);
            assert!(
                d < 1e-9,
                "after step {}: the planner's path is {d} off the rows",
                a.index
            );
        }
        // …and every row on the planner's path (a corner too many or too few shows).
        let full = path;
        for (i, p) in poly.iter().enumerate() {
            let near = full
                .iter()
                .map(|q| dist(p, q))
                .fold(f64::INFINITY, f64::min);
            let on = to_polyline(p, &full);
            assert!(
                on < 0.2 || near < 0.2,
                "after step {}: row {i} is {on} off the planner's path",
                a.index
            );
        }
        checked += 1;
    }
    assert_eq!(checked, 4);
}

#[test]
fn steps_are_a_start_and_an_insert_and_the_csv_is_in_arm_frames() {
    let plan = plan();
    let arms = arms();
    let rows = program_rows(&plan, &arms, &ProgramSettings::default());
    for s in &plan.steps {
        let r = rows
            .iter()
            .find(|r| r.step == s.index && r.kind == RowKind::Step)
            .unwrap();
        assert_eq!(r.insertion_mm, s.insertion_mm[0]);
        let (p, q) = (
            point_of_row(r),
            point_of_condition(&condition(&s.magnets, s.em_field_mt)),
        );
        for (x, y) in p.iter().zip(&q) {
            // Angles agree up to whole turns (tenths of 360° here).
            let d = (x - y).abs();
            assert!(
                d < 1e-9 || (d % 36.0).min(36.0 - d % 36.0) < 1e-9,
                "step {}: {p:?} vs {q:?}",
                s.index
            );
        }
    }
    // Step 5 starts and ends at 30 mm: no insert row.
    assert!(
        !rows
            .iter()
            .any(|r| r.step == 5 && r.kind == RowKind::Insert)
    );
    let text = program_csv(&plan, &arms, &ProgramSettings::default());
    let mut rdr = csv::Reader::from_reader(text.as_bytes());
    assert_eq!(
        rdr.headers().unwrap().iter().collect::<Vec<_>>().join(","),
        program_csv_header(&arms)
    );
    let recs: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
    assert_eq!(recs.len(), rows.len());
    let mut prev: [Option<f64>; 2] = [None; 2];
    let mut first = [true; 2];
    for (i, (rec, row)) in recs.iter().zip(&rows).enumerate() {
        assert_eq!(rec[0].parse::<usize>().unwrap(), i + 1);
        assert_eq!(&rec[14], row.kind.name());
        for (k, arm) in arms.iter().enumerate() {
            let cells: Vec<&str> = (0..4).map(|j| &rec[2 + 4 * k + j]).collect();
            let Some(m) = row.magnets[k] else {
                assert!(cells.iter().all(|c| c.is_empty()));
                // An arm that holds none is not moved to the next one's angle.
                prev[k] = None;
                continue;
            };
            let v: Vec<f64> = cells.iter().map(|c| c.parse().unwrap()).collect();
            // Back to the phantom frame.
            let (s, c) = arm.base_yaw_deg.to_radians().sin_cos();
            let x = arm.base_mm[0] + c * v[0] - s * v[1];
            let y = arm.base_mm[1] + s * v[0] + c * v[1];
            assert!((x - m.center_mm[0]).abs() < 1e-9 && (y - m.center_mm[1]).abs() < 1e-9);
            let r = v[3];
            assert!((wrap_deg(r + arm.base_yaw_deg - m.angle_deg)).abs() < 1e-9);
            // Continuous: no row turns an arm by more than half a turn; each arm's first
            // angle in (−180, 180].
            if let Some(p) = prev[k] {
                assert!((r - p).abs() <= 180.0, "row {}: {p} -> {r}", i + 1);
            } else if first[k] {
                assert!(r > -180.0 && r <= 180.0);
                first[k] = false;
            }
            prev[k] = Some(r);
        }
    }
}

#[test]
fn a_continuous_link_held_between_two_samples_is_an_insert_its_legs_and_a_move_at_that_depth() {
    let mut p = example();
    p.summary.settings.as_mut().unwrap().continuous = true;
    let mut a = step(1, 10.0, 10.0, vec![magnet("arm1", 30.0, -20.0, 90.0)], 0.0);
    let mut b = step(2, 11.0, 11.0, vec![magnet("arm1", 36.0, -26.0, 120.0)], 0.0);
    b.magnets.push(magnet("arm2", -30.0, 25.0, 0.0));
    a.transition = Some(PlanTransition {
        min_wall_distance_mm: 1.0,
        max_jump_mm: 0.1,
        min_gap_margin_mm: None,
        max_wall_force_mn: None,
        min_magnet_lumen_clearance_mm: None,
        legs: vec![leg(&b, Some(&["arm1", "arm2"]), None)],
        insertion_held_at_mm: Some(10.4),
    });
    p.steps = vec![a, b];
    let rows = program_rows(&p, &arms(), &ProgramSettings::default());
    let kinds: Vec<RowKind> = rows.iter().map(|r| r.kind).collect();
    assert_eq!(kinds.first(), Some(&RowKind::Step));
    assert_eq!(kinds[1], RowKind::Insert);
    assert_eq!(kinds.last(), Some(&RowKind::Step));
    let n = rows.len();
    assert!(n >= 5, "{kinds:?}");
    // The insertion alone advances to the held depth, under the first sample's condition.
    assert_eq!(rows[1].insertion_mm, 10.4);
    assert_eq!(rows[1].magnets, rows[0].magnets);
    // The legs' rows all at that depth, the last under the next sample's condition...
    assert!(rows[1..n - 1].iter().all(|r| r.insertion_mm == 10.4));
    assert!(rows[2..n - 1].iter().all(|r| r.kind == RowKind::Move));
    assert_eq!(rows[n - 2].magnets, rows[n - 1].magnets);
    assert_eq!(rows[n - 2].em_field_mt, rows[n - 1].em_field_mt);
    // ... from which the insertion alone advances to the next sample.
    assert_eq!(rows[n - 1].insertion_mm, 11.0);
    // One source at a time: arm1 moves first, then arm2 comes down from its park.
    assert!(rows[2].magnets[1].is_none(), "{:?}", rows[2]);
}

//! Tests of the moves: the mix, the lift, the ranking, the replay, the sweep and the walls.

use nalgebra::{Point3, Vector2};

use super::*;
use crate::plan::condition::PlacedMagnet;
use crate::plan::test_lumen::solver_with_elements_of;

#[test]
fn the_mix_runs_from_one_condition_to_the_other() {
    let a = Condition {
        magnets: vec![PlacedMagnet {
            arm: 0,
            center: Point3::new(0.0, 0.02, 0.0),
            angle: 3.0,
        }],
        em: Vector2::new(1e-3, 0.0),
    };
    let b = Condition {
        magnets: vec![PlacedMagnet {
            arm: 1,
            center: Point3::new(0.01, -0.02, 0.0),
            angle: -3.0,
        }],
        em: Vector2::zeros(),
    };
    let tr = Transition::new(&a, &b, 0.06);
    assert_eq!(tr.movers(), 3);
    assert_eq!(tr.at(&[0.0, 0.0, 0.0]), a);
    assert_eq!(tr.at(&[1.0, 1.0, 1.0]), b);
    // Halfway, arm 0 is lifted 30 mm, arm 1 is coming down, both present.
    let mid = tr.at(&[0.5, 0.5, 0.5]);
    assert_eq!(mid.magnets.len(), 2);
    assert!((mid.magnets[0].center.z - 0.03).abs() < 1e-15);
    // Angles turn the short way round (3 → −3 rad crosses π).
    let c = Transition::new(
        &a,
        &Condition {
            magnets: vec![PlacedMagnet {
                angle: -3.0,
                ..a.magnets[0]
            }],
            em: a.em,
        },
        0.06,
    );
    let h = c.at(&[0.5, 0.5]);
    assert!((h.magnets[0].angle - std::f64::consts::PI).abs() < 1e-12);
}

#[test]
fn a_lifted_magnet_goes_up_across_and_down() {
    let m = |x: f64, angle: f64| PlacedMagnet {
        arm: 0,
        center: Point3::new(x, 0.0, 0.0),
        angle,
    };
    let one = |p: PlacedMagnet| Condition {
        magnets: vec![p],
        em: Vector2::zeros(),
    };
    // 20 mm across, lifted 10 mm: 40 mm of path.
    let tr = Transition::new(&one(m(0.0, 0.0)), &one(m(0.02, 1.0)), 0.06).lifted(0.01);
    let at = |t: f64| tr.at(&[t, 0.0]).magnets[0];
    assert_eq!(at(0.0), m(0.0, 0.0));
    // A quarter of the way: straight up, not turned yet.
    let q = at(0.25);
    assert!((q.center - Point3::new(0.0, 0.0, 0.01)).norm() < 1e-15 && q.angle == 0.0);
    // Halfway: above the middle, half turned.
    let h = at(0.5);
    assert!((h.center - Point3::new(0.01, 0.0, 0.01)).norm() < 1e-15);
    assert!((h.angle - 0.5).abs() < 1e-12);
    let e = at(1.0);
    assert!((e.center - m(0.02, 1.0).center).norm() < 1e-15 && (e.angle - 1.0).abs() < 1e-12);
    // The increments cover the whole path.
    let s = TransitionSettings::default();
    assert_eq!(tr.increments(0, &s), (0.04 / s.max_move).ceil() as usize);
}

#[test]
fn moves_rank_route_then_gap_then_soundness_then_jumps_then_clearance() {
    let s = TransitionSettings::default();
    // Any equilibrium will do for the end state: the straight robot in a channel.
    let bench = crate::plan::test_lumen::ChannelBench::new(0.0);
    let ev = bench.evaluator(Default::default(), crate::field::FieldModel::Dipole);
    let none = Condition::none();
    let end = ev.sample(&none, &ev.sources(&none), &ev.pose(0.03), None);
    let base = |min_clearance: f64| TransitionResult {
        min_clearance,
        max_jump: 0.0,
        max_wall_force: 0.0,
        increments: 1,
        legs: vec![],
        end: end.clone(),
        sound: true,
        off_route: false,
        gap_margin: 1e-3,
        lumen_margin: 1e-3,
        insertion_held_at: None,
    };
    let good = base(0.5e-3);
    let off = TransitionResult {
        off_route: true,
        ..base(2e-3)
    };
    let close = TransitionResult {
        gap_margin: -1e-3,
        ..base(2e-3)
    };
    let in_lumen = TransitionResult {
        lumen_margin: -1e-3,
        ..base(2e-3)
    };
    assert!(!in_lumen.keeps_rig_limits(&s) && good.is_better_than(&in_lumen, &s));
    let jumpy = TransitionResult {
        max_jump: 5e-3,
        ..base(2e-3)
    };
    assert!(good.is_better_than(&jumpy, &s) && jumpy.is_better_than(&close, &s));
    assert!(close.is_better_than(&off, &s));
    assert!(base(1e-3).is_better_than(&good, &s) && !good.is_better_than(&good, &s));
    assert!(good.is_clean(&s) && !base(0.1e-3).is_clean(&s) && !jumpy.is_clean(&s));
}

#[test]
fn replaying_the_recorded_legs_reproduces_every_kind_of_move() {
    let bench = crate::plan::test_lumen::ChannelBench::new(0.0);
    let rig = &bench.rig;
    let solver = solver_with_elements_of(2e-3);
    let ev = bench.evaluator(solver, crate::field::FieldModel::Dipole);
    let pose = ev.pose(0.05);
    let magnet = |arm: usize, x: f64, y: f64, angle: f64| PlacedMagnet {
        arm,
        center: Point3::new(x, y, 0.0),
        angle,
    };
    let a = Condition {
        magnets: vec![magnet(0, 0.04, 0.012, 1.5)],
        em: Vector2::zeros(),
    };
    let b = Condition {
        magnets: vec![magnet(0, 0.035, -0.014, -1.2), magnet(1, 0.05, 0.015, 0.4)],
        em: Vector2::zeros(),
    };
    let w = Condition {
        magnets: vec![magnet(0, 0.045, 0.02, 0.0)],
        em: Vector2::zeros(),
    };
    let start = ev.sample(&a, &a.sources(rig, ev.model), &pose, None);
    let s = TransitionSettings::default();
    // A jump limit no move meets forces the reordered schedules.
    let strict = TransitionSettings {
        max_jump: 1e-9,
        ..s
    };
    let moves = [
        (simulate(&ev, &a, &b, &pose, &start, &s), s),
        (simulate(&ev, &a, &b, &pose, &start, &strict), strict),
        (
            simulate(&ev, &a, &b, &pose, &start, &s.lifted()),
            s.lifted(),
        ),
        (
            split_move(&ev, &a, &b, std::slice::from_ref(&w), &pose, &start, &s)
                .expect("a waypoint"),
            s,
        ),
    ];
    assert!(moves[1].0.legs[0].order.is_some());
    assert!(moves[2].0.legs[0].lift > 0.0 && moves[3].0.legs.len() == 2);
    for (made, settings) in &moves {
        let again = replay(&ev, &a, &made.legs, &pose, &start, settings).expect("legs");
        assert_eq!(again.min_clearance, made.min_clearance);
        assert_eq!(again.max_jump, made.max_jump);
        assert_eq!(again.increments, made.increments);
        assert_eq!(again.gap_margin, made.gap_margin);
        assert_eq!(again.end.eq.centerline, made.end.eq.centerline);
        assert_eq!(again.legs, made.legs);
    }
    // A different order is a different move.
    let mut other = moves[1].0.legs.clone();
    other[0].order.as_mut().unwrap().reverse();
    let swapped = replay(&ev, &a, &other, &pose, &start, &strict).unwrap();
    let path = |r: &TransitionResult| (r.min_clearance, r.max_jump);
    assert_ne!(path(&swapped), path(&moves[1].0));
}

/// A [`Channel`](crate::plan::test_lumen::Channel) that counts its wall-distance
/// queries.
struct Counted(
    crate::plan::test_lumen::Channel,
    std::sync::atomic::AtomicUsize,
);

impl crate::rod::Walls for Counted {
    fn wall_distance(&self, p: &nalgebra::Point2<f64>) -> f64 {
        self.1.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        self.0.wall_distance(p)
    }
}

impl super::super::insertion::Lumen for Counted {
    fn centerline(&self) -> &crate::phantom::Centerline {
        self.0.centerline()
    }
}

#[test]
fn the_keep_out_sweep_finds_every_crossing_that_dense_sampling_does() {
    let lumen = Counted(
        crate::plan::test_lumen::Channel::new(0.0),
        Default::default(),
    );
    let (robot, rig) = (crate::rod::Robot::default(), crate::rig::Rig::default());
    let ev = Evaluator::new(
        &robot,
        &rig,
        &lumen,
        Default::default(),
        crate::field::FieldModel::Dipole,
    );
    // Two magnets either side of the 6 mm channel (|y| < 3 mm), each moved anywhere
    // from 6.5 to 14 mm off its axis, now and then across it.
    let mut seed = 7u64;
    let mut uniform = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut placed = |arm: usize| PlacedMagnet {
        arm,
        center: Point3::new(
            0.04 * uniform(),
            (6.5e-3 + 7.5e-3 * uniform())
                * if (arm == 0) == (uniform() < 0.85) {
                    1.0
                } else {
                    -1.0
                },
            0.0,
        ),
        angle: 6.0 * uniform(),
    };
    let (mut crossings, mut clear) = (0, 0);
    for _ in 0..60 {
        let cond = |a: PlacedMagnet, b: PlacedMagnet| Condition {
            magnets: vec![a, b],
            em: Vector2::zeros(),
        };
        let from = cond(placed(0), placed(1));
        let to = cond(placed(0), placed(1));
        let tr = Transition::new(&from, &to, 0.06);
        let swept = tr.swept_lumen_margin(&ev, &[0.0; 3], &[1.0; 3]);
        let dense = (0..=4000)
            .map(|i| ev.lumen_margin(&tr.at(&[i as f64 / 4000.0; 3])))
            .fold(f64::INFINITY, f64::min);
        // Never below the truth: it is the least of true margins.
        assert!(swept >= dense - SWEEP_RESOLUTION, "{swept} {dense}");
        if dense < -SWEEP_RESOLUTION {
            crossings += 1;
            assert!(swept < 0.0, "a crossing missed: {swept} vs {dense}");
        } else if swept >= 0.0 {
            clear += 1;
            assert!(dense >= -SWEEP_RESOLUTION, "{swept} {dense}");
        }
    }
    assert!(crossings > 5 && clear > 5, "{crossings} {clear}");

    // One magnet standing 0.01 mm outside the band while the other moves 30 mm far from
    // it: the standing one is not looked at again along the way.
    let standing = PlacedMagnet {
        arm: 0,
        center: Point3::new(0.0, 3e-3 + 1.5e-3 + 1.75e-3 + 0.01e-3, 0.0),
        angle: 0.0,
    };
    let far = |x: f64| PlacedMagnet {
        arm: 1,
        center: Point3::new(x, -0.03, 0.0),
        angle: 0.0,
    };
    let from = Condition {
        magnets: vec![standing, far(0.0)],
        em: Vector2::zeros(),
    };
    let to = Condition {
        magnets: vec![standing, far(0.03)],
        ..from.clone()
    };
    let tr = Transition::new(&from, &to, 0.06);
    let count = || lumen.1.load(std::sync::atomic::Ordering::Relaxed);
    let before = count();
    ev.lumen_margin(&from);
    ev.lumen_margin(&to);
    let ends = count() - before;
    let swept = tr.swept_lumen_margin(&ev, &[0.0; 3], &[1.0; 3]);
    let queries = count() - before - ends;
    assert!((swept - 0.01e-3).abs() < 0.03e-3, "{swept}");
    // The ends alone: the far magnet's travel is less than twice its margin, and the
    // standing one does not move. Judged on the far one's travel, the standing one
    // would be halved down to the sweep's resolution, some 600 times.
    assert_eq!(queries, ends, "wall-distance queries");
}

#[test]
fn with_the_walls_a_move_that_would_cross_one_presses_on_it_instead() {
    let bench = crate::plan::test_lumen::ChannelBench::new(0.0);
    let rig = &bench.rig;
    let (free, walled) = bench.free_and_walled(1e-3);
    let pose = free.pose(0.05);
    let pull = crate::plan::test_lumen::pull_through_wall();
    let none = Condition::none();
    let s = TransitionSettings::default();
    let run = |ev: &Evaluator| {
        let start = ev.sample(&none, &none.sources(rig, ev.model), &pose, None);
        simulate(ev, &none, &pull, &pose, &start, &s)
    };
    let (through, pressed) = (run(&free), run(&walled));
    assert!(
        through.min_clearance < -0.5e-3 && through.max_wall_force == 0.0,
        "without walls the tip must cross one: {through:?}"
    );
    // Touching (the centerline one radius from the wall) to within the penalty's give.
    let r = free.robot_radius();
    assert!(
        pressed.min_clearance > r - 0.02e-3 && pressed.min_clearance < r,
        "with walls: {} m",
        pressed.min_clearance
    );
    assert!(pressed.max_wall_force > 0.0 && pressed.end.wall_force > 0.0);
    assert!(pressed.sound && !pressed.is_clean(&s));
}

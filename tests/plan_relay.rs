//! A move on which a magnet must cross the vessel, relayed through a holder
//! ([`magplan::plan::relay`]). The default serpentine plan's move from step 3 to step 4
//! (at 29.8 mm) takes both magnets from above the vessel to below it: each is lifted over
//! the vessel, and while it is away the robot, in the bend, is not held. Every path along
//! the direct move ([`best_path_move`]: lifted low, in full or straight, the sources
//! together or one at a time) leaves it on a wall; the relay moves one magnet at a time
//! while the other, placed to hold the robot by itself, keeps it clear. The relay's legs
//! are replayed from what plan.json would hold of them ([`replay`]) to the same figures.

use magplan::phantom::{PhantomOverrides, builtin};
use magplan::plan::evaluate::SampleState;
use magplan::plan::path_move::{PathMove, PathSettings, Sequence, best_path_move};
use magplan::plan::relay::{Relay, holders, relay_move};
use magplan::plan::transition::{replay, simulate};
use magplan::plan::{Condition, PlacedMagnet, PlanSettings};
use magplan::rig::Rig;
use magplan::rod::Robot;
use nalgebra::{Point3, Vector2};

/// A condition of two magnets: (arm, centre x, y mm, direction x, y).
fn condition(magnets: [(usize, f64, f64, f64, f64); 2]) -> Condition {
    Condition {
        magnets: magnets
            .iter()
            .map(|&(arm, x, y, dx, dy)| PlacedMagnet {
                arm,
                center: Point3::new(x * 1e-3, y * 1e-3, 0.0),
                angle: dy.atan2(dx),
            })
            .collect(),
        em: Vector2::zeros(),
    }
}

#[test]
fn a_relay_through_a_holder_keeps_the_robot_off_the_walls_where_no_direct_path_does() {
    let phantom = builtin::load(&PhantomOverrides::default()).unwrap();
    let (robot, rig) = (Robot::default(), Rig::default());
    let settings = PlanSettings::default();
    let ev = settings.mover(&robot, &rig, &phantom);
    let ts = settings.transition;
    // Steps 3 and 4 of the default plan (plan.json's magnets, rounded).
    let from = condition([
        (0, -59.088, 34.6031, 1.0, 0.0),
        (1, -20.0669, 31.1965, 0.85856, -0.51272),
    ]);
    let to = condition([
        (0, -45.0513, -31.7811, -1.0, 0.0),
        (1, -24.6229, -21.8791, -0.81247, -0.583),
    ]);
    // The robot under step 3, followed from 23.9 mm to where the move happens.
    let poses: Vec<_> = (0..=6)
        .map(|i| ev.pose((23.87 + i as f64 * (29.84 - 23.87) / 6.0) * 1e-3))
        .collect();
    let step: Vec<SampleState> = ev.run_in_lumen(&from, &poses, None);
    let start = step.last().unwrap();
    assert!(
        step.iter()
            .all(|s| s.is_sound() && s.clearance >= ts.contact_clearance),
        "step 3 holds the robot clear: {:?}",
        step.iter().map(|s| s.clearance * 1e3).collect::<Vec<_>>()
    );
    let pose = poses.last().unwrap();
    let path = PathSettings::default();
    let m = PathMove {
        ev: &ev,
        pose,
        start,
        em_allowed: false,
        lift: 0.0,
        sequence: Sequence::Together,
        transition: &ts,
        path: &path,
        give_up_below: ts.contact_clearance,
    };
    // Straight and lifted, then every path along them: on a wall.
    let straight = simulate(&ev, &from, &to, pose, start, &ts);
    let lifted = simulate(&ev, &from, &to, pose, start, &ts.lifted());
    for (name, r) in [("straight", &straight), ("lifted", &lifted)] {
        assert!(
            !r.is_clean(&ts),
            "the {name} move is clean: no relay needed"
        );
    }
    let direct = best_path_move(&m, &from, &to, lifted);
    assert!(
        !direct.is_clean(&ts),
        "a direct path is clean ({:.2} mm): no relay needed",
        direct.min_clearance * 1e3
    );
    // Each magnet alone holds the robot clear at this depth, somewhere on its side.
    let relay = Relay {
        path: m,
        refine: &settings.refine,
    };
    let found = holders(&relay, &from, &to, &[]);
    assert!(found.len() >= 2, "{} holders", found.len());
    assert!(found.iter().all(|h| h.condition.magnets.len() == 1));
    // A move of one magnet (arm 2 in both conditions) has no holder of its own; the other
    // arm's magnet, fetched from a condition that holds the robot here, holds it.
    let (lone_from, lone_to) = (from.with_magnet_alone(1), to.with_magnet_alone(1));
    assert!(holders(&relay, &lone_from, &lone_to, &[]).is_empty());
    let fetched = holders(&relay, &lone_from, &lone_to, std::slice::from_ref(&from));
    assert!(fetched.iter().any(|h| h.condition.magnets[0].arm == 0));
    let made = relay_move(&relay, &from, &to, &[], direct);
    assert!(
        made.is_clean(&ts) && made.min_clearance >= 0.5e-3,
        "relay: {:.2} mm, clean {}",
        made.min_clearance * 1e3,
        made.is_clean(&ts)
    );
    // Through a holder: some leg has one magnet alone.
    assert!(made.legs.iter().any(|l| l.to.magnets.len() == 1));
    assert_eq!(made.legs.last().unwrap().to, to);
    let again = replay(&ev, &from, &made.legs, pose, start, &ts).expect("the legs replay");
    assert!(
        (again.min_clearance - made.min_clearance).abs() < 1e-9,
        "replayed {:.4} mm against {:.4} mm",
        again.min_clearance * 1e3,
        made.min_clearance * 1e3
    );
    assert_eq!(again.end.eq.theta, made.end.eq.theta);
}

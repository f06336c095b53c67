//! On the shipped bifurcation phantom (target in the side branch) the planned robot never
//! enters the main branch: no node of any sample, nor of any transition's end, lies in the
//! main branch's lumen outside the trunk and the side branch and more than 8 mm from the
//! junction (within 8 mm the two branches' lumens still merge into one junction). And it
//! rests on a wall only at depths where nothing found holds it clear: neither the
//! per-depth bound's witness nor another of the plan's samples there (under the nominal
//! objective, which maximises exactly that clearance; the robust one may trade a nominal
//! touch for clearance over the uncertainty set).

use magplan::phantom::synthetic::shipped;
use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::plan::export::{PhantomInfo, to_plan_file};
use magplan::plan::{NoProgress, Objective, PlanSettings, plan};
use magplan::report::CLEAR_ALONE_MARGIN_MM;
use magplan::rig::Rig;
use magplan::rod::Robot;
use nalgebra::Point2;

#[test]
fn the_robot_never_enters_the_branch_that_is_not_the_targets() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("phantoms/bifurcation.png");
    let phantom = Phantom::load(&path, &PhantomOverrides::default()).unwrap();
    let geometry = shipped::bifurcation();
    let (trunk, main, side) = (&geometry.tubes[0], &geometry.tubes[1], &geometry.tubes[2]);
    // The sidecar's target is the side branch's end.
    let t = phantom.target();
    assert!(side.nearest([t.x * 1e3, t.y * 1e3]).distance_mm < 1.0);
    let settings = PlanSettings {
        objective: Objective::Nominal,
        ..PlanSettings::default()
    };
    let planned = plan(
        &phantom,
        &Robot::default(),
        &Rig::default(),
        &settings,
        &NoProgress,
    )
    .unwrap();
    let in_wrong_branch = |p: &Point2<f64>| {
        let q = [p.x * 1e3, p.y * 1e3];
        let inside = |tube: &magplan::phantom::synthetic::Tube| {
            let n = tube.nearest(q);
            n.distance_mm < n.half_width_mm
        };
        let j = shipped::BIFURCATION_JUNCTION_MM;
        let from_junction = (q[0] - j[0]).hypot(q[1] - j[1]);
        inside(main) && !inside(trunk) && !inside(side) && from_junction > 8.0
    };
    let mut nodes = 0;
    for step in &planned.steps {
        let ends = step.transition.iter().map(|t| &t.end);
        for s in step.samples.iter().chain(ends) {
            for p in &s.eq.centerline {
                assert!(
                    !in_wrong_branch(p),
                    "at {:.1} mm insertion a node at ({:.1}, {:.1}) mm is in the main branch (off_route flag {}, clearance {:.2} mm, step {:?})",
                    s.pose.insertion * 1e3,
                    p.x * 1e3,
                    p.y * 1e3,
                    s.off_route,
                    s.clearance * 1e3,
                    step.range
                );
                nodes += 1;
            }
        }
    }
    // The robot does reach past the junction into the side branch.
    let tip = planned.steps.last().unwrap().samples.last().unwrap();
    let tip = tip.eq.centerline.last().unwrap();
    assert!(side.nearest([tip.x * 1e3, tip.y * 1e3]).distance_mm < 3.0);
    assert!(nodes > 1000, "{nodes}");
    // Contact: at 64-66 mm insertion every condition found touches; nowhere else does the
    // robot.
    let info = PhantomInfo::of(&phantom, &path.display().to_string());
    let file = to_plan_file(
        &planned,
        &info,
        &Robot::default(),
        &Rig::default(),
        &settings,
    );
    let contact = file
        .contact(CLEAR_ALONE_MARGIN_MM)
        .expect("it touches at 64-66 mm");
    assert_eq!(contact.clear_alone, 0, "{contact:?}");
    assert!(
        contact.first_mm > 60.0 && contact.last_mm < 70.0,
        "{contact:?}"
    );
}

#[test]
fn a_strategy_that_cannot_keep_to_the_route_is_refused_with_the_depth() {
    // The electromagnet alone leaves the tip straight (its sphere never holds the free
    // part), and straight on past the junction is the main branch.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("phantoms/bifurcation.png");
    let phantom = Phantom::load(&path, &PhantomOverrides::default()).unwrap();
    let err = plan(
        &phantom,
        &Robot::default(),
        &Rig::default(),
        &PlanSettings {
            strategy: magplan::plan::Strategy::Em,
            ..PlanSettings::default()
        },
        &NoProgress,
    )
    .unwrap_err();
    let magplan::plan::PlanError::NoUsableCondition { insertion_mm, .. } = &err else {
        panic!("{err}");
    };
    // The free part reaches the junction (35 mm along the trunk) and beyond.
    assert!(*insertion_mm > 30.0 && *insertion_mm < 60.0, "{err}");
    assert!(err.to_string().contains("--strategy"), "{err}");
}

//! Rig limits on the seed's default rig: reach over the phantom, orientations, magnet
//! height and the minimum magnet-robot gap, against hand-worked geometry.

use std::f64::consts::FRAC_PI_2;

use magplan::rig::Rig;
use nalgebra::{Point2, Point3, Vector3};

const MM: f64 = 1e-3;

#[test]
fn default_arms_reach_the_electromagnet_workspace_but_not_their_own_base() {
    let rig = Rig::default();
    for arm in &rig.arms {
        // The phantom's centre is 150·√2 ≈ 212 mm from both bases.
        assert!(arm.reaches(&Point3::origin()), "{}", arm.name);
        let d = arm.distance_from_base(&Point3::origin());
        assert!((d - 150.0 * 2f64.sqrt() * MM).abs() < 1e-12);
        assert!(!arm.reaches(&arm.base()));
        // The base yaw points the arm's x at the phantom's centre.
        let q = arm.to_arm_frame(&Point3::origin());
        assert!(q.y.abs() < 1e-12 && q.x > 0.0, "{}: {q}", arm.name);
    }
    let arm1 = rig.arm("arm1").unwrap();
    assert!(arm1.allows_orientation(FRAC_PI_2) && !arm1.allows_orientation(0.3));
    assert!((arm1.nearest_orientation(-2.0) - (-FRAC_PI_2)).abs() < 1e-12);
    let arm2 = rig.arm("arm2").unwrap();
    assert!(arm2.allows_orientation(0.3) && arm2.nearest_orientation(0.3) == 0.3);
    assert!(rig.arm("arm3").is_none());
}

#[test]
fn gap_margin_against_hand_geometry() {
    let mut rig = Rig::default();
    let magnet = &rig.arms[0].magnet; // 3.5 mm x 7 mm
    let robot: Vec<Point2<f64>> = (0..=25)
        .map(|i| Point2::new((i as f64 - 10.0) * MM, 0.0))
        .collect();

    // Lying parallel to the robot, centre 10 mm beside it: the side is 10 - 1.75 mm away.
    let side = magnet.body(Point3::new(0.0, 10.0 * MM, 0.0), Vector3::x_axis());
    assert!((rig.gap_margin(&side, &robot) - (8.25 - 3.0) * MM).abs() < 1e-12);
    // Pointing at the robot (either way): the cap is 10 - 3.5 mm away.
    for axis in [Vector3::y_axis(), -Vector3::y_axis()] {
        let cap = magnet.body(Point3::new(0.0, 10.0 * MM, 0.0), axis);
        assert!((rig.gap_margin(&cap, &robot) - (6.5 - 3.0) * MM).abs() < 1e-12);
    }
    // Beyond the robot's tip (15, 0) mm, diagonally: the cap's rim at (18, 4) mm is
    // nearest, a 3-4-5 triangle away.
    let rim = magnet.body(Point3::new(21.5 * MM, 5.75 * MM, 0.0), Vector3::x_axis());
    assert!((rig.gap_margin(&rim, &robot) - (5.0 - 3.0) * MM).abs() < 1e-12);

    // Raised 4 mm above the robot's plane, lying in-plane over the robot: 4 - 1.75 mm.
    rig.magnet_height_mm = 4.0;
    let over = magnet.body(rig.magnet_center(Point2::new(0.0, 0.0)), Vector3::x_axis());
    assert!((over.center.z - 4.0 * MM).abs() < 1e-15);
    assert!((rig.gap_margin(&over, &robot) - (2.25 - 3.0) * MM).abs() < 1e-12);

    assert!(rig.gap_margin(&over, &[]).is_infinite());
}

//! The discrete energy's gradient and Hessian against finite differences, in a field with
//! strong gradients (point dipoles + a uniform field) on a multi-section robot.

mod rod_support;

use magplan::field::UniformField;
use magplan::rod::{BasePose, Contact, DiscreteRod, Discretisation, Loading, Robot, Walls};
use nalgebra::{DMatrix, Point2, Point3, Vector3};
use rod_support::{Dipole, Sum, section};

fn magnets() -> Sum {
    // Two N50 3.5 x 7 mm magnets as dipoles (m = B_r V / µ0 ≈ 0.076 A·m²) and 5 mT.
    Sum(vec![
        Box::new(Dipole {
            at: Point3::new(0.012, 0.011, 0.0),
            m: Vector3::new(0.0, -0.076, 0.0),
        }),
        Box::new(Dipole {
            at: Point3::new(0.030, -0.009, 0.0),
            m: Vector3::new(0.054, 0.054, 0.0),
        }),
        Box::new(UniformField::everywhere(Vector3::new(0.0, 0.005, 0.0))),
    ])
}

fn robot() -> Robot {
    let mut tip = section(0.012, 1e-9, 5e-3);
    tip.magnetization_angle_deg = 30.0;
    Robot {
        sections: vec![section(0.005, 4e-9, 0.0), tip, section(0.008, 0.6e-9, 3e-3)],
    }
}

/// The robot of [`robot`] in 1 mm elements.
fn discretised() -> DiscreteRod {
    DiscreteRod::new(
        &robot(),
        &Discretisation {
            max_element_length_m: 1e-3,
            min_elements: 1,
        },
    )
}

/// Checks the gradient against central differences of the energy (to 1e-6 of its largest
/// entry) and returns the Hessian by central differences of the gradient.
fn finite_differences(
    rod: &DiscreteRod,
    load: &Loading,
    theta: &[f64],
    ev: &magplan::rod::Evaluation,
) -> DMatrix<f64> {
    let n = rod.elements();
    let eps = 1e-6;
    let shifted = |k: usize, by: f64| {
        let mut t = theta.to_vec();
        t[k] += by;
        t
    };
    let gmax = ev.gradient.amax();
    for k in 0..n {
        let fd = (rod.energy(load, &shifted(k, eps)) - rod.energy(load, &shifted(k, -eps)))
            / (2.0 * eps);
        assert!(
            (fd - ev.gradient[k]).abs() < 1e-6 * gmax,
            "gradient {k}: {fd} vs {}",
            ev.gradient[k]
        );
    }
    let mut fd_h = DMatrix::zeros(n, n);
    for k in 0..n {
        let gp = rod.evaluate(load, &shifted(k, eps), None).gradient;
        let gm = rod.evaluate(load, &shifted(k, -eps), None).gradient;
        fd_h.set_column(k, &((gp - gm) / (2.0 * eps)));
    }
    fd_h
}

#[test]
fn gradient_and_hessian_match_finite_differences() {
    let rod = discretised();
    let field = magnets();
    let load = Loading {
        field: &field,
        base: BasePose::new(Point2::new(-0.001, 0.002), 0.2),
        load_scale: 0.8,
        contact: None,
    };
    let n = rod.elements();
    let theta: Vec<f64> = (0..n)
        .map(|j| 0.2 + 0.9 * (j as f64 / n as f64).powi(2))
        .collect();
    let ev = rod.evaluate(&load, &theta, Some(1e-7));
    assert!((ev.energy - rod.energy(&load, &theta)).abs() <= 1e-15 * ev.energy.abs());

    let fd_h = finite_differences(&rod, &load, &theta, &ev);
    let diff = (&fd_h - &ev.hessian).amax();
    // The magnetic part alone, to show the tolerance is tight against what is checked.
    let hmag = rod
        .evaluate(
            &Loading {
                load_scale: 0.0,
                ..load
            },
            &theta,
            Some(1e-7),
        )
        .hessian;
    let mag_scale = (&ev.hessian - hmag).amax();
    assert!(
        mag_scale > 1e-3 * ev.hessian.amax(),
        "the field must matter in this test"
    );
    // Everything is exact but ∇∇(m·B), by forward differences of step δ: error O(δ).
    assert!(
        diff < 1e-4 * mag_scale,
        "Hessian off by {diff} (magnetic part {mag_scale})"
    );
    let finer = (&fd_h - rod.evaluate(&load, &theta, Some(2.5e-8)).hessian).amax();
    assert!(
        diff / finer > 3.0,
        "δ/4 should cut the error ~4x: {diff} -> {finer}"
    );
    assert!((&ev.hessian - ev.hessian.transpose()).amax() < 1e-12 * ev.hessian.amax());
}

/// The half-plane `normal·p < offset` is solid.
struct HalfPlane {
    normal: nalgebra::Vector2<f64>,
    offset: f64,
}

impl Walls for HalfPlane {
    fn wall_distance(&self, p: &Point2<f64>) -> f64 {
        self.normal.dot(&p.coords) - self.offset
    }
}

#[test]
fn wall_contact_gradient_and_hessian_match_finite_differences() {
    let rod = discretised();
    let field = magnets();
    let base = BasePose::new(Point2::new(-0.001, 0.002), 0.2);
    let n = rod.elements();
    let theta: Vec<f64> = (0..n)
        .map(|j| 0.2 + 0.9 * (j as f64 / n as f64).powi(2))
        .collect();
    // A tilted wall that a third of the nodes reach into, none within 1 µm of touching
    // (the penalty's kink, where second differences do not apply).
    let nodes = rod.centerline(&base, &theta);
    let normal = nalgebra::Vector2::new(-0.6, 0.8);
    let mut heights: Vec<f64> = nodes[1..].iter().map(|p| normal.dot(&p.coords)).collect();
    heights.sort_by(f64::total_cmp);
    let walls = HalfPlane {
        normal,
        offset: 0.5 * (heights[n / 3] + heights[n / 3 + 1]) - 0.3e-3,
    };
    let contact = Contact {
        walls: &walls,
        radius_m: 0.3e-3,
        stiffness_n_per_m2: 1e3,
    };
    let touching: Vec<f64> = nodes[1..]
        .iter()
        .map(|p| contact.radius_m - walls.wall_distance(p))
        .collect();
    assert!(touching.iter().filter(|&&phi| phi > 0.0).count() >= n / 3);
    assert!(touching.iter().all(|phi| phi.abs() > 1e-6));
    let load = Loading {
        field: &field,
        base,
        load_scale: 0.8,
        contact: Some(&contact),
    };
    let free = Loading {
        contact: None,
        ..load
    };
    let ev = rod.evaluate(&load, &theta, Some(1e-7));
    let ev_free = rod.evaluate(&free, &theta, Some(1e-7));
    assert!((ev.energy - rod.energy(&load, &theta)).abs() <= 1e-15 * ev.energy.abs());
    let wall_scale = (&ev.hessian - &ev_free.hessian).amax();
    assert!(
        wall_scale > 0.1 * ev_free.hessian.amax(),
        "the walls must matter in this test: {wall_scale} vs {}",
        ev_free.hessian.amax()
    );

    let fd_h = finite_differences(&rod, &load, &theta, &ev);
    // A flat wall has no curvature, so the Gauss–Newton wall Hessian is exact: what is left
    // is the field's forward-difference term, as in the test above.
    let mag_scale = (&ev_free.hessian
        - rod
            .evaluate(
                &Loading {
                    load_scale: 0.0,
                    ..free
                },
                &theta,
                Some(1e-7),
            )
            .hessian)
        .amax();
    let diff = (&fd_h - &ev.hessian).amax();
    assert!(
        diff < 1e-4 * mag_scale + 1e-7 * wall_scale,
        "Hessian off by {diff} (magnetic part {mag_scale}, walls {wall_scale})"
    );
    assert!((&ev.hessian - ev.hessian.transpose()).amax() < 1e-12 * ev.hessian.amax());
}

//! Shared by the rod tests: a point-dipole field with analytic gradient (independent of the
//! library's field code), the uniform magnetic elastica by shooting (independent of the rod
//! solver), and single-section robots with a chosen load q.
#![allow(dead_code)]

use magplan::field::{FieldSample, FieldSource};
use magplan::rod::{Discretisation, Magnetization, Robot, Section, SolverSettings, Stiffness};
use nalgebra::{Matrix3, Point3, Vector3};

const MU0_OVER_4PI: f64 = 1e-7;

/// An ideal point dipole of moment `m` (A·m²) at `at`.
#[derive(Debug, Clone, Copy)]
pub struct Dipole {
    pub at: Point3<f64>,
    pub m: Vector3<f64>,
}

impl FieldSource for Dipole {
    fn field_and_gradient(&self, p: &Point3<f64>) -> FieldSample {
        let r = p - self.at;
        let r2 = r.norm_squared();
        let rn = r2.sqrt();
        let r5 = r2 * r2 * rn;
        let mr = self.m.dot(&r);
        let b = MU0_OVER_4PI * (3.0 * r * mr / r5 - self.m / (r2 * rn));
        let mut g = Matrix3::zeros();
        for i in 0..3 {
            for j in 0..3 {
                let d = if i == j { 1.0 } else { 0.0 };
                g[(i, j)] = MU0_OVER_4PI
                    * (3.0 * (d * mr + r[i] * self.m[j] + self.m[i] * r[j]) / r5
                        - 15.0 * r[i] * r[j] * mr / (r5 * r2));
            }
        }
        FieldSample { b, gradient: g }
    }
}

/// A sum of sources.
#[derive(Debug)]
pub struct Sum(pub Vec<Box<dyn FieldSource>>);

impl FieldSource for Sum {
    fn field_and_gradient(&self, p: &Point3<f64>) -> FieldSample {
        self.0
            .iter()
            .fold(FieldSample::zero(), |acc, s| acc + s.field_and_gradient(p))
    }
}

/// A section of given length (m), EI (N·m²) and moment per length A·M (A·m), 0.6 mm thick.
pub fn section(length_m: f64, ei: f64, moment_per_length: f64) -> Section {
    let d = 0.6e-3f64;
    let area = std::f64::consts::PI * d * d / 4.0;
    Section {
        length_mm: length_m * 1e3,
        diameter_mm: d * 1e3,
        stiffness: Stiffness::BendingStiffnessNm2(ei),
        magnetization: Magnetization::KiloAmperePerMetre(moment_per_length / area / 1e3),
        magnetization_angle_deg: 0.0,
    }
}

/// A uniform 25 mm rod with EI = 1e-9 N·m² whose load in a field of `b` tesla is `q`.
pub fn uniform_rod(q: f64, b: f64) -> Robot {
    let (l, ei) = (0.025, 1e-9);
    Robot {
        sections: vec![section(l, ei, q * ei / (b * l * l))],
    }
}

/// θ'' = −q sin(φ − θ) on s ∈ [0, 1] from θ(0) = 0, θ'(0) = κ0 by classical RK4 with
/// `steps` steps; returns θ(1) and whether θ' stayed positive all along.
fn shoot(q: f64, phi: f64, kappa0: f64, steps: usize) -> (f64, bool) {
    let f = |y: [f64; 2]| [y[1], -q * (phi - y[0]).sin()];
    let h = 1.0 / steps as f64;
    let mut y = [0.0, kappa0];
    for _ in 0..steps {
        let k1 = f(y);
        let k2 = f([y[0] + 0.5 * h * k1[0], y[1] + 0.5 * h * k1[1]]);
        let k3 = f([y[0] + 0.5 * h * k2[0], y[1] + 0.5 * h * k2[1]]);
        let k4 = f([y[0] + h * k3[0], y[1] + h * k3[1]]);
        y[0] += h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]);
        y[1] += h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]);
        if y[1] <= 0.0 {
            return (y[0], false);
        }
    }
    (y[0], true)
}

/// Tip angle of the stable uniform-field elastica θ'' + q sin(φ − θ) = 0, θ(0) = 0,
/// θ'(1) = 0, for φ ∈ (0, π]: shooting on κ0 = θ'(0). On the stable branch θ rises
/// monotonically and θ' first vanishes exactly at the tip: a smaller κ0 turns back before
/// the tip, a larger one is still turning there. Bisection on that, from
/// κ0 ∈ (0, √(2q(1 − cos φ))] (the first integral's bound); RK4 with 20000 steps
/// (error ≪ 1e-9 rad for q ≤ 30).
pub fn elastica_tip_angle(q: f64, phi: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, (2.0 * q * (1.0 - phi.cos())).sqrt() * (1.0 + 1e-9));
    assert!(
        shoot(q, phi, hi, 20_000).1,
        "bound too small for q={q}, phi={phi}"
    );
    for _ in 0..64 {
        let mid = 0.5 * (lo + hi);
        if shoot(q, phi, mid, 20_000).1 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    shoot(q, phi, hi, 20_000).0
}

/// Settings for reference comparisons: exactly `elements` elements, tolerance 1e-10 rad.
pub fn fine(elements: usize) -> SolverSettings {
    SolverSettings {
        discretisation: Discretisation {
            max_element_length_m: 1.0,
            min_elements: elements,
        },
        tolerance_rad: 1e-10,
        ..SolverSettings::default()
    }
}

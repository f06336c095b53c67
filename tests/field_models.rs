//! The field models against references that share no code with them: magpylib's cylinder
//! (committed data), the dipole far field, finite differences, Maxwell's equations and
//! rotation symmetry.

use magplan::field::{CylinderMagnet, Dipole, FieldSource};
use nalgebra::{Matrix3, Point3, Rotation3, Vector3};
use proptest::prelude::*;

fn magnet(
    center_mm: [f64; 3],
    direction: [f64; 3],
    d_mm: f64,
    l_mm: f64,
    br: f64,
) -> CylinderMagnet {
    CylinderMagnet::new(
        Point3::from(center_mm.map(|c| c * 1e-3)),
        Vector3::from(direction),
        d_mm * 1e-3,
        l_mm * 1e-3,
        br,
    )
    .unwrap()
}

fn rig_magnet() -> CylinderMagnet {
    magnet([1.0, -2.0, 0.5], [0.3, 0.9, -0.2], 3.5, 7.0, 1.42)
}

/// magpylib 6.3 values (tests/reference/field_magpylib.py) at points outside, inside, near
/// the axis, near the rim (down to 1e-6 radii) and near the faces, for five poses.
///
/// Agreement is 1e-10 relative, except where the problem itself is worse conditioned:
/// a rounding of the input point (ε‖x‖) moves B by ε·κ relative, κ = ‖x‖‖∇B‖/‖B‖, which
/// reaches 1e6 within 1e-6 radii of the rim. There the bound is 8 ε κ.
#[test]
fn agrees_with_magpylib_to_1e_10() {
    let text = include_str!("data/field_magpylib.csv");
    let mut worst = std::collections::BTreeMap::<String, f64>::new();
    let mut rows = 0;
    for line in text.lines().skip(1) {
        let mut fields = line.split(',');
        let kind = fields.next().unwrap().to_string();
        let v: Vec<f64> = fields.map(|f| f.parse().unwrap()).collect();
        let m = magnet([v[0], v[1], v[2]], [v[3], v[4], v[5]], v[6], v[7], v[8]);
        let p = Point3::new(v[9], v[10], v[11]) * 1e-3;
        let expect = Vector3::new(v[12], v[13], v[14]);
        let sample = m.field_and_gradient(&p);
        let kappa = p.coords.norm() * sample.gradient.norm() / expect.norm();
        let tol = 1e-10f64.max(8.0 * f64::EPSILON * kappa);
        for (path, b) in [("field", m.field(&p)), ("field_and_gradient", sample.b)] {
            let err = (b - expect).norm() / expect.norm();
            assert!(
                err < tol,
                "{path}, {kind} point {line}: relative difference {err:e} > {tol:e}"
            );
            let w = worst.entry(kind.clone()).or_default();
            *w = w.max(err / tol * 1e-10);
        }
        rows += 1;
    }
    assert!(rows > 300);
    assert_eq!(worst.len(), 6, "all kinds present: {worst:?}");
    if std::env::var_os("MAGPLAN_SHOW").is_some() {
        println!("worst difference per kind, in units of the bound × 1e-10: {worst:#?}");
    }
}

/// The exact field approaches the dipole's: the relative difference falls as (size/r)².
#[test]
fn far_field_converges_to_the_dipole_at_second_order() {
    let m = rig_magnet();
    let dipole = Dipole::from(&m);
    let dir = Vector3::new(0.4, -0.3, 0.8).normalize();
    let rel = |r: f64| {
        let p = m.center() + dir * r;
        (m.field(&p) - dipole.field(&p)).norm() / dipole.field(&p).norm()
    };
    let mut prev = rel(0.02);
    for k in 1..5 {
        let r = 0.02 * 2f64.powi(k);
        let now = rel(r);
        let order = (prev / now).log2();
        assert!((order - 2.0).abs() < 0.05, "r = {r} m: order {order}");
        prev = now;
    }
    let size = (3.5e-3f64).hypot(7e-3);
    assert!(prev < (size / 0.32).powi(2), "{prev}");
}

fn finite_difference_gradient(s: &dyn FieldSource, p: &Point3<f64>, h: f64) -> Matrix3<f64> {
    // Sixth-order central differences: error O(h⁶).
    let w = [(1.0, 45.0), (2.0, -9.0), (3.0, 1.0)];
    let mut g = Matrix3::zeros();
    for j in 0..3 {
        let mut col = Vector3::zeros();
        for (k, c) in w {
            let mut e = Vector3::zeros();
            e[j] = k * h;
            col += (s.field(&(p + e)) - s.field(&(p - e))) * c;
        }
        g.set_column(j, &(col / (60.0 * h)));
    }
    g
}

fn sample_points() -> Vec<Point3<f64>> {
    let m = rig_magnet();
    let mut pts = vec![m.center() + Vector3::new(1e-4, 2e-4, -3e-4)]; // inside
    let mut state = 12345u64;
    let mut rnd = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    while pts.len() < 40 {
        let p = m.center() + Vector3::new(rnd(), rnd(), rnd()) * 0.04;
        if m.surface_distance(&p).abs() > 5e-4 {
            pts.push(p);
        }
    }
    pts.push(m.center() + m.direction().into_inner() * 6e-3); // on the axis, outside
    pts
}

#[test]
fn gradients_match_high_order_finite_differences() {
    let m = rig_magnet();
    let d = Dipole::from(&m);
    for p in sample_points() {
        for (name, s) in [("cylinder", &m as &dyn FieldSource), ("dipole", &d)] {
            let exact = s.field_and_gradient(&p).gradient;
            // Steps well inside the distance to the nearest singularity (surface, centre).
            let h = 2e-5f64.min(0.005 * (p - m.center()).norm());
            let fd = finite_difference_gradient(s, &p, h);
            let err = (exact - fd).norm() / exact.norm();
            assert!(err < 1e-8, "{name} at {p:?}: relative difference {err:e}");
        }
    }
}

/// ∇·B = 0 everywhere and ∇×B = 0 away from currents: in and around a uniformly
/// magnetised cylinder (its equivalent current is on the side surface only).
#[test]
fn field_is_divergence_and_curl_free_off_the_surface() {
    let m = rig_magnet();
    for p in sample_points() {
        let g = m.field_and_gradient(&p).gradient;
        let scale = g.norm();
        assert!(g.trace().abs() < 1e-12 * scale, "div at {p:?}");
        assert!((g - g.transpose()).norm() < 1e-12 * scale, "curl at {p:?}");
    }
}

fn rotation() -> impl Strategy<Value = Rotation3<f64>> {
    (-3.2..3.2f64, -3.2..3.2f64, -3.2..3.2f64)
        .prop_map(|(a, b, c)| Rotation3::from_euler_angles(a, b, c))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    /// Rotating the magnet and the point together rotates B and the gradient:
    /// B'(Q p) = Q B(p), G' = Q G Qᵀ. The rotated magnet's local frame differs from the
    /// first one's by a turn about the axis, so this also checks axisymmetry.
    #[test]
    fn rotating_magnet_and_points_rotates_the_field(
        q in rotation(),
        dir in (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64),
        off in (-0.02..0.02f64, -0.02..0.02f64, -0.02..0.02f64),
    ) {
        let dir = Vector3::new(dir.0, dir.1, dir.2);
        prop_assume!(dir.norm() > 0.1);
        let m = CylinderMagnet::new(Point3::new(0.003, -0.001, 0.002), dir, 3.5e-3, 7e-3, 1.42).unwrap();
        let p = m.center() + Vector3::new(off.0, off.1, off.2);
        prop_assume!(m.surface_distance(&p) > 1e-4);
        let qm = CylinderMagnet::new(q * m.center(), q * dir, 3.5e-3, 7e-3, 1.42).unwrap();
        let s = m.field_and_gradient(&p);
        let t = qm.field_and_gradient(&(q * p));
        let qm3 = q.matrix();
        prop_assert!((t.b - qm3 * s.b).norm() <= 1e-12 * s.b.norm());
        prop_assert!((t.gradient - qm3 * s.gradient * qm3.transpose()).norm() <= 1e-11 * s.gradient.norm());
    }
}

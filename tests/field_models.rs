//! The field models against references that share no code with them: magpylib's cylinder
//! (committed data), the dipole far field, finite differences, Maxwell's equations,
//! rotation symmetry, and a current-loop quadrature (also for the planner's table of the
//! exact field).

use magplan::field::{CylinderMagnet, CylinderTable, Dipole, FieldSource, TabulatedCylinder};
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

/// Gauss-Legendre nodes and weights on [−1, 1] (Newton on P_n).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            loop {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    (p0, p1) = (p1, p2);
                }
                let dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    let w = 2.0 / ((1.0 - x * x) * dp * dp);
                    return (x, w);
                }
            }
        })
        .collect()
}

/// A slow reference that shares nothing with the Derby-Olbert code: the magnet as its
/// equivalent surface current K = M on the side, summed as circular loops (the loop field
/// in Legendre's K and E, Simpson et al. 2001) with composite Gauss-Legendre quadrature
/// along the axis. Local frame (axis z), SI.
fn cylinder_by_current_loops(a: f64, half_length: f64, br: f64, rho: f64, z: f64) -> (f64, f64) {
    let nodes = gauss_legendre(24);
    let panels = 64;
    let current_per_length = br / magplan::units::MU_0; // K = M = B_r/µ0, A/m
    let (mut b_rho, mut b_z) = (0.0, 0.0);
    for panel in 0..panels {
        let lo = -half_length + 2.0 * half_length * panel as f64 / panels as f64;
        let h = half_length / panels as f64;
        for &(x, w) in &nodes {
            let zl = z - (lo + h * (x + 1.0));
            let current = current_per_length * h * w;
            let c = magplan::units::MU_0 * current / std::f64::consts::PI;
            let r2 = a * a + rho * rho + zl * zl;
            let alpha2 = r2 - 2.0 * a * rho;
            let beta2 = r2 + 2.0 * a * rho;
            let beta = beta2.sqrt();
            let m = 1.0 - alpha2 / beta2;
            let (k, e) = (ellip::ellipk(m).unwrap(), ellip::ellipe(m).unwrap());
            b_z += c / (2.0 * alpha2 * beta) * ((a * a - rho * rho - zl * zl) * e + alpha2 * k);
            if rho > 0.0 {
                b_rho += c * zl / (2.0 * alpha2 * beta * rho)
                    * ((a * a + rho * rho + zl * zl) * e - alpha2 * k);
            }
        }
    }
    (b_rho, b_z)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// The exact cylinder against the slow current-loop reference, inside and outside,
    /// for several aspect ratios (points kept 0.2 radii off the side surface, where the
    /// quadrature would need more panels).
    #[test]
    fn matches_a_sum_of_current_loops(
        aspect in 0.2..5.0f64,
        rho_over_a in 0.0..4.0f64,
        z_over_b in -3.0..3.0f64,
    ) {
        prop_assume!((rho_over_a - 1.0).abs() > 0.2);
        let (a, b, br) = (1.75e-3, 1.75e-3 * aspect, 1.42);
        let m = CylinderMagnet::new(Point3::origin(), Vector3::z(), 2.0 * a, 2.0 * b, br).unwrap();
        let (rho, z) = (rho_over_a * a, z_over_b * b);
        let (b_rho, b_z) = cylinder_by_current_loops(a, b, br, rho, z);
        let got = m.field(&Point3::new(rho, 0.0, z));
        let scale = b_rho.hypot(b_z);
        prop_assert!((got.x - b_rho).abs() < 1e-11 * scale, "B_ρ {} vs {b_rho}", got.x);
        prop_assert!((got.z - b_z).abs() < 1e-11 * scale, "B_z {} vs {b_z}", got.z);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// The table the planner searches with (`FieldModel::Tabulated`) against the same slow
    /// current-loop reference, beyond the rig's gap (3 mm) plus the robot's radius from
    /// the rig's magnet, out to 120 mm (past the table, where it hands over to the exact
    /// model).
    #[test]
    fn the_table_matches_a_sum_of_current_loops_beyond_the_gap(
        near in proptest::bool::ANY,
        u in 0.0..1.0f64,
        v in -1.0..1.0f64,
    ) {
        let (a, b, br) = (1.75e-3, 3.5e-3, 1.42);
        let m = CylinderMagnet::new(Point3::origin(), Vector3::z(), 2.0 * a, 2.0 * b, br).unwrap();
        // Half the points within 15 mm of the centre, half out to 120 mm.
        let extent = if near { 0.015 } else { 0.12 };
        let (rho, z) = (u * extent, v * extent);
        prop_assume!(m.surface_distance(&Point3::new(rho, 0.0, z)) >= 3.3e-3);
        let table = CylinderTable::shared(2.0 * a, 2.0 * b);
        let got = TabulatedCylinder { magnet: &m, table: &table }.field(&Point3::new(rho, 0.0, z));
        let (b_rho, b_z) = cylinder_by_current_loops(a, b, br, rho, z);
        let scale = b_rho.hypot(b_z);
        prop_assert!((got.x - b_rho).abs() < 1e-6 * scale, "B_ρ {} vs {b_rho} at ({rho}, {z})", got.x);
        prop_assert!((got.z - b_z).abs() < 1e-6 * scale, "B_z {} vs {b_z} at ({rho}, {z})", got.z);
    }
}

/// The gradient against sixth-order differences of the current-loop reference, on and
/// near the cylinder ρ = a beyond the ends (where Bulirsch's recurrence alone loses the
/// derivative's digits) and far along the axis. The reference's own error grows far away.
#[test]
fn gradient_matches_the_current_loop_reference_near_rho_equal_a() {
    let (a, b, br) = (1.75e-3, 3.5e-3, 1.42);
    let m = CylinderMagnet::new(Point3::origin(), Vector3::z(), 2.0 * a, 2.0 * b, br).unwrap();
    let reference = |rho: f64, z: f64| cylinder_by_current_loops(a, b, br, rho, z);
    for z_over_b in [-2.0, 7.0, 30.0] {
        for eps in [1e-1, 1e-2, 1e-4, 1e-6, 1e-8, -1e-6, -0.5] {
            let (rho, z) = (a * (1.0 + eps), z_over_b * b);
            let h = 1e-3 * z.abs();
            let diff = |f: &dyn Fn(f64) -> (f64, f64)| {
                let (mut dr, mut dz) = (0.0, 0.0);
                for (k, c) in [(1.0, 45.0), (2.0, -9.0), (3.0, 1.0)] {
                    let (p, q) = (f(k * h), f(-k * h));
                    dr += c * (p.0 - q.0);
                    dz += c * (p.1 - q.1);
                }
                (dr / (60.0 * h), dz / (60.0 * h))
            };
            let (dbr_dr, dbz_dr) = diff(&|t| reference(rho + t, z));
            let (dbr_dz, dbz_dz) = diff(&|t| reference(rho, z + t));
            let expect = Matrix3::new(
                dbr_dr,
                0.0,
                dbr_dz,
                0.0,
                reference(rho, z).0 / rho,
                0.0,
                dbz_dr,
                0.0,
                dbz_dz,
            );
            let got = m.field_and_gradient(&Point3::new(rho, 0.0, z)).gradient;
            let err = (got - expect).norm() / expect.norm();
            let tol = 2e-12 * z_over_b.powi(2).max(1.0);
            assert!(
                err < tol,
                "z = {z_over_b} b, ρ = (1 + {eps:e}) a: relative error {err:e}"
            );
        }
    }
}

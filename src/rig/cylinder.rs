//! A magnet's body as a solid finite cylinder, and exact distances from it to points and
//! to the robot's centerline.
//!
//! Written by hand: the closed form is a few lines, and parry's 3-D crate (which has it)
//! is not a dependency.

use nalgebra::{Point2, Point3, Unit, Vector3};

/// A solid circular cylinder (SI: m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cylinder {
    /// Centre of the cylinder, m.
    pub center: Point3<f64>,
    /// Unit vector along the axis (for a magnet: its magnetisation direction).
    pub axis: Unit<Vector3<f64>>,
    /// Radius, m.
    pub radius: f64,
    /// Half the length along the axis, m.
    pub half_length: f64,
}

/// The closest approach of a polyline to a cylinder's surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Approach {
    /// Signed distance from the surface, m: negative where the polyline enters the body.
    pub distance: f64,
    /// The polyline's point of closest approach, m.
    pub point: Point3<f64>,
    /// Index of the segment it lies on (segment i joins points i and i + 1).
    pub segment: usize,
}

impl Cylinder {
    /// Height of the body's lowest point, m.
    pub fn lowest_z(&self) -> f64 {
        let u = self.axis.into_inner();
        // The lowest point of the rim: the cap centre's height less the radius times the
        // rim's vertical reach, sqrt(1 − u_z²).
        self.center.z
            - self.half_length * u.z.abs()
            - self.radius * (1.0 - u.z * u.z).max(0.0).sqrt()
    }

    /// The body's footprint in the plane z = 0 (its vertical projection) for a horizontal
    /// axis: the rectangle of its length by its diameter, corners counter-clockwise, m.
    /// (A tilted axis is projected as if horizontal, which over-covers: magnets in this
    /// rig are always held with their axis in the plane.)
    pub fn footprint(&self) -> [Point2<f64>; 4] {
        let u = self.axis.into_inner();
        let along = nalgebra::Vector2::new(u.x, u.y);
        let along = if along.norm() > 0.0 {
            along.normalize()
        } else {
            nalgebra::Vector2::x()
        };
        let across = nalgebra::Vector2::new(-along.y, along.x);
        let c = Point2::new(self.center.x, self.center.y);
        let (a, r) = (along * self.half_length, across * self.radius);
        [c - a - r, c + a - r, c + a + r, c - a + r]
    }

    /// Exact signed distance from `p` to the surface, m: positive outside, negative inside.
    ///
    /// ```
    /// use magplan::rig::Cylinder;
    /// use nalgebra::{Point3, Vector3};
    /// let magnet = Cylinder {
    ///     center: Point3::origin(),
    ///     axis: Vector3::x_axis(),
    ///     radius: 1.75e-3,
    ///     half_length: 3.5e-3,
    /// };
    /// // Beyond the rim: the nearest surface point is the cap's edge.
    /// let d = magnet.signed_distance(&Point3::new(6.5e-3, 5.75e-3, 0.0));
    /// assert!((d - 5e-3).abs() < 1e-15);
    /// assert!((magnet.signed_distance(&Point3::origin()) + 1.75e-3).abs() < 1e-15);
    /// ```
    pub fn signed_distance(&self, p: &Point3<f64>) -> f64 {
        let (axial, radial) = self.local(p);
        let over_cap = axial.abs() - self.half_length;
        let over_side = radial - self.radius;
        if over_cap <= 0.0 && over_side <= 0.0 {
            over_cap.max(over_side)
        } else {
            let (a, r) = (over_cap.max(0.0), over_side.max(0.0));
            (a * a + r * r).sqrt()
        }
    }

    /// Gradient of [`Cylinder::signed_distance`] with respect to `p`: the unit outward
    /// normal of the nearest surface point (outside) or of the nearest face (inside). Moving
    /// the cylinder by δ changes the distance by −gradient·δ, which linearises the
    /// magnet-robot gap for an optimiser. On the axis inside, where the side's normal is
    /// not unique, it is the cap's normal.
    pub fn distance_gradient(&self, p: &Point3<f64>) -> Vector3<f64> {
        let u = self.axis.into_inner();
        let rel = p - self.center;
        let axial = rel.dot(&u);
        let radial_vec = rel - u * axial;
        let radial = radial_vec.norm();
        let over_cap = axial.abs() - self.half_length;
        let over_side = radial - self.radius;
        let cap_normal = u * axial.signum();
        if radial == 0.0 {
            return cap_normal;
        }
        let side_normal = radial_vec / radial;
        if over_cap <= 0.0 && over_side <= 0.0 {
            if over_cap >= over_side {
                cap_normal
            } else {
                side_normal
            }
        } else {
            let (a, r) = (over_cap.max(0.0), over_side.max(0.0));
            (cap_normal * a + side_normal * r) / a.hypot(r)
        }
    }

    /// The closest approach of the robot's centerline (points in the plane z = 0, joined by
    /// straight segments) to the surface, or `None` for no points. The signed distance of a
    /// convex body is convex along a segment, so each segment's minimum is found exactly
    /// (to 10⁻¹⁰ m) by golden-section search; segments that cannot beat the best so far are
    /// skipped (the distance is 1-Lipschitz).
    pub fn approach(&self, polyline: &[Point2<f64>]) -> Option<Approach> {
        let at = |p: &Point2<f64>| Point3::new(p.x, p.y, 0.0);
        let vertex: Vec<f64> = polyline
            .iter()
            .map(|p| self.signed_distance(&at(p)))
            .collect();
        // Start from the nearest vertex, so that far segments are skipped at once.
        let (k, &d) = vertex
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))?;
        let mut best = Approach {
            distance: d,
            point: at(&polyline[k]),
            segment: k.min(polyline.len().saturating_sub(2)),
        };
        for (i, w) in polyline.windows(2).enumerate() {
            let (a, b) = (at(&w[0]), at(&w[1]));
            let len = (b - a).norm();
            if 0.5 * (vertex[i] + vertex[i + 1] - len) >= best.distance {
                continue;
            }
            let (t, d) = self.minimise_on_segment(&a, &b, len);
            if d < best.distance {
                best = Approach {
                    distance: d,
                    point: a + (b - a) * t,
                    segment: i,
                };
            }
        }
        Some(best)
    }

    /// Axial coordinate and radial distance of `p` in the cylinder's frame.
    fn local(&self, p: &Point3<f64>) -> (f64, f64) {
        let rel = p - self.center;
        let axial = rel.dot(&self.axis);
        let radial = (rel - self.axis.into_inner() * axial).norm();
        (axial, radial)
    }

    /// Golden-section search of the convex signed distance on segment ab.
    fn minimise_on_segment(&self, a: &Point3<f64>, b: &Point3<f64>, len: f64) -> (f64, f64) {
        const INV_PHI: f64 = 0.618_033_988_749_894_9;
        let f = |t: f64| self.signed_distance(&(a + (b - a) * t));
        let (mut lo, mut hi) = (0.0, 1.0);
        let mut x1 = hi - INV_PHI * (hi - lo);
        let mut x2 = lo + INV_PHI * (hi - lo);
        let (mut f1, mut f2) = (f(x1), f(x2));
        while (hi - lo) * len > 1e-10 {
            if f1 <= f2 {
                hi = x2;
                (x2, f2) = (x1, f1);
                x1 = hi - INV_PHI * (hi - lo);
                f1 = f(x1);
            } else {
                lo = x1;
                (x1, f1) = (x2, f2);
                x2 = lo + INV_PHI * (hi - lo);
                f2 = f(x2);
            }
        }
        let t = 0.5 * (lo + hi);
        (t, f(t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::TAU;

    /// The surface sampled on a grid: side (angle × axial) and both caps (rings).
    fn surface_samples(c: &Cylinder, n: usize) -> Vec<Point3<f64>> {
        let u = c.axis.into_inner();
        let helper = if u.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let e1 = u.cross(&helper).normalize();
        let e2 = u.cross(&e1);
        let ring = |k: usize| {
            let t = TAU * k as f64 / n as f64;
            e1 * t.cos() + e2 * t.sin()
        };
        let mut pts = Vec::new();
        for k in 0..n {
            let r = ring(k);
            for j in 0..=n {
                let z = -c.half_length + 2.0 * c.half_length * j as f64 / n as f64;
                pts.push(c.center + u * z + r * c.radius);
            }
            for j in 0..n {
                let rho = c.radius * j as f64 / n as f64;
                pts.push(c.center + u * c.half_length + r * rho);
                pts.push(c.center - u * c.half_length + r * rho);
            }
        }
        pts
    }

    fn cylinder() -> impl Strategy<Value = Cylinder> {
        (
            (-0.01..0.01f64, -0.01..0.01f64, -0.005..0.005f64),
            (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64),
            (0.5e-3..3e-3f64, 0.5e-3..5e-3f64),
        )
            .prop_filter("axis must not vanish", |(_, a, _)| {
                a.0 * a.0 + a.1 * a.1 + a.2 * a.2 > 0.01
            })
            .prop_map(|(c, a, (radius, half_length))| Cylinder {
                center: Point3::new(c.0, c.1, c.2),
                axis: Unit::new_normalize(Vector3::new(a.0, a.1, a.2)),
                radius,
                half_length,
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn point_distance_matches_a_sampled_surface(
            c in cylinder(),
            p in (-0.015..0.015f64, -0.015..0.015f64, -0.01..0.01f64),
        ) {
            let n = 120;
            let p = Point3::new(p.0, p.1, p.2);
            let brute = surface_samples(&c, n)
                .iter()
                .map(|s| (s - p).norm())
                .fold(f64::INFINITY, f64::min);
            // Grid spacing bounds how far the nearest sample can be from the true nearest
            // surface point.
            let spacing = (TAU * c.radius / n as f64).hypot(2.0 * c.half_length / n as f64)
                .max(c.radius / n as f64);
            let exact = c.signed_distance(&p).abs();
            prop_assert!(exact <= brute + 1e-15, "exact {exact} brute {brute}");
            prop_assert!(brute - exact <= spacing, "exact {exact} brute {brute} h {spacing}");
        }

        #[test]
        fn polyline_approach_matches_dense_sampling(
            c in cylinder(),
            pts in prop::collection::vec((-0.015..0.015f64, -0.015..0.015f64), 2..6),
        ) {
            let line: Vec<_> = pts.iter().map(|&(x, y)| Point2::new(x, y)).collect();
            let found = c.approach(&line).unwrap();
            let mut brute = f64::INFINITY;
            for w in line.windows(2) {
                for k in 0..=2000 {
                    let t = k as f64 / 2000.0;
                    let q = w[0] + (w[1] - w[0]) * t;
                    brute = brute.min(c.signed_distance(&Point3::new(q.x, q.y, 0.0)));
                }
            }
            let step = line.windows(2).map(|w| (w[1] - w[0]).norm()).fold(0.0, f64::max) / 2000.0;
            prop_assert!(found.distance <= brute + 1e-10, "found {} brute {brute}", found.distance);
            prop_assert!(brute - found.distance <= step, "found {} brute {brute}", found.distance);
            let at = c.signed_distance(&found.point);
            prop_assert!((at - found.distance).abs() < 1e-15);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn gradient_matches_finite_differences(
            c in cylinder(),
            p in (-0.015..0.015f64, -0.015..0.015f64, -0.01..0.01f64),
        ) {
            let p = Point3::new(p.0, p.1, p.2);
            let g = c.distance_gradient(&p);
            prop_assert!((g.norm() - 1.0).abs() < 1e-12);
            let h = 1e-8;
            let fd = Vector3::from_fn(|i, _| {
                let mut dp = Vector3::zeros();
                dp[i] = h;
                (c.signed_distance(&(p + dp)) - c.signed_distance(&(p - dp))) / (2.0 * h)
            });
            // Away from the kinks of the signed distance (inside, where two faces are
            // equally near), central differences agree to O(h).
            let (axial, radial) = c.local(&p);
            let kink = (axial.abs() - c.half_length - (radial - c.radius)).abs() < 1e-6
                && axial.abs() < c.half_length && radial < c.radius;
            if !kink && radial > 1e-6 {
                prop_assert!((g - fd).norm() < 1e-6, "g {g} fd {fd}");
            }
        }
    }

    #[test]
    fn distances_in_each_region() {
        let c = Cylinder {
            center: Point3::new(1.0, 2.0, 0.5),
            axis: Vector3::z_axis(),
            radius: 1.0,
            half_length: 2.0,
        };
        let d = |x: f64, y: f64, z: f64| c.signed_distance(&Point3::new(1.0 + x, 2.0 + y, 0.5 + z));
        assert!((d(3.0, 0.0, 1.0) - 2.0).abs() < 1e-15); // side
        assert!((d(0.0, 0.5, -5.0) - 3.0).abs() < 1e-15); // cap
        assert!((d(4.0, 0.0, 6.0) - 5.0).abs() < 1e-15); // rim: 3-4-5
        assert!((d(0.0, 0.5, 1.9) + 0.1).abs() < 1e-12); // inside, near the cap
        assert!((d(0.0, 0.7, 0.0) + 0.3).abs() < 1e-12); // inside, near the side
        assert!(c.approach(&[]).is_none());
    }
}

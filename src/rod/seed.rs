//! The seed paper's own tip-angle models (seed 000 §II.B), kept for comparison with the
//! full solver ([`super::solve`]).
//!
//! - [`closed_form_tip_angle`]: eq. 16 for a uniform rod in a uniform field, solved for
//!   θ_end by quadrature and bisection. It is the exact continuum answer for that case (the
//!   full solver converges to it as the elements shrink), but it has no magnetic force, no
//!   field variation along the body and one stiffness and magnetisation.
//! - [`seed_shape`] with [`SeedModel::ClosedForm`]: eq. 16 applied to the free part with
//!   the field sampled once, at the middle of the straight (undeformed) free part; several
//!   sections are chained, each bending as a free cantilever from the previous one's tip.
//! - [`seed_shape`] with [`SeedModel::Superposition`]: the seed's treatment of a permanent
//!   magnet: the body cut into segments, each in the uniform field found at its middle
//!   (taken on the straight continuation of the previous segment), each bent by eq. 16 as
//!   if its tip were free, and the bending angles added. It departs from the full solver
//!   in three ways: the field is frozen per segment at a point the segment does not
//!   actually reach; a segment does not feel the moment that the distal segments transmit
//!   to it (each is a free cantilever, so stiffness-weighted coupling is lost); and the
//!   magnetic force (m·∇)B, strong near a permanent magnet, is ignored.

use nalgebra::{Point2, Vector2};

use super::{BasePose, Robot};
use crate::field::FieldSource;
use std::f64::consts::PI;

/// Gauss–Legendre 8-point nodes and weights on [−1, 1].
const GL8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

/// ∫_lo^hi f by 8-point Gauss–Legendre.
fn gauss(f: &impl Fn(f64) -> f64, lo: f64, hi: f64) -> f64 {
    let (c, r) = (0.5 * (hi + lo), 0.5 * (hi - lo));
    GL8.iter().map(|(x, w)| w * f(c + r * x)).sum::<f64>() * r
}

/// ∫_lo^1 f on panels halving toward 0 (the integrand below is nearly singular there when
/// the tip is almost aligned with the field).
fn graded(f: &impl Fn(f64) -> f64, lo: f64) -> f64 {
    let mut sum = 0.0;
    let mut hi = 1.0;
    for _ in 0..64 {
        let mid = 0.5 * hi;
        if mid <= lo {
            return sum + gauss(f, lo, hi);
        }
        sum += gauss(f, mid, hi);
        hi = mid;
    }
    sum + if lo < hi { gauss(f, lo, hi) } else { 0.0 }
}

/// Integrand of eq. 16 after θ = t(1 − w²), which removes the 1/√ singularity at θ = t:
/// dθ/√(cos(φ − t) − cos(φ − θ)) = 2tw dw / √(2 sin(a + tw²/2) sin(tw²/2)), a = φ − t.
fn eq16_integrand(phi: f64, t: f64) -> impl Fn(f64) -> f64 {
    move |w: f64| {
        let half = 0.5 * t * w * w;
        let d = 2.0 * (phi - t + half).sin() * half.sin();
        if d <= 0.0 {
            0.0
        } else {
            2.0 * t * w / d.sqrt()
        }
    }
}

/// Non-dimensional arc length √(1/(2q))·∫_0^θ dθ'/√(cos(φ − t) − cos(φ − θ')) at which the
/// eq. 15 elastica with tip angle t reaches angle θ = t(1 − w_lo²).
fn eq15_arc(q: f64, phi: f64, t: f64, w_lo: f64) -> f64 {
    graded(&eq16_integrand(phi, t), w_lo) / (2.0 * q).sqrt()
}

/// `angle` wrapped into (−π, π].
fn wrap(angle: f64) -> f64 {
    let a = angle.rem_euclid(2.0 * PI);
    if a > PI { a - 2.0 * PI } else { a }
}

/// Tip angle θ_end (rad, from the base tangent) of a uniform rod in a uniform field by the
/// seed's eq. 16: L = √(EI/(2MBA)) ∫_0^θ_end dθ/√(cos(φ − θ_end) − cos(φ − θ)), for the
/// load q = M·B·A·L²/(EI) and the field angle φ from the base tangent (the magnetisation).
/// The stable branch: θ_end between 0 and φ; 0 in an antiparallel field below q = π²/4.
///
/// ```
/// use magplan::rod::seed::closed_form_tip_angle;
/// let small = closed_form_tip_angle(0.01, 1.0);
/// assert!((small - 0.01 * 1.0f64.sin() / 2.0).abs() < 1e-4); // linear: θ_end ≈ q sin φ / 2
/// assert!((closed_form_tip_angle(1000.0, 1.0) - 1.0).abs() < 1e-6); // aligned
/// ```
pub fn closed_form_tip_angle(q: f64, phi: f64) -> f64 {
    let phi = wrap(phi);
    if q.is_nan() || q <= 0.0 || phi == 0.0 {
        return 0.0;
    }
    if phi < 0.0 {
        return -closed_form_tip_angle(q, -phi);
    }
    // F(t) = nondimensional length needed to reach tip angle t; increasing in t.
    let f = |t: f64| eq15_arc(q, phi, t, 0.0);
    let (mut lo, mut hi) = (0.0, phi);
    if phi >= PI && f(1e-9) >= 1.0 {
        return 0.0; // antiparallel, below the buckling load: straight
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if f(mid) < 1.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Which of the seed's models [`seed_shape`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeedModel {
    /// Eq. 16 in the field at the middle of the straight free part.
    ClosedForm,
    /// Eq. 16 per segment in the field at each segment's middle, angles added.
    Superposition {
        /// Segments per section (the seed does not say; 10 is a fine cut of 25 mm).
        segments_per_section: usize,
    },
}

/// The shape a seed model predicts.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedShape {
    /// Centerline from the base to the tip, m (each segment drawn as its eq. 15 elastica).
    pub centerline: Vec<Point2<f64>>,
    /// Tip tangent angle from the base heading, rad.
    pub tip_angle_rad: f64,
}

/// The seed's prediction for the free part `robot` clamped at `base` in `field`.
pub fn seed_shape(
    robot: &Robot,
    base: &BasePose,
    field: &dyn FieldSource,
    model: SeedModel,
) -> SeedShape {
    let uniform_b = {
        let half = 0.5 * robot.total_length_m();
        let t = Vector2::new(base.heading_rad.cos(), base.heading_rad.sin());
        let p = base.position + half * t;
        field.field(&nalgebra::Point3::new(p.x, p.y, 0.0))
    };
    let segments = match model {
        SeedModel::ClosedForm => 1,
        SeedModel::Superposition {
            segments_per_section,
        } => segments_per_section.max(1),
    };
    let mut x = base.position;
    let mut heading = base.heading_rad;
    let mut centerline = vec![x];
    for s in &robot.sections {
        let l = s.length_m() / segments as f64;
        let moment = s.moment_per_length_am();
        let ei = s.bending_stiffness_nm2();
        for _ in 0..segments {
            let t = Vector2::new(heading.cos(), heading.sin());
            let b = match model {
                SeedModel::ClosedForm => uniform_b,
                SeedModel::Superposition { .. } => {
                    let p = x + 0.5 * l * t;
                    field.field(&nalgebra::Point3::new(p.x, p.y, 0.0))
                }
            };
            let b_in_plane = Vector2::new(b.x, b.y);
            let q = moment * b_in_plane.norm() * l * l / ei;
            let phi = wrap(b.y.atan2(b.x) - heading - s.magnetization_angle_rad());
            let (points, bend) = segment_elastica(q, phi, l);
            for p in points.iter().skip(1) {
                let r = Vector2::new(
                    p.x * heading.cos() - p.y * heading.sin(),
                    p.x * heading.sin() + p.y * heading.cos(),
                );
                centerline.push(x + r);
            }
            x = *centerline.last().expect("segment has points");
            heading += bend;
        }
    }
    SeedShape {
        centerline,
        tip_angle_rad: heading - base.heading_rad,
    }
}

/// Points (in the segment's frame: base at 0, tangent along +x) of a segment of length
/// `l` bent by eq. 15 under load `q` at field angle `phi`, and its tip angle.
fn segment_elastica(q: f64, phi: f64, l: f64) -> (Vec<Point2<f64>>, f64) {
    let te = closed_form_tip_angle(q, phi);
    let samples = ((l / 0.25e-3).ceil() as usize).max(8);
    if te == 0.0 {
        let pts = (0..=samples)
            .map(|k| Point2::new(l * k as f64 / samples as f64, 0.0))
            .collect();
        return (pts, 0.0);
    }
    let (sign, t, phi) = if te < 0.0 {
        (-1.0, -te, -phi)
    } else {
        (1.0, te, phi)
    };
    // Angles θ_k = t(1 − w_k²) with w from 1 (base) to 0 (tip); s_k from eq. 15.
    let total = eq15_arc(q, phi, t, 0.0);
    let mut pts = vec![Point2::origin()];
    let (mut s_prev, mut th_prev) = (0.0, 0.0);
    for k in 1..=samples {
        let w = 1.0 - k as f64 / samples as f64;
        let th = t * (1.0 - w * w);
        let s = if k == samples {
            1.0
        } else {
            eq15_arc(q, phi, t, w) / total
        };
        let mid = 0.5 * (th + th_prev);
        let last = *pts.last().expect("has the base");
        pts.push(last + (s - s_prev) * l * Vector2::new(mid.cos(), sign * mid.sin()));
        s_prev = s;
        th_prev = th;
    }
    (pts, sign * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq16_reproduces_the_linear_small_load_limit_and_buckling() {
        // Linear theory: θ'' = −q sin φ gives θ_end = q sin φ / 2.
        for &phi in &[0.3, 1.5, 2.8] {
            let q = 1e-4;
            let t = closed_form_tip_angle(q, phi);
            assert!((t / (q * f64::sin(phi) / 2.0) - 1.0).abs() < 1e-3, "{t}");
        }
        let qc = PI * PI / 4.0;
        assert_eq!(closed_form_tip_angle(0.95 * qc, PI), 0.0);
        assert!(closed_form_tip_angle(1.1 * qc, PI) > 0.3);
        assert_eq!(
            closed_form_tip_angle(5.0, -1.0),
            -closed_form_tip_angle(5.0, 1.0)
        );
    }

    #[test]
    fn superposition_misses_the_distal_moment_in_a_uniform_field() {
        use crate::field::UniformField;
        use nalgebra::Vector3;
        let tip = Robot::default().free_part(0.025).unwrap();
        let base = BasePose::new(Point2::new(0.003, -0.002), 0.4);
        let field = UniformField::everywhere(Vector3::new(0.0, 0.005, 0.0));
        let closed = seed_shape(&tip, &base, &field, SeedModel::ClosedForm);
        let one = SeedModel::Superposition {
            segments_per_section: 1,
        };
        let ten = SeedModel::Superposition {
            segments_per_section: 10,
        };
        // One segment in a uniform field is eq. 16 itself.
        let single = seed_shape(&tip, &base, &field, one);
        assert!((single.tip_angle_rad - closed.tip_angle_rad).abs() < 1e-12);
        // Cut into free cantilevers, each bends only under its own torque: less in all.
        let cut = seed_shape(&tip, &base, &field, ten);
        assert!(
            cut.tip_angle_rad > 0.0 && cut.tip_angle_rad < 0.9 * closed.tip_angle_rad,
            "{} vs {}",
            cut.tip_angle_rad,
            closed.tip_angle_rad
        );
        let arc: f64 = cut
            .centerline
            .windows(2)
            .map(|w| (w[1] - w[0]).norm())
            .sum();
        assert!((arc - 0.025).abs() < 1e-9);
    }

    #[test]
    fn segment_shape_ends_at_its_length_with_its_tip_angle() {
        let (pts, te) = segment_elastica(5.0, 2.0, 0.025);
        let arc: f64 = pts.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        assert!((arc - 0.025).abs() < 1e-9);
        let last = pts[pts.len() - 1] - pts[pts.len() - 2];
        assert!((last.y.atan2(last.x) - te).abs() < 0.05);
    }
}

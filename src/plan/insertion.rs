//! The insertion model: where the robot's free part is clamped at each insertion depth.
//!
//! The robot is pushed in from the entry along the lumen centerline. At insertion depth `d`
//! (robot length past the entry) the free part is the distal magnetised length `ℓ`
//! (the 25 mm tip by default; `ℓ = d` while `d` is shorter). Its base is clamped at the
//! centerline point at arc length `d − ℓ`, along the centerline's tangent there; the body
//! behind it, 10⁴ times stiffer than the tip and unmagnetised, lies on the centerline.

use nalgebra::Point2;

use crate::phantom::{Centerline, Phantom};
use crate::rod::{Robot, Walls};

/// What the planner needs of a phantom: its centerline, and its walls with a fast signed
/// wall distance (positive inside the lumen, m), which the rod may also touch.
pub trait Lumen: Walls {
    /// The centerline from entry to target (m).
    fn centerline(&self) -> &Centerline;
}

impl Lumen for Phantom {
    fn centerline(&self) -> &Centerline {
        Phantom::centerline(self)
    }
}

impl Walls for Phantom {
    fn wall_distance(&self, p: &Point2<f64>) -> f64 {
        Phantom::wall_distance(self, p)
    }

    /// The distance to the nearest wall point and the direction from it: the normal is
    /// the segment's own, not a difference quotient of the distance across the cells'
    /// choices of segment.
    fn contact_distance(&self, p: &Point2<f64>) -> (f64, nalgebra::Vector2<f64>) {
        let v = p - self.nearest_wall_point(p);
        let d = v.norm();
        let n = if d > 0.0 {
            v / d
        } else {
            nalgebra::Vector2::zeros()
        };
        if self.in_lumen(p) { (d, n) } else { (-d, -n) }
    }
}

/// The clamp of the free part at one insertion depth (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SamplePose {
    /// Insertion depth `d`, m.
    pub insertion: f64,
    /// Free length `ℓ`, m.
    pub free_length: f64,
    /// Arc length of the clamp along the centerline, `d − ℓ`, m.
    pub base_s: f64,
    /// Clamp point, m.
    pub base: Point2<f64>,
    /// Clamp heading, rad.
    pub heading: f64,
}

/// The insertion model for one robot on one centerline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InsertionModel {
    /// Longest free part: the robot's distal magnetised length, m.
    pub max_free_length: f64,
    /// Centerline length from entry to target: the last insertion depth, m.
    pub path_length: f64,
}

impl InsertionModel {
    /// The model for `robot` on `centerline`.
    pub fn new(robot: &Robot, centerline: &Centerline) -> Self {
        Self {
            max_free_length: distal_magnetised_length(robot),
            path_length: centerline.length(),
        }
    }

    /// The clamp at insertion depth `d` (m), `0 < d ≤ path_length`.
    pub fn pose(&self, centerline: &Centerline, d: f64) -> SamplePose {
        let free_length = self.max_free_length.min(d);
        let base_s = (d - free_length).max(0.0);
        SamplePose {
            insertion: d,
            free_length,
            base_s,
            base: centerline.point_at(base_s),
            heading: centerline.heading_at(base_s),
        }
    }

    /// Insertion depths from `start` to the path's end, at most `max_spacing` apart and
    /// evenly spaced.
    pub fn depths(&self, start: f64, max_spacing: f64) -> Vec<f64> {
        let span = (self.path_length - start).max(0.0);
        let n = (span / max_spacing).ceil().max(1.0) as usize;
        (0..=n)
            .map(|i| start + span * i as f64 / n as f64)
            .collect()
    }
}

/// Length of the contiguous magnetised sections at the robot's distal end, m (the whole
/// robot if every section is magnetised; the last section if none is).
pub fn distal_magnetised_length(robot: &Robot) -> f64 {
    let mut len = 0.0;
    for s in robot.sections.iter().rev() {
        if s.magnetization_a_per_m() > 0.0 {
            len += s.length_m();
        } else {
            break;
        }
    }
    if len == 0.0 {
        robot.sections.last().map_or(0.0, |s| s.length_m())
    } else {
        len
    }
}

/// The centred ("ideal") free part: the centerline from `base_s` to `base_s + ℓ`, at most
/// `spacing` apart.
pub fn centred_free_part(
    centerline: &Centerline,
    pose: &SamplePose,
    spacing: f64,
) -> Vec<Point2<f64>> {
    let n = (pose.free_length / spacing).ceil().max(1.0) as usize;
    (0..=n)
        .map(|i| centerline.point_at(pose.base_s + pose.free_length * i as f64 / n as f64))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arc_centerline() -> Centerline {
        // A quarter circle of radius 20 mm from (0, 0) heading +x, turning left.
        let n = 400;
        let r = 0.02;
        let pts = (0..=n)
            .map(|i| {
                let a = std::f64::consts::FRAC_PI_2 * i as f64 / n as f64;
                Point2::new(r * a.sin(), r * (1.0 - a.cos()))
            })
            .collect();
        Centerline::from_points(pts, vec![3e-3; n + 1])
    }

    #[test]
    fn default_robot_frees_its_25_mm_tip() {
        assert!((distal_magnetised_length(&Robot::default()) - 0.025).abs() < 1e-15);
    }

    #[test]
    fn the_clamp_follows_the_centerline() {
        let c = arc_centerline();
        let m = InsertionModel::new(&Robot::default(), &c);
        // Short insertion: the whole inserted length is free, clamped at the entry.
        let p = m.pose(&c, 0.01);
        assert_eq!(p.free_length, 0.01);
        assert!(p.base.coords.norm() < 1e-12 && p.heading.abs() < 1e-2);
        // 30 mm: clamp 5 mm along the arc, heading 5/20 rad.
        let p = m.pose(&c, 0.03);
        assert!((p.free_length - 0.025).abs() < 1e-15);
        assert!((p.heading - 0.25).abs() < 2e-3, "{}", p.heading);
        assert!(
            (p.base - Point2::new(0.02 * 0.25f64.sin(), 0.02 * (1.0 - 0.25f64.cos()))).norm()
                < 1e-6
        );
    }

    #[test]
    fn depths_are_even_and_close_enough() {
        let c = arc_centerline();
        let m = InsertionModel::new(&Robot::default(), &c);
        let d = m.depths(0.002, 1e-3);
        assert_eq!(*d.last().unwrap(), m.path_length);
        assert!(d.windows(2).all(|w| w[1] - w[0] <= 1e-3 + 1e-15));
    }
}

//! Shape descriptors of a free-part centerline: tip angle, TDA and body-shape class.
//!
//! Every function takes the free part's centerline as points in metres (any frame), base
//! first, and the base heading (the clamp's tangent angle in that frame, rad). Angles come
//! back in the base frame: x along the base tangent, counter-clockwise positive. So the
//! descriptors do not change when the whole centerline and its heading are rotated or
//! moved, and mirroring the shape negates the angles and keeps the class.
//!
//! ```
//! use magplan::shape::{ShapeClass, describe};
//! use nalgebra::Point2;
//! let straight: Vec<_> = (0..=25).map(|i| Point2::new(0.0, i as f64 * 1e-3)).collect();
//! let d = describe(&straight, std::f64::consts::FRAC_PI_2).unwrap();
//! assert_eq!(d.class, ShapeClass::Straight);
//! assert!(d.tip_angle_rad.abs() < 1e-12 && d.tda_rad.abs() < 1e-12);
//! assert_eq!(d.pattern(), "L");
//! ```

mod angles;
mod class;
mod polyline;

pub use angles::{tda_rad, tip_angle_rad};
pub use class::{
    InvalidShapeClass, LINEAR_CURVATURE_PER_M, MIN_RUN_FRACTION, Mark, Run, ShapeClass, shape_class,
};

use nalgebra::Point2;

use polyline::Polyline;

/// A centerline the descriptors cannot be computed on.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShapeError {
    /// Fewer than two points.
    #[error("centerline has {count} point(s); give at least two (base and tip)")]
    TooFewPoints {
        /// How many points there were.
        count: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("centerline point {index} is not finite; every coordinate must be a number")]
    NonFinitePoint {
        /// Index of the point, base = 0.
        index: usize,
    },
    /// Two consecutive points coincide, so the tangent there is undefined.
    #[error(
        "centerline points {index} and {} coincide; remove the duplicate point",
        index + 1
    )]
    ZeroLengthSegment {
        /// Index of the segment's first point.
        index: usize,
    },
    /// The base heading is NaN or infinite.
    #[error("base heading is not finite; give the base tangent's angle in radians")]
    NonFiniteHeading,
}

/// All descriptors of one free-part centerline.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapeDescriptors {
    /// Free length (arc length of the centerline), m.
    pub free_length: f64,
    /// Tangent angle at the tip in the base frame, unwrapped, rad (see [`tip_angle_rad`]).
    pub tip_angle_rad: f64,
    /// Tip deformation angle in (−π, π], rad (see [`tda_rad`]).
    pub tda_rad: f64,
    /// Body-shape class (see [`shape_class`]).
    pub class: ShapeClass,
    runs: Vec<Run>,
}

impl ShapeDescriptors {
    /// The runs left after SPEC §5's merging, base to tip; they cover the free length.
    pub fn runs(&self) -> &[Run] {
        &self.runs
    }

    /// The merged runs in SPEC §5's alphabet, e.g. `"L C C'"` (class 10 shows what it is).
    pub fn pattern(&self) -> String {
        class::pattern_text(&self.runs)
    }
}

/// Tip angle, TDA and body-shape class (with its runs) in one pass over the centerline.
pub fn describe(
    centerline: &[Point2<f64>],
    base_heading_rad: f64,
) -> Result<ShapeDescriptors, ShapeError> {
    let line = Polyline::new(centerline, base_heading_rad)?;
    let runs = class::merged_runs(&line);
    Ok(ShapeDescriptors {
        free_length: line.length,
        tip_angle_rad: angles::tip_angle(&line),
        tda_rad: angles::tda(&line),
        class: ShapeClass::from_runs(&runs),
        runs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_centerlines_are_errors_naming_the_point() {
        let p = |x: f64, y: f64| Point2::new(x, y);
        assert_eq!(
            describe(&[p(0.0, 0.0)], 0.0).unwrap_err(),
            ShapeError::TooFewPoints { count: 1 }
        );
        let nan = [p(0.0, 0.0), p(f64::NAN, 0.0)];
        assert_eq!(
            tda_rad(&nan, 0.0).unwrap_err(),
            ShapeError::NonFinitePoint { index: 1 }
        );
        let dup = [p(0.0, 0.0), p(1e-3, 0.0), p(1e-3, 0.0)];
        let err = shape_class(&dup, 0.0).unwrap_err();
        assert_eq!(err, ShapeError::ZeroLengthSegment { index: 1 });
        assert!(err.to_string().contains("points 1 and 2 coincide"));
        let ok = [p(0.0, 0.0), p(1e-3, 0.0)];
        assert_eq!(
            tip_angle_rad(&ok, f64::INFINITY).unwrap_err(),
            ShapeError::NonFiniteHeading
        );
    }

    #[test]
    fn one_segment_is_straight_and_angles_are_its_direction() {
        let seg = [Point2::new(0.0, 0.0), Point2::new(0.0, -2e-3)];
        let d = describe(&seg, 0.0).unwrap();
        assert_eq!((d.class, d.pattern().as_str()), (ShapeClass::Straight, "L"));
        assert!((d.tip_angle_rad + std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert!((d.tda_rad + std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert!((d.free_length - 2e-3).abs() < 1e-18);
    }

    #[test]
    fn tda_straight_back_is_plus_pi() {
        // A chord pointing exactly against the base tangent reads +π, never −π.
        let back = [Point2::new(0.0, 0.0), Point2::new(-1e-3, -0.0)];
        assert_eq!(tda_rad(&back, 0.0).unwrap(), std::f64::consts::PI);
    }
}

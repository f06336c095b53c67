//! The validated free-part centerline every descriptor works on: segments, their lengths
//! and the turning angle at each interior point.

use std::f64::consts::PI;

use nalgebra::{Point2, Vector2};

use super::ShapeError;

/// A centerline checked once (finite, at least two points, no zero-length segment) with the
/// per-segment quantities the descriptors share. Angles are in the base frame.
pub(crate) struct Polyline<'a> {
    pub points: &'a [Point2<f64>],
    /// Segment vectors `p[i+1] − p[i]`, m.
    pub segments: Vec<Vector2<f64>>,
    /// Segment lengths, m.
    pub lengths: Vec<f64>,
    /// Free length (sum of segment lengths), m.
    pub length: f64,
    /// Unit base tangent `(cos h, sin h)`.
    pub base_tangent: Vector2<f64>,
}

impl<'a> Polyline<'a> {
    pub fn new(points: &'a [Point2<f64>], base_heading_rad: f64) -> Result<Self, ShapeError> {
        if !base_heading_rad.is_finite() {
            return Err(ShapeError::NonFiniteHeading);
        }
        if points.len() < 2 {
            return Err(ShapeError::TooFewPoints {
                count: points.len(),
            });
        }
        if let Some(index) = points
            .iter()
            .position(|p| !(p.x.is_finite() && p.y.is_finite()))
        {
            return Err(ShapeError::NonFinitePoint { index });
        }
        let segments: Vec<Vector2<f64>> = points.windows(2).map(|w| w[1] - w[0]).collect();
        let lengths: Vec<f64> = segments.iter().map(|s| s.norm()).collect();
        if let Some(index) = lengths.iter().position(|&l| l <= 0.0) {
            return Err(ShapeError::ZeroLengthSegment { index });
        }
        let length = lengths.iter().sum();
        Ok(Self {
            points,
            segments,
            lengths,
            length,
            base_tangent: Vector2::new(base_heading_rad.cos(), base_heading_rad.sin()),
        })
    }

    /// Signed angle from segment `i − 1` to segment `i` (the turning at point `i`), in
    /// (−π, π].
    pub fn turning(&self, i: usize) -> f64 {
        signed_angle(&self.segments[i - 1], &self.segments[i])
    }

    /// Angle of `v` in the base frame, in (−π, π].
    pub fn base_frame_angle(&self, v: &Vector2<f64>) -> f64 {
        signed_angle(&self.base_tangent, v)
    }
}

/// Signed angle from `a` to `b` in (−π, π] (counter-clockwise positive).
pub(crate) fn signed_angle(a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    let angle = a.perp(b).atan2(a.dot(b));
    // atan2 gives −π only for a negative zero cross product; the interval is half-open.
    if angle <= -PI { PI } else { angle }
}

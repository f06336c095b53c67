//! A straight test lumen for the planner's unit tests.

use nalgebra::Point2;

use super::insertion::Lumen;
use crate::phantom::Centerline;

/// A straight 6 mm channel along x from `x0` (m), 80 mm long, sampled every 1 mm.
pub(crate) struct Channel(Centerline);

impl Channel {
    pub(crate) fn new(x0: f64) -> Self {
        let pts: Vec<Point2<f64>> = (0..=80)
            .map(|i| Point2::new(x0 + i as f64 * 1e-3, 0.0))
            .collect();
        Self(Centerline::from_points(pts, vec![3e-3; 81]))
    }
}

impl Lumen for Channel {
    fn centerline(&self) -> &Centerline {
        &self.0
    }
    fn wall_distance(&self, p: &Point2<f64>) -> f64 {
        3e-3 - p.y.abs()
    }
}

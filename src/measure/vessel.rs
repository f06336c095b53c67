//! What measuring needs from the vessel: where its lumen is and how far a point is from
//! its wall. [`crate::phantom::Phantom`] is one; [`FnVessel`] wraps a distance function.

use nalgebra::Point2;

/// The lumen a robot is measured in (phantom frame, m).
pub trait Vessel {
    /// Signed distance from `p` to the nearest wall, m: positive inside the lumen.
    fn wall_distance(&self, p: &Point2<f64>) -> f64;

    /// Whether `p` lies in the lumen.
    fn in_lumen(&self, p: &Point2<f64>) -> bool {
        self.wall_distance(p) > 0.0
    }

    /// The lumen's entry (where the introducer is), if known.
    fn entry(&self) -> Option<Point2<f64>> {
        None
    }
}

/// A vessel given by its signed wall-distance function (m → m), e.g. an analytic tube.
///
/// ```
/// use magplan::measure::{FnVessel, Vessel};
/// use nalgebra::Point2;
/// // A straight channel 6 mm wide along x.
/// let channel = FnVessel(|p: &Point2<f64>| 3e-3 - p.y.abs());
/// assert!((channel.wall_distance(&Point2::new(0.0, 1e-3)) - 2e-3).abs() < 1e-15);
/// assert!(!channel.in_lumen(&Point2::new(0.0, 4e-3)));
/// ```
#[derive(Debug, Clone, Copy)]
pub struct FnVessel<F>(pub F);

impl<F: Fn(&Point2<f64>) -> f64> Vessel for FnVessel<F> {
    fn wall_distance(&self, p: &Point2<f64>) -> f64 {
        (self.0)(p)
    }
}

/// A loaded phantom is the vessel: its lumen, fast wall distance and snapped entry.
impl Vessel for crate::phantom::Phantom {
    fn wall_distance(&self, p: &Point2<f64>) -> f64 {
        crate::phantom::Phantom::wall_distance(self, p)
    }

    fn in_lumen(&self, p: &Point2<f64>) -> bool {
        crate::phantom::Phantom::in_lumen(self, p)
    }

    fn entry(&self) -> Option<Point2<f64>> {
        Some(crate::phantom::Phantom::entry(self))
    }
}

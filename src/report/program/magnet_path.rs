//! A magnet's path over one leg of a move, by the plan's model
//! ([`crate::plan::transition::Transition::at`]): straight, or lifted (up, across, down).

use super::MagnetPose;
use crate::report::plan_file::PlanMagnet;

/// A magnet's path over one leg, by the plan's model.
pub(super) struct Path3 {
    pub(super) a: MagnetPose,
    pub(super) b: MagnetPose,
    /// Absent at the start / at the end (parked there).
    pub(super) parked_start: bool,
    pub(super) parked_end: bool,
    pub(super) lift_mm: f64,
}

impl Path3 {
    /// The turn of the leg, degrees, the plan's way: the shorter, in [−180, 180).
    fn turn_deg(&self) -> f64 {
        (self.b.angle_deg - self.a.angle_deg + 180.0).rem_euclid(360.0) - 180.0
    }

    fn lifted(&self) -> bool {
        self.lift_mm > 0.0 && !self.parked_start && !self.parked_end
    }

    fn across_mm(&self) -> f64 {
        let d = sub(self.b.center_mm, self.a.center_mm);
        (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
    }

    /// Fractions inside (0, 1) where a lifted path turns from up to across to down.
    pub(super) fn corners(&self) -> Vec<f64> {
        if !self.lifted() {
            return Vec::new();
        }
        let (l, c) = (self.lift_mm, self.across_mm());
        let total = 2.0 * l + c;
        vec![l / total, (l + c) / total]
    }

    /// The pose at fraction `s` of the leg.
    pub(super) fn at(&self, s: f64) -> MagnetPose {
        let (a, b) = (self.a.center_mm, self.b.center_mm);
        let turn = self.turn_deg();
        let (center, f) = if self.lifted() {
            let (l, c) = (self.lift_mm, self.across_mm());
            let u = s * (2.0 * l + c);
            if u <= l {
                (add(a, [0.0, 0.0, u]), 0.0)
            } else if u <= l + c {
                let f = if c > 0.0 { (u - l) / c } else { 1.0 };
                (add(lerp(a, b, f), [0.0, 0.0, l]), f)
            } else {
                (add(b, [0.0, 0.0, 2.0 * l + c - u]), 1.0)
            }
        } else {
            (lerp(a, b, s), s)
        };
        MagnetPose {
            center_mm: center,
            angle_deg: self.a.angle_deg + turn * f,
        }
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(super) fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub(super) fn lerp(a: [f64; 3], b: [f64; 3], f: f64) -> [f64; 3] {
    [
        a[0] + (b[0] - a[0]) * f,
        a[1] + (b[1] - a[1]) * f,
        a[2] + (b[2] - a[2]) * f,
    ]
}

/// A plan magnet's pose, its angle continued from `near` (degrees) when given.
pub(super) fn pose_of(m: &PlanMagnet, near: Option<f64>) -> MagnetPose {
    let raw = m.direction[1].atan2(m.direction[0]).to_degrees();
    let angle_deg = match near {
        Some(prev) => prev + (raw - prev + 180.0).rem_euclid(360.0) - 180.0,
        None => raw,
    };
    MagnetPose {
        center_mm: m.center_mm,
        angle_deg,
    }
}

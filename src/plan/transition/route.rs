//! The route of a move: the sources that move between two conditions, the condition at
//! any mix of their fractions, and the schedule of increments.

use nalgebra::Point3;

use super::{Mover, TransitionSettings};
use crate::plan::condition::{Condition, PlacedMagnet};

/// The sources that move between two conditions, and the condition at any mix.
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    pub(super) from: Condition,
    pub(super) to: Condition,
    /// (arm, start, end) of each magnet, a missing one parked above the other's place.
    pub(super) magnets: Vec<(usize, PlacedMagnet, PlacedMagnet)>,
    /// Height magnets rise to before moving across and come down from after, m (0: a
    /// straight line).
    pub(super) lift: f64,
}

impl Transition {
    /// The move from `from` to `to`.
    pub fn new(from: &Condition, to: &Condition, park_height: f64) -> Self {
        let mut arms: Vec<usize> = from
            .magnets
            .iter()
            .chain(&to.magnets)
            .map(|m| m.arm)
            .collect();
        arms.sort_unstable();
        arms.dedup();
        let park = |m: &PlacedMagnet| PlacedMagnet {
            center: Point3::new(m.center.x, m.center.y, m.center.z + park_height),
            ..*m
        };
        let magnets = arms
            .into_iter()
            .map(|arm| {
                let a = from.magnets.iter().find(|m| m.arm == arm);
                let b = to.magnets.iter().find(|m| m.arm == arm);
                match (a, b) {
                    (Some(a), Some(b)) => (arm, *a, *b),
                    (Some(a), None) => (arm, *a, park(a)),
                    (None, Some(b)) => (arm, park(b), *b),
                    (None, None) => unreachable!("arm came from one of the conditions"),
                }
            })
            .collect();
        Self {
            from: from.clone(),
            to: to.clone(),
            magnets,
            lift: 0.0,
        }
    }

    /// The same move with every magnet that is in both conditions raised by `lift` (m)
    /// first, moved across at that height, then lowered: it passes over the robot instead
    /// of through it.
    pub fn lifted(self, lift: f64) -> Self {
        Self { lift, ..self }
    }

    /// Number of independently moving sources: the magnets, then the electromagnet.
    pub fn movers(&self) -> usize {
        self.magnets.len() + 1
    }

    /// Mover `k` (of [`Transition::movers`]).
    pub fn mover(&self, k: usize) -> Mover {
        self.magnets
            .get(k)
            .map_or(Mover::Electromagnet, |(arm, _, _)| Mover::Arm(*arm))
    }

    /// The condition with mover k at fraction `t[k]` of its move. A magnet that ends
    /// parked is absent at `t = 1`; one that starts parked is absent at `t = 0`.
    pub fn at(&self, t: &[f64]) -> Condition {
        let mut magnets = Vec::new();
        for (k, (arm, a, b)) in self.magnets.iter().enumerate() {
            let s = t[k];
            let parked_end = !self.to.magnets.iter().any(|m| m.arm == *arm);
            let parked_start = !self.from.magnets.iter().any(|m| m.arm == *arm);
            if (parked_end && s >= 1.0) || (parked_start && s <= 0.0) {
                continue;
            }
            let d = angle_between(a.angle, b.angle);
            let (center, f) = if self.lift > 0.0 && !parked_start && !parked_end {
                // Up, across, down, by arc length; the turn happens on the way across.
                let up = nalgebra::Vector3::new(0.0, 0.0, self.lift);
                let across = (b.center - a.center).norm();
                let u = s * (2.0 * self.lift + across);
                if u <= self.lift {
                    (a.center + up * (u / self.lift), 0.0)
                } else if u <= self.lift + across {
                    let f = if across > 0.0 {
                        (u - self.lift) / across
                    } else {
                        1.0
                    };
                    (a.center + up + (b.center - a.center) * f, f)
                } else {
                    let down = (2.0 * self.lift + across - u) / self.lift;
                    (b.center + up * down, 1.0)
                }
            } else {
                (a.center + (b.center - a.center) * s, s)
            };
            magnets.push(PlacedMagnet {
                arm: *arm,
                center,
                angle: a.angle + d * f,
            });
        }
        let se = t[self.magnets.len()];
        Condition {
            magnets,
            em: self.from.em + (self.to.em - self.from.em) * se,
        }
    }

    /// The fractions of each mover's move at every increment, from all 0 to all 1: all
    /// together, or one mover at a time in `order` (indices of [`Transition::mover`]).
    pub(super) fn schedule(
        &self,
        order: Option<&[usize]>,
        s: &TransitionSettings,
    ) -> Vec<Vec<f64>> {
        let m = self.movers();
        match order {
            None => {
                let together = (0..m)
                    .map(|k| self.increments(k, s))
                    .max()
                    .unwrap_or(1)
                    .max(1);
                (0..=together)
                    .map(|i| vec![i as f64 / together as f64; m])
                    .collect()
            }
            Some(order) => {
                let mut t = vec![0.0; m];
                let mut schedule = vec![t.clone()];
                for &k in order {
                    let n = self.increments(k, s).max(1);
                    for i in 1..=n {
                        t[k] = i as f64 / n as f64;
                        schedule.push(t.clone());
                    }
                }
                schedule
            }
        }
    }

    /// The conditions along the move from `from` to `to`, all sources together or one
    /// at a time in `order`, in increments no larger than `s` allows
    /// ([`TransitionSettings::max_move`], `max_turn`, `max_em_change`); a source that
    /// does not move adds none.
    pub(in crate::plan) fn nodes(
        &self,
        order: Option<&[usize]>,
        s: &TransitionSettings,
    ) -> Vec<Condition> {
        let moving: Vec<usize> = order
            .unwrap_or(&[])
            .iter()
            .copied()
            .filter(|&k| self.increments(k, s) > 0)
            .collect();
        let schedule = self.schedule(order.map(|_| moving.as_slice()), s);
        schedule.iter().map(|t| self.at(t)).collect()
    }

    /// Increments a mover needs.
    pub(super) fn increments(&self, k: usize, s: &TransitionSettings) -> usize {
        let n = if k < self.magnets.len() {
            let (_, a, b) = &self.magnets[k];
            let turn = angle_between(a.angle, b.angle);
            let path = (b.center - a.center).norm() + 2.0 * self.lift;
            (path / s.max_move).max(turn.abs() / s.max_turn)
        } else {
            (self.to.em - self.from.em).norm() / s.max_em_change
        };
        n.ceil() as usize
    }
}

/// The turn from angle `a` to angle `b` the short way round, rad, in [−π, π).
pub(super) fn angle_between(a: f64, b: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    (b - a + PI).rem_euclid(TAU) - PI
}

//! The keep-out sweep along a move: the magnets' margin from the lumen at every point of
//! their paths, not only at the increments.

use super::route::{Transition, angle_between};
use crate::plan::condition::{Condition, PlacedMagnet};
use crate::plan::evaluate::Evaluator;

impl Transition {
    /// The smallest keep-out margin from the lumen ([`crate::plan::keep_out::lumen_margin`])
    /// over the magnets' paths from fractions `t0` to `t1`, at every point between, not
    /// only the ends (the move is halved until each magnet is shown to keep out between
    /// the points looked at, or moves less than [`SWEEP_RESOLUTION`] between them). The
    /// value is the smallest at the points looked at.
    pub fn swept_lumen_margin(&self, ev: &Evaluator, t0: &[f64], t1: &[f64]) -> f64 {
        let (a, b) = (SweepPoint::new(ev, self, t0), SweepPoint::new(ev, self, t1));
        self.sweep_between(ev, &a, &b)
    }

    /// [`Transition::sweep`] from `a` to `b` over all of `a`'s magnets.
    pub(crate) fn sweep_between(&self, ev: &Evaluator, a: &SweepPoint, b: &SweepPoint) -> f64 {
        let open: Vec<usize> = a.cond.magnets.iter().map(|m| m.arm).collect();
        self.sweep(ev, a, b, &open, 0)
    }

    /// The keep-out sweep from `a` to `b` over the magnets (arms) in `open`, halved until
    /// each magnet is shown to keep out between the two: the wall distance is
    /// 1-Lipschitz, so a magnet whose footprint points move at most `travel` keeps a
    /// margin of at least `(m_a + m_b − travel) / 2` between ends where its margins are
    /// `m_a` and `m_b` (the smaller less half the travel where one end is above the
    /// phantom), or until no point of its footprint moves more than [`SWEEP_RESOLUTION`].
    /// Each magnet is judged on its own travel, so one that stands still is never halved
    /// for the other's move. The smallest margin at the points looked at.
    fn sweep(
        &self,
        ev: &Evaluator,
        a: &SweepPoint,
        b: &SweepPoint,
        open: &[usize],
        depth: usize,
    ) -> f64 {
        let low = a.margin().min(b.margin());
        if depth >= 16 {
            return low;
        }
        let still: Vec<usize> = open
            .iter()
            .copied()
            .filter(|&arm| {
                let (Some((m, ma)), Some((n, mb))) = (a.magnet(arm), b.magnet(arm)) else {
                    // Parked above its place at one end: it moves straight up or down.
                    return false;
                };
                let travel = footprint_travel(ev, m, n);
                let proven = if ma.is_finite() && mb.is_finite() {
                    0.5 * (ma + mb - travel) >= 0.0
                } else {
                    ma.min(mb) - 0.5 * travel >= 0.0
                };
                !proven && travel > SWEEP_RESOLUTION
            })
            .collect();
        if still.is_empty() {
            return low;
        }
        let tm: Vec<f64> = a.t.iter().zip(&b.t).map(|(x, y)| 0.5 * (x + y)).collect();
        let mid = SweepPoint::only(ev, self, tm, &still);
        let left = self.sweep(ev, a, &mid, &still, depth + 1);
        let right = self.sweep(ev, &mid, b, &still, depth + 1);
        low.min(left).min(right)
    }
}

/// The keep-out check along a move stops halving where no footprint point moves further
/// than this, m.
pub const SWEEP_RESOLUTION: f64 = 0.05e-3;

/// The most any point of a magnet's footprint moves in the plane from `a` to `b` (the
/// same arm's placements), m: its centre's travel plus its turn times half its diagonal.
fn footprint_travel(ev: &Evaluator, a: &PlacedMagnet, b: &PlacedMagnet) -> f64 {
    let magnet = &ev.rig.arms[a.arm].magnet;
    let half_diagonal = (0.5 * magnet.length()).hypot(0.5 * magnet.diameter());
    let turn = angle_between(a.angle, b.angle);
    (b.center.xy() - a.center.xy()).norm() + turn.abs() * half_diagonal
}

/// A point of a move that the keep-out sweep looks at: its fractions, its condition and
/// each of its magnets' keep-out margin (m, in the condition's order; +∞ for a magnet not
/// looked at).
pub(crate) struct SweepPoint {
    t: Vec<f64>,
    pub(crate) cond: Condition,
    margins: Vec<f64>,
}

impl SweepPoint {
    /// The move at fractions `t`, every magnet looked at.
    pub(crate) fn new(ev: &Evaluator, tr: &Transition, t: &[f64]) -> Self {
        let cond = tr.at(t);
        let margins = cond.magnets.iter().map(|m| ev.magnet_margin(m)).collect();
        Self {
            t: t.to_vec(),
            cond,
            margins,
        }
    }

    /// The move at fractions `t`, only the magnets on `arms` looked at.
    fn only(ev: &Evaluator, tr: &Transition, t: Vec<f64>, arms: &[usize]) -> Self {
        let cond = tr.at(&t);
        let margins = cond
            .magnets
            .iter()
            .map(|m| {
                if arms.contains(&m.arm) {
                    ev.magnet_margin(m)
                } else {
                    f64::INFINITY
                }
            })
            .collect();
        Self { t, cond, margins }
    }

    /// The smallest margin looked at, m.
    pub(crate) fn margin(&self) -> f64 {
        self.margins.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// The magnet on `arm` and its margin, where it is placed.
    fn magnet(&self, arm: usize) -> Option<(&PlacedMagnet, f64)> {
        self.cond
            .magnets
            .iter()
            .zip(&self.margins)
            .find(|(m, _)| m.arm == arm)
            .map(|(m, &v)| (m, v))
    }
}

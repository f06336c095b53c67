//! The program's rows from a plan (see the module's documentation of [`super`]).

use super::magnet_path::{Path3, add, lerp, pose_of};
use super::{MagnetPose, ProgramRow, ProgramSettings, RowKind};
use crate::report::plan_csv::ArmFrame;
use crate::report::plan_file::{PlanFile, PlanLeg, PlanMagnet};

/// The rows' builder: the rig's current state and the rows so far.
struct Writer<'a> {
    arms: &'a [ArmFrame],
    settings: &'a ProgramSettings,
    rows: Vec<ProgramRow>,
    /// The current state (as the last row).
    magnets: Vec<Option<MagnetPose>>,
    em: [f64; 3],
}

impl Writer<'_> {
    fn push(&mut self, insertion_mm: f64, step: usize, kind: RowKind) {
        self.rows.push(ProgramRow {
            insertion_mm,
            magnets: self.magnets.clone(),
            em_field_mt: self.em,
            step,
            kind,
        });
    }

    /// The state of `magnets` (by arm name) and `em`, angles continued from the current.
    fn set(&mut self, magnets: &[PlanMagnet], em: [f64; 3]) {
        self.magnets = self
            .arms
            .iter()
            .enumerate()
            .map(|(k, arm)| {
                let near = self.magnets[k].map(|p| p.angle_deg);
                magnets
                    .iter()
                    .find(|m| m.arm == arm.name)
                    .map(|m| pose_of(m, near))
            })
            .collect();
        self.em = em;
    }

    /// Each arm's path over `leg` from the current state (`None`: the arm holds no
    /// magnet at either end); a magnet in one of the two conditions only is parked
    /// [`ProgramSettings::park_height_mm`] above its place at the other end.
    fn paths(&self, leg: &PlanLeg) -> Vec<Option<Path3>> {
        let park = self.settings.park_height_mm;
        let up = |p: MagnetPose| MagnetPose {
            center_mm: add(p.center_mm, [0.0, 0.0, park]),
            ..p
        };
        let lift_mm = leg.lift_mm.unwrap_or(0.0);
        let path = |a, b, parked_start, parked_end| Path3 {
            a,
            b,
            parked_start,
            parked_end,
            lift_mm,
        };
        self.arms
            .iter()
            .enumerate()
            .map(|(k, arm)| {
                let now = self.magnets[k];
                let near = now.map(|p| p.angle_deg);
                let to = leg
                    .magnets
                    .iter()
                    .find(|m| m.arm == arm.name)
                    .map(|m| pose_of(m, near));
                match (now, to) {
                    (Some(a), Some(b)) => Some(path(a, b, false, false)),
                    (Some(a), None) => Some(path(a, up(a), false, true)),
                    (None, Some(b)) => Some(path(up(b), b, true, false)),
                    (None, None) => None,
                }
            })
            .collect()
    }

    /// The movers of `leg` (arm indices, the electromagnet after the arms) in the order
    /// they move: all together (one group), or one at a time, a source the order leaves
    /// out last.
    fn groups(&self, leg: &PlanLeg) -> Vec<Vec<usize>> {
        let em_index = self.arms.len();
        match &leg.order {
            None => vec![(0..=em_index).collect()],
            Some(order) => {
                let mut g: Vec<Vec<usize>> = order
                    .iter()
                    .filter_map(|name| {
                        self.arms
                            .iter()
                            .position(|a| &a.name == name)
                            .or((name == "electromagnet").then_some(em_index))
                    })
                    .map(|k| vec![k])
                    .collect();
                for k in 0..=em_index {
                    if !g.iter().any(|x| x[0] == k) {
                        g.push(vec![k]);
                    }
                }
                g
            }
        }
    }

    /// Writes the rows of one leg from the current state, a row at fraction `s` of a
    /// group's move at depth `d(s)` (mm); the state ends at the leg's end, whose row is
    /// left to the caller.
    fn leg(&mut self, leg: &PlanLeg, d: &dyn Fn(f64) -> f64, step: usize) {
        let paths = self.paths(leg);
        let groups = self.groups(leg);
        let em_index = self.arms.len();
        let em_from = self.em;
        let n_groups = groups.len();
        for (g, group) in groups.into_iter().enumerate() {
            let moving: Vec<usize> = group
                .into_iter()
                .filter(|&k| k == em_index || paths[k].is_some())
                .collect();
            let parked = |start: bool| {
                moving.iter().any(|&k| {
                    k < em_index
                        && paths[k]
                            .as_ref()
                            .is_some_and(|p| if start { p.parked_start } else { p.parked_end })
                })
            };
            let (appears, leaves) = (parked(true), parked(false));
            let mut fractions: Vec<f64> = moving
                .iter()
                .filter(|&&k| k < em_index)
                .flat_map(|&k| paths[k].as_ref().map_or(Vec::new(), Path3::corners))
                .collect();
            fractions.push(1.0);
            fractions.sort_by(f64::total_cmp);
            fractions.dedup();
            let place = |w: &mut Self, s: f64, removed: bool| {
                for &k in &moving {
                    if k == em_index {
                        w.em = lerp(em_from, leg.em_field_mt, s);
                    } else if let Some(p) = &paths[k] {
                        w.magnets[k] = (!(removed && p.parked_end)).then(|| p.at(s));
                    }
                }
            };
            // A magnet that comes down from its park is there before the group moves.
            if appears {
                place(self, 0.0, false);
                self.push(d(0.0), step, RowKind::Move);
            }
            for (i, &s) in fractions.iter().enumerate() {
                place(self, s, false);
                let group_ends = i + 1 == fractions.len();
                let leg_ends = group_ends && g + 1 == n_groups;
                // The leg's end is the caller's row, unless a magnet still leaves there.
                if !leg_ends || leaves {
                    self.push(d(s), step, RowKind::Move);
                }
                if group_ends && leaves {
                    place(self, s, true);
                    // Gone before the next group moves.
                    if !leg_ends {
                        self.push(d(s), step, RowKind::Move);
                    }
                }
            }
        }
        // The leg ends exactly at its condition (not at the sums of its increments).
        self.set(&leg.magnets, leg.em_field_mt);
    }
}

impl Writer<'_> {
    /// Writes the rows of a move's `legs` at depth `at` (mm), a row at each leg's end but
    /// the last (the caller's, as [`Writer::leg`]).
    fn legs(&mut self, legs: &[PlanLeg], at: f64, step: usize) {
        for (k, leg) in legs.iter().enumerate() {
            self.leg(leg, &|_| at, step);
            if k + 1 < legs.len() {
                self.push(at, step, RowKind::Move);
            }
        }
    }
}

/// The program's rows (see the module's documentation).
pub fn program_rows(
    plan: &PlanFile,
    arms: &[ArmFrame],
    settings: &ProgramSettings,
) -> Vec<ProgramRow> {
    let mut w = Writer {
        arms,
        settings,
        rows: Vec::new(),
        magnets: vec![None; arms.len()],
        em: [0.0; 3],
    };
    if plan.summary.settings.as_ref().is_some_and(|s| s.continuous) {
        // A condition per sample, every axis linear with the insertion between them; a
        // link lifted over the robot has its corners as rows along the insertion. A link
        // made with the insertion held is its legs' rows at that depth, after an `insert`
        // row there under this condition (unless it is this sample's) and before a `move`
        // row there under the next (unless it is the next sample's): the insertion alone
        // advances between.
        for (i, step) in plan.steps.iter().enumerate() {
            w.set(&step.magnets, step.em_field_mt);
            let here = step.insertion_mm[0];
            w.push(here, step.index, RowKind::Step);
            let (Some(next), Some(tr)) = (plan.steps.get(i + 1), step.transition.as_ref()) else {
                continue;
            };
            let there = next.insertion_mm[0];
            match tr.insertion_held_at_mm {
                None => {
                    if let Some(leg) = tr.legs.first().filter(|l| l.lift_mm.is_some()) {
                        w.leg(leg, &|s| here + (there - here) * s, step.index);
                    }
                }
                Some(depth) => {
                    // The insertion advances to the held depth under this condition, the
                    // legs are made there, and the insertion goes on under the next.
                    // `max`/`min`, not `clamp`, which panics where a hand-edited plan's
                    // next sample is shallower.
                    let at = depth.min(there).max(here);
                    if at > here {
                        w.push(at, step.index, RowKind::Insert);
                    }
                    w.legs(&tr.legs, at, step.index);
                    if at < there {
                        w.push(at, step.index, RowKind::Move);
                    }
                }
            }
        }
        return w.rows;
    }
    for (i, step) in plan.steps.iter().enumerate() {
        let [start, end] = step.insertion_mm;
        // The last leg of the move before has brought the state to this step's condition.
        w.set(&step.magnets, step.em_field_mt);
        if let Some(last) = w.rows.last().filter(|r| r.insertion_mm != start) {
            // A move that ended at another depth than this step starts at.
            let (depth, from) = (last.insertion_mm, last.step);
            w.push(depth, from, RowKind::Move);
        }
        w.push(start, step.index, RowKind::Step);
        if end > start {
            w.push(end, step.index, RowKind::Insert);
        }
        let (Some(next), Some(tr)) = (plan.steps.get(i + 1), step.transition.as_ref()) else {
            continue;
        };
        let direct = [PlanLeg {
            magnets: next.magnets.clone(),
            em_field_mt: next.em_field_mt,
            order: None,
            lift_mm: None,
        }];
        let legs = if tr.legs.is_empty() {
            &direct[..]
        } else {
            &tr.legs[..]
        };
        w.legs(legs, end, step.index);
    }
    w.rows
}

//! `program.csv` (SPEC §9): the plan as the rig executes it, a table of full rig states in
//! the order the rig must reach them, every axis moved linearly and together between
//! consecutive rows.
//!
//! A step is two rows: `step` at its first insertion depth under its condition, `insert`
//! at its last (only the insertion advances). A move between steps is made at the step's
//! last depth and written as the rows that make linear motion follow the plan's own path
//! (the model of [`crate::plan::transition::Transition::at`]): a leg with all sources
//! together is one segment; one source at a time, a segment per source in the leg's order;
//! a lifted magnet rises, crosses and comes down, so a row where each of its three
//! stretches ends; a magnet that is in only one of the two conditions is parked
//! [`ProgramSettings::park_height_mm`] above its place, so a row puts it there before it
//! descends, or after it rises, and the next row has its arm empty. The last leg ends in
//! the next step's `step` row.
//!
//! A continuous plan (`summary.settings.continuous`) is a row per sample, each a step's
//! start: the rig moves every axis linearly with the insertion from one to the next, as
//! the planner simulated its links.
//!
//! Angles (`<arm>_r_deg`) are continuous from row to row, not wrapped into (−180, 180]
//! (each arm's first is), so that interpolating them linearly turns the magnet the way the
//! plan does.

use std::path::Path;

use super::plan_csv::{ArmFrame, push_arm_header, wrap_deg};
use super::plan_file::{PlanFile, PlanLeg, PlanMagnet};
use super::{WriteError, push_f64, write_atomic_bytes};

/// Settings of the program (mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProgramSettings {
    /// Height above its place at which a magnet that one of a move's two conditions does
    /// not hold is parked, mm: the planner's
    /// [`crate::plan::transition::TransitionSettings::park_height`].
    pub park_height_mm: f64,
}

impl Default for ProgramSettings {
    fn default() -> Self {
        Self {
            park_height_mm: crate::plan::transition::TransitionSettings::default().park_height
                * 1e3,
        }
    }
}

/// What a row is (SPEC §9 `kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RowKind {
    /// A step's start: its first insertion depth under its condition.
    Step,
    /// The insertion advanced to the step's last depth, the sources held.
    Insert,
    /// A state of a move between steps.
    Move,
}

impl RowKind {
    /// The name in the CSV.
    pub fn name(self) -> &'static str {
        match self {
            RowKind::Step => "step",
            RowKind::Insert => "insert",
            RowKind::Move => "move",
        }
    }
}

/// A magnet's place in a row, in the phantom frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagnetPose {
    /// Centre, mm.
    pub center_mm: [f64; 3],
    /// In-plane direction angle from the phantom's x, degrees, continuous along the rows.
    pub angle_deg: f64,
}

/// One full rig state.
#[derive(Debug, Clone, PartialEq)]
pub struct ProgramRow {
    /// Insertion depth, mm.
    pub insertion_mm: f64,
    /// Each arm's magnet, in the arms' order (`None`: the arm holds none).
    pub magnets: Vec<Option<MagnetPose>>,
    /// Electromagnet field, mT.
    pub em_field_mt: [f64; 3],
    /// The step the row belongs to (a move's rows: the step it leaves).
    pub step: usize,
    /// What the row is.
    pub kind: RowKind,
}

/// A magnet's path over one leg, by the plan's model.
struct Path3 {
    a: MagnetPose,
    b: MagnetPose,
    /// Absent at the start / at the end (parked there).
    parked_start: bool,
    parked_end: bool,
    lift_mm: f64,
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
    fn corners(&self) -> Vec<f64> {
        if !self.lifted() {
            return Vec::new();
        }
        let (l, c) = (self.lift_mm, self.across_mm());
        let total = 2.0 * l + c;
        vec![l / total, (l + c) / total]
    }

    /// The pose at fraction `s` of the leg.
    fn at(&self, s: f64) -> MagnetPose {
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

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn lerp(a: [f64; 3], b: [f64; 3], f: f64) -> [f64; 3] {
    [
        a[0] + (b[0] - a[0]) * f,
        a[1] + (b[1] - a[1]) * f,
        a[2] + (b[2] - a[2]) * f,
    ]
}

/// A plan magnet's pose, its angle continued from `near` (degrees) when given.
fn pose_of(m: &PlanMagnet, near: Option<f64>) -> MagnetPose {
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

    /// Writes the rows of one leg from the current state, a row at fraction `s` of a
    /// group's move at depth `d(s)` (mm); the state ends at the leg's end, whose row is
    /// left to the caller.
    fn leg(&mut self, leg: &PlanLeg, d: &dyn Fn(f64) -> f64, step: usize) {
        let park = self.settings.park_height_mm;
        let up = |p: MagnetPose| MagnetPose {
            center_mm: add(p.center_mm, [0.0, 0.0, park]),
            ..p
        };
        let paths: Vec<Option<Path3>> = self
            .arms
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
                let lift_mm = leg.lift_mm.unwrap_or(0.0);
                match (now, to) {
                    (Some(a), Some(b)) => Some(Path3 {
                        a,
                        b,
                        parked_start: false,
                        parked_end: false,
                        lift_mm,
                    }),
                    (Some(a), None) => Some(Path3 {
                        a,
                        b: up(a),
                        parked_start: false,
                        parked_end: true,
                        lift_mm,
                    }),
                    (None, Some(b)) => Some(Path3 {
                        a: up(b),
                        b,
                        parked_start: true,
                        parked_end: false,
                        lift_mm,
                    }),
                    (None, None) => None,
                }
            })
            .collect();
        // The movers in the order they move: all together (one group), or one at a time.
        let em_index = self.arms.len();
        let groups: Vec<Vec<usize>> = match &leg.order {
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
                // A source the order leaves out moves last.
                for k in 0..=em_index {
                    if !g.iter().any(|x| x[0] == k) {
                        g.push(vec![k]);
                    }
                }
                g
            }
        };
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
        // link lifted over the robot has its corners as rows along the insertion.
        for (i, step) in plan.steps.iter().enumerate() {
            w.set(&step.magnets, step.em_field_mt);
            let here = step.insertion_mm[0];
            w.push(here, step.index, RowKind::Step);
            let (Some(next), Some(tr)) = (plan.steps.get(i + 1), step.transition.as_ref()) else {
                continue;
            };
            if let Some(leg) = tr.legs.first().filter(|l| l.lift_mm.is_some()) {
                let there = next.insertion_mm[0];
                w.leg(leg, &|s| here + (there - here) * s, step.index);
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
        for (k, leg) in legs.iter().enumerate() {
            w.leg(leg, &|_| end, step.index);
            if k + 1 < legs.len() {
                w.push(end, step.index, RowKind::Move);
            }
        }
    }
    w.rows
}

/// The header: `seq,insertion_mm`, each arm's `x_mm,y_mm,z_mm,r_deg`, then
/// `em_bx_mT,em_by_mT,em_bz_mT,step,kind`.
pub fn program_csv_header(arms: &[ArmFrame]) -> String {
    let mut h = String::from("seq,insertion_mm");
    push_arm_header(&mut h, arms);
    h.push_str(",em_bx_mT,em_by_mT,em_bz_mT,step,kind");
    h
}

/// The whole CSV text: each magnet in its arm's frame, its angle less the arm's yaw
/// (continuous along the rows; the first of each arm in (−180, 180]).
pub fn program_csv(plan: &PlanFile, arms: &[ArmFrame], settings: &ProgramSettings) -> String {
    let mut out = program_csv_header(arms);
    out.push('\n');
    let rows = program_rows(plan, arms, settings);
    // The first angle of each arm wrapped, the rest shifted by the same whole turns.
    let shift = first_angle_shifts(&rows, arms);
    for (seq, row) in rows.iter().enumerate() {
        out.push_str(&(seq + 1).to_string());
        out.push(',');
        push_f64(&mut out, row.insertion_mm);
        for (k, arm) in arms.iter().enumerate() {
            match row.magnets[k] {
                Some(m) => {
                    for x in arm.to_arm_frame(m.center_mm) {
                        out.push(',');
                        push_f64(&mut out, x);
                    }
                    out.push(',');
                    push_f64(&mut out, m.angle_deg - arm.base_yaw_deg + shift[k]);
                }
                None => out.push_str(",,,,"),
            }
        }
        for x in row.em_field_mt {
            out.push(',');
            push_f64(&mut out, x);
        }
        out.push(',');
        out.push_str(&row.step.to_string());
        out.push(',');
        out.push_str(row.kind.name());
        out.push('\n');
    }
    out
}

/// Per arm, the whole turns that bring its first angle in the arm's frame into
/// (−180, 180].
fn first_angle_shifts(rows: &[ProgramRow], arms: &[ArmFrame]) -> Vec<f64> {
    arms.iter()
        .enumerate()
        .map(|(k, arm)| {
            rows.iter().find_map(|r| r.magnets[k]).map_or(0.0, |m| {
                let a = m.angle_deg - arm.base_yaw_deg;
                wrap_deg(a) - a
            })
        })
        .collect()
}

/// Writes `program.csv` atomically.
pub fn write_program_csv(
    path: &Path,
    plan: &PlanFile,
    arms: &[ArmFrame],
    settings: &ProgramSettings,
) -> Result<(), WriteError> {
    write_atomic_bytes(path, program_csv(plan, arms, settings).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::transition::Transition;
    use crate::plan::{Condition, PlacedMagnet};
    use crate::report::plan_file::tests::example;
    use crate::report::{PlanStep, PlanTransition};
    use crate::rig::Rig;

    fn arms() -> Vec<ArmFrame> {
        Rig::default().arms.iter().map(ArmFrame::from).collect()
    }

    fn magnet(arm: &str, x: f64, y: f64, deg: f64) -> PlanMagnet {
        let (s, c) = deg.to_radians().sin_cos();
        PlanMagnet {
            arm: arm.into(),
            center_mm: [x, y, 0.0],
            direction: [c, s, 0.0],
            diameter_mm: 3.5,
            length_mm: 7.0,
            remanence_t: 1.42,
            magnet_lumen_clearance_mm: None,
        }
    }

    fn step(index: usize, from: f64, to: f64, magnets: Vec<PlanMagnet>, em: f64) -> PlanStep {
        PlanStep {
            index,
            insertion_mm: [from, to],
            magnets,
            em_field_mt: [em, -0.5 * em, 0.0],
            samples: Vec::new(),
            min_wall_distance_mm: 1.0,
            transition: None,
            robust_min_wall_distance_mm: None,
        }
    }

    fn leg(s: &PlanStep, order: Option<&[&str]>, lift_mm: Option<f64>) -> PlanLeg {
        PlanLeg {
            magnets: s.magnets.clone(),
            em_field_mt: s.em_field_mt,
            order: order.map(|o| o.iter().map(|n| n.to_string()).collect()),
            lift_mm,
        }
    }

    /// The planner's condition of a leg's end or a step.
    fn condition(magnets: &[PlanMagnet], em: [f64; 3]) -> Condition {
        let rig = Rig::default();
        Condition {
            magnets: magnets
                .iter()
                .map(|m| PlacedMagnet {
                    arm: rig.arms.iter().position(|a| a.name == m.arm).unwrap(),
                    center: nalgebra::Point3::from(nalgebra::Vector3::from(m.center_mm) * 1e-3),
                    angle: m.direction[1].atan2(m.direction[0]),
                })
                .collect(),
            em: nalgebra::Vector2::new(em[0], em[1]) * 1e-3,
        }
    }

    /// A state as a point: each arm's centre (mm) and angle (tenths of degrees... in
    /// units of 10°), or far away when it holds none; the field (mT).
    fn point_of_condition(c: &Condition) -> Vec<f64> {
        let mut p = Vec::new();
        for arm in 0..2 {
            match c.magnets.iter().find(|m| m.arm == arm) {
                Some(m) => p.extend([
                    m.center.x * 1e3,
                    m.center.y * 1e3,
                    m.center.z * 1e3,
                    m.angle.to_degrees() / 10.0,
                ]),
                None => p.extend([1e6; 4]),
            }
        }
        p.extend([c.em.x * 1e3, c.em.y * 1e3]);
        p
    }

    fn point_of_row(r: &ProgramRow) -> Vec<f64> {
        let mut p = Vec::new();
        for m in &r.magnets {
            match m {
                Some(m) => {
                    p.extend(m.center_mm);
                    p.push(m.angle_deg / 10.0);
                }
                None => p.extend([1e6; 4]),
            }
        }
        p.extend([r.em_field_mt[0], r.em_field_mt[1]]);
        p
    }

    fn dist(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// Distance from `p` to the polyline through `pts`.
    fn to_polyline(p: &[f64], pts: &[Vec<f64>]) -> f64 {
        pts.windows(2)
            .map(|w| {
                let d: Vec<f64> = w[1].iter().zip(&w[0]).map(|(b, a)| b - a).collect();
                let dd: f64 = d.iter().map(|x| x * x).sum();
                let t = if dd > 0.0 {
                    let along: f64 = p
                        .iter()
                        .zip(&w[0])
                        .zip(&d)
                        .map(|((p, a), d)| (p - a) * d)
                        .sum();
                    (along / dd).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let q: Vec<f64> = w[0].iter().zip(&d).map(|(a, d)| a + d * t).collect();
                dist(p, &q)
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// The planner's path of a leg, finely: every point of its schedule (all sources
    /// together, or one at a time in `order`, indices of the transition's movers).
    fn planner_path(tr: &Transition, order: Option<Vec<usize>>) -> Vec<Vec<f64>> {
        let m = tr.movers();
        let n = 400;
        let mut out = Vec::new();
        match order {
            None => {
                for i in 1..n {
                    out.push(point_of_condition(&tr.at(&vec![i as f64 / n as f64; m])));
                }
            }
            Some(order) => {
                let mut t = vec![0.0; m];
                for k in order {
                    for i in 1..n {
                        t[k] = i as f64 / n as f64;
                        out.push(point_of_condition(&tr.at(&t)));
                    }
                    t[k] = 1.0;
                }
            }
        }
        out
    }

    /// A plan with every kind of move: lifted together, one source at a time, a magnet
    /// parked and one brought in, through a waypoint.
    fn plan() -> PlanFile {
        let mut p = example();
        let s1 = step(
            1,
            0.0,
            10.0,
            vec![
                magnet("arm1", 20.0, -30.0, 170.0),
                magnet("arm2", -25.0, -20.0, 10.0),
            ],
            2.0,
        );
        let s2 = step(
            2,
            10.0,
            18.0,
            vec![
                magnet("arm1", 35.0, -28.0, -150.0),
                magnet("arm2", -10.0, -40.0, 100.0),
            ],
            -3.0,
        );
        let s3 = step(3, 18.0, 25.0, vec![magnet("arm2", 5.0, -35.0, -100.0)], 0.0);
        let s4 = step(4, 25.0, 30.0, vec![magnet("arm1", 10.0, -25.0, 90.0)], 1.0);
        let way = step(
            0,
            0.0,
            0.0,
            vec![
                magnet("arm1", 15.0, -45.0, 0.0),
                magnet("arm2", -30.0, -45.0, 45.0),
            ],
            4.0,
        );
        let s5 = step(
            5,
            30.0,
            30.0,
            vec![
                magnet("arm1", 12.0, -28.0, 60.0),
                magnet("arm2", -12.0, -28.0, 120.0),
            ],
            0.0,
        );
        let legs = [
            vec![leg(&s2, None, Some(25.0))],
            vec![leg(&s3, Some(&["arm2", "electromagnet", "arm1"]), None)],
            vec![leg(&s4, None, None)],
            vec![
                leg(&way, Some(&["arm1", "arm2", "electromagnet"]), Some(10.0)),
                leg(&s5, None, None),
            ],
        ];
        let mut steps = vec![s1, s2, s3, s4, s5];
        for (s, legs) in steps.iter_mut().zip(legs) {
            s.transition = Some(PlanTransition {
                min_wall_distance_mm: 1.0,
                max_jump_mm: 0.1,
                min_gap_margin_mm: None,
                max_wall_force_mn: None,
                min_magnet_lumen_clearance_mm: None,
                legs,
            });
        }
        p.steps = steps;
        p
    }

    #[test]
    fn linear_motion_between_rows_follows_the_planners_moves() {
        let plan = plan();
        let arms = arms();
        let settings = ProgramSettings::default();
        let rows = program_rows(&plan, &arms, &settings);
        let park = settings.park_height_mm * 1e-3;
        let rig = Rig::default();
        let mover = |name: &str, tr: &Transition| {
            let target = rig.arms.iter().position(|a| a.name == name).map_or(
                crate::plan::transition::Mover::Electromagnet,
                crate::plan::transition::Mover::Arm,
            );
            (0..tr.movers()).find(|&k| tr.mover(k) == target).unwrap()
        };
        let mut checked = 0;
        for pair in plan.steps.windows(2) {
            let (a, b) = (&pair[0], &pair[1]);
            // The rows from this step's `insert` to the next's `step`.
            let first = rows
                .iter()
                .position(|r| r.step == a.index && r.kind == RowKind::Insert)
                .unwrap();
            let last = rows
                .iter()
                .position(|r| r.step == b.index && r.kind == RowKind::Step)
                .unwrap();
            let poly: Vec<Vec<f64>> = rows[first..=last].iter().map(point_of_row).collect();
            assert!(
                rows[first..=last]
                    .iter()
                    .all(|r| r.insertion_mm == a.insertion_mm[1])
            );
            assert!(
                rows[first + 1..last]
                    .iter()
                    .all(|r| r.kind == RowKind::Move)
            );
            let mut from = condition(&a.magnets, a.em_field_mt);
            let mut path = vec![point_of_condition(&from)];
            for l in &a.transition.as_ref().unwrap().legs {
                let to = condition(&l.magnets, l.em_field_mt);
                let tr = Transition::new(&from, &to, park).lifted(l.lift_mm.unwrap_or(0.0) * 1e-3);
                let order = l
                    .order
                    .as_ref()
                    .map(|o| o.iter().map(|n| mover(n, &tr)).collect());
                path.extend(planner_path(&tr, order));
                path.push(point_of_condition(&to));
                from = to;
            }
            // The planner's angles taken continuously from the rows' first.
            for arm in 0..2 {
                let Some(mut prev) = poly.iter().map(|p| p[4 * arm + 3]).find(|x| *x < 1e5) else {
                    continue;
                };
                for p in &mut path {
                    let x = &mut p[4 * arm + 3];
                    if *x < 1e5 {
                        *x = prev + ((*x - prev) * 10.0 + 180.0).rem_euclid(360.0) / 10.0 - 18.0;
                        prev = *x;
                    }
                }
            }
            // Every point of the planner's path lies on the rows' polyline…
            for p in &path[1..] {
                let d = to_polyline(p, &poly);
                assert!(
                    d < 1e-9,
                    "after step {}: the planner's path is {d} off the rows",
                    a.index
                );
            }
            // …and every row on the planner's path (a corner too many or too few shows).
            let full = path;
            for (i, p) in poly.iter().enumerate() {
                let near = full
                    .iter()
                    .map(|q| dist(p, q))
                    .fold(f64::INFINITY, f64::min);
                let on = to_polyline(p, &full);
                assert!(
                    on < 0.2 || near < 0.2,
                    "after step {}: row {i} is {on} off the planner's path",
                    a.index
                );
            }
            checked += 1;
        }
        assert_eq!(checked, 4);
    }

    #[test]
    fn steps_are_a_start_and_an_insert_and_the_csv_is_in_arm_frames() {
        let plan = plan();
        let arms = arms();
        let rows = program_rows(&plan, &arms, &ProgramSettings::default());
        for s in &plan.steps {
            let r = rows
                .iter()
                .find(|r| r.step == s.index && r.kind == RowKind::Step)
                .unwrap();
            assert_eq!(r.insertion_mm, s.insertion_mm[0]);
            let (p, q) = (
                point_of_row(r),
                point_of_condition(&condition(&s.magnets, s.em_field_mt)),
            );
            for (x, y) in p.iter().zip(&q) {
                // Angles agree up to whole turns (tenths of 360° here).
                let d = (x - y).abs();
                assert!(
                    d < 1e-9 || (d % 36.0).min(36.0 - d % 36.0) < 1e-9,
                    "step {}: {p:?} vs {q:?}",
                    s.index
                );
            }
        }
        // Step 5 starts and ends at 30 mm: no insert row.
        assert!(
            !rows
                .iter()
                .any(|r| r.step == 5 && r.kind == RowKind::Insert)
        );
        let text = program_csv(&plan, &arms, &ProgramSettings::default());
        let mut rdr = csv::Reader::from_reader(text.as_bytes());
        assert_eq!(
            rdr.headers().unwrap().iter().collect::<Vec<_>>().join(","),
            program_csv_header(&arms)
        );
        let recs: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
        assert_eq!(recs.len(), rows.len());
        let mut prev: [Option<f64>; 2] = [None; 2];
        let mut first = [true; 2];
        for (i, (rec, row)) in recs.iter().zip(&rows).enumerate() {
            assert_eq!(rec[0].parse::<usize>().unwrap(), i + 1);
            assert_eq!(&rec[14], row.kind.name());
            for (k, arm) in arms.iter().enumerate() {
                let cells: Vec<&str> = (0..4).map(|j| &rec[2 + 4 * k + j]).collect();
                let Some(m) = row.magnets[k] else {
                    assert!(cells.iter().all(|c| c.is_empty()));
                    // An arm that holds none is not moved to the next one's angle.
                    prev[k] = None;
                    continue;
                };
                let v: Vec<f64> = cells.iter().map(|c| c.parse().unwrap()).collect();
                // Back to the phantom frame.
                let (s, c) = arm.base_yaw_deg.to_radians().sin_cos();
                let x = arm.base_mm[0] + c * v[0] - s * v[1];
                let y = arm.base_mm[1] + s * v[0] + c * v[1];
                assert!((x - m.center_mm[0]).abs() < 1e-9 && (y - m.center_mm[1]).abs() < 1e-9);
                let r = v[3];
                assert!((wrap_deg(r + arm.base_yaw_deg - m.angle_deg)).abs() < 1e-9);
                // Continuous: no row turns an arm by more than half a turn; each arm's first
                // angle in (−180, 180].
                if let Some(p) = prev[k] {
                    assert!((r - p).abs() <= 180.0, "row {}: {p} -> {r}", i + 1);
                } else if first[k] {
                    assert!(r > -180.0 && r <= 180.0);
                    first[k] = false;
                }
                prev[k] = Some(r);
            }
        }
    }
}

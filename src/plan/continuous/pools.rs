//! Each depth's pool of candidate conditions, scored at that depth alone.

use rayon::prelude::*;

use super::{ContinuousSettings, between};
use crate::plan::condition::Condition;
use crate::plan::evaluate::Evaluator;
use crate::plan::insertion::SamplePose;
use crate::plan::planner::Groundwork;
use crate::plan::refine::refine;
use crate::plan::search::feasible;
use crate::rig::{Orientations, Rig};

/// One candidate at one depth: its condition and its clearance there alone (`None`:
/// unsound or outside the rig's limits).
#[derive(Debug, Clone)]
pub(super) struct Node {
    pub(super) condition: Condition,
    pub(super) clearance: Option<f64>,
}

/// `from` moved towards `to` as far as the link limit allows over `advance` m of insertion
/// (all of the way when it is within it; `None` for magnets on other arms).
/// An arm whose magnet only takes listed orientations keeps its angle until the whole
/// move fits in one link: a condition between two never holds it at an unlisted one.
fn towards(
    rig: &Rig,
    from: &Condition,
    to: &Condition,
    advance: f64,
    settings: &ContinuousSettings,
    park_height: f64,
) -> Option<Condition> {
    let load = settings.link_load(from, to, advance)?;
    if load <= 1.0 {
        return Some(to.clone());
    }
    let mut c = between(from, to, 1.0 / load, park_height);
    for (m, start) in c.magnets.iter_mut().zip(&from.magnets) {
        if !matches!(rig.arms[m.arm].orientations_deg, Orientations::Continuous) {
            m.angle = start.angle;
        }
    }
    Some(c)
}

/// The samples up to `reach` after `anchor` and up to `reach` before it (of `n`), each run
/// in the order a track walks it: away from the anchor.
fn runs_from(anchor: usize, reach: usize, n: usize) -> [Vec<usize>; 2] {
    [
        (anchor + 1..(anchor + reach + 1).min(n)).collect(),
        (anchor.saturating_sub(reach)..anchor).rev().collect(),
    ]
}

/// One anchor's optimum followed `reach` samples forward and back: at each depth refined
/// from the previous depth's condition and moved towards the result within the link
/// limit, so that consecutive conditions of a track always make a link within it.
fn track_from(
    ev: &Evaluator,
    work: &Groundwork,
    anchor: usize,
    settings: &ContinuousSettings,
    park_height: f64,
) -> Vec<(usize, Condition)> {
    let Some(start) = work.tracked[anchor].clone() else {
        return Vec::new();
    };
    let mut out = vec![(anchor, start.clone())];
    for run in runs_from(anchor, settings.track_reach, work.poses.len()) {
        let (mut cond, mut at) = (start.clone(), anchor);
        for k in run {
            let r = refine(
                ev,
                &cond,
                &work.poses[k..=k],
                work.em_ok[k],
                &settings.track_refine,
            );
            let advance = (work.depths[k] - work.depths[at]).abs();
            if r.min_clearance > f64::NEG_INFINITY
                && let Some(c) =
                    towards(ev.rig, &cond, &r.condition, advance, settings, park_height)
            {
                cond = c;
            }
            out.push((k, cond.clone()));
            at = k;
        }
    }
    out
}

/// One anchor's optimum moved, depth by depth, towards each depth's own tracked optimum
/// within the link limit, `reach` samples forward and back: tracks that bridge from one
/// optimum to the next (no solve; [`pools`] scores them).
fn pursuit_from(
    rig: &Rig,
    work: &Groundwork,
    anchor: usize,
    reach: usize,
    settings: &ContinuousSettings,
    park_height: f64,
) -> Vec<(usize, Condition)> {
    let Some(start) = work.tracked[anchor].clone() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for run in runs_from(anchor, reach, work.poses.len()) {
        let (mut cond, mut at) = (start.clone(), anchor);
        for k in run {
            let advance = (work.depths[k] - work.depths[at]).abs();
            if let Some(c) = work.tracked[k]
                .as_ref()
                .and_then(|t| towards(rig, &cond, t, advance, settings, park_height))
            {
                cond = c;
            }
            out.push((k, cond.clone()));
            at = k;
        }
    }
    out
}

/// Each depth's pool, scored at that depth by `ev` from the centred shape: no sources at
/// all, the tracked optima of the depths around it and every anchor's track through it.
pub(super) fn pools(
    ev: &Evaluator,
    work: &Groundwork,
    settings: &ContinuousSettings,
    park_height: f64,
) -> Vec<Vec<Node>> {
    let n = work.poses.len();
    let h = settings.pool_half_width;
    let tracks: Vec<Vec<(usize, Condition)>> = work
        .anchors
        .par_iter()
        .map(|&a| track_from(ev, work, a, settings, park_height))
        .collect();
    let mut conds: Vec<Vec<Condition>> = (0..n)
        .map(|k| {
            let mut v = vec![Condition::none()];
            v.extend(
                work.tracked[k.saturating_sub(h)..=(k + h).min(n - 1)]
                    .iter()
                    .flatten()
                    .cloned(),
            );
            v
        })
        .collect();
    let pursuits: Vec<Vec<(usize, Condition)>> = work
        .anchors
        .par_iter()
        .map(|&a| {
            pursuit_from(
                ev.rig,
                work,
                a,
                settings.pursuit_reach,
                settings,
                park_height,
            )
        })
        .collect();
    for (k, c) in tracks.into_iter().chain(pursuits).flatten() {
        conds[k].push(c);
    }
    conds
        .into_par_iter()
        .enumerate()
        .map(|(k, mut cs)| {
            let mut unique: Vec<Condition> = Vec::with_capacity(cs.len());
            for c in cs.drain(..) {
                if !unique.contains(&c) {
                    unique.push(c);
                }
            }
            unique
                .into_iter()
                .map(|condition| {
                    let clearance = score(ev, &condition, &work.poses[k], work.em_ok[k]);
                    Node {
                        condition,
                        clearance,
                    }
                })
                .collect()
        })
        .collect()
}

/// The clearance of `c` at `pose` alone, from the centred shape, where it is feasible.
pub(super) fn score(ev: &Evaluator, c: &Condition, pose: &SamplePose, em_ok: bool) -> Option<f64> {
    let s = ev.sample(c, &ev.sources(c), pose, None);
    feasible(&s, c, em_ok).then_some(s.clearance)
}

//! What every plan starts from (stages 1 and 2 of [`super::plan_with_seeder`], shared with
//! the continuous plans): the samples along the insertion, the global search at anchors
//! and each depth's own optimum.

use rayon::prelude::*;

use super::super::bound::track;
use super::super::condition::Condition;
use super::super::evaluate::Evaluator;
use super::super::insertion::{InsertionModel, Lumen, SamplePose, centred_free_part};
use super::super::refine::refine;
use super::super::search::Seeder;
use super::{Evaluators, PlanError, PlanSettings, Progress, StageClock, check_input};
use crate::rig::Rig;
use crate::rod::Robot;

/// What every plan starts from (stages 1 and 2 of [`super::plan_with_seeder`]): the samples along
/// the insertion and what the global search and the tracking found at them.
pub(in crate::plan) struct Groundwork {
    /// Insertion depths of the samples, m.
    pub depths: Vec<f64>,
    /// The clamps at those depths.
    pub poses: Vec<SamplePose>,
    /// Whether the electromagnet may be on at each sample.
    pub em_ok: Vec<bool>,
    /// Each sample's clearance if the robot lay on the centerline, m.
    pub ideal: Vec<f64>,
    /// The samples the global search was seeded at.
    pub anchors: Vec<usize>,
    /// The global search's conditions at each anchor (with their refined versions).
    pub seeds: Vec<Vec<Condition>>,
    /// Each depth's own optimum ([`track`]).
    pub tracked: Vec<Option<Condition>>,
    /// Wall-clock time of each stage so far, s.
    pub stage_times_s: Vec<(&'static str, f64)>,
}

/// Checks the input, samples the insertion, seeds at anchors and tracks each depth's own
/// optimum: the [`Groundwork`].
pub(in crate::plan) fn groundwork(
    lumen: &dyn Lumen,
    robot: &Robot,
    rig: &Rig,
    settings: &PlanSettings,
    seeder: &dyn Seeder,
    progress: &dyn Progress,
) -> Result<Groundwork, PlanError> {
    check_input(lumen, robot, rig, settings)?;
    let scoring = settings.robust_scoring();
    let ev = Evaluators::new(settings, robot, rig, lumen, scoring.as_ref());
    let Samples {
        depths,
        poses,
        em_ok,
        ideal,
    } = Samples::new(lumen, robot, rig, settings);
    let n = poses.len();

    // 1. Seeds at anchors.
    let mut anchors: Vec<usize> = (0..n).step_by(settings.anchor_every.max(1)).collect();
    if *anchors.last().unwrap() != n - 1 {
        anchors.push(n - 1);
    }
    let mut clock = StageClock::continuing(Vec::new());
    progress.stage("global search", anchors.len() as u64);
    let at = Anchors {
        settings,
        fine: &ev.fine,
        poses: &poses,
        em_ok: &em_ok,
    };
    let seeds: Vec<_> = anchors
        .par_iter()
        .map(|&a| {
            let found = seeder.seeds(&ev.sampler, settings.strategy, &poses[a], em_ok[a]);
            let found = found.into_iter().map(|c| c.condition).collect();
            let (out, best) = at.refine(a, found);
            progress.tick();
            (out, best.map(|(c, _)| (a, c)))
        })
        .collect();
    let (seeds, starts): (Vec<Vec<Condition>>, Vec<_>) = seeds.into_iter().unzip();
    clock.mark("global search");

    // 2. Each depth's own optimum, followed from the anchors' best (the per-depth bound's
    // witnesses and extra starts for the steps' refinement).
    let starts: Vec<(usize, Condition)> = starts.into_iter().flatten().collect();
    let from = starts.first().map_or(n, |s| s.0);
    progress.stage("tracking", (n - from) as u64);
    let tracked = track(&ev.fine, &starts, &poses, &em_ok, &settings.bound, &|| {
        progress.tick()
    });
    clock.mark("tracking");
    Ok(Groundwork {
        depths,
        poses,
        em_ok,
        ideal,
        anchors,
        seeds,
        tracked,
        stage_times_s: clock.into_times(),
    })
}

/// The samples along the insertion.
struct Samples {
    /// Insertion depths, m.
    depths: Vec<f64>,
    /// The clamps at those depths.
    poses: Vec<SamplePose>,
    /// Whether the electromagnet may be on at each.
    em_ok: Vec<bool>,
    /// Each one's clearance if the robot lay on the centerline, m.
    ideal: Vec<f64>,
}

impl Samples {
    /// The samples of `robot`'s insertion into `lumen` that `settings` ask for.
    fn new(lumen: &dyn Lumen, robot: &Robot, rig: &Rig, settings: &PlanSettings) -> Self {
        let c = lumen.centerline();
        let insertion = InsertionModel::new(robot, c);
        let depths = insertion.depths(settings.start_depth, settings.sample_spacing);
        let poses: Vec<SamplePose> = depths.iter().map(|&d| insertion.pose(c, d)).collect();
        let em = &rig.electromagnet;
        let em_ok: Vec<bool> = poses
            .iter()
            .map(|p| {
                settings.strategy.uses_em()
                    && em.max_field_mt > 0.0
                    && centred_free_part(c, p, 1e-3).iter().all(|q| {
                        (nalgebra::Point3::new(q.x, q.y, 0.0) - em.center()).norm()
                            <= em.radius() - settings.em_margin
                    })
            })
            .collect();
        let ideal: Vec<f64> = poses
            .iter()
            .map(|p| {
                centred_free_part(c, p, 0.5e-3)
                    .iter()
                    .map(|q| lumen.wall_distance(q))
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        Self {
            depths,
            poses,
            em_ok,
            ideal,
        }
    }
}

/// The short refinement of the global search's best seeds around their anchor.
struct Anchors<'a> {
    settings: &'a PlanSettings,
    /// The refinement's evaluator.
    fine: &'a Evaluator<'a>,
    poses: &'a [SamplePose],
    em_ok: &'a [bool],
}

impl Anchors<'_> {
    /// A short refinement of an anchor's best seeds around anchor `a` in the exact field
    /// (the sampling's cheap model ranks conditions, it does not place them): the seeds
    /// `found` and the refined ones that improved, and the best refined with its
    /// clearance.
    fn refine(
        &self,
        a: usize,
        found: Vec<Condition>,
    ) -> (Vec<Condition>, Option<(Condition, f64)>) {
        let settings = self.settings;
        let n = self.poses.len();
        let lo = a.saturating_sub(settings.anchor_refine_half_window);
        let hi = (a + settings.anchor_refine_half_window).min(n - 1);
        let allowed = self.em_ok[lo..=hi].iter().all(|&x| x);
        let refined: Vec<_> = found
            .iter()
            .take(settings.anchor_refine_count)
            .map(|seed| {
                refine(
                    self.fine,
                    seed,
                    &self.poses[lo..=hi],
                    allowed,
                    &settings.anchor_refine,
                )
            })
            .collect();
        let best = refined
            .iter()
            .filter(|r| r.min_clearance > f64::NEG_INFINITY)
            .max_by(|a, b| a.min_clearance.total_cmp(&b.min_clearance))
            .map(|r| (r.condition.clone(), r.min_clearance));
        let mut out = found;
        out.extend(
            refined
                .into_iter()
                .filter(|r| r.min_clearance > r.seed_min_clearance)
                .map(|r| r.condition),
        );
        (out, best)
    }
}

//! The evolutionary search over one step: differential evolution over the condition space,
//! for steps where the sampled searches find nothing that holds the robot well.
//!
//! A step's good conditions are rare and sit in narrow ridges of a rugged landscape (the
//! equilibrium jumps between branches as a magnet moves), so sampling the space evenly
//! ([`super::search`]) and refining locally ([`super::refine`]) misses most of them.
//! Differential evolution follows the population's own spread along those ridges.
//!
//! Written here rather than taken from a crate because its genome mixes continuous
//! coordinates with an arm's listed orientations (a gene read as an index), its fitness is
//! the step's follow-on clearance with the rig's limits as −∞, and each generation's trials
//! are solved in parallel (rayon) while the random sequence stays serial, so a plan is the
//! same on any number of threads; the algorithm itself is a dozen lines (rand/1/bin). The
//! sequence is the synthetic phantoms' SplitMix64, fixed on every platform and build.

use nalgebra::{Point2, Vector2};
use rayon::prelude::*;

use super::condition::{Condition, PlacedMagnet, Strategy};
use super::evaluate::Evaluator;
use super::insertion::SamplePose;
use super::search::{Candidate, feasible, listed_angle, placeable};
use crate::phantom::synthetic::SplitMix;
use crate::rig::{Orientations, Rig};
use crate::rod::Equilibrium;

/// Settings of [`evolve`] (lengths in m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvolveSettings {
    /// Members of the population.
    pub population: usize,
    /// Largest number of generations.
    pub generations: usize,
    /// Stop after this many generations without the best improving by `improvement`.
    pub stall_generations: usize,
    /// What counts as an improvement, m.
    pub improvement: f64,
    /// Magnet centres range over a square of this half-width around the middle of the
    /// centred free part at the step's middle sample, m.
    pub half_width: f64,
    /// Independent runs (each from its own random population).
    pub runs: usize,
    /// Seed of the random sequence (the search is deterministic). Each run draws from its
    /// own stream of it, and two seeds share no run.
    pub seed: u64,
    /// Only steps whose best candidate holds less than this get the search, m.
    pub below: f64,
    /// How many of each run's best distinct members are returned in [`Evolved::found`].
    pub keep: usize,
}

impl Default for EvolveSettings {
    fn default() -> Self {
        Self {
            population: 60,
            generations: 800,
            stall_generations: 250,
            improvement: 1e-6,
            half_width: 0.035,
            runs: 3,
            seed: 0x6d61_6770_6c61_6e00,
            below: 2.5e-3,
            keep: 8,
        }
    }
}

/// What [`evolve`] found and how the search ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Evolved {
    /// Each run's best distinct members (at most [`EvolveSettings::keep`] a run), best
    /// first, each with its minimum clearance over the step, m; empty if no member was
    /// feasible.
    pub found: Vec<Candidate>,
    /// Generations run, over all runs.
    pub generations: usize,
    /// Conditions solved over the step.
    pub evaluations: usize,
    /// How many runs stopped because their best stalled (rather than at the limit).
    pub stalled: usize,
}

impl Evolved {
    /// The best member found, if any was feasible.
    pub fn best(&self) -> Option<&Candidate> {
        self.found.first()
    }
}

/// The random stream of run `run` of a search seeded with `seed`: the seed is scrambled
/// before the run is added, so that neighbouring seeds (as a user trying "another seed"
/// passes) share no run, which `seed + run` did.
fn run_stream(seed: u64, run: usize) -> SplitMix {
    SplitMix(SplitMix(seed).next_u64().wrapping_add(run as u64))
}

/// Uniform over `0..n` from `rng`.
fn index(rng: &mut SplitMix, n: usize) -> usize {
    ((rng.uniform() * n as f64) as usize).min(n - 1)
}

/// One coordinate of the genome.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Gene {
    /// Magnet slot k's centre x or y, m.
    X(usize),
    Y(usize),
    /// A continuous arm's angle, rad.
    Angle(usize),
    /// A listed arm's orientation, as an index into its list.
    Listed(usize),
    /// Which arm holds the one magnet (one-magnet strategy), as an index.
    Holder,
    /// Electromagnet field x, y, T.
    Bx,
    By,
}

/// The genes and their ranges for a strategy on a rig around a point.
struct Genome<'a> {
    rig: &'a Rig,
    /// The arm of each magnet slot (the one-magnet strategy's is chosen by [`Gene::Holder`]).
    arms: Vec<usize>,
    genes: Vec<(Gene, f64, f64)>,
}

impl<'a> Genome<'a> {
    fn new(rig: &'a Rig, strategy: Strategy, em_allowed: bool, mid: Point2<f64>, w: f64) -> Self {
        let slots = strategy.magnets().min(rig.arms.len());
        let arms: Vec<usize> = (0..slots).collect();
        let mut genes = Vec::new();
        if slots == 1 && rig.arms.len() > 1 {
            genes.push((Gene::Holder, 0.0, 2.0));
        }
        for k in 0..slots {
            genes.push((Gene::X(k), mid.x - w, mid.x + w));
            genes.push((Gene::Y(k), mid.y - w, mid.y + w));
            // With a holder gene the arm is chosen per member; the orientation gene is
            // read against whichever arm it is.
            match &rig.arms[k].orientations_deg {
                Orientations::Continuous if slots > 1 || rig.arms.len() == 1 => {
                    genes.push((Gene::Angle(k), -std::f64::consts::PI, std::f64::consts::PI))
                }
                _ => genes.push((Gene::Listed(k), 0.0, 1.0)),
            }
        }
        if strategy.uses_em() && em_allowed && rig.electromagnet.max_field_mt > 0.0 {
            let b = rig.electromagnet.max_field_mt * 1e-3;
            genes.push((Gene::Bx, -b, b));
            genes.push((Gene::By, -b, b));
        }
        Self { rig, arms, genes }
    }

    /// Gene `j` drawn uniformly over its range.
    fn draw(&self, rng: &mut SplitMix, j: usize) -> f64 {
        let (_, lo, hi) = self.genes[j];
        lo + rng.uniform() * (hi - lo)
    }

    /// The condition a member stands for, or `None` where a magnet is out of its arm's
    /// reach or inside the lumen.
    fn decode(&self, x: &[f64], ev: &Evaluator) -> Option<Condition> {
        let mut arms = self.arms.clone();
        let mut em = Vector2::zeros();
        let mut xy = vec![Point2::origin(); arms.len()];
        let mut angle_gene = vec![0.0; arms.len()];
        for (&(g, _, _), &v) in self.genes.iter().zip(x) {
            match g {
                Gene::Holder => arms[0] = (v as usize).min(1),
                Gene::X(k) => xy[k].x = v,
                Gene::Y(k) => xy[k].y = v,
                Gene::Angle(k) | Gene::Listed(k) => angle_gene[k] = v,
                Gene::Bx => em.x = v,
                Gene::By => em.y = v,
            }
        }
        let max = self.rig.electromagnet.max_field_mt * 1e-3;
        if em.norm() > max {
            em *= max / em.norm();
        }
        let mut magnets = Vec::with_capacity(arms.len());
        for (k, &arm) in arms.iter().enumerate() {
            let a = &self.rig.arms[arm];
            let center = self.rig.magnet_center(xy[k]);
            if !placeable(ev, a, &center) {
                return None;
            }
            let angle = match &a.orientations_deg {
                Orientations::Continuous if self.genes.iter().any(|g| g.0 == Gene::Angle(k)) => {
                    angle_gene[k]
                }
                Orientations::Continuous => std::f64::consts::TAU * angle_gene[k],
                Orientations::Discrete(v) => listed_angle(angle_gene[k], v),
            };
            magnets.push(PlacedMagnet { arm, center, angle });
        }
        Some(Condition { magnets, em })
    }
}

/// Differential evolution over the conditions of `strategy` for the step's samples
/// (`poses`), each member followed over the step from `first` (the robot's state; `None`:
/// the centred shape) and scored by its minimum clearance (as
/// [`super::refine::step_score`]), in `settings.runs` independent runs from populations
/// drawn uniformly over the ranges; each run's best distinct members are kept
/// ([`Evolved::found`]).
///
/// A member is switched on at once from `first`, without walls: a gradual move of the
/// magnets may not reach its branch, so a caller ranks what it keeps on the move
/// (the planner previews each on two routes, [`super::transition`]). Several are kept
/// because the best switched-on branch is often not the best reached one.
///
/// The runs are not started from the step's known candidates: those would pull the
/// population into their own basin, and the point of this search is the others.
pub fn evolve(
    ev: &Evaluator,
    strategy: Strategy,
    poses: &[SamplePose],
    em_allowed: bool,
    first: Option<&Equilibrium>,
    settings: &EvolveSettings,
) -> Evolved {
    let mut out = Evolved {
        found: Vec::new(),
        generations: 0,
        evaluations: 0,
        stalled: 0,
    };
    let Some(mid) = poses.get(poses.len() / 2) else {
        return out;
    };
    let centre = ev
        .lumen
        .centerline()
        .point_at(mid.base_s + mid.free_length / 2.0);
    let genome = Genome::new(ev.rig, strategy, em_allowed, centre, settings.half_width);
    if genome.genes.is_empty() {
        return out;
    }
    let scorer = Scorer {
        ev,
        genome: &genome,
        poses,
        em_allowed,
        first,
    };
    for run in 0..settings.runs.max(1) {
        let mine = evolve_run(&scorer, settings, run, &mut out);
        out.found.extend(mine);
    }
    out.found.sort_by(|a, b| b.score.total_cmp(&a.score));
    out
}

/// What a member of the population is scored on: its condition held over the step's
/// poses, followed along the insertion from `first`.
struct Scorer<'a> {
    ev: &'a Evaluator<'a>,
    genome: &'a Genome<'a>,
    poses: &'a [SamplePose],
    em_allowed: bool,
    first: Option<&'a Equilibrium>,
}

impl Scorer<'_> {
    /// A member's minimum clearance over the step and its condition (`None` where it is
    /// infeasible or lost to `beat`). The follow stops at the first sample that falls
    /// below `beat` (the member it would replace), since its minimum can then only lose:
    /// selection needs no more, and most trials lose within a sample or two.
    fn score(&self, x: &[f64], beat: f64) -> (f64, Option<Condition>) {
        let ev = self.ev;
        let Some(c) = self.genome.decode(x, ev) else {
            return (f64::NEG_INFINITY, None);
        };
        let sources = ev.sources(&c);
        let mut min = f64::INFINITY;
        let mut last: Option<Equilibrium> = None;
        for pose in self.poses {
            let s = ev.sample(&c, &sources, pose, last.as_ref().or(self.first));
            if !feasible(&s, &c, self.em_allowed) {
                return (f64::NEG_INFINITY, None);
            }
            min = min.min(s.clearance);
            if min < beat {
                return (min, None);
            }
            last = Some(s.eq);
        }
        (min, Some(c))
    }
}

/// One run of the evolution from its own random stream, counted into `out`: its best
/// distinct members ([`EvolveSettings::keep`] of them, best first).
fn evolve_run(
    scorer: &Scorer,
    settings: &EvolveSettings,
    run: usize,
    out: &mut Evolved,
) -> Vec<Candidate> {
    let genome = scorer.genome;
    let (dim, np) = (genome.genes.len(), settings.population.max(4));
    let mut rng = run_stream(settings.seed, run);
    let mut pop: Vec<Vec<f64>> = (0..np)
        .map(|_| (0..dim).map(|j| genome.draw(&mut rng, j)).collect())
        .collect();
    let mut fit: Vec<(f64, Option<Condition>)> = pop
        .par_iter()
        .map(|x| scorer.score(x, f64::NEG_INFINITY))
        .collect();
    out.evaluations += np;
    let best_of = |fit: &[(f64, Option<Condition>)]| {
        fit.iter().map(|f| f.0).fold(f64::NEG_INFINITY, f64::max)
    };
    let mut best = best_of(&fit);
    let mut since = 0;
    for _ in 0..settings.generations {
        let trials = trials(&pop, genome, &mut rng);
        let scored: Vec<(f64, Option<Condition>)> = trials
            .par_iter()
            .zip(&fit)
            .map(|(x, f)| scorer.score(x, f.0))
            .collect();
        out.evaluations += np;
        out.generations += 1;
        for (i, (x, f)) in trials.into_iter().zip(scored).enumerate() {
            if f.1.is_some() && f.0 >= fit[i].0 {
                pop[i] = x;
                fit[i] = f;
            }
        }
        let now = best_of(&fit);
        if now > best + settings.improvement {
            best = now;
            since = 0;
        } else {
            since += 1;
            if since >= settings.stall_generations {
                out.stalled += 1;
                break;
            }
        }
    }
    // This run's best distinct members: runs end in different basins, and within one the
    // population crowds round its best.
    let mut mine: Vec<Candidate> = fit
        .into_iter()
        .filter_map(|(score, c)| c.map(|condition| Candidate { condition, score }))
        .collect();
    mine.sort_by(|a, b| b.score.total_cmp(&a.score));
    mine.dedup_by(|a, b| a.condition == b.condition);
    mine.truncate(settings.keep);
    mine
}

/// A generation's trials from `pop`: rand/1/bin with a dithered scale; a coordinate
/// pushed out of its range is drawn again inside it.
fn trials(pop: &[Vec<f64>], genome: &Genome, rng: &mut SplitMix) -> Vec<Vec<f64>> {
    let (np, dim) = (pop.len(), genome.genes.len());
    (0..np)
        .map(|i| {
            let mut pick = |not: &[usize]| loop {
                let k = index(rng, np);
                if !not.contains(&k) {
                    break k;
                }
            };
            let a = pick(&[i]);
            let b = pick(&[i, a]);
            let c = pick(&[i, a, b]);
            let f = 0.5 + 0.3 * rng.uniform();
            let forced = index(rng, dim);
            (0..dim)
                .map(|j| {
                    if j == forced || rng.uniform() < 0.9 {
                        let v = pop[a][j] + f * (pop[b][j] - pop[c][j]);
                        let (_, lo, hi) = genome.genes[j];
                        if (lo..=hi).contains(&v) {
                            v
                        } else {
                            genome.draw(rng, j)
                        }
                    } else {
                        pop[i][j]
                    }
                })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::FieldModel;
    use crate::plan::refine::step_score;
    use crate::plan::test_lumen::{ChannelBench, solver_with_elements_of};

    #[test]
    fn neighbouring_seeds_share_no_run() {
        let mut first: Vec<u64> = (0..8u64)
            .flat_map(|seed| (0..4).map(move |run| run_stream(seed, run).next_u64()))
            .collect();
        first.sort_unstable();
        first.dedup();
        assert_eq!(first.len(), 32);
    }

    fn small() -> EvolveSettings {
        EvolveSettings {
            population: 16,
            generations: 120,
            stall_generations: 60,
            runs: 1,
            ..EvolveSettings::default()
        }
    }

    #[test]
    fn its_best_is_the_step_score_of_the_rod_it_follows() {
        let bench = ChannelBench::new(-0.04);
        let ev = bench.evaluator(solver_with_elements_of(2e-3), FieldModel::Dipole);
        let poses: Vec<SamplePose> = (0..3).map(|k| ev.pose(0.05 + k as f64 * 1e-3)).collect();
        let found = evolve(&ev, Strategy::Pm2, &poses, false, None, &small());
        let best = found.best().expect("a feasible member");
        let c = &best.condition;
        assert_eq!(c.magnets.len(), 2);
        assert_eq!(best.score, step_score(&ev.run(c, &poses, None), c, false));
        // In a straight channel the straight rod is best (3 mm); the magnets' best placing
        // must come close to leaving it so.
        assert!(best.score > 2.9e-3, "{}", best.score);
        // The initial population and one trial per member each generation.
        assert_eq!(found.evaluations, 16 * (found.generations + 1));
        // Deterministic: the same settings give the same members.
        let again = evolve(&ev, Strategy::Pm2, &poses, false, None, &small());
        assert_eq!(again.found, found.found);
    }

    #[test]
    fn it_keeps_each_runs_best_distinct_members_best_first() {
        let bench = ChannelBench::new(-0.04);
        let ev = bench.evaluator(solver_with_elements_of(2e-3), FieldModel::Dipole);
        let poses: Vec<SamplePose> = (0..2).map(|k| ev.pose(0.05 + k as f64 * 1e-3)).collect();
        let settings = EvolveSettings {
            runs: 2,
            keep: 3,
            generations: 20,
            ..small()
        };
        let found = evolve(&ev, Strategy::Pm1, &poses, false, None, &settings);
        assert!(
            found.found.len() > 3 && found.found.len() <= 6,
            "{}",
            found.found.len()
        );
        assert_eq!(Some(&found.found[0]), found.best());
        for w in found.found.windows(2) {
            assert!(w[0].score >= w[1].score);
        }
        for (i, a) in found.found.iter().enumerate() {
            // Each is scored as the step it stands for, and none is listed twice.
            let c = &a.condition;
            assert_eq!(a.score, step_score(&ev.run(c, &poses, None), c, false));
            assert!(found.found[i + 1..].iter().all(|b| b.condition != *c));
        }
    }

    #[test]
    fn nowhere_to_place_a_magnet_is_reported_as_nothing_found() {
        let bench = ChannelBench::new(-0.04);
        let ev = bench.evaluator(solver_with_elements_of(2e-3), FieldModel::Dipole);
        let poses = vec![ev.pose(0.05)];
        // A square of no width around the free part: every magnet would sit over the lumen.
        let found = evolve(
            &ev,
            Strategy::Pm1,
            &poses,
            false,
            None,
            &EvolveSettings {
                half_width: 0.0,
                generations: 5,
                ..small()
            },
        );
        assert_eq!(found.best(), None);
        assert!(found.found.is_empty());
    }
}

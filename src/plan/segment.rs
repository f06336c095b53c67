//! Step segmentation: split the insertion into steps by dynamic programming over candidate
//! breakpoints (seed 000 §VI: "the length of each segment was dynamically changed").
//!
//! The insertion is a row of samples; a step covers the samples between two breakpoints,
//! both included (the magnets move at the step's last depth, which is also the next step's
//! first). Each candidate step has a score, the best minimum wall distance one condition can
//! hold over it. The segmentation maximises, in this order:
//!
//! 1. the worst step score (the bottleneck);
//! 2. among segmentations reaching that bottleneck, the length-weighted mean step score
//!    (each step weighted by the share of the insertion it covers) minus
//!    [`SegmentSettings::step_penalty`] per step and [`SegmentSettings::travel_penalty`] per
//!    unit of magnet travel between consecutive steps — small weights that make fewer steps
//!    and shorter moves win near-ties;
//!
//! with at most [`SegmentSettings::max_steps`] steps.
//!
//! Why length-weighted: with a plain mean over steps, cutting an easy stretch (a straight
//! lead-in where the robot stays centred) into many short steps adds many top scores and
//! raises the mean for nothing, so the step budget went there instead of into the bends.
//! Weighted by length, splitting a stretch only pays where it raises the score over part of
//! it, which is where the bends are. The plain mean (the metric the seed and the plan's
//! summary report) is there as [`StepMean::PerStep`].

/// A candidate step: samples `start..=end` (indices into the insertion samples).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Interval {
    /// First sample.
    pub start: usize,
    /// Last sample (the depth where the magnets move to the next step's condition).
    pub end: usize,
}

/// What the segmentation needs to know about candidate steps.
pub trait StepScores {
    /// The best minimum wall distance one condition holds over `interval`, or `None` when no
    /// condition is known for it (the step is not allowed).
    fn score(&self, interval: Interval) -> Option<f64>;

    /// The magnet travel between the conditions of two consecutive steps (`a.end == b.start`).
    /// Only used to break near-ties; the default is no travel.
    fn travel(&self, _a: Interval, _b: Interval) -> f64 {
        0.0
    }
}

/// How the second objective averages the step scores.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StepMean {
    /// Each step weighted by the share of the insertion it covers: the step budget goes
    /// to the bends.
    #[default]
    ByLength,
    /// Each step counts once: the plain mean of the step scores, the metric that the seed
    /// and the plan's summary report (cutting an easy stretch into short steps raises it).
    PerStep,
}

impl StepMean {
    /// The name the command line takes: `by-length` or `per-step`.
    pub fn name(self) -> &'static str {
        match self {
            StepMean::ByLength => "by-length",
            StepMean::PerStep => "per-step",
        }
    }
}

impl std::str::FromStr for StepMean {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        [StepMean::ByLength, StepMean::PerStep]
            .into_iter()
            .find(|m| m.name() == s.trim())
            .ok_or_else(|| format!("unknown step mean `{s}`; use by-length or per-step"))
    }
}

impl std::fmt::Display for StepMean {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Settings of [`segment`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentSettings {
    /// At most this many steps.
    pub max_steps: usize,
    /// How the mean of the second objective weighs the steps.
    pub mean: StepMean,
    /// Subtracted from the mean score per step (same unit as the scores).
    pub step_penalty: f64,
    /// Subtracted from the mean score per unit of [`StepScores::travel`].
    pub travel_penalty: f64,
}

impl Default for SegmentSettings {
    fn default() -> Self {
        Self {
            max_steps: 20,
            mean: StepMean::ByLength,
            step_penalty: 1e-6,
            travel_penalty: 1e-6,
        }
    }
}

/// The chosen steps and their objective values.
#[derive(Debug, Clone, PartialEq)]
pub struct Segmentation {
    /// Consecutive steps from the first breakpoint to the last.
    pub steps: Vec<Interval>,
    /// The worst step score.
    pub worst: f64,
    /// The mean step score ([`SegmentSettings::mean`]).
    pub mean: f64,
    /// The secondary objective that was maximised (mean minus tie-break penalties).
    pub objective: f64,
}

/// Why no segmentation exists.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SegmentError {
    /// Fewer than two breakpoints, or breakpoints not strictly increasing.
    #[error("step breakpoints must be at least two strictly increasing sample indices")]
    BadBreakpoints,
    /// `max_steps` is zero.
    #[error("the maximum number of steps must be at least 1")]
    NoSteps,
    /// No chain of allowed steps covers the insertion within `max_steps`.
    #[error("no sequence of at most {max_steps} allowed steps covers the insertion")]
    Uncovered {
        /// The limit that was asked for.
        max_steps: usize,
    },
}

/// The objective of one segmentation, as [`segment`] defines it (the slow reference and the
/// tests use it to score any chain of steps).
pub fn objective<S: StepScores + ?Sized>(
    scores: &S,
    steps: &[Interval],
    settings: &SegmentSettings,
) -> Option<(f64, f64, f64)> {
    let mut worst = f64::INFINITY;
    let mut sum = 0.0;
    let span = match (steps.first(), steps.last()) {
        (Some(a), Some(b)) if b.end > a.start => (b.end - a.start) as f64,
        _ => return None,
    };
    let k = steps.len() as f64;
    for s in steps {
        let v = scores.score(*s)?;
        worst = worst.min(v);
        sum += v * match settings.mean {
            StepMean::ByLength => (s.end - s.start) as f64 / span,
            StepMean::PerStep => 1.0 / k,
        };
    }
    let travel: f64 = steps.windows(2).map(|w| scores.travel(w[0], w[1])).sum();
    let mean = sum; // the weights sum to one
    let obj = mean - settings.step_penalty * k - settings.travel_penalty * travel;
    Some((worst, mean, obj))
}

/// Splits the samples from `breakpoints[0]` to the last breakpoint into steps whose ends
/// are breakpoints; see the module doc for the objective.
///
/// Cost: O(B² + max_steps² · B³) score/travel look-ups for B breakpoints, in practice far
/// less because steps under the bottleneck are pruned.
///
/// ```
/// use magplan::plan::segment::{segment, Interval, SegmentSettings, StepScores};
/// struct Short;
/// impl StepScores for Short {
///     // Long steps score worse.
///     fn score(&self, i: Interval) -> Option<f64> { Some(3.0 - 0.1 * (i.end - i.start) as f64) }
/// }
/// let s = segment(&Short, &[0, 5, 10, 20], &SegmentSettings { max_steps: 2, ..Default::default() }).unwrap();
/// assert_eq!(s.steps.len(), 2);
/// assert_eq!(s.steps[0], Interval { start: 0, end: 10 }); // two equal halves: worst 2.0
/// assert!((s.worst - 2.0).abs() < 1e-12);
/// ```
pub fn segment<S: StepScores + ?Sized>(
    scores: &S,
    breakpoints: &[usize],
    settings: &SegmentSettings,
) -> Result<Segmentation, SegmentError> {
    let b = breakpoints.len();
    if b < 2 || breakpoints.windows(2).any(|w| w[0] >= w[1]) {
        return Err(SegmentError::BadBreakpoints);
    }
    if settings.max_steps == 0 {
        return Err(SegmentError::NoSteps);
    }
    let dp = Layout::new(scores, breakpoints, settings);
    let worst = dp.bottleneck();
    if worst == f64::NEG_INFINITY {
        return Err(SegmentError::Uncovered {
            max_steps: settings.max_steps,
        });
    }
    let mut chosen: Option<(f64, Vec<Interval>)> = None;
    for k in 1..=dp.kmax {
        if let Some((obj, steps)) = dp.best_chain(k, worst)
            && chosen.as_ref().is_none_or(|(o, _)| obj > *o)
        {
            chosen = Some((obj, steps));
        }
    }
    let (_, steps) = chosen.expect("the bottleneck pass found a covering chain");
    let (worst, mean, objective) =
        objective(scores, &steps, settings).expect("chosen steps are allowed");
    Ok(Segmentation {
        steps,
        worst,
        mean,
        objective,
    })
}

/// The dynamic programmes of [`segment`] over one set of breakpoints: every step's score
/// looked up once.
struct Layout<'a, S: StepScores + ?Sized> {
    scores: &'a S,
    breakpoints: &'a [usize],
    settings: &'a SegmentSettings,
    /// Most steps: `max_steps`, or fewer where there are fewer breakpoint gaps.
    kmax: usize,
    /// The score of the step between breakpoints i < j, at `i * b + j`.
    table: Vec<Option<f64>>,
}

// Index loops read closer to the recurrences than iterator chains here.
#[allow(clippy::needless_range_loop)]
impl<'a, S: StepScores + ?Sized> Layout<'a, S> {
    fn new(scores: &'a S, breakpoints: &'a [usize], settings: &'a SegmentSettings) -> Self {
        let b = breakpoints.len();
        let mut dp = Layout {
            scores,
            breakpoints,
            settings,
            kmax: settings.max_steps.min(b - 1),
            table: vec![None; b * b],
        };
        for i in 0..b {
            for j in i + 1..b {
                dp.table[i * b + j] = scores.score(dp.iv(i, j)).filter(|v| v.is_finite());
            }
        }
        dp
    }

    fn iv(&self, i: usize, j: usize) -> Interval {
        Interval {
            start: self.breakpoints[i],
            end: self.breakpoints[j],
        }
    }

    fn sc(&self, i: usize, j: usize) -> Option<f64> {
        self.table[i * self.breakpoints.len() + j]
    }

    /// A step's weight in the sum: its share of the insertion, or 1 (the sum of k steps'
    /// scores is divided by k at the end; the travel penalty is scaled by k to match).
    fn share(&self, i: usize, j: usize) -> f64 {
        let bp = self.breakpoints;
        match self.settings.mean {
            StepMean::ByLength => (bp[j] - bp[i]) as f64 / (bp[bp.len() - 1] - bp[0]) as f64,
            StepMean::PerStep => 1.0,
        }
    }

    /// The first programme, the bottleneck: the best worst step score of any layout of at
    /// most `kmax` steps (−∞ if none covers the breakpoints). `best[k][j]` is the best
    /// worst score of `k` steps covering breakpoints `0..=j`.
    fn bottleneck(&self) -> f64 {
        let b = self.breakpoints.len();
        let mut best = vec![vec![f64::NEG_INFINITY; b]; self.kmax + 1];
        best[0][0] = f64::INFINITY;
        for k in 1..=self.kmax {
            for j in 1..b {
                let mut v = f64::NEG_INFINITY;
                for i in 0..j {
                    if let (Some(s), true) = (self.sc(i, j), best[k - 1][i] > f64::NEG_INFINITY) {
                        v = v.max(best[k - 1][i].min(s));
                    }
                }
                best[k][j] = v;
            }
        }
        (1..=self.kmax)
            .map(|k| best[k][b - 1])
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The second programme: for `k` steps, the chain of steps scoring at least `worst`
    /// that maximises Σ share·score − travel_penalty·Σ travel, with its objective (less
    /// the step penalty); `None` if no such chain covers the breakpoints. The state is the
    /// last step (i, j), because travel couples neighbours.
    fn best_chain(&self, k: usize, worst: f64) -> Option<(f64, Vec<Interval>)> {
        let b = self.breakpoints.len();
        let allowed = |i: usize, j: usize| self.sc(i, j).filter(|&v| v >= worst);
        let kf = k as f64;
        let per_step = match self.settings.mean {
            StepMean::ByLength => 1.0,
            StepMean::PerStep => kf,
        };
        // value[(i, j)]: best partial sum with m steps, the last being (i, j).
        let mut value = vec![f64::NEG_INFINITY; b * b];
        let mut parent: Vec<Vec<usize>> = vec![vec![usize::MAX; b * b]; k + 1];
        for j in 1..b {
            if let Some(s) = allowed(0, j) {
                value[j] = s * self.share(0, j);
            }
        }
        for m in 2..=k {
            let mut next = vec![f64::NEG_INFINITY; b * b];
            for i in 1..b {
                for j in i + 1..b {
                    let Some(s) = allowed(i, j) else { continue };
                    for h in 0..i {
                        let prev = value[h * b + i];
                        if prev == f64::NEG_INFINITY {
                            continue;
                        }
                        let t = self.scores.travel(self.iv(h, i), self.iv(i, j));
                        let v = prev + s * self.share(i, j)
                            - self.settings.travel_penalty * per_step * t;
                        if v > next[i * b + j] {
                            next[i * b + j] = v;
                            parent[m][i * b + j] = h;
                        }
                    }
                }
            }
            value = next;
        }
        let mut end = None;
        for i in 0..b - 1 {
            let v = value[i * b + (b - 1)];
            if v > f64::NEG_INFINITY && end.is_none_or(|(bv, _)| v > bv) {
                end = Some((v, i));
            }
        }
        let (total, mut i) = end?;
        let obj = total / per_step - self.settings.step_penalty * kf;
        let mut steps = vec![self.iv(i, b - 1)];
        let mut j = b - 1;
        for m in (2..=k).rev() {
            let h = parent[m][i * b + j];
            steps.push(self.iv(h, i));
            (i, j) = (h, i);
        }
        steps.reverse();
        Some((obj, steps))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A synthetic score table over breakpoint indices, with per-pair travel.
    #[derive(Debug, Clone)]
    struct Table {
        bp: Vec<usize>,
        scores: Vec<Vec<Option<f64>>>,
        travel: Vec<f64>,
    }

    impl Table {
        fn idx(&self, s: usize) -> usize {
            self.bp.iter().position(|&x| x == s).unwrap()
        }
    }

    impl StepScores for Table {
        fn score(&self, iv: Interval) -> Option<f64> {
            self.scores[self.idx(iv.start)][self.idx(iv.end)]
        }
        fn travel(&self, a: Interval, b: Interval) -> f64 {
            (self.travel[self.idx(a.start)] - self.travel[self.idx(b.end)]).abs()
        }
    }

    /// Every chain of breakpoints from first to last, by brute force.
    fn all_chains(b: usize) -> Vec<Vec<usize>> {
        let inner = b - 2;
        (0..1u32 << inner)
            .map(|mask| {
                let mut c = vec![0];
                c.extend((0..inner).filter(|k| mask & (1 << k) != 0).map(|k| k + 1));
                c.push(b - 1);
                c
            })
            .collect()
    }

    fn table_strategy() -> impl Strategy<Value = (Table, usize)> {
        (2usize..8, 1usize..8).prop_flat_map(|(b, kmax)| {
            let cells = proptest::collection::vec(
                prop_oneof![1 => Just(None), 6 => (0u32..30).prop_map(|v| Some(v as f64 * 0.1))],
                b * b,
            );
            let travel = proptest::collection::vec(0.0f64..5.0, b);
            let gaps = proptest::collection::vec(1usize..4, b);
            (cells, travel, gaps).prop_map(move |(cells, travel, gaps)| {
                let mut bp = vec![0];
                for g in gaps.iter().take(b - 1) {
                    bp.push(bp.last().unwrap() + g);
                }
                let scores = (0..b)
                    .map(|i| (0..b).map(|j| cells[i * b + j]).collect())
                    .collect();
                (Table { bp, scores, travel }, kmax)
            })
        })
    }

    proptest! {
        #[test]
        fn matches_brute_force((t, kmax) in table_strategy(), per_step in any::<bool>()) {
            let mean = if per_step { StepMean::PerStep } else { StepMean::ByLength };
            let settings = SegmentSettings { max_steps: kmax, mean, step_penalty: 0.01, travel_penalty: 0.003 };
            let mut best: Option<(f64, f64)> = None;
            for chain in all_chains(t.bp.len()) {
                if chain.len() - 1 > kmax { continue; }
                let steps: Vec<Interval> = chain.windows(2)
                    .map(|w| Interval { start: t.bp[w[0]], end: t.bp[w[1]] }).collect();
                if let Some((w, _, o)) = objective(&t, &steps, &settings) {
                    let better = match best {
                        None => true,
                        Some((bw, bo)) => w > bw || (w == bw && o > bo),
                    };
                    if better { best = Some((w, o)); }
                }
            }
            match (segment(&t, &t.bp, &settings), best) {
                (Err(SegmentError::Uncovered { .. }), None) => {}
                (Ok(s), Some((bw, bo))) => {
                    prop_assert!(s.steps.len() <= kmax);
                    prop_assert_eq!(s.steps[0].start, t.bp[0]);
                    prop_assert_eq!(s.steps.last().unwrap().end, *t.bp.last().unwrap());
                    prop_assert!(s.steps.windows(2).all(|w| w[0].end == w[1].start));
                    prop_assert_eq!(s.worst, bw);
                    prop_assert!((s.objective - bo).abs() < 1e-9, "dp {} brute {}", s.objective, bo);
                }
                (got, want) => prop_assert!(false, "dp {:?} brute {:?}", got, want),
            }
        }
    }

    #[test]
    fn more_steps_only_when_they_raise_the_bottleneck() {
        // Two half steps score 2.0 each; the whole range 1.0. The bottleneck wants halves.
        let t = Table {
            bp: vec![0, 5, 10],
            scores: vec![
                vec![None, Some(2.0), Some(1.0)],
                vec![None, None, Some(2.0)],
                vec![None, None, None],
            ],
            travel: vec![0.0; 3],
        };
        let s = segment(&t, &t.bp, &SegmentSettings::default()).unwrap();
        assert_eq!(s.steps.len(), 2);
        let one = segment(
            &t,
            &t.bp,
            &SegmentSettings {
                max_steps: 1,
                ..Default::default()
            },
        );
        assert_eq!(one.unwrap().worst, 1.0);
    }

    #[test]
    fn equal_scores_prefer_fewer_steps() {
        let t = Table {
            bp: vec![0, 5, 10],
            scores: vec![
                vec![None, Some(2.0), Some(2.0)],
                vec![None, None, Some(2.0)],
                vec![None, None, None],
            ],
            travel: vec![0.0; 3],
        };
        let s = segment(&t, &t.bp, &SegmentSettings::default()).unwrap();
        assert_eq!(s.steps, vec![Interval { start: 0, end: 10 }]);
    }

    #[test]
    fn an_easy_stretch_is_not_cut_up_to_raise_the_mean() {
        // 0..4 is easy (3.0 whole or halved), 4..10 is the bend (1.0). A plain mean over
        // steps would halve the easy stretch (3 steps, mean 2.33); weighted by length both
        // layouts score 1.8, and fewer steps win.
        let t = Table {
            bp: vec![0, 2, 4, 10],
            scores: vec![
                vec![None, Some(3.0), Some(3.0), Some(1.0)],
                vec![None, None, Some(3.0), Some(1.0)],
                vec![None, None, None, Some(1.0)],
                vec![None; 4],
            ],
            travel: vec![0.0; 4],
        };
        let s = segment(&t, &t.bp, &SegmentSettings::default()).unwrap();
        assert_eq!(
            s.steps,
            vec![
                Interval { start: 0, end: 4 },
                Interval { start: 4, end: 10 }
            ]
        );
        assert!((s.mean - 1.8).abs() < 1e-12);
        // The plain mean, asked for, does cut it.
        let plain = SegmentSettings {
            mean: StepMean::PerStep,
            ..SegmentSettings::default()
        };
        let s = segment(&t, &t.bp, &plain).unwrap();
        assert_eq!(s.steps.len(), 3);
        assert!((s.mean - 7.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn step_means_parse_by_name() {
        for m in [StepMean::ByLength, StepMean::PerStep] {
            assert_eq!(m.name().parse::<StepMean>(), Ok(m));
        }
        assert!(
            "plain"
                .parse::<StepMean>()
                .unwrap_err()
                .contains("per-step")
        );
    }

    #[test]
    fn bad_breakpoints_are_refused() {
        let t = Table {
            bp: vec![0],
            scores: vec![vec![None]],
            travel: vec![0.0],
        };
        assert_eq!(
            segment(&t, &[0], &SegmentSettings::default()),
            Err(SegmentError::BadBreakpoints)
        );
    }
}

//! The final pass's beam: partial plans ([`Partial`]), the steps made for them
//! ([`Child`]), and the contact they could have avoided (handoffs, [`hands_off`]).

use super::super::bound::{Witness, holds_clear, on_avoidable_wall};
use super::super::evaluate::SampleState;
use super::super::planner::PlannedStep;
use super::super::segment::Interval;
use super::super::transition::TransitionResult;

/// The best known clearance at each depth of the step `iv` as it is made, m: the witness,
/// or at its first depth the step before's last sample where that is further out.
pub(super) fn step_clear_at(
    witness: &[Option<Witness>],
    iv: &Interval,
    prev: Option<&SampleState>,
) -> Vec<f64> {
    (iv.start..=iv.end)
        .map(|k| {
            let w = witness[k]
                .as_ref()
                .map_or(f64::NEG_INFINITY, |w| w.1.clearance);
            match prev {
                Some(last) if k == iv.start && last.is_sound() => w.max(last.clearance),
                _ => w,
            }
        })
        .collect()
}

/// Samples that rest on a wall where `clear_at` (each sample's best known clearance at its
/// depth, m) lies at least [`CLEAR_ALONE_MARGIN`] further out.
pub(super) fn avoidable_in(samples: &[SampleState], clear_at: &[f64]) -> usize {
    samples
        .iter()
        .zip(clear_at)
        .filter(|&(s, &c)| on_avoidable_wall(s, c))
        .count()
}

/// A step's minimum and ideal minimum clearance made again over its samples and range
/// (`ideal`: every sample's, m), after a handoff or a hold changed them.
pub(super) fn remeasure(step: &mut PlannedStep, ideal: &[f64]) {
    step.min_clearance = step
        .samples
        .iter()
        .map(|s| s.clearance)
        .fold(f64::INFINITY, f64::min);
    step.ideal_min_clearance = ideal[step.range.0..=step.range.1]
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
}

/// Whether a handoff may take `shift` samples from `step`: it keeps at least two, and the
/// one it takes last rests on a wall that its witness holds the robot clear of, or that the
/// move one sample later releases the robot from (`released`).
pub(super) fn hands_off(
    step: &PlannedStep,
    witness: &[Option<Witness>],
    shift: usize,
    released: bool,
) -> bool {
    let n = step.samples.len();
    if shift == 0 || n < shift + 2 {
        return false;
    }
    let j = n - shift;
    let s = &step.samples[j];
    let witnessed = witness[step.range.0 + j]
        .as_ref()
        .is_some_and(|w| holds_clear(w.1.clearance, s));
    s.wall_force > 0.0 && (witnessed || released)
}

/// A step made in the final pass for one partial plan: the move into it and the step.
pub(super) struct Child {
    /// Whether the move keeps the rig's limits and does not snap through.
    pub(super) ok: bool,
    /// Samples on a wall that something holds clear, as the step is made
    /// ([`step_clear_at`]), and the step before's last if this step's move releases it.
    pub(super) avoidable: usize,
    /// Whether the move into it lifts the robot off a wall the step before ends on, that
    /// nothing else held it clear of.
    pub(super) releases: bool,
    pub(super) into: Option<TransitionResult>,
    pub(super) step: PlannedStep,
}

/// A partial plan in the final pass's beam.
#[derive(Default, Clone)]
pub(super) struct Partial {
    pub(super) steps: Vec<PlannedStep>,
    /// Moves that break a rig limit or snap through.
    pub(super) broken: usize,
    /// Samples on a wall that something held clear as each step was made.
    pub(super) avoidable: usize,
}

impl Partial {
    /// The plan with its last step's last `shift` samples taken off, where a handoff
    /// starts: its minimum and ideal made again over what is left (`ideal` as
    /// [`FinalPass`] has it), and its count of avoidable contact without theirs.
    pub(super) fn without_tail(
        &self,
        shift: usize,
        ideal: &[f64],
        witness: &[Option<Witness>],
    ) -> Partial {
        let mut p = self.clone();
        let last = p.steps.last_mut().expect("a handoff starts after a step");
        let iv = Interval {
            start: last.range.0,
            end: last.range.1,
        };
        let cut = last.samples.len() - shift;
        let clear = step_clear_at(witness, &iv, None);
        p.avoidable -= avoidable_in(&last.samples[cut..], &clear[cut..]);
        last.samples.truncate(cut);
        last.range.1 -= shift;
        remeasure(last, ideal);
        p
    }

    /// The sum of the steps' minimum clearances, m (the plan's mean, times the steps).
    pub(super) fn sum(&self) -> f64 {
        self.steps.iter().map(|s| s.min_clearance).sum()
    }

    /// The `width` best partial plans that `children` (each of the parent it extends) make:
    /// fewest broken moves, then fewest samples on walls that something holds clear, then
    /// the largest sum of step minima (the plan's mean); the
    /// parent's order breaks ties, so a beam of one is the greedy pass. Only the kept
    /// ones are built.
    pub(super) fn select(
        parents: &[Partial],
        children: Vec<(usize, Child)>,
        width: usize,
    ) -> Vec<Partial> {
        let key = |(b, c): &(usize, Child)| {
            let p = &parents[*b];
            (
                p.broken + usize::from(!c.ok),
                p.avoidable + c.avoidable,
                p.sum() + c.step.min_clearance,
            )
        };
        let mut ranked = children;
        // Stable: among equals the earlier parent and the earlier child stay first.
        ranked.sort_by(|x, y| {
            let (a, b) = (key(x), key(y));
            (a.0, a.1).cmp(&(b.0, b.1)).then(b.2.total_cmp(&a.2))
        });
        ranked.truncate(width);
        ranked
            .into_iter()
            .map(|(b, c)| {
                let mut p = parents[b].clone();
                if let Some(last) = p.steps.last_mut() {
                    last.transition = c.into;
                }
                p.broken += usize::from(!c.ok);
                p.avoidable += c.avoidable;
                p.steps.push(c.step);
                p
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::condition::Condition;
    use crate::plan::final_pass::reached;

    fn child(min_mm: f64, ok: bool) -> Child {
        Child {
            ok,
            avoidable: 0,
            releases: false,
            into: None,
            step: PlannedStep {
                range: (0, 1),
                condition: Condition::none(),
                samples: Vec::new(),
                min_clearance: min_mm * 1e-3,
                ideal_min_clearance: 3e-3,
                coarse_score: 0.0,
                refined_score: None,
                em_allowed: false,
                transition: None,
                bound: Vec::new(),
            },
        }
    }

    pub(super) fn sums_mm(beam: &[Partial]) -> Vec<(usize, f64)> {
        beam.iter()
            .map(|p| (p.broken, (p.sum() * 1e6).round() / 1e3))
            .collect()
    }

    #[test]
    fn the_beam_keeps_the_plans_with_fewest_broken_moves_then_avoidable_contacts_then_the_largest_sum()
     {
        let parents = Partial::select(
            &[Partial::default()],
            vec![(0, child(1.0, true)), (0, child(2.0, true))],
            2,
        );
        assert_eq!(sums_mm(&parents), [(0, 2.0), (0, 1.0)]);
        // The weaker parent's child wins on the sum; a broken move ranks last however
        // clear its step.
        let next = Partial::select(
            &parents,
            vec![
                (0, child(0.5, true)),
                (0, child(3.0, false)),
                (1, child(2.0, true)),
            ],
            2,
        );
        assert_eq!(sums_mm(&next), [(0, 3.0), (0, 2.5)]);
        assert_eq!(next[0].steps.len(), 2);
        assert_eq!(
            next[0].steps[0].min_clearance, 1e-3,
            "the plan of the weaker parent"
        );
        // With nothing better, the broken one is kept over an empty beam.
        let only = Partial::select(&parents, vec![(1, child(3.0, false))], 2);
        assert_eq!(sums_mm(&only), [(1, 4.0)]);
        // Between moves that keep the limits, fewer samples on avoidable walls come first.
        let mut touching = child(3.0, true);
        touching.avoidable = 1;
        let kept = Partial::select(&parents, vec![(0, touching), (1, child(0.5, true))], 2);
        assert_eq!(sums_mm(&kept), [(0, 1.5), (0, 5.0)]);
        assert_eq!((kept[0].avoidable, kept[1].avoidable), (0, 1));
    }

    #[test]
    fn a_beam_of_one_is_the_greedy_choice_first_among_equals() {
        let parents = [Partial::default()];
        let mut kids = vec![
            (0, child(1.5, true)),
            (0, child(1.5, true)),
            (0, child(1.0, true)),
        ];
        kids[1].1.step.coarse_score = 1.0; // a tag: the second of the equals
        let kept = Partial::select(&parents, kids, 1);
        assert_eq!(sums_mm(&kept), [(0, 1.5)]);
        assert_eq!(
            kept[0].steps[0].coarse_score, 0.0,
            "the first of the equals"
        );
    }

    /// Samples at `(clearance mm, wall force N)`, from one real equilibrium.
    fn samples(at: &[(f64, f64)]) -> Vec<SampleState> {
        let bench = crate::plan::test_lumen::ChannelBench::new(0.0);
        let ev = bench.evaluator(Default::default(), crate::field::FieldModel::Dipole);
        let none = Condition::none();
        let base = ev.sample(&none, &ev.sources(&none), &ev.pose(0.05), None);
        assert!(base.is_sound());
        at.iter()
            .map(|&(c, f)| SampleState {
                clearance: c * 1e-3,
                wall_force: f,
                ..base.clone()
            })
            .collect()
    }

    /// A step over samples `start..` at `(clearance mm, wall force N)`.
    fn step_at(start: usize, at: &[(f64, f64)]) -> PlannedStep {
        let mut s = child(0.0, true).step;
        s.samples = samples(at);
        s.range = (start, start + at.len() - 1);
        s.min_clearance = s
            .samples
            .iter()
            .map(|x| x.clearance)
            .fold(f64::INFINITY, f64::min);
        s
    }

    /// A step over samples 0-3, clear at the first and on the wall at the others, and the
    /// witnesses: none at 0 and 3, 0.32 mm at 1 (only 0.02 mm out), 1.0 mm at 2.
    fn on_the_wall() -> (PlannedStep, Vec<Option<Witness>>) {
        let step = step_at(0, &[(1.0, 0.0), (0.3, 1e-5), (0.3, 1e-5), (0.3, 1e-5)]);
        let w = |c_mm: f64| Some((Condition::none(), samples(&[(c_mm, 0.0)]).remove(0)));
        (step, vec![None, w(0.32), w(1.0), None])
    }

    #[test]
    fn contact_is_avoidable_where_the_witness_or_the_step_before_holds_clear() {
        let (step, witness) = on_the_wall();
        let iv = Interval { start: 0, end: 3 };
        let clear = step_clear_at(&witness, &iv, None);
        assert_eq!(clear[0], f64::NEG_INFINITY);
        assert_eq!(
            (clear[1], clear[2], clear[3]),
            (0.32 * 1e-3, 1.0 * 1e-3, f64::NEG_INFINITY)
        );
        // Only sample 2: sample 1's witness is within the margin, sample 3 has none.
        assert_eq!(avoidable_in(&step.samples, &clear), 1);
        // At the step's first depth, the step before's last sample counts too.
        let before = samples(&[(0.9, 0.0)]).remove(0);
        let clear = step_clear_at(&witness, &iv, Some(&before));
        assert_eq!(clear[0], 0.9 * 1e-3);
        assert_eq!(
            avoidable_in(&step.samples[..1], &[0.9 * 1e-3]),
            0,
            "it is clear"
        );
        let mut steps = vec![step];
        assert_eq!(reached(&steps, 5)[4], None);
        steps[0].samples[1].eq.converged = false;
        assert_eq!(
            reached(&steps, 5)[..2],
            [Some(1e-3), None],
            "only sound samples"
        );
    }

    #[test]
    fn a_handoff_takes_the_last_samples_on_an_avoidable_wall_and_leaves_two() {
        let (step, witness) = on_the_wall();
        // The last sample has no witness: it is taken only where the next move releases
        // it; sample 2 whether or not the move at 3 does (its witness); sample 1 only if
        // the move at 2 does.
        assert!(!hands_off(&step, &witness, 1, false));
        assert!(hands_off(&step, &witness, 1, true));
        assert!(hands_off(&step, &witness, 2, false));
        assert!(!hands_off(&step, &witness, 3, false));
        // It leaves the step two samples.
        assert!(!hands_off(&step, &witness, 3, true));
        assert!(!hands_off(&step, &witness, 0, true));
        // Where it starts: the step without those samples, and their contact no longer
        // counted.
        let plan = Partial {
            steps: vec![step],
            broken: 0,
            avoidable: 1,
        };
        let ideal = [3e-3, 2.5e-3, 2e-3, 2e-3];
        let cut = plan.without_tail(2, &ideal, &witness);
        let s = &cut.steps[0];
        assert_eq!((s.range, s.samples.len(), cut.avoidable), ((0, 1), 2, 0));
        assert_eq!(
            (s.min_clearance, s.ideal_min_clearance),
            (0.3 * 1e-3, 2.5e-3)
        );
    }
}

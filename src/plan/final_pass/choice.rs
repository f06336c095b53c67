//! Which candidate a step keeps: ranked on its preview ([`choose`]), then made in full in
//! turn until one passes ([`make_first_passing`]).

use super::super::condition::Condition;
use super::super::evaluate::SampleState;
use super::super::planner::PlanSettings;
use super::super::transition::TransitionResult;

/// One candidate condition for a step in the final pass, scored after the move into it
/// (its samples at the refinement's rod).
#[derive(Clone)]
pub(super) struct Tried {
    /// The step's score, what it is ranked by: its minimum clearance under the plan's
    /// objective (−∞ where a rig limit is broken), m.
    pub(super) step: f64,
    /// The step's minimum nominal clearance (−∞ where `step` is), m: what a made step's
    /// own (nominal) minimum is held to. The same as `step` under the nominal objective.
    pub(super) nominal: f64,
    /// Whether the move into it is clean (no jump, no wall contact; true for the first).
    pub(super) clean: bool,
    /// The move's minimum clearance (+∞ for the first step), m.
    pub(super) move_min: f64,
    /// Samples of the step that rest on a wall (the walls push back).
    pub(super) touching: usize,
    pub(super) condition: Condition,
    pub(super) refined_score: Option<f64>,
    /// Whether the move into it is ranked, and made first, lifted over the robot.
    pub(super) lifted: bool,
}

/// The candidate to keep: the best step clearance, except that one within `tolerance` (m)
/// of it with fewer samples on a wall, then with a clean move, or failing that a better
/// move, is preferred; the first (best refined) among equals. Where the best step must
/// touch somewhere, its minimum says nothing about the rest of it, and a robot that rests
/// on the wall at fewer depths is the one a lab wants.
pub(super) fn choose(tried: &[Tried], tolerance: f64) -> usize {
    let top = tried
        .iter()
        .map(|t| t.step)
        .fold(f64::NEG_INFINITY, f64::max);
    let rank = |t: &Tried| {
        let near = t.step > f64::NEG_INFINITY && t.step >= top - tolerance;
        (
            near,
            std::cmp::Reverse(if near { t.touching } else { 0 }),
            near && t.clean,
            if near { t.move_min } else { t.step },
        )
    };
    let better = |a: &Tried, b: &Tried| {
        let (ra, rb) = (rank(a), rank(b));
        (ra.0, ra.1, ra.2) > (rb.0, rb.1, rb.2)
            || ((ra.0, ra.1, ra.2) == (rb.0, rb.1, rb.2) && ra.3 > rb.3)
    };
    (1..tried.len()).fold(0, |b, i| if better(&tried[i], &tried[b]) { i } else { b })
}

/// A step's candidate made for real in the final pass: its move in full, then its samples.
pub(super) struct Made {
    /// Index of the candidate.
    pub(super) pick: usize,
    pub(super) transition: Option<TransitionResult>,
    pub(super) samples: Vec<SampleState>,
    /// The samples' minimum clearance, m.
    pub(super) min_clearance: f64,
    /// Whether every sample's equilibrium converged and is stable: a made step with a
    /// failed solve passes only where no sound one does.
    pub(super) sound: bool,
    /// Whether the move keeps the rig's limits (route, gap).
    pub(super) limits: bool,
    /// Whether the move is safe (also sound and without a jump).
    pub(super) safe: bool,
    /// Whether the move is safe and keeps the robot off the walls.
    pub(super) clean: bool,
    /// Whether the move snaps through: a jump beyond the limit.
    pub(super) snaps: bool,
    /// The condition a lift-off made instead of the candidate's, and its refined minimum
    /// clearance (m).
    pub(super) lift_off: Option<(Condition, f64)>,
}

/// The order in which candidates' moves are made in full until one keeps the rig's limits:
/// the chosen one first, then the others that keep the limits over the step, best step
/// clearance first.
pub(super) fn fallback_order(tried: &[Tried], chosen: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..tried.len())
        .filter(|&i| i != chosen && tried[i].step > f64::NEG_INFINITY)
        .collect();
    order.sort_by(|&a, &b| tried[b].step.total_cmp(&tried[a].step));
    order.insert(0, chosen);
    order
}

/// Makes candidates (`attempt`) in [`fallback_order`] until one passes, and returns the
/// one to keep. Passing: the move keeps the rig's limits, does not snap through, every
/// sample's equilibrium is sound, and the step comes within `final_tolerance` of its
/// ranking. A move whose increment failed to
/// converge is traded for another candidate's safe one only within
/// `safe_move_tolerance` of the chosen candidate's ranking, and so is a safe move that
/// touches a wall for a clean one (trying at most `clean_move_attempts` more). One that
/// snaps through is
/// taken only where none passes (the first such that keeps its ranking); failing all, the
/// best made (limits, then soundness, then no snap, then clearance). The first step has no
/// move: its chosen candidate is kept where its samples are sound.
pub(super) fn make_first_passing(
    tried: &[Tried],
    best: usize,
    first_step: bool,
    settings: &PlanSettings,
    attempt: impl Fn(usize) -> Made,
) -> Made {
    // Made steps are nominal: they are held to their candidates' nominal figures.
    let floor = tried[best].nominal - settings.safe_move_tolerance;
    let mut fallback: Option<Made> = None;
    let mut passed: Option<Made> = None;
    let mut snapping: Option<Made> = None;
    let mut touching: Option<Made> = None;
    let mut more = 0;
    for i in fallback_order(tried, best) {
        if (passed.is_some() || touching.is_some()) && tried[i].nominal < floor {
            break;
        }
        if touching.is_some() {
            if more >= settings.clean_move_attempts {
                break;
            }
            more += 1;
        }
        let a = attempt(i);
        if first_step && a.sound {
            return a;
        }
        let ranked =
            a.limits && a.sound && a.min_clearance >= tried[i].nominal - settings.final_tolerance;
        let passes = ranked && !a.snaps;
        if passes && a.safe && a.min_clearance >= floor {
            if a.clean {
                return a;
            }
            touching.get_or_insert(a);
            continue;
        }
        let key = |m: &Made| (m.limits, m.sound, !m.snaps, m.min_clearance);
        if passes && passed.is_none() {
            passed = Some(a);
        } else if ranked && a.snaps && snapping.is_none() {
            snapping = Some(a);
        } else if fallback.as_ref().is_none_or(|m| key(&a) > key(m)) {
            fallback = Some(a);
        }
    }
    touching
        .or(passed)
        .or(snapping)
        .or(fallback)
        .expect("the chosen candidate is made")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tried(step: f64, clean: bool, move_min: f64) -> Tried {
        Tried {
            step,
            nominal: step,
            clean,
            move_min,
            touching: 0,
            condition: Condition::none(),
            refined_score: Some(step),
            lifted: false,
        }
    }

    #[test]
    fn moves_are_made_in_full_chosen_first_then_by_step_clearance() {
        let t = [
            tried(1.0e-3, false, 0.0),
            tried(f64::NEG_INFINITY, true, 1.0),
            tried(2.0e-3, false, 0.0),
            tried(1.5e-3, true, 0.0),
        ];
        // The chosen one first even if others score better; infeasible ones never.
        assert_eq!(fallback_order(&t, 3), [3, 2, 0]);
        assert_eq!(fallback_order(&t, 0), [0, 2, 3]);
    }

    #[test]
    fn a_clean_move_wins_only_within_the_tolerance() {
        let tol = 0.15e-3;
        // The best step has a dirty move; one 0.1 mm worse has a clean one: that one.
        let a = [tried(2.0e-3, false, -5e-3), tried(1.9e-3, true, 0.5e-3)];
        assert_eq!(choose(&a, tol), 1);
        // 0.5 mm worse is too much to give for the move.
        let b = [tried(2.0e-3, false, -5e-3), tried(1.5e-3, true, 0.5e-3)];
        assert_eq!(choose(&b, tol), 0);
        // Both dirty and near: the better move; neither near the top: the better step.
        let c = [
            tried(2.0e-3, false, -5e-3),
            tried(1.95e-3, false, -1e-3),
            tried(1.0e-3, true, 1e-3),
        ];
        assert_eq!(choose(&c, tol), 1);
        // Equal: the first; nothing usable: the first.
        let d = [tried(1e-3, true, 1e-3), tried(1e-3, true, 1e-3)];
        assert_eq!(choose(&d, tol), 0);
        let e = [
            tried(f64::NEG_INFINITY, true, 1e-3),
            tried(f64::NEG_INFINITY, true, 2e-3),
        ];
        assert_eq!(choose(&e, tol), 0);
    }

    #[test]
    fn fewer_samples_on_a_wall_win_within_the_tolerance() {
        let tol = 0.15e-3;
        let on_wall = |step: f64, touching: usize, clean: bool| Tried {
            touching,
            ..tried(step, clean, 0.0)
        };
        // Both touch somewhere; the one resting on the wall at fewer depths wins, even
        // against a clean move and a slightly better minimum.
        let a = [on_wall(0.30e-3, 7, true), on_wall(0.29e-3, 2, false)];
        assert_eq!(choose(&a, tol), 1);
        // Not beyond the tolerance: a clearer step wins however many samples touch.
        let b = [on_wall(0.60e-3, 3, false), on_wall(0.30e-3, 1, true)];
        assert_eq!(choose(&b, tol), 0);
        // Equal contact: the clean move, as before.
        let c = [on_wall(0.30e-3, 2, false), on_wall(0.29e-3, 2, true)];
        assert_eq!(choose(&c, tol), 1);
    }

    /// A candidate made: its step's clearance (mm) and how its move went.
    fn made(pick: usize, clearance_mm: f64, safe: bool, snaps: bool) -> Made {
        Made {
            pick,
            transition: None,
            samples: Vec::new(),
            min_clearance: clearance_mm * 1e-3,
            sound: true,
            limits: true,
            safe,
            clean: safe,
            snaps,
            lift_off: None,
        }
    }

    /// Which candidate [`make_first_passing`] keeps when candidate i is made as `made[i]`,
    /// and the candidates it made, in order.
    fn kept(steps_mm: &[f64], made_as: &[(f64, bool, bool)]) -> (usize, Vec<usize>) {
        let t: Vec<Tried> = steps_mm
            .iter()
            .map(|&s| tried(s * 1e-3, false, 0.0))
            .collect();
        let order = std::cell::RefCell::new(Vec::new());
        let m = make_first_passing(&t, 0, false, &PlanSettings::default(), |i| {
            order.borrow_mut().push(i);
            let (c, safe, snaps) = made_as[i];
            made(i, c, safe, snaps)
        });
        (m.pick, order.into_inner())
    }

    #[test]
    fn a_move_that_snaps_through_is_kept_only_where_no_candidate_passes() {
        // The best candidate snaps through; one 1 mm worse does not, and is kept, though
        // it is far outside the safe-move tolerance (0.3 mm).
        let (pick, order) = kept(&[2.0, 1.0], &[(2.0, false, true), (1.0, true, false)]);
        assert_eq!((pick, order), (1, vec![0, 1]));
        // Every candidate snaps through: the first that keeps its ranking.
        let (pick, _) = kept(
            &[2.0, 1.9, 1.8],
            &[(1.0, false, true), (1.9, false, true), (1.8, false, true)],
        );
        assert_eq!(pick, 1);
    }

    #[test]
    fn an_unconverged_move_gives_way_only_within_the_tolerance() {
        // Unsafe without a jump (an increment did not converge), then a safe one 0.2 mm
        // worse: the safe one. 0.5 mm worse: the first, without making the others (their
        // rankings are below the tolerance already).
        let (pick, _) = kept(&[2.0, 1.8], &[(2.0, false, false), (1.8, true, false)]);
        assert_eq!(pick, 1);
        let (pick, order) = kept(
            &[2.0, 1.5, 1.4],
            &[(2.0, false, false), (1.5, true, false), (1.4, true, false)],
        );
        assert_eq!((pick, order), (0, vec![0]));
        // A safe first one is kept at once.
        let (pick, order) = kept(&[2.0, 1.9], &[(2.0, true, false), (1.9, true, false)]);
        assert_eq!((pick, order), (0, vec![0]));
        // Made far below its ranking (over 0.3 mm): the next.
        let (pick, _) = kept(&[2.0, 1.9], &[(1.5, true, false), (1.9, true, false)]);
        assert_eq!(pick, 1);
    }

    #[test]
    fn a_step_with_a_failed_solve_is_kept_only_where_no_sound_one_is_made() {
        let t: Vec<Tried> = [2.0, 1.0]
            .iter()
            .map(|&s| tried(s * 1e-3, false, 0.0))
            .collect();
        let keep = |first_step: bool, sound: [bool; 2]| {
            make_first_passing(&t, 0, first_step, &PlanSettings::default(), |i| Made {
                sound: sound[i],
                ..made(i, [2.0, 1.0][i], true, false)
            })
            .pick
        };
        // The best candidate's last sample did not converge: the sound one 1 mm worse,
        // far outside the tolerances, on the first step (no move) as on any other.
        assert_eq!(keep(false, [false, true]), 1);
        assert_eq!(keep(true, [false, true]), 1);
        // Sound, it is kept; none sound, the best of them.
        assert_eq!(keep(false, [true, true]), 0);
        assert_eq!(keep(false, [false, false]), 0);
        assert_eq!(keep(true, [false, false]), 0);
    }
}

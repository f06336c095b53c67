//! The planner's stage times, as `MAGPLAN_STAGE_TIMES=1` prints them.

use std::time::Instant;

/// Each stage's wall-clock time, s, in the order the stages ran: [`StageClock::mark`] ends
/// the stage that began at the last mark (or when the clock started).
#[derive(Debug, Clone)]
pub(in crate::plan) struct StageClock {
    times: Vec<(&'static str, f64)>,
    lap: Instant,
}

impl StageClock {
    /// A clock started now, after the stages already timed in `times`.
    pub(in crate::plan) fn continuing(times: Vec<(&'static str, f64)>) -> Self {
        Self {
            times,
            lap: Instant::now(),
        }
    }

    /// Ends the stage `name` now; the next begins.
    pub(in crate::plan) fn mark(&mut self, name: &'static str) {
        self.times.push((name, self.lap.elapsed().as_secs_f64()));
        self.lap = Instant::now();
    }

    /// Every stage's name and time, s.
    pub(in crate::plan) fn into_times(self) -> Vec<(&'static str, f64)> {
        self.times
    }
}

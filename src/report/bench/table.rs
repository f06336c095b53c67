//! `bench.md`: the bench as markdown tables.

use super::{BenchReport, BenchRow};
use crate::check::CheckSummary;

impl BenchReport {
    /// The table as markdown: one row per phantom × strategy × mode, distances in mm (in
    /// a continuous row, a step is a sample and a move a link).
    ///
    /// ```
    /// let r = magplan::report::bench::BenchReport {
    ///     format: "magplan.bench/1".into(), strategies: vec!["em".into()],
    ///     modes: vec!["step".into()], results: vec![], wall_time_s: 0.0,
    /// };
    /// assert!(r.to_markdown().starts_with("| phantom | strategy | mode |"));
    /// ```
    pub fn to_markdown(&self) -> String {
        let mut s = String::from(
            "| phantom | strategy | mode | steps (continuous: samples) | mean min wall distance (mm) | worst (mm) | ideal mean (mm) | share of ideal | solver failures | touching samples (clear at their depth alone, and from the robot's state) | max wall force (mN) | snap-throughs (largest jump mm) | run min, samples and moves (mm) | moves touching (continuous: links) | keep-out violations | planning time (s) | error |\n\
             |---|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|---|\n",
        );
        let num =
            |v: Option<f64>, digits: usize| v.map_or("–".into(), |x| format!("{x:.digits$}"));
        for r in &self.results {
            let failures = match (r.solver_failures, r.samples, r.transition_failures) {
                (Some(f), Some(n), Some(1)) => format!("{f}/{n} (+1 transition)"),
                (Some(f), Some(n), Some(t)) if t > 1 => format!("{f}/{n} (+{t} transitions)"),
                (Some(f), Some(n), _) => format!("{f}/{n}"),
                _ => "–".into(),
            };
            let error = r
                .error
                .as_deref()
                .unwrap_or("")
                .replace('|', "\\|")
                .replace('\n', " ");
            let touching = match (
                r.touching_samples,
                r.samples,
                r.touching_clear_alone,
                r.touching_clear_from_robot,
            ) {
                (Some(t), Some(n), Some(a), Some(f)) => format!("{t}/{n} ({a}, {f})"),
                (Some(t), Some(n), Some(a), None) => format!("{t}/{n} ({a})"),
                (Some(t), Some(n), None, _) => format!("{t}/{n}"),
                _ => "–".into(),
            };
            let snaps = match (r.snap_throughs, r.moves, r.largest_jump_mm) {
                (Some(k), Some(n), Some(j)) => format!("{k}/{n} ({j:.2})"),
                _ => "–".into(),
            };
            let touching_moves = match (r.moves_touching, r.moves) {
                (Some(k), Some(n)) => format!("{k}/{n}"),
                _ => "–".into(),
            };
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
                r.phantom,
                r.strategy,
                r.mode,
                r.steps.map_or("–".into(), |n| n.to_string()),
                num(r.mean_min_wall_distance_mm, 3),
                num(r.worst_min_wall_distance_mm, 3),
                num(r.ideal_mean_min_wall_distance_mm, 3),
                r.share_of_ideal
                    .map_or("–".into(), |x| format!("{:.1}%", 100.0 * x)),
                failures,
                touching,
                num(r.max_wall_force_mn, 3),
                snaps,
                num(r.run_min_wall_distance_mm, 3),
                touching_moves,
                r.keep_out_violations.map_or("–".into(), |n| n.to_string()),
                num(r.planning_time_s, 2),
                error
            ));
        }
        s
    }

    /// The checked plans' robust figures as a second markdown table (empty when no plan
    /// was checked): the share of draws that touch a wall anywhere (and in the steps
    /// alone) and the steps' 5th-percentile clearance, mean and worst.
    pub fn robust_markdown(&self) -> String {
        let checked: Vec<(&BenchRow, &CheckSummary)> = self
            .results
            .iter()
            .filter_map(|r| r.check.as_ref().map(|c| (r, c)))
            .collect();
        if checked.is_empty() {
            return String::new();
        }
        let mut s = String::from(
            "\n| phantom | strategy | mode | draws touching (steps alone) | robust mean (mm) | robust worst (mm) | median mean (mm) |\n|---|---|---|--:|--:|--:|--:|\n",
        );
        for (r, c) in checked {
            s.push_str(&format!(
                "| {} | {} | {} | {:.1}% ({:.1}%) | {:.3} | {:.3} | {:.3} |\n",
                r.phantom,
                r.strategy,
                r.mode,
                100.0 * c.touching_share,
                100.0 * c.steps_touching_share,
                c.robust_mean_min_wall_distance_mm,
                c.robust_worst_min_wall_distance_mm,
                c.median_mean_min_wall_distance_mm
            ));
        }
        s
    }
}

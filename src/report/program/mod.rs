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
//! the planner simulated its links. A link the plan makes with the insertion held
//! (`insertion_held_at_mm`) is written as a move between steps is, at that depth: an
//! `insert` row there under the sample's condition first (unless it is the sample's own
//! depth), and a `move` row there under the next condition last (unless it is the next
//! sample's), the insertion alone advancing between.
//!
//! Angles (`<arm>_r_deg`) are continuous from row to row, not wrapped into (−180, 180]
//! (each arm's first is), so that interpolating them linearly turns the magnet the way the
//! plan does.
//!
//! The files: `magnet_path` (a magnet's path over a leg, by the plan's model), `rows`
//! (the rows from the plan) and `csv_text` (the rows as text in the arms' frames).

mod csv_text;
mod magnet_path;
mod rows;
#[cfg(test)]
mod tests;

pub use csv_text::{program_csv, program_csv_header, write_program_csv};
pub use rows::program_rows;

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

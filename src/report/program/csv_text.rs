//! `program.csv` as text: each magnet in its arm's frame, angles continuous.

use std::path::Path;

use super::{ProgramRow, ProgramSettings, program_rows};
use crate::report::plan_csv::{ArmFrame, push_arm_header, wrap_deg};
use crate::report::plan_file::PlanFile;
use crate::report::{WriteError, push_f64, write_atomic_bytes};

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

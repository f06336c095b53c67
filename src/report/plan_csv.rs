//! `plan.csv` (SPEC §6): one row per step for the rig, each arm's magnet in that arm's own
//! frame.

use std::path::Path;

use super::plan_file::{PlanFile, PlanStep};
use super::push_f64;

/// An arm's base frame: origin `base_mm` in the phantom frame, x turned by `base_yaw_deg`.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmFrame {
    /// The arm's name (the CSV column prefix).
    pub name: String,
    /// Base position in the phantom frame.
    pub base_mm: [f64; 3],
    /// Base yaw from the phantom's x, counter-clockwise.
    pub base_yaw_deg: f64,
}

impl From<&crate::rig::Arm> for ArmFrame {
    fn from(a: &crate::rig::Arm) -> Self {
        ArmFrame {
            name: a.name.clone(),
            base_mm: a.base_mm,
            base_yaw_deg: a.base_yaw_deg,
        }
    }
}

impl ArmFrame {
    /// A phantom-frame point in this arm's frame: R(−yaw)·(p − base) (SPEC §3).
    ///
    /// ```
    /// use magplan::report::ArmFrame;
    /// let arm = ArmFrame { name: "a".into(), base_mm: [1.0, 0.0, 0.0], base_yaw_deg: 90.0 };
    /// let p = arm.to_arm_frame([1.0, 2.0, 3.0]);
    /// assert!((p[0] - 2.0).abs() < 1e-12 && p[1].abs() < 1e-12 && p[2] == 3.0);
    /// ```
    pub fn to_arm_frame(&self, p: [f64; 3]) -> [f64; 3] {
        let (s, c) = self.base_yaw_deg.to_radians().sin_cos();
        let d = [
            p[0] - self.base_mm[0],
            p[1] - self.base_mm[1],
            p[2] - self.base_mm[2],
        ];
        [c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]]
    }

    /// The in-plane angle of a phantom-frame direction in this arm's frame, in (−180, 180].
    pub fn angle_in_arm_frame_deg(&self, direction: [f64; 3]) -> f64 {
        wrap_deg(direction[1].atan2(direction[0]).to_degrees() - self.base_yaw_deg)
    }
}

/// Wraps an angle into (−180, 180].
pub fn wrap_deg(a: f64) -> f64 {
    let mut x = a % 360.0;
    if x <= -180.0 {
        x += 360.0;
    } else if x > 180.0 {
        x -= 360.0;
    }
    x
}

/// Each arm's columns, `,<name>_x_mm,<name>_y_mm,<name>_z_mm,<name>_r_deg` (plan.csv and
/// program.csv).
pub(crate) fn push_arm_header(h: &mut String, arms: &[ArmFrame]) {
    for a in arms {
        for c in ["x_mm", "y_mm", "z_mm", "r_deg"] {
            h.push(',');
            h.push_str(&a.name);
            h.push('_');
            h.push_str(c);
        }
    }
}

/// The CSV header for these arms.
pub fn plan_csv_header(arms: &[ArmFrame]) -> String {
    let mut h = String::from("step,insertion_start_mm,insertion_end_mm");
    push_arm_header(&mut h, arms);
    h.push_str(",em_bx_mT,em_by_mT,em_bz_mT,shape_class,tda_deg,min_wall_distance_mm");
    h
}

/// One step's row. `shape_class` and `tda_deg` are the step's last sample's: the shape the
/// robot holds when the step is done.
pub fn plan_csv_row(step: &PlanStep, arms: &[ArmFrame]) -> String {
    let mut r = step.index.to_string();
    for x in step.insertion_mm {
        r.push(',');
        push_f64(&mut r, x);
    }
    for arm in arms {
        match step.magnets.iter().find(|m| m.arm == arm.name) {
            Some(m) => {
                for x in arm.to_arm_frame(m.center_mm) {
                    r.push(',');
                    push_f64(&mut r, x);
                }
                r.push(',');
                push_f64(&mut r, arm.angle_in_arm_frame_deg(m.direction));
            }
            None => r.push_str(",,,,"),
        }
    }
    for x in step.em_field_mt {
        r.push(',');
        push_f64(&mut r, x);
    }
    match step.samples.last() {
        Some(s) => {
            r.push(',');
            r.push_str(&s.shape_class.to_string());
            r.push(',');
            push_f64(&mut r, s.tda_deg);
        }
        None => r.push_str(",,"),
    }
    r.push(',');
    push_f64(&mut r, step.min_wall_distance_mm);
    r
}

/// The whole CSV text.
pub fn plan_csv(plan: &PlanFile, arms: &[ArmFrame]) -> String {
    let mut out = plan_csv_header(arms);
    out.push('\n');
    for s in &plan.steps {
        out.push_str(&plan_csv_row(s, arms));
        out.push('\n');
    }
    out
}

/// Writes `plan.csv` atomically.
pub fn write_plan_csv(
    path: &Path,
    plan: &PlanFile,
    arms: &[ArmFrame],
) -> Result<(), super::WriteError> {
    super::write_atomic_bytes(path, plan_csv(plan, arms).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::plan_file::tests::example;

    fn arms() -> Vec<ArmFrame> {
        vec![
            ArmFrame {
                name: "arm1".into(),
                base_mm: [-150.0, -150.0, 0.0],
                base_yaw_deg: 45.0,
            },
            ArmFrame {
                name: "arm2".into(),
                base_mm: [150.0, -150.0, 0.0],
                base_yaw_deg: 135.0,
            },
        ]
    }

    #[test]
    fn header_is_the_specs() {
        assert_eq!(
            plan_csv_header(&arms()),
            "step,insertion_start_mm,insertion_end_mm,\
             arm1_x_mm,arm1_y_mm,arm1_z_mm,arm1_r_deg,\
             arm2_x_mm,arm2_y_mm,arm2_z_mm,arm2_r_deg,\
             em_bx_mT,em_by_mT,em_bz_mT,shape_class,tda_deg,min_wall_distance_mm"
        );
    }

    #[test]
    fn rows_put_each_magnet_in_its_arm_frame_and_leave_empty_arms_blank() {
        let plan = example();
        let text = plan_csv(&plan, &arms());
        let mut rdr = csv::Reader::from_reader(text.as_bytes());
        let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
        assert_eq!(rows.len(), 2);
        let r = &rows[0];
        assert_eq!(&r[0], "1");
        assert_eq!(&r[3], ""); // arm1 holds nothing in step 1
        assert_eq!(&r[6], "");
        // arm2 at (150, -150), yaw 135°; the magnet at (10, -20): d = (-140, 130).
        let (s, c) = 135f64.to_radians().sin_cos();
        let x: f64 = r[7].parse().unwrap();
        let y: f64 = r[8].parse().unwrap();
        assert_eq!(x, c * -140.0 + s * 130.0);
        assert_eq!(y, -s * -140.0 + c * 130.0);
        // Back to the phantom frame.
        assert!((150.0 + c * x - s * y - 10.0).abs() < 1e-12);
        let rdeg: f64 = r[10].parse().unwrap();
        assert!((rdeg - wrap_deg(0.8f64.atan2(0.6).to_degrees() - 135.0)).abs() < 1e-12);
        assert_eq!(&r[11], "2.0");
        assert_eq!(&r[14], "1");
        assert_eq!(r[16].parse::<f64>().unwrap(), 2.64);
        assert_eq!(&rows[1][7], "");
    }

    #[test]
    fn wrap_stays_in_range() {
        for a in [-540.0, -180.0, -179.0, 0.0, 180.0, 181.0, 720.0] {
            let w = wrap_deg(a);
            assert!(w > -180.0 && w <= 180.0, "{a} -> {w}");
            assert!(((a - w) / 360.0 - ((a - w) / 360.0).round()).abs() < 1e-12);
        }
    }
}

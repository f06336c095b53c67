//! The robot: sections from base to tip, each with its stiffness and magnetisation, as read
//! from `robot.json` (SPEC §3).
//!
//! A [`Section`] keeps the file's values in the file's units (`length_mm`,
//! `youngs_modulus_kPa`, ...) so a robot reads and writes back exactly; the SI values the
//! solver uses come from its methods (`length_m`, `bending_stiffness_nm2`, ...).

use serde::{Deserialize, Serialize};

use crate::units::{MU_0, m_to_mm, mm_to_m};

/// Remanence per unit NdFeB volume fraction of an NdFeB/silicone composite, in tesla:
/// B_r = 1686.6·phi gauss (seed 001), and 1 G = 1e-4 T.
pub const REMANENCE_PER_VOLUME_FRACTION_T: f64 = 1686.6e-4;

/// How stiff a section is in bending: from Young's modulus and the circular cross-section,
/// or given directly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stiffness {
    /// Young's modulus E in kPa; EI = E·π d⁴/64.
    YoungsModulusKpa(f64),
    /// Bending stiffness EI in N·m².
    BendingStiffnessNm2(f64),
}

/// How strongly a section is magnetised: directly, or from its NdFeB volume fraction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Magnetization {
    /// Magnetisation M in kA/m.
    KiloAmperePerMetre(f64),
    /// NdFeB volume fraction phi in [0, 1]; M = B_r/µ0 with B_r = 1686.6·phi gauss.
    NdfebVolumeFraction(f64),
}

/// One section of the robot, in file units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SectionFile", into = "SectionFile")]
pub struct Section {
    /// Length along the centerline, mm.
    pub length_mm: f64,
    /// Outer diameter of the circular cross-section, mm.
    pub diameter_mm: f64,
    /// Bending stiffness, from E or EI.
    pub stiffness: Stiffness,
    /// Magnetisation magnitude, from M or the NdFeB volume fraction.
    pub magnetization: Magnetization,
    /// In-plane angle of the magnetisation from the local tangent (towards the tip), deg.
    pub magnetization_angle_deg: f64,
}

/// A section as written in `robot.json` (SPEC §3): either/or keys are optional here and
/// checked when converting to [`Section`].
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)] // the keys carry their units as SPEC §3 spells them
struct SectionFile {
    length_mm: f64,
    diameter_mm: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    youngs_modulus_kPa: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    bending_stiffness_Nm2: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    magnetization_kA_per_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    ndfeb_volume_fraction: Option<f64>,
    #[serde(default)]
    magnetization_angle_deg: f64,
}

impl TryFrom<SectionFile> for Section {
    type Error = String;
    fn try_from(f: SectionFile) -> Result<Self, String> {
        let stiffness = match (f.youngs_modulus_kPa, f.bending_stiffness_Nm2) {
            (Some(e), None) => Stiffness::YoungsModulusKpa(e),
            (None, Some(ei)) => Stiffness::BendingStiffnessNm2(ei),
            (Some(_), Some(_)) => {
                return Err(
                    "gives both `youngs_modulus_kPa` and `bending_stiffness_Nm2`; \
                            keep exactly one"
                        .into(),
                );
            }
            (None, None) => {
                return Err(
                    "gives neither `youngs_modulus_kPa` nor `bending_stiffness_Nm2`; \
                            add one of them"
                        .into(),
                );
            }
        };
        let magnetization = match (f.magnetization_kA_per_m, f.ndfeb_volume_fraction) {
            (Some(m), None) => Magnetization::KiloAmperePerMetre(m),
            (None, Some(phi)) => Magnetization::NdfebVolumeFraction(phi),
            (Some(_), Some(_)) => {
                return Err(
                    "gives both `magnetization_kA_per_m` and `ndfeb_volume_fraction`; \
                            keep exactly one"
                        .into(),
                );
            }
            (None, None) => {
                return Err(
                    "gives neither `magnetization_kA_per_m` nor `ndfeb_volume_fraction`; \
                            add one of them (0 for an unmagnetised section)"
                        .into(),
                );
            }
        };
        Ok(Section {
            length_mm: f.length_mm,
            diameter_mm: f.diameter_mm,
            stiffness,
            magnetization,
            magnetization_angle_deg: f.magnetization_angle_deg,
        })
    }
}

impl From<Section> for SectionFile {
    #[allow(non_snake_case)]
    fn from(s: Section) -> Self {
        let (youngs_modulus_kPa, bending_stiffness_Nm2) = match s.stiffness {
            Stiffness::YoungsModulusKpa(e) => (Some(e), None),
            Stiffness::BendingStiffnessNm2(ei) => (None, Some(ei)),
        };
        let (magnetization_kA_per_m, ndfeb_volume_fraction) = match s.magnetization {
            Magnetization::KiloAmperePerMetre(m) => (Some(m), None),
            Magnetization::NdfebVolumeFraction(phi) => (None, Some(phi)),
        };
        SectionFile {
            length_mm: s.length_mm,
            diameter_mm: s.diameter_mm,
            youngs_modulus_kPa,
            bending_stiffness_Nm2,
            magnetization_kA_per_m,
            ndfeb_volume_fraction,
            magnetization_angle_deg: s.magnetization_angle_deg,
        }
    }
}

impl Section {
    /// Length, m.
    pub fn length_m(&self) -> f64 {
        mm_to_m(self.length_mm)
    }

    /// Cross-section area A = π d²/4, m².
    pub fn area_m2(&self) -> f64 {
        let d = mm_to_m(self.diameter_mm);
        std::f64::consts::PI * d * d / 4.0
    }

    /// Bending stiffness EI, N·m² (EI = E·π d⁴/64 when given by Young's modulus).
    pub fn bending_stiffness_nm2(&self) -> f64 {
        match self.stiffness {
            Stiffness::BendingStiffnessNm2(ei) => ei,
            Stiffness::YoungsModulusKpa(e_kpa) => {
                let d = mm_to_m(self.diameter_mm);
                e_kpa * 1e3 * std::f64::consts::PI * d.powi(4) / 64.0
            }
        }
    }

    /// Magnetisation magnitude M, A/m (M = B_r/µ0 when given by volume fraction).
    pub fn magnetization_a_per_m(&self) -> f64 {
        match self.magnetization {
            Magnetization::KiloAmperePerMetre(m) => m * 1e3,
            Magnetization::NdfebVolumeFraction(phi) => REMANENCE_PER_VOLUME_FRACTION_T * phi / MU_0,
        }
    }

    /// Magnetic moment per unit length A·M, A·m.
    pub fn moment_per_length_am(&self) -> f64 {
        self.area_m2() * self.magnetization_a_per_m()
    }

    /// Magnetisation angle from the tangent, rad.
    pub fn magnetization_angle_rad(&self) -> f64 {
        self.magnetization_angle_deg.to_radians()
    }

    /// Checks every value is finite and physically sensible; the error names the key.
    fn check(&self) -> Result<(), (&'static str, String)> {
        fn in_range(
            key: &'static str,
            v: f64,
            lo_exclusive: f64,
            hi: f64,
            unit: &str,
        ) -> Result<(), (&'static str, String)> {
            if !v.is_finite() || v <= lo_exclusive || v > hi {
                Err((
                    key,
                    format!("is {v}; it must be in ({lo_exclusive}, {hi}] {unit}"),
                ))
            } else {
                Ok(())
            }
        }
        in_range("length_mm", self.length_mm, 0.0, 10_000.0, "mm")?;
        in_range("diameter_mm", self.diameter_mm, 0.0, 50.0, "mm")?;
        match self.stiffness {
            // 1 kPa (softest gels) .. 1e9 kPa (1 TPa, stiffer than any metal).
            Stiffness::YoungsModulusKpa(e) => in_range("youngs_modulus_kPa", e, 0.0, 1e9, "kPa")?,
            Stiffness::BendingStiffnessNm2(ei) => {
                in_range("bending_stiffness_Nm2", ei, 0.0, 1e3, "N·m²")?
            }
        }
        match self.magnetization {
            // NdFeB saturates near 1.2e3 kA/m; a composite cannot exceed it.
            Magnetization::KiloAmperePerMetre(m) => in_range(
                "magnetization_kA_per_m",
                m,
                -f64::MIN_POSITIVE,
                1.5e3,
                "kA/m",
            )?,
            Magnetization::NdfebVolumeFraction(phi) => {
                in_range("ndfeb_volume_fraction", phi, -f64::MIN_POSITIVE, 1.0, "")?
            }
        }
        if !self.magnetization_angle_deg.is_finite() || self.magnetization_angle_deg.abs() > 360.0 {
            return Err((
                "magnetization_angle_deg",
                format!(
                    "is {}; it must be a finite angle in [-360, 360] deg",
                    self.magnetization_angle_deg
                ),
            ));
        }
        Ok(())
    }
}

/// What is wrong with a robot description.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RobotError {
    /// The JSON does not parse or a section misses or repeats a key.
    #[error(
        "robot file is not valid robot JSON: {0}. Expected {{\"sections\": [{{\"length_mm\": .., \
         \"diameter_mm\": .., \"youngs_modulus_kPa\" or \"bending_stiffness_Nm2\": .., \
         \"magnetization_kA_per_m\" or \"ndfeb_volume_fraction\": ..}}, ..]}} (SPEC §3)"
    )]
    Parse(String),
    /// The robot has no sections.
    #[error("robot has no sections; give at least one under \"sections\" (base to tip)")]
    NoSections,
    /// A value is out of its physical range.
    #[error("robot section {index} (counting from 1 at the base): `{key}` {problem}")]
    Section {
        /// 1-based index of the section, base first.
        index: usize,
        /// The offending key.
        key: &'static str,
        /// What is wrong and the allowed range.
        problem: String,
    },
    /// The requested free length is not a positive length within the robot.
    #[error(
        "free length {free_length_mm} mm is not within the robot: it must be in (0, \
         {total_length_mm}] mm (the robot's total length); shorten it or give a longer robot"
    )]
    FreeLength {
        /// The requested free length, mm.
        free_length_mm: f64,
        /// The robot's total length, mm.
        total_length_mm: f64,
    },
}

/// The robot: sections from base to tip (SPEC §3).
///
/// ```
/// use magplan::rod::Robot;
/// let robot = Robot::default();
/// assert_eq!(robot.total_length_m(), 0.125);
/// let tip = robot.free_part(0.02).unwrap();
/// assert_eq!(tip.sections.len(), 1);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Robot {
    /// Sections from base to tip.
    pub sections: Vec<Section>,
}

impl Default for Robot {
    /// The SPEC §3 default robot: a 100 mm body (0.6 mm, EI = 1.0e-5 N·m², unmagnetised)
    /// and the 25 mm magnetic tip (0.6 mm, 150 kPa, NdFeB volume fraction 0.123, ≈16.5 kA/m).
    fn default() -> Self {
        Robot {
            sections: vec![
                Section {
                    length_mm: 100.0,
                    diameter_mm: 0.6,
                    stiffness: Stiffness::BendingStiffnessNm2(1.0e-5),
                    magnetization: Magnetization::KiloAmperePerMetre(0.0),
                    magnetization_angle_deg: 0.0,
                },
                Section {
                    length_mm: 25.0,
                    diameter_mm: 0.6,
                    stiffness: Stiffness::YoungsModulusKpa(150.0),
                    magnetization: Magnetization::NdfebVolumeFraction(0.123),
                    magnetization_angle_deg: 0.0,
                },
            ],
        }
    }
}

impl Robot {
    /// Parses and validates `robot.json` text.
    pub fn from_json_str(text: &str) -> Result<Robot, RobotError> {
        let robot: Robot =
            serde_json::from_str(text).map_err(|e| RobotError::Parse(e.to_string()))?;
        robot.validate()?;
        Ok(robot)
    }

    /// The robot as `robot.json` text, every section spelled out.
    pub fn to_json_string(&self) -> String {
        serde_json::to_string_pretty(self).expect("a robot always serialises")
    }

    /// Checks there is a section and every value is finite and physically sensible.
    pub fn validate(&self) -> Result<(), RobotError> {
        if self.sections.is_empty() {
            return Err(RobotError::NoSections);
        }
        for (i, s) in self.sections.iter().enumerate() {
            s.check().map_err(|(key, problem)| RobotError::Section {
                index: i + 1,
                key,
                problem,
            })?;
        }
        Ok(())
    }

    /// Total length, m.
    pub fn total_length_m(&self) -> f64 {
        mm_to_m(self.total_length_mm())
    }

    fn total_length_mm(&self) -> f64 {
        self.sections.iter().map(|s| s.length_mm).sum()
    }

    /// The distal part of the robot of length `free_length_m`: the tip-side sections that
    /// cover it, the most proximal one shortened. The solver clamps this part at its base.
    ///
    /// A free length within 1 nm above the total is taken as the whole robot.
    pub fn free_part(&self, free_length_m: f64) -> Result<Robot, RobotError> {
        let total_mm = self.total_length_mm();
        let mut want_mm = m_to_mm(free_length_m);
        let err = RobotError::FreeLength {
            free_length_mm: want_mm,
            total_length_mm: total_mm,
        };
        if !want_mm.is_finite() || want_mm <= 0.0 || want_mm > total_mm + 1e-6 {
            return Err(err);
        }
        let mut sections = Vec::new();
        for s in self.sections.iter().rev() {
            if want_mm <= 0.0 {
                break;
            }
            // Whole sections keep their exact length; only the most proximal one is cut.
            let mut part = *s;
            if s.length_mm - want_mm > 1e-9 {
                part.length_mm = want_mm;
            }
            want_mm -= part.length_mm;
            sections.push(part);
        }
        sections.reverse();
        Ok(Robot { sections })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_tip_is_about_16_5_ka_per_m_and_150_kpa() {
        let r = Robot::default();
        let tip = r.sections[1];
        assert!((tip.magnetization_a_per_m() - 16.5e3).abs() < 0.05e3);
        // EI = 150e3 · π (0.6e-3)⁴ / 64
        let ei = 150e3 * std::f64::consts::PI * 0.6e-3f64.powi(4) / 64.0;
        assert!((tip.bending_stiffness_nm2() - ei).abs() < 1e-22);
        r.validate().unwrap();
    }

    #[test]
    fn json_round_trips_exactly() {
        let r = Robot::default();
        let text = r.to_json_string();
        assert!(text.contains("\"ndfeb_volume_fraction\": 0.123"));
        assert!(text.contains("\"magnetization_angle_deg\": 0.0"));
        assert_eq!(Robot::from_json_str(&text).unwrap(), r);
    }

    #[test]
    fn free_part_takes_distal_sections() {
        let r = Robot::default();
        let p = r.free_part(0.030).unwrap();
        assert_eq!(p.sections.len(), 2);
        assert!((p.sections[0].length_mm - 5.0).abs() < 1e-9);
        assert_eq!(p.sections[1].length_mm, 25.0);
        assert_eq!(r.free_part(0.125).unwrap(), r);
        assert!(matches!(
            r.free_part(0.2),
            Err(RobotError::FreeLength { .. })
        ));
        assert!(r.free_part(0.0).is_err());
        assert!(r.free_part(f64::NAN).is_err());
    }

    #[test]
    fn errors_name_the_section_and_key() {
        let text = r#"{"sections":[{"length_mm":10,"diameter_mm":0.6,"youngs_modulus_kPa":150,
            "magnetization_kA_per_m":10},{"length_mm":-1,"diameter_mm":0.6,
            "bending_stiffness_Nm2":1e-9,"magnetization_kA_per_m":0}]}"#;
        let e = Robot::from_json_str(text).unwrap_err();
        assert!(matches!(
            e,
            RobotError::Section {
                index: 2,
                key: "length_mm",
                ..
            }
        ));
        assert!(e.to_string().contains("section 2"));

        let both = r#"{"sections":[{"length_mm":10,"diameter_mm":0.6,"youngs_modulus_kPa":150,
            "bending_stiffness_Nm2":1e-9,"magnetization_kA_per_m":10}]}"#;
        let e = Robot::from_json_str(both).unwrap_err().to_string();
        assert!(e.contains("keep exactly one"), "{e}");
        assert!(e.contains("line"), "{e}");

        let phi = r#"{"sections":[{"length_mm":10,"diameter_mm":0.6,"youngs_modulus_kPa":150,
            "ndfeb_volume_fraction":1.5}]}"#;
        let e = Robot::from_json_str(phi).unwrap_err();
        assert!(matches!(
            e,
            RobotError::Section {
                key: "ndfeb_volume_fraction",
                ..
            }
        ));
        assert_eq!(
            Robot::from_json_str(r#"{"sections":[]}"#).unwrap_err(),
            RobotError::NoSections
        );
        let typo = r#"{"sections":[{"length_mm":10,"diameter_mm":0.6,"youngs_modulus_kpa":150,
            "magnetization_kA_per_m":10}]}"#;
        assert!(
            Robot::from_json_str(typo)
                .unwrap_err()
                .to_string()
                .contains("youngs_modulus_kpa")
        );
    }
}

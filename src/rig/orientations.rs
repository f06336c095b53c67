//! The magnet orientations an arm allows: a list of in-plane angles or any angle.

use std::f64::consts::PI;
use std::fmt;

use serde::de::{self, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// Two orientations closer than this (rad) are the same one.
pub const ORIENTATION_TOLERANCE_RAD: f64 = 1e-9;

/// The in-plane directions (magnetisation angle, counter-clockwise from the phantom's +x,
/// degrees) an arm can hold its magnet at. In `rig.json`: a list of angles such as
/// `[0, 90, 180, 270]`, or the string `"continuous"`.
#[derive(Debug, Clone, PartialEq)]
pub enum Orientations {
    /// Any in-plane angle.
    Continuous,
    /// Only these angles, degrees.
    Discrete(Vec<f64>),
}

impl Orientations {
    /// The allowed direction nearest to `angle_rad` (the first listed on a tie), in
    /// (−π, π]; `angle_rad` itself (normalised) when any angle is allowed.
    ///
    /// ```
    /// use magplan::rig::Orientations;
    /// let quarter_turns = Orientations::Discrete(vec![0.0, 90.0, 180.0, 270.0]);
    /// let nearest = quarter_turns.nearest_rad(100f64.to_radians());
    /// assert!((nearest - 90f64.to_radians()).abs() < 1e-12);
    /// assert!((quarter_turns.nearest_rad(-80f64.to_radians()) + 90f64.to_radians()).abs() < 1e-12);
    /// ```
    pub fn nearest_rad(&self, angle_rad: f64) -> f64 {
        match self {
            Orientations::Continuous => normalize_angle(angle_rad),
            Orientations::Discrete(angles_deg) => {
                let mut best = (f64::INFINITY, normalize_angle(angle_rad));
                for &deg in angles_deg {
                    let allowed = normalize_angle(deg.to_radians());
                    let miss = normalize_angle(angle_rad - allowed).abs();
                    if miss < best.0 {
                        best = (miss, allowed);
                    }
                }
                best.1
            }
        }
    }

    /// Whether the magnet may point at `angle_rad` (within [`ORIENTATION_TOLERANCE_RAD`]).
    pub fn allows_rad(&self, angle_rad: f64) -> bool {
        normalize_angle(angle_rad - self.nearest_rad(angle_rad)).abs() <= ORIENTATION_TOLERANCE_RAD
    }
}

/// An angle in (−π, π].
pub(crate) fn normalize_angle(angle_rad: f64) -> f64 {
    if angle_rad > -PI && angle_rad <= PI {
        return angle_rad;
    }
    let a = (angle_rad + PI).rem_euclid(2.0 * PI) - PI;
    if a <= -PI { a + 2.0 * PI } else { a }
}

const CONTINUOUS: &str = "continuous";

impl Serialize for Orientations {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Orientations::Continuous => s.serialize_str(CONTINUOUS),
            Orientations::Discrete(angles) => angles.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Orientations {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(OrientationsVisitor)
    }
}

struct OrientationsVisitor;

impl<'de> Visitor<'de> for OrientationsVisitor {
    type Value = Orientations;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(
            f,
            "orientations_deg as a list of angles in degrees (e.g. [0, 90, 180, 270]) or \"{CONTINUOUS}\""
        )
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
        if v == CONTINUOUS {
            Ok(Orientations::Continuous)
        } else {
            Err(E::invalid_value(de::Unexpected::Str(v), &self))
        }
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut angles = Vec::with_capacity(seq.size_hint().unwrap_or(4));
        while let Some(angle) = seq.next_element::<f64>()? {
            angles.push(angle);
        }
        Ok(Orientations::Discrete(angles))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_lists_and_continuous_and_rejects_the_rest() {
        let list: Orientations = serde_json::from_str("[0, 90.5, -90]").unwrap();
        assert_eq!(list, Orientations::Discrete(vec![0.0, 90.5, -90.0]));
        let any: Orientations = serde_json::from_str("\"continuous\"").unwrap();
        assert_eq!(any, Orientations::Continuous);
        assert_eq!(serde_json::to_string(&any).unwrap(), "\"continuous\"");
        for bad in ["\"any\"", "45", "[\"a\"]", "{}"] {
            let err = serde_json::from_str::<Orientations>(bad)
                .unwrap_err()
                .to_string();
            assert!(
                err.contains("orientations_deg") || bad == "[\"a\"]",
                "{bad}: {err}"
            );
        }
    }

    #[test]
    fn nearest_works_across_the_wrap() {
        let o = Orientations::Discrete(vec![170.0, -100.0]);
        // −175° is 15° from 170° across ±180° and 75° from −100°.
        let n = o.nearest_rad((-175f64).to_radians());
        assert!((n - 170f64.to_radians()).abs() < 1e-12);
        assert!(o.allows_rad((170.0f64 - 360.0).to_radians()));
        assert!(!o.allows_rad(171f64.to_radians()));
        assert!(Orientations::Continuous.allows_rad(1.234));
        assert_eq!(normalize_angle(-PI), PI);
        assert!((normalize_angle(3.0 * PI + 0.5) - (-PI + 0.5)).abs() < 1e-12);
    }
}

//! One database entry: an actuation in the robot's base frame and the equilibrium shape it
//! gives (or the shape measured on the rig).
//!
//! Entries live in the *base frame*: the free part is clamped at the origin with heading +x,
//! so an entry can be moved to any base pose along a path by one rigid motion of the magnet
//! poses, the electromagnet field and the centerline. Entries are a file format, so their
//! fields carry units in their names (mm, mT, degrees); [`Entry::tda_rad`] and friends give
//! SI values.

use serde::{Deserialize, Serialize};

/// The seed's experiment families (seed 000 §IV), which the sweeps reproduce.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Family {
    /// One magnet whose near face attracts the tip (seed Fig. 5a).
    OneMagnetPull,
    /// One magnet whose near face repels the tip.
    OneMagnetPush,
    /// A push magnet on one side and a pull magnet on the other (seed Fig. 5b).
    PushPull,
    /// Two pull magnets on the same side (seed Fig. 6a-b).
    PullPull,
    /// Two push magnets on the same side (seed Fig. 6c-d).
    PushPush,
    /// A pull magnet and the electromagnet along the base tangent (seed §IV.B.3a, Fig. 7-8).
    HybridEm0,
    /// A pull magnet and the electromagnet across the base tangent (seed §IV.B.3b, Fig. 9).
    HybridEm90,
    /// The electromagnet alone (seed §V, eq. 16).
    EmOnly,
}

impl Family {
    /// Every family, in the order the sweeps and reports use.
    pub const ALL: [Family; 8] = [
        Family::OneMagnetPull,
        Family::OneMagnetPush,
        Family::PushPull,
        Family::PullPull,
        Family::PushPush,
        Family::HybridEm0,
        Family::HybridEm90,
        Family::EmOnly,
    ];

    /// The kebab-case name used in files and on the command line (`one-magnet-pull`).
    pub fn name(self) -> &'static str {
        match self {
            Family::OneMagnetPull => "one-magnet-pull",
            Family::OneMagnetPush => "one-magnet-push",
            Family::PushPull => "push-pull",
            Family::PullPull => "pull-pull",
            Family::PushPush => "push-push",
            Family::HybridEm0 => "hybrid-em0",
            Family::HybridEm90 => "hybrid-em90",
            Family::EmOnly => "em-only",
        }
    }

    /// Parses [`Family::name`].
    pub fn from_name(name: &str) -> Option<Family> {
        Family::ALL.into_iter().find(|f| f.name() == name.trim())
    }

    /// How many permanent magnets the family uses.
    pub fn magnet_count(self) -> usize {
        match self {
            Family::EmOnly => 0,
            Family::OneMagnetPull
            | Family::OneMagnetPush
            | Family::HybridEm0
            | Family::HybridEm90 => 1,
            Family::PushPull | Family::PullPull | Family::PushPush => 2,
        }
    }
}

impl std::fmt::Display for Family {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// How an entry was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Provenance {
    /// Solved by the rod model during a sweep.
    Simulated,
    /// The mirror image (y → −y) of a simulated entry: exact by the planar symmetry of the
    /// rig (magnets in the robot plane), so it is not solved again.
    SimulatedMirror,
    /// Measured on the rig and imported (`magplan db import`).
    Measured,
}

/// A permanent magnet's pose relative to the robot's base (base frame, robot plane).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MagnetPose {
    /// Centre in the base frame, mm (the height above the plane is the rig's).
    pub position_mm: [f64; 2],
    /// In-plane magnetisation direction (south to north), counter-clockwise from the base
    /// tangent, degrees.
    pub direction_deg: f64,
}

impl MagnetPose {
    /// The mirror image across the base tangent (y → −y; the direction, a polar vector in
    /// the magnet model, mirrors to −angle).
    pub fn mirrored(&self) -> MagnetPose {
        MagnetPose {
            position_mm: [self.position_mm[0], -self.position_mm[1]],
            direction_deg: normalise_deg(-self.direction_deg),
        }
    }
}

/// The magnetic condition of an entry, in the base frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Actuation {
    /// Zero, one or two magnets.
    pub magnets: Vec<MagnetPose>,
    /// Uniform electromagnet field in the robot plane, base frame, mT.
    pub em_field_mt: [f64; 2],
}

impl Actuation {
    /// The mirror image across the base tangent.
    pub fn mirrored(&self) -> Actuation {
        Actuation {
            magnets: self.magnets.iter().map(MagnetPose::mirrored).collect(),
            em_field_mt: [self.em_field_mt[0], -self.em_field_mt[1]],
        }
    }
}

/// A compact free-part centerline: [`CENTERLINE_POINTS`] points equally spaced in arc
/// length, base (the origin) first, base frame, mm, stored as `f32` (resolution about
/// 2 nm at 25 mm, far below the model's accuracy; halves the file).
pub type CompactCenterline = Vec<[f32; 2]>;

/// Points of a stored centerline (1.25 mm apart on a 25 mm free part).
pub const CENTERLINE_POINTS: usize = 21;

/// One achievable shape.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// The experiment family it belongs to.
    pub family: Family,
    /// Magnet poses and electromagnet field, base frame.
    pub actuation: Actuation,
    /// Body-shape class 1-10 (SPEC §5).
    pub class: u8,
    /// Tip deformation angle (SPEC §4), degrees in (−180, 180].
    pub tda_deg: f64,
    /// Tip tangent angle in the base frame, degrees (unwrapped; NaN when only measured TDA
    /// is known).
    pub tip_angle_deg: f64,
    /// The free-part centerline, or empty when a measurement gives none.
    pub centerline_mm: CompactCenterline,
    /// Simulated, mirrored or measured.
    pub provenance: Provenance,
}

impl Entry {
    /// TDA in rad.
    pub fn tda_rad(&self) -> f64 {
        self.tda_deg.to_radians()
    }

    /// Tip angle in rad.
    pub fn tip_angle_rad(&self) -> f64 {
        self.tip_angle_deg.to_radians()
    }

    /// The mirror image across the base tangent (angles negate, the class is unchanged
    /// because C and C' are named relative to the first curved run).
    pub fn mirrored(&self) -> Entry {
        Entry {
            family: self.family,
            actuation: self.actuation.mirrored(),
            class: self.class,
            tda_deg: mirror_tda_deg(self.tda_deg),
            tip_angle_deg: -self.tip_angle_deg,
            centerline_mm: self.centerline_mm.iter().map(|p| [p[0], -p[1]]).collect(),
            provenance: match self.provenance {
                Provenance::Measured => Provenance::Measured,
                _ => Provenance::SimulatedMirror,
            },
        }
    }
}

/// −TDA kept in (−180, 180] (a TDA of exactly 180° mirrors to itself).
fn mirror_tda_deg(tda_deg: f64) -> f64 {
    if tda_deg >= 180.0 { 180.0 } else { -tda_deg }
}

/// An angle in (−180, 180] degrees.
pub fn normalise_deg(angle_deg: f64) -> f64 {
    let a = (angle_deg + 180.0).rem_euclid(360.0) - 180.0;
    if a <= -180.0 { a + 360.0 } else { a }
}

/// Resamples a polyline (m) to `n` points equally spaced in arc length, in mm as `f32`.
///
/// ```
/// use magplan::database::resample_mm;
/// use nalgebra::Point2;
/// let line = [Point2::new(0.0, 0.0), Point2::new(0.01, 0.0)];
/// let r = resample_mm(&line, 3);
/// assert_eq!(r, vec![[0.0, 0.0], [5.0, 0.0], [10.0, 0.0]]);
/// ```
pub fn resample_mm(points: &[nalgebra::Point2<f64>], n: usize) -> CompactCenterline {
    resample_m(points, n)
        .into_iter()
        .map(|p| [(p.x * 1e3) as f32, (p.y * 1e3) as f32])
        .collect()
}

/// Resamples a polyline to `n ≥ 2` points equally spaced in arc length (same units).
pub fn resample_m(points: &[nalgebra::Point2<f64>], n: usize) -> Vec<nalgebra::Point2<f64>> {
    if points.is_empty() || n == 0 {
        return Vec::new();
    }
    let mut cumulative = Vec::with_capacity(points.len());
    let mut s = 0.0;
    cumulative.push(0.0);
    for w in points.windows(2) {
        s += (w[1] - w[0]).norm();
        cumulative.push(s);
    }
    let total = s;
    let mut out = Vec::with_capacity(n);
    let mut seg = 0;
    for i in 0..n {
        let target = if n == 1 {
            0.0
        } else {
            total * i as f64 / (n - 1) as f64
        };
        while seg + 2 < points.len() && cumulative[seg + 1] < target {
            seg += 1;
        }
        if points.len() == 1 {
            out.push(points[0]);
            continue;
        }
        let (s0, s1) = (cumulative[seg], cumulative[seg + 1]);
        let t = if s1 > s0 {
            ((target - s0) / (s1 - s0)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        out.push(points[seg] + (points[seg + 1] - points[seg]) * t);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point2;
    use proptest::prelude::*;

    #[test]
    fn family_names_round_trip() {
        for f in Family::ALL {
            assert_eq!(Family::from_name(f.name()), Some(f));
            let json = serde_json::to_string(&f).unwrap();
            assert_eq!(json, format!("\"{}\"", f.name()));
        }
        assert_eq!(Family::from_name("two-magnets"), None);
    }

    #[test]
    fn normalise_is_half_open() {
        assert_eq!(normalise_deg(180.0), 180.0);
        assert_eq!(normalise_deg(-180.0), 180.0);
        assert_eq!(normalise_deg(270.0), -90.0);
        assert_eq!(normalise_deg(-90.0), -90.0);
    }

    #[test]
    fn mirror_twice_is_identity() {
        let e = Entry {
            family: Family::PushPull,
            actuation: Actuation {
                magnets: vec![
                    MagnetPose {
                        position_mm: [5.0, -10.0],
                        direction_deg: -90.0,
                    },
                    MagnetPose {
                        position_mm: [-5.0, 10.0],
                        direction_deg: 30.0,
                    },
                ],
                em_field_mt: [1.0, 2.0],
            },
            class: 3,
            tda_deg: 12.5,
            tip_angle_deg: 30.0,
            centerline_mm: vec![[0.0, 0.0], [1.0, 0.5]],
            provenance: Provenance::Simulated,
        };
        let m = e.mirrored();
        assert_eq!(m.actuation.magnets[0].direction_deg, 90.0);
        assert_eq!(m.centerline_mm[1], [1.0, -0.5]);
        let mut back = m.mirrored();
        back.provenance = Provenance::Simulated;
        assert_eq!(back, e);
    }

    proptest! {
        #[test]
        fn resampling_keeps_ends_and_spacing(ys in proptest::collection::vec(-1.0f64..1.0, 2..30)) {
            let pts: Vec<_> = ys.iter().enumerate().map(|(i, y)| Point2::new(i as f64, *y)).collect();
            let r = resample_m(&pts, 11);
            prop_assert_eq!(r.len(), 11);
            prop_assert!((r[0] - pts[0]).norm() < 1e-12);
            prop_assert!((r[10] - pts[pts.len() - 1]).norm() < 1e-9);
            // Chords never exceed the arc-length spacing.
            let total: f64 = pts.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
            for w in r.windows(2) {
                prop_assert!((w[1] - w[0]).norm() <= total / 10.0 + 1e-9);
            }
        }
    }
}

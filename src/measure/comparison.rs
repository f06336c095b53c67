//! A measurement against the plan's prediction for the same step.

use super::{Deviation, Measurement, PredictedSample, TracedRobot};

/// How the measured robot differs from one predicted sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The plan step.
    pub step: usize,
    /// The sample compared with.
    pub sample: PredictedSample,
    /// Geometric deviation of the measured free part from the predicted centerline.
    pub deviation: Deviation,
    /// Measured minus predicted TDA, rad, wrapped to (−π, π].
    pub tda_difference_rad: Option<f64>,
    /// Whether the measured class is the predicted one.
    pub class_matches: Option<bool>,
    /// Measured (free part) minus predicted minimum wall distance, m.
    pub wall_difference: Option<f64>,
}

/// The sample nearest `insertion` (m) if given, else the one whose predicted centerline
/// lies closest (RMS) to the traced robot. `samples` must not be empty.
pub fn choose_sample<'a>(
    samples: &'a [PredictedSample],
    robot: &TracedRobot,
    insertion: Option<f64>,
) -> &'a PredictedSample {
    let key = |s: &PredictedSample| match insertion {
        Some(d) => (s.insertion - d).abs(),
        None => Deviation::between(&robot.centerline, &s.centerline).rms,
    };
    samples
        .iter()
        .min_by(|a, b| key(a).total_cmp(&key(b)))
        .expect("a step has samples")
}

impl Comparison {
    /// Compares a measurement (made with the sample's base) with the sample.
    pub fn new(step: usize, sample: &PredictedSample, m: &Measurement) -> Comparison {
        let d = &m.free.descriptors;
        Comparison {
            step,
            deviation: Deviation::between(&m.free.centerline, &sample.centerline),
            tda_difference_rad: sample.tda_rad.map(|t| {
                let a = d.tda_rad - t;
                let w = a.sin().atan2(a.cos());
                if w == -std::f64::consts::PI { -w } else { w }
            }),
            class_matches: sample.shape_class.map(|c| c == d.class.number()),
            wall_difference: match (m.wall, sample.min_wall_distance) {
                (Some(w), Some(p)) => Some(w.free_min_distance - p),
                _ => None,
            },
            sample: sample.clone(),
        }
    }
}

//! The measurement as JSON (`magplan.measure/1`): mm and degrees, full precision.

use nalgebra::Point2;
use serde::Serialize;

use super::{Comparison, Measurement};

/// Format tag of the JSON report.
pub const MEASURE_FORMAT: &str = "magplan.measure/1";

fn mm(p: &Point2<f64>) -> [f64; 2] {
    [p.x * 1e3, p.y * 1e3]
}

/// The polynomial fit in the report.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PolynomialReport {
    /// Degree of x(u) and y(u).
    pub degree: usize,
    /// The basis of the series.
    pub basis: &'static str,
    /// What u is.
    pub parameter: &'static str,
    /// L, mm.
    pub length_mm: f64,
    /// Chebyshev coefficients of x, mm (T_0 first).
    pub x_mm: Vec<f64>,
    /// Chebyshev coefficients of y, mm.
    pub y_mm: Vec<f64>,
    /// RMS distance of the measured points from the fit, mm.
    pub rms_residual_mm: f64,
}

/// The comparison with the plan in the report.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PredictedReport {
    /// Plan step.
    pub step: usize,
    /// Insertion depth of the sample compared with, mm.
    pub insertion_mm: f64,
    /// The sample's base, mm.
    pub base_mm: [f64; 2],
    /// The sample's base heading, degrees.
    pub base_heading_deg: f64,
    /// The predicted free-part centerline, mm.
    pub centerline_mm: Vec<[f64; 2]>,
    /// The plan's TDA, degrees.
    pub tda_deg: Option<f64>,
    /// The plan's class.
    pub shape_class: Option<u8>,
    /// The plan's minimum wall distance, mm.
    pub min_wall_distance_mm: Option<f64>,
    /// Largest distance of a predicted point from the measured free part, mm.
    pub deviation_max_mm: f64,
    /// RMS of those distances, mm.
    pub deviation_rms_mm: f64,
    /// Distance between measured and predicted tips, mm.
    pub tip_deviation_mm: f64,
    /// Measured minus predicted TDA, degrees.
    pub tda_difference_deg: Option<f64>,
    /// Measured class equals predicted.
    pub class_matches: Option<bool>,
    /// Measured (free part) minus predicted minimum wall distance, mm.
    pub min_wall_distance_difference_mm: Option<f64>,
}

/// The whole report.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct MeasureReport {
    /// [`MEASURE_FORMAT`].
    pub format: &'static str,
    /// The frame measured.
    pub frame: String,
    /// The phantom image used as background and vessel, if any.
    pub phantom: Option<String>,
    /// `"none"`, `"corners"` or `"homography"`.
    pub registration: String,
    /// Scale, mm per pixel.
    pub mm_per_px: f64,
    /// Measured centerline, introducer end to tip, mm.
    pub centerline_mm: Vec<[f64; 2]>,
    /// Its length, mm.
    pub length_mm: f64,
    /// Whether it starts at the image border.
    pub starts_at_border: bool,
    /// Median half-contrast width of the body, mm.
    pub body_width_mm: f64,
    /// Median blur (Gaussian σ) of the body's edges, mm.
    pub edge_blur_mm: f64,
    /// Median ridge contrast (0–1).
    pub ridge_contrast: f64,
    /// Base of the free part (on the measured centerline), mm.
    pub base_mm: [f64; 2],
    /// Base heading used, degrees.
    pub base_heading_deg: f64,
    /// `"plan"`, `"given"` or `"measured"`.
    pub base_heading_source: String,
    /// Distance of the plan's (or given) base from the measured centerline, mm.
    pub base_offset_mm: f64,
    /// Free length (of the fit), mm.
    pub free_length_mm: f64,
    /// Measured tip, mm.
    pub tip_mm: [f64; 2],
    /// Tip angle in the base frame (fit), degrees.
    pub tip_angle_deg: f64,
    /// TDA (seed eq. 17) of the fit, degrees.
    pub tda_deg: f64,
    /// TDA of the measured points themselves, degrees.
    pub tda_raw_deg: f64,
    /// Body-shape class (SPEC §5) of the fit.
    pub shape_class: u8,
    /// Its pattern, e.g. `"L C"`.
    pub shape_pattern: String,
    /// How borderline the class is: the smallest relative change of the free part's
    /// curvature (0.05 = 5 %) that changes it; `None` if none up to ×2 or ÷2 does.
    pub shape_class_margin: Option<f64>,
    /// The class that change gives.
    pub shape_class_nearest: Option<u8>,
    /// Whether that change is more bending (true) or less (false).
    pub shape_class_nearest_more_bending: Option<bool>,
    /// The seed's polynomial shape fit.
    pub polynomial: PolynomialReport,
    /// Minimum centerline-to-wall distance over the whole visible robot, mm.
    pub min_wall_distance_mm: Option<f64>,
    /// Where it is, mm.
    pub min_wall_point_mm: Option<[f64; 2]>,
    /// Minimum over the free part, mm.
    pub free_min_wall_distance_mm: Option<f64>,
    /// The comparison with the plan.
    pub predicted: Option<PredictedReport>,
}

/// Where the inputs came from (for the report).
#[derive(Debug, Clone, Default)]
pub struct ReportSources {
    /// Frame path.
    pub frame: String,
    /// Phantom path.
    pub phantom: Option<String>,
    /// Registration kind.
    pub registration: String,
    /// Scale, mm per pixel.
    pub mm_per_px: f64,
    /// Heading source.
    pub heading_source: String,
}

impl MeasureReport {
    /// Builds the report.
    pub fn new(m: &Measurement, cmp: Option<&Comparison>, src: &ReportSources) -> MeasureReport {
        let d = &m.free.descriptors;
        let poly = &m.free.polynomial;
        MeasureReport {
            format: MEASURE_FORMAT,
            frame: src.frame.clone(),
            phantom: src.phantom.clone(),
            registration: src.registration.clone(),
            mm_per_px: src.mm_per_px,
            centerline_mm: m.robot.centerline.iter().map(mm).collect(),
            length_mm: m.robot.length * 1e3,
            starts_at_border: m.robot.starts_at_border,
            body_width_mm: m.robot.body_width * 1e3,
            edge_blur_mm: m.robot.edge_blur * 1e3,
            ridge_contrast: m.robot.ridge_contrast,
            base_mm: mm(&m.free.base),
            base_heading_deg: m.free.base_heading_rad.to_degrees(),
            base_heading_source: src.heading_source.clone(),
            base_offset_mm: m.free.base_offset * 1e3,
            free_length_mm: d.free_length * 1e3,
            tip_mm: mm(&m.tip()),
            tip_angle_deg: d.tip_angle_rad.to_degrees(),
            tda_deg: d.tda_rad.to_degrees(),
            tda_raw_deg: m.free.raw_tda_rad.to_degrees(),
            shape_class: d.class.number(),
            shape_pattern: d.pattern(),
            shape_class_margin: m.free.class_margin.relative_curvature,
            shape_class_nearest: m.free.class_margin.nearest.map(|c| c.number()),
            shape_class_nearest_more_bending: m.free.class_margin.more_bending,
            polynomial: PolynomialReport {
                degree: poly.degree,
                basis: "chebyshev",
                parameter: "u = 2 s / L - 1, s = arc length from the base",
                length_mm: poly.length * 1e3,
                x_mm: poly.x.iter().map(|v| v * 1e3).collect(),
                y_mm: poly.y.iter().map(|v| v * 1e3).collect(),
                rms_residual_mm: poly.rms_residual * 1e3,
            },
            min_wall_distance_mm: m.wall.map(|w| w.min_distance * 1e3),
            min_wall_point_mm: m.wall.map(|w| mm(&w.at)),
            free_min_wall_distance_mm: m.wall.map(|w| w.free_min_distance * 1e3),
            predicted: cmp.map(|c| PredictedReport {
                step: c.step,
                insertion_mm: c.sample.insertion * 1e3,
                base_mm: mm(&c.sample.base),
                base_heading_deg: c.sample.base_heading_rad.to_degrees(),
                centerline_mm: c.sample.centerline.iter().map(mm).collect(),
                tda_deg: c.sample.tda_rad.map(f64::to_degrees),
                shape_class: c.sample.shape_class,
                min_wall_distance_mm: c.sample.min_wall_distance.map(|v| v * 1e3),
                deviation_max_mm: c.deviation.max * 1e3,
                deviation_rms_mm: c.deviation.rms * 1e3,
                tip_deviation_mm: c.deviation.tip * 1e3,
                tda_difference_deg: c.tda_difference_rad.map(f64::to_degrees),
                class_matches: c.class_matches,
                min_wall_distance_difference_mm: c.wall_difference.map(|v| v * 1e3),
            }),
        }
    }
}

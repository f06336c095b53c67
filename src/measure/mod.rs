//! Measuring the robot in a camera frame: the seed's image processing (seed 000 §V-VI,
//! its Fig. 11), made sub-pixel and robust to blur, noise and uneven light.
//!
//! 1. registration ([`Homography`]): the frame is resampled onto the phantom image's
//!    pixel grid (four marked points or a given 3×3 matrix);
//! 2. background correction ([`contrast`]): the robot's relative darkness `(b − f)/b`
//!    against the phantom image, or against a grey-closing estimate of the background;
//! 3. segmentation: a threshold at a fraction of the peak contrast inside the lumen, the
//!    largest component, the pixel path between its geodesic extremes;
//! 4. centerline: the path moved along its normals onto the ridge (midpoint of each
//!    cross-section's half-maximum crossings), ends placed where the axial profile falls to
//!    half; the tip's rounded end (half the measured width) is taken off;
//! 5. free part from the base (a plan sample's clamp, or the visible introducer end), the
//!    10th-order polynomial fit ([`ArcPolynomial`]), and on it TDA, tip angle and class
//!    ([`crate::shape`]); the minimum centerline-to-wall distance ([`Vessel`]).
//!
//! ```
//! use magplan::measure::{measure, FnVessel, MeasureInput, MeasureSettings, PixelFrame};
//! use image::{GrayImage, Luma};
//! // A bright 6 mm channel with a dark 0.6 mm straight robot from the left border to x = 2 mm.
//! let px = PixelFrame { width: 100, height: 80, mm_per_px: 0.1 };
//! let frame = GrayImage::from_fn(100, 80, |c, r| {
//!     let p = px.to_m(c as f64, r as f64);
//!     let robot = p.y.abs() < 0.3e-3 && p.x < 2e-3;
//!     Luma([if p.y.abs() > 3e-3 { 40 } else if robot { 30 } else { 200 }])
//! });
//! let vessel = FnVessel(|p: &nalgebra::Point2<f64>| 3e-3 - p.y.abs());
//! let input = MeasureInput { vessel: Some(&vessel), ..MeasureInput::new(&frame, px) };
//! let m = measure(&input, &MeasureSettings::default()).unwrap();
//! assert!((m.tip().x - 1.7e-3).abs() < 0.1e-3); // the rounded end is taken off
//! assert!((m.wall.unwrap().min_distance - 3e-3).abs() < 0.05e-3);
//! ```

pub mod contrast;

mod body;
mod class_margin;
mod comparison;
mod deviation;
mod picture;
mod pixels;
mod polynomial;
mod predicted;
mod registration;
mod report;
mod ridge;
mod run;
mod vessel;

pub use class_margin::{ClassMargin, class_margin};
pub use comparison::{Comparison, choose_sample};
pub use contrast::Background;
pub use deviation::{Deviation, project, project_along};
pub use picture::picture;
pub use pixels::PixelFrame;
pub use polynomial::ArcPolynomial;
pub use predicted::{
    PlanPhantom, PlanReadError, PredictedPlan, PredictedSample, read_plan, read_plan_step,
};
pub use registration::Homography;
pub use report::{MEASURE_FORMAT, MeasureReport, PolynomialReport, PredictedReport, ReportSources};
pub use run::{
    FRAMES_HEADER, RUN_CSV_HEADER, RunFrame, RunFramesError, RunRow, read_run_frames, run_csv,
    run_picture,
};
pub use vessel::{FnVessel, Vessel};

use image::GrayImage;
use nalgebra::Point2;

use crate::shape::{ShapeDescriptors, ShapeError, describe, tda_rad};

/// A frame that cannot be measured.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeasureError {
    /// Nothing in the lumen is dark enough to be the robot.
    #[error(
        "no robot found: the darkest structure in the lumen has contrast {peak_contrast:.3} \
         against the background, below {min_contrast}; check that the frame shows the robot \
         and that the phantom image (background) is the same view"
    )]
    NoRobot {
        /// Largest contrast seen.
        peak_contrast: f64,
        /// Smallest contrast accepted.
        min_contrast: f64,
    },
    /// The robot's centerline is too short to describe.
    #[error(
        "the robot's visible centerline is only {length_mm:.2} mm long; at least 1 mm is needed"
    )]
    RobotTooShort {
        /// Its length, mm.
        length_mm: f64,
    },
    /// The background image does not match the frame.
    #[error(
        "the background image is {background:?} pixels but the (registered) frame is {frame:?}; \
         give the phantom image of the same view, or register the frame onto it"
    )]
    SizeMismatch {
        /// Frame size (width, height).
        frame: (u32, u32),
        /// Background size.
        background: (u32, u32),
    },
    /// Registration data are unusable.
    #[error("registration: {0}")]
    Registration(String),
    /// The shape descriptors failed on the measured centerline.
    #[error("shape descriptors of the measured centerline: {0}")]
    Shape(#[from] ShapeError),
}

/// Settings of [`measure`]; lengths in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasureSettings {
    /// Expected body diameter, m (sets search widths and the closing radius).
    pub body_diameter: f64,
    /// Gaussian smoothing of frame and background before the contrast, pixels.
    pub smoothing_sigma_px: f64,
    /// Smallest peak contrast accepted as a robot (0–1).
    pub min_contrast: f64,
    /// Segmentation threshold as a fraction of the peak contrast.
    pub threshold_fraction: f64,
    /// Spacing of the measured centerline's points, m.
    pub spacing: f64,
    /// Ridge refinement passes.
    pub iterations: usize,
    /// Degree of the shape polynomial (the seed's 10).
    pub polynomial_degree: usize,
    /// Spacing at which the polynomial is sampled for TDA and class, m.
    pub descriptor_spacing: f64,
    /// Step along the centerline at which the wall distance is evaluated, m.
    pub wall_step: f64,
    /// Length of the free part's start over which a quadratic gives the measured base
    /// heading, m (a degree-10 fit's end tangent wiggles by degrees).
    pub heading_window: f64,
}

impl Default for MeasureSettings {
    fn default() -> Self {
        MeasureSettings {
            body_diameter: 0.6e-3,
            smoothing_sigma_px: 1.0,
            min_contrast: 0.1,
            threshold_fraction: 0.4,
            spacing: 0.2e-3,
            iterations: 3,
            polynomial_degree: 10,
            descriptor_spacing: 0.5e-3,
            wall_step: 0.02e-3,
            heading_window: 3e-3,
        }
    }
}

/// The clamp the free part starts at (a plan sample's base, or given by the user).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Base {
    /// Base point, phantom frame, m.
    pub point: Point2<f64>,
    /// Base heading, rad; `None` takes the measured tangent there.
    pub heading_rad: Option<f64>,
}

/// Problem data of [`measure`].
#[derive(Clone, Copy)]
pub struct MeasureInput<'a> {
    /// The frame, on the phantom image's pixel grid (registered).
    pub frame: &'a GrayImage,
    /// The grid's mapping to the phantom frame.
    pub pixels: PixelFrame,
    /// The phantom image without the robot (same grid), else the background is estimated.
    pub background: Option<&'a GrayImage>,
    /// The lumen: limits the search and gives wall distances.
    pub vessel: Option<&'a dyn Vessel>,
    /// Where the free part starts; else at the visible introducer end.
    pub base: Option<Base>,
}

impl<'a> MeasureInput<'a> {
    /// A frame alone: estimated background, no vessel, free part from the visible start.
    pub fn new(frame: &'a GrayImage, pixels: PixelFrame) -> MeasureInput<'a> {
        MeasureInput {
            frame,
            pixels,
            background: None,
            vessel: None,
            base: None,
        }
    }
}

/// Minimum centerline-to-wall distance (the seed's Fig. 11 metric).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallClearance {
    /// Over the whole visible centerline, m.
    pub min_distance: f64,
    /// Where it is, phantom frame, m.
    pub at: Point2<f64>,
    /// Arc length from the introducer end to it, m.
    pub at_s: f64,
    /// Over the free part only, m.
    pub free_min_distance: f64,
}

/// The free part: from the base to the tip, with its polynomial fit and descriptors.
#[derive(Debug, Clone)]
pub struct FreePart {
    /// Base point on the measured centerline, m.
    pub base: Point2<f64>,
    /// Distance of the given base point from the measured centerline, m (0 without one).
    pub base_offset: f64,
    /// Arc length of the base along the measured centerline, m.
    pub base_s: f64,
    /// Base heading used, rad.
    pub base_heading_rad: f64,
    /// Whether the heading was given (true) or measured on the fit (false).
    pub heading_given: bool,
    /// The free part of the measured centerline, base first, m.
    pub centerline: Vec<Point2<f64>>,
    /// The polynomial fit of it.
    pub polynomial: ArcPolynomial,
    /// The fit sampled at [`MeasureSettings::descriptor_spacing`], m.
    pub fitted: Vec<Point2<f64>>,
    /// TDA, tip angle and class of the fit.
    pub descriptors: ShapeDescriptors,
    /// How close the fit's class is to the next class.
    pub class_margin: ClassMargin,
    /// TDA of the measured points themselves (no fit), rad.
    pub raw_tda_rad: f64,
}

/// The robot found in a frame: its sub-pixel centerline and how it looked.
#[derive(Debug, Clone)]
pub struct TracedRobot {
    /// Sub-pixel centerline, introducer end to tip, phantom frame, m.
    pub centerline: Vec<Point2<f64>>,
    /// Its length, m.
    pub length: f64,
    /// Median full width at half contrast of the body, m (0.6 mm expected; blur widens it).
    pub body_width: f64,
    /// Median contrast on the ridge (0–1).
    pub ridge_contrast: f64,
    /// Median blur (Gaussian σ) of the body's edges, m.
    pub edge_blur: f64,
    /// Segmentation threshold used (contrast).
    pub threshold: f64,
    /// Pixels in the robot's component.
    pub area_px: usize,
    /// Whether the centerline starts at the image border (the introducer is outside).
    pub starts_at_border: bool,
}

/// Everything measured in one frame.
#[derive(Debug, Clone)]
pub struct Measurement {
    /// The robot as traced.
    pub robot: TracedRobot,
    /// The free part.
    pub free: FreePart,
    /// Wall clearance, when a vessel was given.
    pub wall: Option<WallClearance>,
}

impl Measurement {
    /// The measured tip, m.
    pub fn tip(&self) -> Point2<f64> {
        *self
            .robot
            .centerline
            .last()
            .expect("a measurement has points")
    }
}

fn polyline_length(p: &[Point2<f64>]) -> f64 {
    p.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

/// Points of `p` from arc length `s0` on, starting with the point at `s0`.
fn cut_from(p: &[Point2<f64>], s0: f64) -> Vec<Point2<f64>> {
    let mut s = 0.0;
    for (i, w) in p.windows(2).enumerate() {
        let h = (w[1] - w[0]).norm();
        if s + h > s0 {
            let t = ((s0 - s) / h).clamp(0.0, 1.0);
            let mut out = vec![w[0] + (w[1] - w[0]) * t];
            // Skip the next point if it (nearly) coincides with the cut.
            let rest = &p[i + 1..];
            let skip = usize::from((rest[0] - out[0]).norm() < 1e-3 * h.max(1e-12));
            out.extend_from_slice(&rest[skip..]);
            return out;
        }
        s += h;
    }
    vec![p[p.len() - 2], p[p.len() - 1]]
}

/// The leading points of `p` spanning at least `len` (all of `p` if shorter).
fn take_length(p: &[Point2<f64>], len: f64) -> Vec<Point2<f64>> {
    let mut s = 0.0;
    let mut out = vec![p[0]];
    for w in p.windows(2) {
        out.push(w[1]);
        s += (w[1] - w[0]).norm();
        if s >= len {
            break;
        }
    }
    out
}

/// Minimum of the vessel's wall distance along a polyline sampled every `step`: (distance,
/// point, arc length).
fn min_wall(vessel: &dyn Vessel, p: &[Point2<f64>], step: f64) -> (f64, Point2<f64>, f64) {
    let mut best = (f64::INFINITY, p[0], 0.0);
    let mut s = 0.0;
    for w in p.windows(2) {
        let h = (w[1] - w[0]).norm();
        let n = (h / step).ceil().max(1.0) as usize;
        for k in 0..=n {
            let q = w[0] + (w[1] - w[0]) * (k as f64 / n as f64);
            let d = vessel.wall_distance(&q);
            if d < best.0 {
                best = (d, q, s + h * k as f64 / n as f64);
            }
        }
        s += h;
    }
    best
}

/// Measures the robot in a (registered) frame: [`trace`], then [`describe_free`].
pub fn measure(
    input: &MeasureInput<'_>,
    settings: &MeasureSettings,
) -> Result<Measurement, MeasureError> {
    describe_free(trace(input, settings)?, input.base, input.vessel, settings)
}

/// Finds the robot in the frame and its sub-pixel centerline, introducer end first: the end
/// that runs off the picture's edge, else the end the free part leaves `input.base` away
/// from (along its heading), else the end nearer the vessel's entry, else the end nearer
/// the edge (never merely the end nearest the base).
pub fn trace(
    input: &MeasureInput<'_>,
    settings: &MeasureSettings,
) -> Result<TracedRobot, MeasureError> {
    let px = input.pixels;
    let frame_size = input.frame.dimensions();
    let body_px = settings.body_diameter / px.m_per_px();
    let background = match input.background {
        Some(bg) if bg.dimensions() != frame_size => {
            return Err(MeasureError::SizeMismatch {
                frame: frame_size,
                background: bg.dimensions(),
            });
        }
        Some(bg) => Background::Image(bg),
        None => Background::Closing {
            radius_px: (1.5 * body_px + 3.0 * settings.smoothing_sigma_px).ceil() as usize,
        },
    };
    let k = contrast::contrast(input.frame, background, settings.smoothing_sigma_px);
    let w = frame_size.0 as usize;
    let lumen = input
        .vessel
        .map(|v| move |i: usize| v.in_lumen(&px.to_m((i % w) as f64, (i / w) as f64)));
    let introducer = body::Introducer {
        entry: input.vessel.and_then(|v| v.entry()).map(|p| px.to_px(&p)),
        base: input.base.map(|b| {
            // Pixel rows run down: the heading's direction has its y negated.
            let dir = b.heading_rad.map(|h| [h.cos(), -h.sin()]);
            (px.to_px(&b.point), dir)
        }),
    };
    let body = body::trace(
        &k,
        lumen.as_ref().map(|f| f as &dyn Fn(usize) -> bool),
        settings.min_contrast,
        settings.threshold_fraction,
        &introducer,
    )?;
    let ridge = ridge::refine(
        &k,
        &body.path,
        &ridge::RidgeSettings {
            spacing_px: settings.spacing / px.m_per_px(),
            body_width_px: body_px,
            iterations: settings.iterations,
        },
    );
    let centerline: Vec<Point2<f64>> = ridge.points.iter().map(|q| px.to_m(q[0], q[1])).collect();
    let length = polyline_length(&centerline);
    if centerline.len() < 3 || length < 1e-3 {
        return Err(MeasureError::RobotTooShort {
            length_mm: length * 1e3,
        });
    }
    Ok(TracedRobot {
        starts_at_border: px.border_distance_px(ridge.points[0]) < 1.0,
        centerline,
        length,
        body_width: ridge.width_px * px.m_per_px(),
        ridge_contrast: ridge.level,
        edge_blur: ridge.sigma_px * px.m_per_px(),
        threshold: body.threshold,
        area_px: body.area_px,
    })
}

/// The free part from `base` (else from the introducer end): the polynomial fit, TDA, tip
/// angle and class on it, and the wall clearance against `vessel`.
pub fn describe_free(
    robot: TracedRobot,
    base: Option<Base>,
    vessel: Option<&dyn Vessel>,
    settings: &MeasureSettings,
) -> Result<Measurement, MeasureError> {
    let centerline = &robot.centerline;
    let (base_s, base_offset) = match base {
        Some(b) => {
            let (s, d, _) = match b.heading_rad {
                Some(h) => project_along(centerline, &b.point, h),
                None => project(centerline, &b.point),
            };
            (s, d)
        }
        None => (0.0, 0.0),
    };
    let free_line = cut_from(centerline, base_s);
    if polyline_length(&free_line) < 1e-3 {
        return Err(MeasureError::RobotTooShort {
            length_mm: polyline_length(&free_line) * 1e3,
        });
    }
    let polynomial = ArcPolynomial::fit(&free_line, settings.polynomial_degree)?;
    let fitted = polynomial.sample(settings.descriptor_spacing);
    let (heading, heading_given) = match base.and_then(|b| b.heading_rad) {
        Some(h) => (h, true),
        None => {
            let start = take_length(&free_line, settings.heading_window);
            let t = ArcPolynomial::fit(&start, 2)?.tangent(0.0);
            (t.y.atan2(t.x), false)
        }
    };
    let descriptors = describe(&fitted, heading)?;
    let class_margin = class_margin(&fitted, heading, descriptors.class)?;
    let raw_tda_rad = tda_rad(&free_line, heading)?;
    let wall = vessel.map(|v| {
        let (min_distance, at, at_s) = min_wall(v, centerline, settings.wall_step);
        let free_min_distance = min_wall(v, &free_line, settings.wall_step).0;
        WallClearance {
            min_distance,
            at,
            at_s,
            free_min_distance,
        }
    });
    Ok(Measurement {
        free: FreePart {
            base: free_line[0],
            base_offset,
            base_s,
            base_heading_rad: heading,
            heading_given,
            centerline: free_line,
            polynomial,
            fitted,
            descriptors,
            class_margin,
            raw_tda_rad,
        },
        wall,
        robot,
    })
}

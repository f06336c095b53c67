//! `magplan measure FRAME [--phantom IMAGE] [--plan plan.json --step K] [--out JSON]
//! [--picture PNG]`: the robot in a camera frame — centerline, the seed's polynomial fit,
//! TDA, shape class and minimum wall distance — and, with a plan step, its deviation from
//! the predicted shape.
//!
//! Registration is read from the frame's sidecar (`FRAME.json`, `frame.png` →
//! `frame.json`), all keys optional:
//!
//! ```json
//! { "corners_px": [[12.5, 8.0], [1190.0, 11.2], [1187.3, 790.4], [9.8, 786.0]],
//!   "corners_mm": [[-59.95, 39.95], [59.95, 39.95], [59.95, -39.95], [-59.95, -39.95]],
//!   "homography": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
//!   "mm_per_px": 0.1 }
//! ```
//!
//! `corners_px`: where four marks are in the frame (pixels, pixel centres at integers);
//! `corners_mm`: where the same marks are in the phantom frame (default: the centres of the
//! phantom image's corner pixels, top-left, top-right, bottom-right, bottom-left).
//! `homography`: instead of corners, the 3×3 matrix (row-major) taking phantom-image pixel
//! coordinates (col, row, 1) to frame pixel coordinates. `mm_per_px`: the scale when no
//! phantom is given. Without registration the frame must be the phantom image's size.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow};
use image::GrayImage;
use magplan::measure::{
    Base, Comparison, Homography, MeasureError, MeasureInput, MeasureReport, MeasureSettings,
    Measurement, PixelFrame, PlanPhantom, PredictedSample, ReportSources, Vessel, choose_sample,
    describe_free, picture, read_plan_step, trace,
};
use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::report::{write_atomic, write_png};
use nalgebra::{Matrix3, Point2};
use serde::Deserialize;

use crate::exit::{Failure, bad_input, internal};

mod run;

/// Arguments of `magplan measure`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Camera frame of the robot in the phantom (PNG or JPEG). Its optional sidecar
    /// `FRAME.json` registers it onto the phantom image: `corners_px` (four marks in the
    /// frame) with `corners_mm` (the same marks in the phantom frame; default: the image's
    /// corners), or `homography` (3×3, phantom-image pixels to frame pixels). Without one
    /// the frame must be the phantom image's size.
    #[arg(required_unless_present = "run")]
    pub frame: Option<PathBuf>,
    /// A whole run: a CSV with the header `frame,step,insertion_mm` (frame paths relative
    /// to it), measured against --plan; writes DIR/run.csv and DIR/run.png into --out DIR.
    #[arg(long, value_name = "FRAMES.csv", conflicts_with_all = ["frame", "step", "insertion", "base", "picture"], requires_all = ["plan", "out"])]
    pub run: Option<PathBuf>,
    /// Phantom image of the same view without the robot: background and walls (default:
    /// the plan's phantom image, if it exists).
    #[arg(long, value_name = "IMAGE")]
    pub phantom: Option<PathBuf>,
    /// A plan (`plan.json`) to compare with; needs --step.
    #[arg(long, value_name = "FILE")]
    pub plan: Option<PathBuf>,
    /// The plan step (its `index`) the frame shows.
    #[arg(long, value_name = "K", requires = "plan")]
    pub step: Option<usize>,
    /// Insertion depth of the frame, mm (picks the step's nearest sample; default: the
    /// sample whose shape lies closest to the measured one).
    #[arg(long, value_name = "MM", allow_hyphen_values = true)]
    pub insertion: Option<f64>,
    /// Base of the free part X,Y[,HEADING_DEG] (mm, degrees; default: the plan sample's
    /// base, else the visible introducer end with the measured heading).
    #[arg(long, value_name = "X,Y[,H]", value_parser = parse_base, allow_hyphen_values = true)]
    pub base: Option<(Point2<f64>, Option<f64>)>,
    /// Image scale, mm per pixel (overrides the sidecars; default: 120 mm wide).
    #[arg(long, value_name = "X")]
    pub mm_per_px: Option<f64>,
    /// Output JSON (`magplan.measure/1`); standard output if omitted. With --run, the
    /// output directory.
    #[arg(long, value_name = "FILE|DIR")]
    pub out: Option<PathBuf>,
    /// Also write a PNG: the registered frame with the measured (green), fitted (yellow)
    /// and predicted (magenta) shapes, base (cyan), tip (green) and nearest-wall point (red).
    #[arg(long, value_name = "PNG")]
    pub picture: Option<PathBuf>,
}

/// Parses `X,Y` or `X,Y,HEADING_DEG` into metres and radians.
fn parse_base(s: &str) -> Result<(Point2<f64>, Option<f64>), String> {
    let bad =
        || format!("expected X,Y or X,Y,HEADING_DEG in mm and degrees (e.g. -35.1,0,0), got {s:?}");
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad())?;
    if !(v.len() == 2 || v.len() == 3) || !v.iter().all(|x| x.is_finite()) {
        return Err(bad());
    }
    Ok((
        Point2::new(v[0] * 1e-3, v[1] * 1e-3),
        v.get(2).map(|h| h.to_radians()),
    ))
}

/// The frame's sidecar.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FrameSidecar {
    mm_per_px: Option<f64>,
    corners_px: Option<[[f64; 2]; 4]>,
    corners_mm: Option<[[f64; 2]; 4]>,
    homography: Option<[[f64; 3]; 3]>,
}

pub(crate) fn read_gray(path: &Path, what: &str) -> anyhow::Result<GrayImage> {
    let img = image::ImageReader::open(path)
        .with_context(|| format!("cannot read {what} {}; check the path", path.display()))?
        .with_guessed_format()
        .with_context(|| format!("cannot read {what} {}", path.display()))?
        .decode()
        .with_context(|| {
            format!(
                "{what} {} is not a readable PNG or JPEG image",
                path.display()
            )
        })?;
    Ok(img.into_luma8())
}

pub(crate) fn read_sidecar(frame: &Path) -> anyhow::Result<Option<(PathBuf, FrameSidecar)>> {
    let path = frame.with_extension("json");
    match std::fs::read_to_string(&path) {
        Ok(text) => {
            let s: FrameSidecar = serde_json::from_str(&text).with_context(|| {
                format!(
                    "frame sidecar {}: not valid (keys: mm_per_px, corners_px, corners_mm, homography)",
                    path.display()
                )
            })?;
            Ok(Some((path, s)))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(anyhow!("cannot read frame sidecar {}: {e}", path.display())),
    }
}

/// The registration from the sidecar, onto a phantom grid `px`: (homography, its kind).
fn registration(
    side: &FrameSidecar,
    origin: &Path,
    px: &PixelFrame,
) -> anyhow::Result<Option<(Homography, &'static str)>> {
    let at = |e: magplan::measure::MeasureError| anyhow!("frame sidecar {}: {e}", origin.display());
    match (&side.homography, &side.corners_px) {
        (Some(_), Some(_)) => Err(anyhow!(
            "frame sidecar {}: give either \"homography\" or \"corners_px\", not both",
            origin.display()
        )),
        (Some(m), None) => {
            let m = Matrix3::from_fn(|i, j| m[i][j]);
            Ok(Some((
                Homography::from_matrix(m).map_err(at)?,
                "homography",
            )))
        }
        (None, Some(frame_px)) => {
            let (w, h) = (f64::from(px.width) - 1.0, f64::from(px.height) - 1.0);
            let phantom_px = match side.corners_mm {
                Some(mm) => mm.map(|p| px.to_px(&Point2::new(p[0] * 1e-3, p[1] * 1e-3))),
                None => [[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]],
            };
            Ok(Some((
                Homography::from_points(&phantom_px, frame_px).map_err(at)?,
                "corners",
            )))
        }
        (None, None) if side.corners_mm.is_some() => Err(anyhow!(
            "frame sidecar {}: \"corners_mm\" needs \"corners_px\" (where the marks are in the frame)",
            origin.display()
        )),
        (None, None) => Ok(None),
    }
}

fn check_scale(v: f64, origin: &str) -> Result<f64, Failure> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(bad_input(anyhow!(
            "{origin}: mm_per_px must be a positive number, got {v}"
        )))
    }
}

/// The phantom image loaded as walls and background, and the pixel grid frames are
/// measured on.
pub(crate) struct Setup {
    /// The phantom and its image, if one is given or the plan's exists.
    pub phantom: Option<(Phantom, GrayImage)>,
    /// Where it was read from.
    pub phantom_path: Option<PathBuf>,
    /// The grid of the phantom image (or of the frame, without one).
    pub px: PixelFrame,
    /// Measurement settings.
    pub settings: MeasureSettings,
}

impl Setup {
    /// Loads the phantom: `--phantom`, else the plan's image (as written, or beside the
    /// plan). `frame_size` gives the grid when there is no phantom.
    pub fn load(
        args_phantom: Option<&Path>,
        mm_per_px: Option<f64>,
        plan: Option<(&Path, Option<&PlanPhantom>)>,
        frame_size: Option<(u32, u32)>,
        side_scale: Option<f64>,
    ) -> Result<Setup, Failure> {
        let phantom_path = args_phantom.map(Path::to_path_buf).or_else(|| {
            let (path, ph) = plan?;
            let image = ph?.image.as_ref()?;
            let beside = path.parent().map(|d| d.join(image));
            [Some(image.clone()), beside]
                .into_iter()
                .flatten()
                .find(|p| p.is_file())
        });
        let plan_scale = plan.and_then(|(_, ph)| ph?.mm_per_px);
        let phantom = match &phantom_path {
            Some(p) => {
                let overrides = PhantomOverrides {
                    mm_per_px: mm_per_px.or(plan_scale),
                    ..Default::default()
                };
                let ph = Phantom::load(p, &overrides).map_err(bad_input)?;
                let bg = read_gray(p, "phantom image").map_err(bad_input)?;
                Some((ph, bg))
            }
            None => None,
        };
        let px = match (&phantom, frame_size) {
            (Some((ph, _)), _) => {
                let (w, h) = ph.size_px();
                PixelFrame {
                    width: w,
                    height: h,
                    mm_per_px: ph.mm_per_px(),
                }
            }
            (None, Some((w, h))) => {
                let mut px = PixelFrame::default_scale(w, h);
                if let Some(v) = mm_per_px.or(side_scale).or(plan_scale) {
                    px.mm_per_px = check_scale(v, "frame scale")?;
                }
                px
            }
            (None, None) => {
                return Err(bad_input(anyhow!(
                    "no phantom image: the plan's phantom image was not found; pass --phantom IMAGE"
                )));
            }
        };
        Ok(Setup {
            phantom,
            phantom_path,
            px,
            settings: MeasureSettings::default(),
        })
    }

    /// The frame at `path` on the phantom's grid: registered by its sidecar, else checked
    /// to be the phantom image's size. Returns the frame and the registration's kind.
    pub fn frame(
        &self,
        path: &Path,
        frame: GrayImage,
        sidecar: Option<&(PathBuf, FrameSidecar)>,
    ) -> Result<(GrayImage, &'static str), Failure> {
        let px = self.px;
        let reg = match sidecar {
            Some((side_path, side)) => registration(side, side_path, &px).map_err(bad_input)?,
            None => None,
        };
        if reg.is_some() && self.phantom.is_none() {
            return Err(bad_input(anyhow!(
                "the frame sidecar registers the frame onto a phantom image, but none is given; pass --phantom IMAGE"
            )));
        }
        match reg {
            Some((h, kind)) => Ok((h.warp(&frame, px.width, px.height).0, kind)),
            None if frame.dimensions() != (px.width, px.height) => Err(bad_input(anyhow!(
                "frame {} is {}x{} pixels but the phantom image is {}x{}; register it by giving \
                 \"corners_px\" or \"homography\" in {}",
                path.display(),
                frame.width(),
                frame.height(),
                px.width,
                px.height,
                path.with_extension("json").display()
            ))),
            None => Ok((frame, "none")),
        }
    }

    /// Measures a registered frame; with a plan step's `samples`, against the sample at
    /// `insertion` (m; else the nearest in shape), its base the free part's unless `given`.
    /// Returns the measurement, the sample and where the base heading came from.
    pub fn measure<'s>(
        &self,
        frame: &GrayImage,
        samples: Option<&'s [PredictedSample]>,
        insertion: Option<f64>,
        given: Option<Base>,
    ) -> Result<(Measurement, Option<&'s PredictedSample>, &'static str), MeasureError> {
        let vessel: Option<&dyn Vessel> = self.phantom.as_ref().map(|(p, _)| p as &dyn Vessel);
        // Which end is the introducer's: the given base, else the base of the sample at
        // the insertion (else the step's first; the body behind a base runs through it).
        let nearest = |d: f64| {
            move |a: &&PredictedSample, b: &&PredictedSample| {
                (a.insertion - d).abs().total_cmp(&(b.insertion - d).abs())
            }
        };
        let hint = given.or_else(|| {
            let s = samples?;
            let at = insertion.map_or(&s[0], |d| s.iter().min_by(nearest(d)).unwrap_or(&s[0]));
            Some(Base {
                point: at.base,
                heading_rad: Some(at.base_heading_rad),
            })
        });
        let input = MeasureInput {
            frame,
            pixels: self.px,
            background: self.phantom.as_ref().map(|(_, bg)| bg),
            vessel,
            base: hint,
        };
        let robot = trace(&input, &self.settings)?;
        let sample = samples.map(|s| choose_sample(s, &robot, insertion));
        let (base, heading_source) = match (given, sample) {
            (Some(b), _) => (
                Some(b),
                if b.heading_rad.is_some() {
                    "given"
                } else {
                    "measured"
                },
            ),
            (None, Some(s)) => (
                Some(Base {
                    point: s.base,
                    heading_rad: Some(s.base_heading_rad),
                }),
                "plan",
            ),
            (None, None) => (None, "measured"),
        };
        let m = describe_free(robot, base, vessel, &self.settings)?;
        Ok((m, sample, heading_source))
    }
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    if let Some(d) = args.insertion {
        if !d.is_finite() {
            return Err(bad_input(anyhow!(
                "--insertion must be a number of mm, got {d}"
            )));
        }
    }
    if let Some(v) = args.mm_per_px {
        check_scale(v, "--mm-per-px")?;
    }
    if let Some(list) = &args.run {
        return run::run(&args, list);
    }
    let frame_path = args
        .frame
        .clone()
        .ok_or_else(|| bad_input(anyhow!("give a FRAME to measure, or --run FRAMES.csv")))?;
    let frame = read_gray(&frame_path, "frame").map_err(bad_input)?;
    let sidecar = read_sidecar(&frame_path).map_err(bad_input)?;
    let plan = match (&args.plan, args.step) {
        (Some(path), Some(step)) => {
            Some((path, step, read_plan_step(path, step).map_err(bad_input)?))
        }
        (Some(_), None) => {
            return Err(bad_input(anyhow!(
                "--plan needs --step K (the plan step the frame shows), or --run FRAMES.csv"
            )));
        }
        _ => None,
    };
    let setup = Setup::load(
        args.phantom.as_deref(),
        args.mm_per_px,
        plan.as_ref()
            .map(|(p, _, (ph, _))| (p.as_path(), ph.as_ref())),
        Some(frame.dimensions()),
        sidecar.as_ref().and_then(|(_, s)| s.mm_per_px),
    )?;
    let (frame, reg_kind) = setup.frame(&frame_path, frame, sidecar.as_ref())?;
    let samples = plan.as_ref().map(|(_, _, (_, s))| s.as_slice());
    let given_base = args
        .base
        .map(|(point, heading_rad)| Base { point, heading_rad });
    let (m, sample, heading_source) = setup
        .measure(
            &frame,
            samples,
            args.insertion.map(|d| d * 1e-3),
            given_base,
        )
        .map_err(|e| bad_input(anyhow!("{}: {e}", frame_path.display())))?;
    let cmp = plan
        .as_ref()
        .zip(sample)
        .map(|((_, step, _), s)| Comparison::new(*step, s, &m));
    let report = MeasureReport::new(
        &m,
        cmp.as_ref(),
        &ReportSources {
            frame: frame_path.display().to_string(),
            phantom: setup.phantom_path.as_ref().map(|p| p.display().to_string()),
            registration: reg_kind.into(),
            mm_per_px: setup.px.mm_per_px,
            heading_source: heading_source.into(),
        },
    );
    let json = serde_json::to_string_pretty(&report).map_err(internal)? + "\n";
    if let Some(path) = &args.picture {
        let pic = picture(
            &frame,
            &setup.px,
            &m,
            sample.map(|s| s.centerline.as_slice()),
        );
        write_png(path, &pic).map_err(internal)?;
    }
    match &args.out {
        Some(path) => write_atomic(path, |w| w.write_all(json.as_bytes())).map_err(internal)?,
        None => std::io::stdout()
            .lock()
            .write_all(json.as_bytes())
            .context("writing to standard output")
            .map_err(internal)?,
    }
    Ok(())
}

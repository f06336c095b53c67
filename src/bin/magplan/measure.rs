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
    Base, Comparison, Homography, MeasureInput, MeasureReport, MeasureSettings, PixelFrame,
    ReportSources, Vessel, choose_sample, describe_free, picture, read_plan_step, trace,
};
use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::report::{write_atomic, write_png};
use nalgebra::{Matrix3, Point2};
use serde::Deserialize;

use crate::exit::{Failure, bad_input, internal};

/// Arguments of `magplan measure`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Camera frame of the robot in the phantom (PNG or JPEG); its sidecar `FRAME.json`
    /// may give the registration (see `magplan measure --help`).
    pub frame: PathBuf,
    /// Phantom image of the same view without the robot: background and walls (default:
    /// the plan's phantom image, if it exists).
    #[arg(long, value_name = "IMAGE")]
    pub phantom: Option<PathBuf>,
    /// A plan (`plan.json`) to compare with; needs --step.
    #[arg(long, value_name = "FILE", requires = "step")]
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
    /// Output JSON (`magplan.measure/1`); standard output if omitted.
    #[arg(long, value_name = "FILE")]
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
struct FrameSidecar {
    mm_per_px: Option<f64>,
    corners_px: Option<[[f64; 2]; 4]>,
    corners_mm: Option<[[f64; 2]; 4]>,
    homography: Option<[[f64; 3]; 3]>,
}

fn read_gray(path: &Path, what: &str) -> anyhow::Result<GrayImage> {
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

fn read_sidecar(frame: &Path) -> anyhow::Result<Option<(PathBuf, FrameSidecar)>> {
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
    let frame = read_gray(&args.frame, "frame").map_err(bad_input)?;
    let sidecar = read_sidecar(&args.frame).map_err(bad_input)?;
    let plan = match (&args.plan, args.step) {
        (Some(path), Some(step)) => {
            Some((path, step, read_plan_step(path, step).map_err(bad_input)?))
        }
        _ => None,
    };
    let phantom_path = args.phantom.clone().or_else(|| {
        let (path, _, (ph, _)) = plan.as_ref()?;
        let image = ph.as_ref()?.image.as_ref()?;
        let beside = path.parent().map(|d| d.join(image));
        [Some(image.clone()), beside]
            .into_iter()
            .flatten()
            .find(|p| p.is_file())
    });
    let plan_scale = plan
        .as_ref()
        .and_then(|(_, _, (ph, _))| ph.as_ref()?.mm_per_px);
    let phantom = match &phantom_path {
        Some(p) => {
            let overrides = PhantomOverrides {
                mm_per_px: args.mm_per_px.or(plan_scale),
                ..Default::default()
            };
            let ph = Phantom::load(p, &overrides).map_err(bad_input)?;
            let bg = read_gray(p, "phantom image").map_err(bad_input)?;
            Some((ph, bg))
        }
        None => None,
    };
    let px = match &phantom {
        Some((ph, _)) => {
            let (w, h) = ph.size_px();
            PixelFrame {
                width: w,
                height: h,
                mm_per_px: ph.mm_per_px(),
            }
        }
        None => {
            let side_scale = sidecar.as_ref().and_then(|(_, s)| s.mm_per_px);
            let mut px = PixelFrame::default_scale(frame.width(), frame.height());
            if let Some(v) = args.mm_per_px.or(side_scale).or(plan_scale) {
                px.mm_per_px = check_scale(v, "frame scale")?;
            }
            px
        }
    };
    let reg = match &sidecar {
        Some((path, side)) => registration(side, path, &px).map_err(bad_input)?,
        None => None,
    };
    if reg.is_some() && phantom.is_none() {
        return Err(bad_input(anyhow!(
            "the frame sidecar registers the frame onto a phantom image, but none is given; pass --phantom IMAGE"
        )));
    }
    let (frame, reg_kind) = match reg {
        Some((h, kind)) => (h.warp(&frame, px.width, px.height).0, kind),
        None => {
            if frame.dimensions() != (px.width, px.height) {
                return Err(bad_input(anyhow!(
                    "frame {} is {}x{} pixels but the phantom image is {}x{}; register it by giving \
                     \"corners_px\" or \"homography\" in {}",
                    args.frame.display(),
                    frame.width(),
                    frame.height(),
                    px.width,
                    px.height,
                    args.frame.with_extension("json").display()
                )));
            }
            (frame, "none")
        }
    };

    let settings = MeasureSettings::default();
    let vessel: Option<&dyn Vessel> = phantom.as_ref().map(|(p, _)| p as &dyn Vessel);
    let samples = plan.as_ref().map(|(_, _, (_, s))| s.as_slice());
    let given_base = args
        .base
        .map(|(point, heading_rad)| Base { point, heading_rad });
    // Which end is the introducer's: the given base, else the base of the sample at the
    // given insertion (else the step's first; the body behind a base runs through it too).
    let hint = given_base.or_else(|| {
        let s = samples?;
        let at = args.insertion.map_or(&s[0], |d| {
            s.iter()
                .min_by(|a, b| {
                    (a.insertion - d * 1e-3)
                        .abs()
                        .total_cmp(&(b.insertion - d * 1e-3).abs())
                })
                .expect("a step has samples")
        });
        Some(Base {
            point: at.base,
            heading_rad: Some(at.base_heading_rad),
        })
    });
    let input = MeasureInput {
        frame: &frame,
        pixels: px,
        background: phantom.as_ref().map(|(_, bg)| bg),
        vessel,
        base: hint,
    };
    let robot = trace(&input, &settings)
        .map_err(|e| bad_input(anyhow!("{}: {e}", args.frame.display())))?;
    let sample = samples.map(|s| choose_sample(s, &robot, args.insertion.map(|d| d * 1e-3)));
    let (base, heading_source) = match (given_base, sample) {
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
    let m = describe_free(robot, base, vessel, &settings)
        .map_err(|e| bad_input(anyhow!("{}: {e}", args.frame.display())))?;
    let cmp = plan
        .as_ref()
        .zip(sample)
        .map(|((_, step, _), s)| Comparison::new(*step, s, &m));
    let report = MeasureReport::new(
        &m,
        cmp.as_ref(),
        &ReportSources {
            frame: args.frame.display().to_string(),
            phantom: phantom_path.as_ref().map(|p| p.display().to_string()),
            registration: reg_kind.into(),
            mm_per_px: px.mm_per_px,
            heading_source: heading_source.into(),
        },
    );
    let json = serde_json::to_string_pretty(&report).map_err(internal)? + "\n";
    if let Some(path) = &args.picture {
        let pic = picture(&frame, &px, &m, sample.map(|s| s.centerline.as_slice()));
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

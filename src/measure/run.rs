//! A whole run's frames (SPEC §10): the list of frames (`FRAMES.csv`), one row per frame
//! measured against its plan step (`run.csv`), and the clearance along the insertion,
//! measured against planned (`run.png`).

use std::path::{Path, PathBuf};

use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_filled_circle_mut, draw_hollow_circle_mut, draw_line_segment_mut};

use super::{Comparison, Measurement};
use crate::report::pictures::{draw_label, draw_thick_segment};
use crate::report::push_f64;
use crate::units::m_to_mm;

/// The header `FRAMES.csv` must have.
pub const FRAMES_HEADER: [&str; 3] = ["frame", "step", "insertion_mm"];

/// One frame of a run, as `FRAMES.csv` lists it.
#[derive(Debug, Clone, PartialEq)]
pub struct RunFrame {
    /// The frame's path (relative paths resolved against the CSV's directory).
    pub frame: PathBuf,
    /// The path as written in the CSV.
    pub name: String,
    /// The plan step (its `index`) the frame shows.
    pub step: usize,
    /// Insertion depth, m.
    pub insertion: f64,
    /// Line of the CSV it is on (the header is line 1).
    pub line: usize,
}

/// `FRAMES.csv` cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum RunFramesError {
    /// The file cannot be read.
    #[error("cannot read the run's frame list {path}: {source}")]
    Read {
        /// The CSV path.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A line is not `frame,step,insertion_mm`.
    #[error("{path} line {line}: {detail}")]
    Line {
        /// The CSV path.
        path: PathBuf,
        /// The line (header = 1).
        line: usize,
        /// What is wrong, and the fix.
        detail: String,
    },
    /// No frames are listed.
    #[error("{path} lists no frames; add one line per frame: frame,step,insertion_mm")]
    Empty {
        /// The CSV path.
        path: PathBuf,
    },
}

/// Reads `FRAMES.csv` (header `frame,step,insertion_mm`; frame paths relative to the CSV).
pub fn read_run_frames(path: &Path) -> Result<Vec<RunFrame>, RunFramesError> {
    let text = std::fs::read_to_string(path).map_err(|source| RunFramesError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let bad = |line: usize, detail: String| RunFramesError::Line {
        path: path.to_path_buf(),
        line,
        detail,
    };
    let dir = path.parent().unwrap_or(Path::new(""));
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim()));
    let header: Vec<&str> = lines
        .next()
        .map(|(_, l)| l.split(',').map(str::trim).collect())
        .unwrap_or_default();
    if header != FRAMES_HEADER {
        return Err(bad(
            1,
            format!("the header is {header:?}; it must be frame,step,insertion_mm"),
        ));
    }
    let mut frames = Vec::new();
    for (line, l) in lines.filter(|(_, l)| !l.is_empty()) {
        let cells: Vec<&str> = l.split(',').map(str::trim).collect();
        let [name, step, insertion] = cells[..] else {
            return Err(bad(
                line,
                format!(
                    "{} values; give three: frame,step,insertion_mm",
                    cells.len()
                ),
            ));
        };
        if name.is_empty() {
            return Err(bad(line, "the frame's path is empty".into()));
        }
        let step: usize = step.parse().map_err(|_| {
            bad(
                line,
                format!("step {step:?} is not a step index (a whole number ≥ 0)"),
            )
        })?;
        let insertion_mm: f64 = insertion
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| {
                bad(
                    line,
                    format!("insertion_mm {insertion:?} is not a number of mm"),
                )
            })?;
        frames.push(RunFrame {
            frame: dir.join(name),
            name: name.to_string(),
            step,
            insertion: insertion_mm * 1e-3,
            line,
        });
    }
    if frames.is_empty() {
        return Err(RunFramesError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(frames)
}

/// One measured frame of the run against the plan's sample at its insertion; SI.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRow {
    /// The frame as `FRAMES.csv` names it.
    pub frame: String,
    /// Plan step.
    pub step: usize,
    /// Insertion depth, m.
    pub insertion: f64,
    /// Measured TDA, rad.
    pub tda_rad: f64,
    /// Measured class (1–10).
    pub class: u8,
    /// Its margin: the smallest relative curvature change that changes it (see
    /// [`super::ClassMargin`]).
    pub class_margin: Option<f64>,
    /// Minimum wall distance of the free part, m.
    pub free_min_wall: Option<f64>,
    /// Minimum wall distance of the whole visible robot, m.
    pub robot_min_wall: Option<f64>,
    /// The plan's TDA at the sample, rad.
    pub planned_tda_rad: Option<f64>,
    /// The plan's class at the sample.
    pub planned_class: Option<u8>,
    /// The plan's minimum wall distance at the sample, m.
    pub planned_min_wall: Option<f64>,
    /// Insertion of the plan's sample compared with, m.
    pub planned_insertion: f64,
    /// Largest distance of the plan's shape from the measured free part, m.
    pub deviation_max: f64,
    /// RMS of those distances, m.
    pub deviation_rms: f64,
    /// Distance between measured and planned tips, m.
    pub tip_deviation: f64,
}

impl RunRow {
    /// The row of `frame` (step and insertion) measured as `m` and compared as `c`.
    pub fn new(frame: &RunFrame, m: &Measurement, c: &Comparison) -> RunRow {
        RunRow {
            frame: frame.name.clone(),
            step: frame.step,
            insertion: frame.insertion,
            tda_rad: m.free.descriptors.tda_rad,
            class: m.free.descriptors.class.number(),
            class_margin: m.free.class_margin.relative_curvature,
            free_min_wall: m.wall.map(|w| w.free_min_distance),
            robot_min_wall: m.wall.map(|w| w.min_distance),
            planned_tda_rad: c.sample.tda_rad,
            planned_class: c.sample.shape_class,
            planned_min_wall: c.sample.min_wall_distance,
            planned_insertion: c.sample.insertion,
            deviation_max: c.deviation.max,
            deviation_rms: c.deviation.rms,
            tip_deviation: c.deviation.tip,
        }
    }

    /// Whether the robot touches a wall in this frame: its centerline comes within
    /// `radius` (m, the body's) of it.
    pub fn touches(&self, radius: f64) -> bool {
        self.robot_min_wall.is_some_and(|d| d < radius)
    }
}

/// The columns of `run.csv`.
pub const RUN_CSV_HEADER: &str = "frame,step,insertion_mm,tda_deg,shape_class,\
shape_class_margin,free_min_wall_distance_mm,robot_min_wall_distance_mm,\
planned_insertion_mm,planned_tda_deg,planned_shape_class,planned_min_wall_distance_mm,\
deviation_max_mm,deviation_rms_mm,tip_deviation_mm";

/// `run.csv`: [`RUN_CSV_HEADER`], then a row per frame in mm and degrees at full precision
/// (an empty cell where a value is unknown: no phantom, or not in the plan).
pub fn run_csv(rows: &[RunRow]) -> String {
    let mut out = String::from(RUN_CSV_HEADER);
    out.push('\n');
    for r in rows {
        let opt = |out: &mut String, v: Option<f64>| {
            out.push(',');
            if let Some(v) = v {
                push_f64(out, v);
            }
        };
        let mm = |v: f64| v * 1e3;
        // A frame's path with a comma or quote is quoted (CSV).
        if r.frame.contains([',', '"', '\n']) {
            out.push('"');
            out.push_str(&r.frame.replace('"', "\"\""));
            out.push('"');
        } else {
            out.push_str(&r.frame);
        }
        out.push_str(&format!(",{}", r.step));
        opt(&mut out, Some(mm(r.insertion)));
        opt(&mut out, Some(r.tda_rad.to_degrees()));
        out.push_str(&format!(",{}", r.class));
        opt(&mut out, r.class_margin);
        opt(&mut out, r.free_min_wall.map(mm));
        opt(&mut out, r.robot_min_wall.map(mm));
        opt(&mut out, Some(mm(r.planned_insertion)));
        opt(&mut out, r.planned_tda_rad.map(f64::to_degrees));
        out.push(',');
        if let Some(c) = r.planned_class {
            out.push_str(&c.to_string());
        }
        opt(&mut out, r.planned_min_wall.map(mm));
        opt(&mut out, Some(mm(r.deviation_max)));
        opt(&mut out, Some(mm(r.deviation_rms)));
        opt(&mut out, Some(mm(r.tip_deviation)));
        out.push('\n');
    }
    out
}

const BLACK: Rgb<u8> = Rgb([0, 0, 0]);
const GREY: Rgb<u8> = Rgb([200, 200, 200]);
const MEASURED_BLUE: Rgb<u8> = Rgb([31, 80, 200]);
const ROBOT_GREEN: Rgb<u8> = Rgb([40, 160, 60]);
const TOUCH_RED: Rgb<u8> = Rgb([214, 39, 40]);

/// `run.png`: along the insertion, the planned clearance (black line through the samples
/// compared with), the measured free part's (blue circles) and the whole robot's (green
/// dots); frames where the robot touches a wall (centerline within `radius`, m) are red,
/// with a red tick at the bottom.
pub fn run_picture(rows: &[RunRow], radius: f64) -> RgbImage {
    let plot = RunPlot::new(rows);
    let mut img = RgbImage::from_pixel(RUN_WIDTH, RUN_HEIGHT, Rgb([255, 255, 255]));
    plot.draw_axes(&mut img);
    let mut planned: Vec<(f64, f64)> = rows
        .iter()
        .filter_map(|r| Some((m_to_mm(r.planned_insertion), m_to_mm(r.planned_min_wall?))))
        .collect();
    planned.sort_by(|a, b| a.0.total_cmp(&b.0));
    for p in planned.windows(2) {
        let (a, b) = (
            (plot.xp(p[0].0), plot.yp(p[0].1)),
            (plot.xp(p[1].0), plot.yp(p[1].1)),
        );
        draw_thick_segment(&mut img, a, b, BLACK, 2.0);
    }
    for r in rows {
        plot.draw_frame(&mut img, r, radius);
    }
    let touching = rows.iter().filter(|r| r.touches(radius)).count();
    let title = format!(
        "minimum wall distance [mm] along the insertion: planned (black), measured free part (blue), whole robot (green); {touching} of {} frames touch (red)",
        rows.len()
    );
    draw_label(&mut img, 10, 6, 14.0, BLACK, &title);
    let (w, h) = (RUN_WIDTH as i32, RUN_HEIGHT as i32);
    draw_label(&mut img, w / 2 - 60, h - 28, 16.0, BLACK, "insertion [mm]");
    img
}

/// [`run_picture`]'s size, px.
const RUN_WIDTH: u32 = 900;
const RUN_HEIGHT: u32 = 520;
/// Its plot's margins, px.
const RUN_LEFT: i32 = 80;
const RUN_RIGHT: i32 = 20;
const RUN_TOP: i32 = 50;
const RUN_BOTTOM: i32 = 60;

/// [`run_picture`]'s plot: insertion (mm) across, wall distance (mm) up, each range
/// rounded out to whole millimetres.
struct RunPlot {
    x_range: (f64, f64),
    y_range: (f64, f64),
}

impl RunPlot {
    /// The plot sized to every frame's insertion and wall distances.
    fn new(rows: &[RunRow]) -> Self {
        let values: Vec<f64> = rows
            .iter()
            .flat_map(|r| [r.free_min_wall, r.robot_min_wall, r.planned_min_wall])
            .flatten()
            .map(m_to_mm)
            .collect();
        let ymax = values.iter().copied().fold(1.0f64, f64::max).ceil();
        let ymin = values.iter().copied().fold(0.0f64, f64::min).floor();
        let xs = || rows.iter().map(|r| m_to_mm(r.insertion));
        let xmin = xs().fold(f64::INFINITY, f64::min).floor();
        let xmax = xs().fold(f64::NEG_INFINITY, f64::max).ceil();
        Self {
            x_range: (xmin, xmax),
            y_range: (ymin, ymax),
        }
    }

    fn x_span(&self) -> f64 {
        (self.x_range.1 - self.x_range.0).max(1.0)
    }

    /// The pixel column of insertion `x` (mm).
    fn xp(&self, x: f64) -> f32 {
        let pw = f64::from(RUN_WIDTH) - f64::from(RUN_LEFT + RUN_RIGHT);
        RUN_LEFT as f32 + (pw * (x - self.x_range.0) / self.x_span()) as f32
    }

    /// The pixel row of wall distance `v` (mm).
    fn yp(&self, v: f64) -> f32 {
        let (ymin, ymax) = self.y_range;
        let ph = f64::from(RUN_HEIGHT) - f64::from(RUN_TOP + RUN_BOTTOM);
        RUN_TOP as f32 + (ph * (1.0 - (v - ymin) / (ymax - ymin))) as f32
    }

    /// Grid, tick labels and the axes.
    fn draw_axes(&self, img: &mut RgbImage) {
        let ((xmin, xmax), (ymin, ymax)) = (self.x_range, self.y_range);
        let (left, right) = (RUN_LEFT as f32, (RUN_WIDTH as i32 - RUN_RIGHT) as f32);
        let axis_bottom = RUN_HEIGHT as i32 - RUN_BOTTOM;
        let tick = if ymax - ymin > 6.0 { 2.0 } else { 0.5 };
        let mut v = ymin;
        while v <= ymax + 1e-9 {
            let y = self.yp(v);
            draw_line_segment_mut(img, (left, y), (right, y), GREY);
            draw_label(img, 20, y as i32 - 9, 16.0, BLACK, &format!("{v:.1}"));
            v += tick;
        }
        let xtick = [1.0, 2.0, 5.0, 10.0, 20.0, 50.0]
            .into_iter()
            .find(|t| self.x_span() / t <= 10.0)
            .unwrap_or(100.0);
        let mut x = (xmin / xtick).ceil() * xtick;
        while x <= xmax + 1e-9 {
            let label = format!("{x:.0}");
            draw_label(
                img,
                self.xp(x) as i32 - 8,
                axis_bottom + 6,
                16.0,
                BLACK,
                &label,
            );
            x += xtick;
        }
        draw_line_segment_mut(
            img,
            (left, RUN_TOP as f32),
            (left, axis_bottom as f32),
            BLACK,
        );
        let y0 = self.yp(0.0);
        draw_line_segment_mut(img, (left, y0), (right, y0), BLACK);
    }

    /// One frame: the whole robot's minimum (dot) and the free part's (ring), red with a
    /// tick on the axis where the robot touches.
    fn draw_frame(&self, img: &mut RgbImage, r: &RunRow, radius: f64) {
        let x = self.xp(m_to_mm(r.insertion)) as i32;
        let touch = r.touches(radius);
        if let Some(d) = r.robot_min_wall {
            let c = if touch { TOUCH_RED } else { ROBOT_GREEN };
            draw_filled_circle_mut(img, (x, self.yp(m_to_mm(d)) as i32), 2, c);
        }
        if let Some(d) = r.free_min_wall {
            let c = if touch { TOUCH_RED } else { MEASURED_BLUE };
            draw_hollow_circle_mut(img, (x, self.yp(m_to_mm(d)) as i32), 4, c);
        }
        if touch {
            let yb = (RUN_HEIGHT as i32 - RUN_BOTTOM) as f32;
            draw_thick_segment(img, (x as f32, yb - 8.0), (x as f32, yb), TOUCH_RED, 3.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, text: &str) -> PathBuf {
        let p = dir.join("frames.csv");
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn frames_are_read_relative_to_the_list() {
        let d = tempfile::tempdir().unwrap();
        let p = write(
            d.path(),
            "frame,step,insertion_mm\nf/a.png, 3, 61.5\n\nb.jpg,4,70\n",
        );
        let f = read_run_frames(&p).unwrap();
        assert_eq!(f.len(), 2);
        assert_eq!(f[0].frame, d.path().join("f/a.png"));
        assert_eq!((f[0].step, f[0].line), (3, 2));
        assert!((f[0].insertion - 61.5e-3).abs() < 1e-15);
        assert_eq!((f[1].name.as_str(), f[1].line), ("b.jpg", 4));
    }

    #[test]
    fn a_bad_list_names_the_line_and_the_fix() {
        let d = tempfile::tempdir().unwrap();
        let cases = [
            ("frame,insertion_mm\n", "line 1", "frame,step,insertion_mm"),
            (
                "frame,step,insertion_mm\na.png,x,3\n",
                "line 2",
                "step \"x\"",
            ),
            (
                "frame,step,insertion_mm\na.png,1,3\nb.png,1,nan\n",
                "line 3",
                "insertion_mm",
            ),
            ("frame,step,insertion_mm\na.png,1\n", "line 2", "three"),
            (
                "frame,step,insertion_mm\n",
                "no frames",
                "frame,step,insertion_mm",
            ),
        ];
        for (text, at, fix) in cases {
            let e = read_run_frames(&write(d.path(), text))
                .unwrap_err()
                .to_string();
            assert!(e.contains(at) && e.contains(fix), "{text:?}: {e}");
        }
    }
}

//! Magnets only where a rig can hold them (SPEC §3, rig.json `wall_thickness_mm`,
//! `phantom_top_mm`), checked from plan.json alone against the phantom's mask at its own
//! pixels: every magnet footprint below the phantom's top, at every step and along every
//! leg of every move, keeps at least the wall thickness from every lumen pixel.
//!
//! Nothing here shares code with the planner's constraint (`plan::keep_out`, which walks
//! the footprint's edges over the walls' signed distance): the footprints are rebuilt from
//! the file's magnets, the moves' paths from the file's legs (SPEC §6: one source at a time
//! in `order`, straight lines, or up-across-down by `lift_mm`), and each footprint's
//! distance is measured to lumen pixel centres by brute force.

use std::path::{Path, PathBuf};
use std::process::Command;

use magplan::phantom::synthetic::{Piece, SyntheticPhantom, Tube};
use magplan::phantom::{Phantom, PhantomOverrides};
use magplan::rig::Rig;
use serde_json::Value;

/// A magnet's footprint in the plane, mm: centre, unit axis, half length, half width.
#[derive(Clone, Copy, Debug)]
struct Footprint {
    center: [f64; 2],
    axis: [f64; 2],
    half_length: f64,
    half_width: f64,
    lowest_z: f64,
}

impl Footprint {
    fn of(magnet: &Value) -> Footprint {
        let c = &magnet["center_mm"];
        let d = &magnet["direction"];
        let (dx, dy) = (d[0].as_f64().unwrap(), d[1].as_f64().unwrap());
        let n = dx.hypot(dy);
        let diameter = magnet["diameter_mm"].as_f64().unwrap();
        Footprint {
            center: [c[0].as_f64().unwrap(), c[1].as_f64().unwrap()],
            axis: [dx / n, dy / n],
            half_length: 0.5 * magnet["length_mm"].as_f64().unwrap(),
            half_width: 0.5 * diameter,
            lowest_z: c[2].as_f64().unwrap() - 0.5 * diameter,
        }
    }

    /// Distance from a point (mm) to the rectangle, 0 inside it.
    fn distance(&self, p: [f64; 2]) -> f64 {
        let (x, y) = (p[0] - self.center[0], p[1] - self.center[1]);
        let u = (x * self.axis[0] + y * self.axis[1]).abs() - self.half_length;
        let v = (-x * self.axis[1] + y * self.axis[0]).abs() - self.half_width;
        u.max(0.0).hypot(v.max(0.0))
    }

    fn angle(&self) -> f64 {
        self.axis[1].atan2(self.axis[0])
    }

    /// The footprint a fraction `f` of the way to `to`: centre linear, the turn the shorter
    /// way round.
    fn toward(&self, to: &Footprint, f: f64) -> Footprint {
        let turn = (to.angle() - self.angle() + std::f64::consts::PI)
            .rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        let a = self.angle() + f * turn;
        Footprint {
            center: [
                self.center[0] + f * (to.center[0] - self.center[0]),
                self.center[1] + f * (to.center[1] - self.center[1]),
            ],
            axis: [a.cos(), a.sin()],
            lowest_z: self.lowest_z + f * (to.lowest_z - self.lowest_z),
            ..*self
        }
    }

    /// The footprints along the straight path to `to`, no point moving more than `step`
    /// (mm) between them.
    fn path_to(&self, to: &Footprint, step: f64) -> Vec<Footprint> {
        let turn = (to.angle() - self.angle()).abs().min(std::f64::consts::TAU);
        let travel = (to.center[0] - self.center[0]).hypot(to.center[1] - self.center[1])
            + turn * self.half_length.hypot(self.half_width);
        let n = (travel / step).ceil().max(1.0) as usize;
        (0..=n)
            .map(|i| self.toward(to, i as f64 / n as f64))
            .collect()
    }
}

/// The phantom's lumen at its own pixels: the centres (mm) of pixels the mask holds.
struct Mask {
    inside: Vec<bool>,
    width: usize,
    height: usize,
    mm_per_px: f64,
}

impl Mask {
    fn of(phantom: &Phantom) -> Mask {
        let (w, h) = phantom.size_px();
        let (width, height) = (w as usize, h as usize);
        let mm_per_px = phantom.mm_per_px();
        let mut inside = vec![false; width * height];
        for j in 0..height {
            for i in 0..width {
                let [x, y] = Self::centre(width, height, mm_per_px, i, j);
                inside[j * width + i] =
                    phantom.in_lumen(&nalgebra::Point2::new(x * 1e-3, y * 1e-3));
            }
        }
        Mask {
            inside,
            width,
            height,
            mm_per_px,
        }
    }

    /// Pixel (i, j)'s centre in the phantom frame, mm (SPEC §2: origin at the image's
    /// centre, x right, y up).
    fn centre(width: usize, height: usize, mm_per_px: f64, i: usize, j: usize) -> [f64; 2] {
        [
            (i as f64 + 0.5 - width as f64 / 2.0) * mm_per_px,
            (height as f64 / 2.0 - j as f64 - 0.5) * mm_per_px,
        ]
    }

    /// The smallest distance from the footprint to a lumen pixel centre within `reach`
    /// (mm) of it; `reach` when there is none.
    fn clearance(&self, f: &Footprint, reach: f64) -> f64 {
        let r = f.half_length.hypot(f.half_width) + reach;
        let s = self.mm_per_px;
        let (w, h) = (self.width as f64, self.height as f64);
        let col = |x: f64| ((x / s + w / 2.0 - 0.5).floor().clamp(0.0, w - 1.0)) as usize;
        let row = |y: f64| ((h / 2.0 - y / s - 0.5).floor().clamp(0.0, h - 1.0)) as usize;
        let (i0, i1) = (col(f.center[0] - r), col(f.center[0] + r) + 1);
        let (j0, j1) = (row(f.center[1] + r), row(f.center[1] - r) + 1);
        let mut best = reach;
        for j in j0..j1.min(self.height) {
            for i in i0..i1.min(self.width) {
                if self.inside[j * self.width + i] {
                    let p = Self::centre(self.width, self.height, s, i, j);
                    best = best.min(f.distance(p));
                }
            }
        }
        best
    }
}

/// Every footprint a plan puts below the phantom's top, where it is: each step's
/// placements and every point of every move's legs.
fn footprints(plan: &Value, step_mm: f64) -> Vec<(String, Footprint)> {
    let magnets = |v: &Value| -> Vec<(String, Footprint)> {
        v["magnets"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| (m["arm"].as_str().unwrap().to_string(), Footprint::of(m)))
            .collect()
    };
    let mut out = Vec::new();
    let moves = |from: Vec<(String, Footprint)>, t: &Value, out: &mut Vec<(String, Footprint)>| {
        let mut at = from;
        for leg in t["legs"].as_array().unwrap() {
            let end = magnets(leg);
            let lift = leg["lift_mm"].as_f64().unwrap_or(0.0);
            for (arm, a) in &at {
                // A magnet in only one of the two goes straight up or down over its
                // place: its footprint is that place's, checked there.
                let Some((_, b)) = end.iter().find(|(e, _)| e == arm) else {
                    continue;
                };
                let mut path = a.path_to(b, step_mm);
                for p in &mut path {
                    p.lowest_z += lift; // across at the lifted height (up and down over the ends)
                }
                out.extend(path.into_iter().map(|p| (format!("{arm} moving"), p)));
            }
            at = end;
        }
    };
    let steps = plan["steps"].as_array().unwrap();
    for (k, step) in steps.iter().enumerate() {
        let here = magnets(step);
        out.extend(
            here.iter()
                .map(|(a, f)| (format!("{a} at step {}", k + 1), *f)),
        );
        if let Some(t) = step.get("transition").filter(|v| !v.is_null()) {
            moves(here, t, &mut out);
        }
    }
    out
}

/// Plans `image` with `args` through the binary and returns plan.json. The keep-out rule
/// is enforced alike under both objectives (search, refinement, final pass and moves);
/// these plans are nominal, at about half the robust objective's time in a debug build.
fn plan(image: &Path, args: &[&str], out: &Path) -> Value {
    let o = Command::new(env!("CARGO_BIN_EXE_magplan"))
        .arg("plan")
        .arg(image)
        .args(["--objective", "nominal"])
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{}: {err}", image.display());
    serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap()
}

/// The footprints of a plan that break the rule at the mask's pixels: (where, clearance mm).
fn violations(phantom: &Phantom, plan: &Value, rig: &Rig) -> Vec<(String, f64)> {
    let mask = Mask::of(phantom);
    // Half a pixel (where the mask's centres sit against its 0.5 level) and the footprint
    // sampling along moves.
    let step_mm = 0.05;
    let tolerance = 0.5 * phantom.mm_per_px() * std::f64::consts::SQRT_2 + step_mm;
    let thickness = rig.wall_thickness_mm;
    footprints(plan, step_mm)
        .into_iter()
        .filter(|(_, f)| f.lowest_z < rig.phantom_top_mm)
        .map(|(w, f)| (w, mask.clearance(&f, thickness + 1.0)))
        .filter(|(_, c)| *c < thickness - tolerance)
        .collect()
}

fn shipped() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("phantoms");
    let mut all: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("png" | "jpg")))
        .collect();
    all.sort();
    all
}

/// Every shipped phantom, planned by every strategy that places magnets (one strategy per
/// phantom, in turn, to keep the test's time), keeps every footprint out of the lumen and
/// its wall, at the steps and along the moves.
#[test]
fn no_magnet_in_or_against_the_vessel_on_any_shipped_phantom() {
    let rig = Rig::default();
    let strategies = ["hybrid", "pm2", "pm1"];
    let dir = tempfile::tempdir().unwrap();
    let images = shipped();
    assert!(images.len() >= 4, "{images:?}");
    for (k, image) in images.iter().enumerate() {
        let strategy = strategies[k % strategies.len()];
        let out = dir.path().join(format!("{k}"));
        let file = plan(image, &["--strategy", strategy, "--max-steps", "5"], &out);
        let phantom = Phantom::load(image, &PhantomOverrides::default()).unwrap();
        let bad = violations(&phantom, &file, &rig);
        assert!(bad.is_empty(), "{} {strategy}: {bad:?}", image.display());
    }
}

/// A hairpin: two 6 mm channels 12 mm apart on their centrelines, joined by a U-turn, so
/// that the 6 mm septum between them is where a magnet would best pull the robot round,
/// and no magnet (3.5 mm wide) fits there with 1.5 mm of wall on both sides.
fn hairpin(dir: &Path) -> PathBuf {
    let tube = Tube::from_pieces(
        [-50.0, -6.0],
        0.0,
        &[
            Piece::Straight(60.0),
            Piece::Arc {
                radius_mm: 6.0,
                turn_deg: 180.0,
            },
            Piece::Straight(60.0),
        ],
        3.0,
    );
    let image = SyntheticPhantom {
        width_px: 1000,
        height_px: 600,
        mm_per_px: 0.1,
        tubes: vec![tube],
        lumen_bright: true,
    }
    .render();
    let path = dir.join("hairpin.png");
    image.save(&path).unwrap();
    std::fs::write(
        dir.join("hairpin.json"),
        r#"{"mm_per_px": 0.1, "entry_mm": [-49.0, -6.0], "target_mm": [-20.0, 6.0]}"#,
    )
    .unwrap();
    path
}

/// Where the good magnet positions lie in the keep-out band, the rule holds them out: the
/// same hairpin planned with no wall (`wall_thickness_mm` 0) puts a magnet within the
/// band, and with the default wall none is.
#[test]
fn a_lumen_that_loops_back_keeps_its_magnets_out_of_the_septum() {
    let dir = tempfile::tempdir().unwrap();
    let image = hairpin(dir.path());
    let phantom = Phantom::load(&image, &PhantomOverrides::default()).unwrap();
    let rig = Rig::default();
    let args = ["--strategy", "pm2", "--max-steps", "6"];
    let file = plan(&image, &args, &dir.path().join("default"));
    let bad = violations(&phantom, &file, &rig);
    assert!(bad.is_empty(), "{bad:?}");

    let thin = Rig {
        wall_thickness_mm: 0.0,
        ..rig.clone()
    };
    let thin_path = dir.path().join("thin_rig.json");
    std::fs::write(&thin_path, serde_json::to_string(&thin).unwrap()).unwrap();
    let mut thin_args = args.to_vec();
    thin_args.extend(["--rig", thin_path.to_str().unwrap()]);
    let file = plan(&image, &thin_args, &dir.path().join("thin"));
    let in_band = violations(&phantom, &file, &rig);
    assert!(
        !in_band.is_empty(),
        "with no wall the plan keeps out of the band anyway: the test shows nothing"
    );
}

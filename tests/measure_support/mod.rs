//! Synthetic camera frames of a known robot in a known lumen, rendered independently of
//! `magplan::measure`: analytic vessel walls, the robot as an anti-aliased 0.6 mm capsule
//! around a curve integrated from its curvature profile, multiplicative uneven light,
//! Gaussian blur and Gaussian noise.
#![allow(dead_code)]

use image::{GrayImage, ImageBuffer, Luma};
use magplan::phantom::synthetic::{Tube as SynthTube, shipped};
use magplan::phantom::{Phantom, PhantomOverrides};
use nalgebra::Point2;

pub const MM: f64 = 1e-3;
/// Free length of the test robots, m.
pub const FREE: f64 = 25.0 * MM;

/// A piece of a vessel's centerline.
#[derive(Clone, Copy, Debug)]
pub enum Piece {
    /// Segment from a to b (m).
    Line(Point2<f64>, Point2<f64>),
}

/// A lumen of constant half-width around straight pieces (walls are offset lines).
#[derive(Clone, Debug)]
pub struct Tube {
    pub pieces: Vec<Piece>,
    pub half_width: f64,
}

fn seg_dist(p: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>) -> f64 {
    let d = b - a;
    let t = ((p - a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
    (p - (a + d * t)).norm()
}

impl Tube {
    /// Exact signed distance to the walls (positive inside).
    pub fn wall_distance(&self, p: &Point2<f64>) -> f64 {
        let d = self
            .pieces
            .iter()
            .map(|Piece::Line(a, b)| seg_dist(p, a, b))
            .fold(f64::INFINITY, f64::min);
        self.half_width - d
    }
}

/// A curve integrated from a heading and a curvature profile κ(s) (1/m), fine steps.
pub fn integrate(
    start: Point2<f64>,
    heading: f64,
    length: f64,
    kappa: impl Fn(f64) -> f64,
) -> Vec<Point2<f64>> {
    let n = (length / (0.005 * MM)).ceil() as usize;
    let h = length / n as f64;
    let mut pts = vec![start];
    let mut theta = heading;
    let mut p = start;
    for i in 0..n {
        // Midpoint rule for θ, exact-enough position step.
        let s = (i as f64 + 0.5) * h;
        let th_mid = theta + 0.5 * h * kappa(s);
        p += nalgebra::Vector2::new(th_mid.cos(), th_mid.sin()) * h;
        theta += h * kappa(s);
        pts.push(p);
    }
    pts
}

/// The polyline's point at arc length `s`.
pub fn point_at(line: &[Point2<f64>], s: f64) -> Point2<f64> {
    let mut acc = 0.0;
    for w in line.windows(2) {
        let h = (w[1] - w[0]).norm();
        if acc + h >= s {
            return w[0] + (w[1] - w[0]) * ((s - acc) / h);
        }
        acc += h;
    }
    *line.last().unwrap()
}

pub fn length(line: &[Point2<f64>]) -> f64 {
    line.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

/// Distance from `p` to a polyline.
pub fn dist_to(line: &[Point2<f64>], p: &Point2<f64>) -> f64 {
    line.windows(2)
        .map(|w| seg_dist(p, &w[0], &w[1]))
        .fold(f64::INFINITY, f64::min)
}

/// TDA by its definition (SPEC §4): chord from half the free length to the tip, in the
/// base frame; rad in (−π, π].
pub fn tda(free: &[Point2<f64>], base_heading: f64) -> f64 {
    let mid = point_at(free, 0.5 * length(free));
    let c = free.last().unwrap() - mid;
    let a = c.y.atan2(c.x) - base_heading;
    let w = a.sin().atan2(a.cos());
    if w == -std::f64::consts::PI {
        std::f64::consts::PI
    } else {
        w
    }
}

/// How the camera sees the scene.
#[derive(Clone, Copy, Debug)]
pub struct Look {
    pub lumen: f64,
    pub wall: f64,
    pub robot: f64,
    /// Relative light drop from one corner to the other (0 = even).
    pub light_drop: f64,
    pub blur_px: f32,
    pub noise: f64,
    pub seed: u64,
}

impl Default for Look {
    fn default() -> Self {
        Look {
            lumen: 215.0,
            wall: 70.0,
            robot: 30.0,
            light_drop: 0.4,
            blur_px: 1.2,
            noise: 3.0,
            seed: 7,
        }
    }
}

/// A scene on a pixel grid (SPEC §2 mapping, written out here on purpose).
pub struct Scene {
    pub width: u32,
    pub height: u32,
    pub mm_per_px: f64,
    pub tube: Tube,
    /// The robot's centerline from outside the image to the tip (m).
    pub robot: Vec<Point2<f64>>,
    pub radius: f64,
}

impl Scene {
    pub fn to_m(&self, col: f64, row: f64) -> Point2<f64> {
        let s = self.mm_per_px * MM;
        Point2::new(
            (col + 0.5 - 0.5 * self.width as f64) * s,
            (0.5 * self.height as f64 - row - 0.5) * s,
        )
    }

    /// Distance (m) from each pixel centre to the robot's centerline, within a band.
    fn robot_distance(&self) -> Vec<f64> {
        let (w, h) = (self.width as usize, self.height as usize);
        let s = self.mm_per_px * MM;
        let band = self.radius + 2.0 * s;
        let mut d = vec![f64::INFINITY; w * h];
        for seg in self.robot.windows(2) {
            let lo = seg[0].coords.inf(&seg[1].coords).add_scalar(-band);
            let hi = seg[0].coords.sup(&seg[1].coords).add_scalar(band);
            let to_px =
                |x: f64, y: f64| (x / s + 0.5 * w as f64 - 0.5, 0.5 * h as f64 - 0.5 - y / s);
            let (c0, r1) = to_px(lo.x, lo.y);
            let (c1, r0) = to_px(hi.x, hi.y);
            for r in
                (r0.floor().max(0.0) as usize)..=(r1.ceil().min(h as f64 - 1.0).max(0.0) as usize)
            {
                for c in (c0.floor().max(0.0) as usize)
                    ..=(c1.ceil().min(w as f64 - 1.0).max(0.0) as usize)
                {
                    let p = self.to_m(c as f64, r as f64);
                    let v = seg_dist(&p, &seg[0], &seg[1]);
                    let i = r * w + c;
                    if v < d[i] {
                        d[i] = v;
                    }
                }
            }
        }
        d
    }

    /// Renders the frame; `with_robot = false` gives the phantom image of the same view.
    pub fn render(&self, look: &Look, with_robot: bool) -> GrayImage {
        let s = self.mm_per_px * MM;
        self.render_with(look, with_robot, |c, r| {
            cover(self.tube.wall_distance(&self.to_m(c as f64, r as f64)), s)
        })
    }

    /// Renders the robot over a phantom mask image (lumen = 255) of the scene's size,
    /// photographed with `look`; the scene's tube is not used.
    pub fn render_over(&self, mask: &GrayImage, look: &Look, with_robot: bool) -> GrayImage {
        self.render_with(look, with_robot, |c, r| {
            f64::from(mask.get_pixel(c, r)[0]) / 255.0
        })
    }

    fn render_with(
        &self,
        look: &Look,
        with_robot: bool,
        lumen: impl Fn(u32, u32) -> f64,
    ) -> GrayImage {
        let (w, h) = (self.width as usize, self.height as usize);
        let s = self.mm_per_px * MM;
        let robot = if with_robot {
            self.robot_distance()
        } else {
            vec![f64::INFINITY; w * h]
        };
        let img = ImageBuffer::<Luma<f32>, Vec<f32>>::from_fn(self.width, self.height, |c, r| {
            let base = look.wall + (look.lumen - look.wall) * lumen(c, r);
            let body = cover(self.radius - robot[r as usize * w + c as usize], s);
            let v = base + (look.robot - base) * body;
            let u = (c as f64 / w as f64 + r as f64 / h as f64) * 0.5;
            let light = 1.0 - look.light_drop * u * u;
            Luma([(v * light) as f32])
        });
        let img = if look.blur_px > 0.0 {
            imageproc::filter::gaussian_blur_f32(&img, look.blur_px)
        } else {
            img
        };
        // Gaussian noise from the library's SplitMix64.
        let mut rng = magplan::phantom::synthetic::SplitMix(look.seed ^ u64::from(with_robot));
        GrayImage::from_fn(self.width, self.height, |c, r| {
            let v = f64::from(img.get_pixel(c, r)[0]) + look.noise * rng.gaussian();
            Luma([v.round().clamp(0.0, 255.0) as u8])
        })
    }
}

/// Anti-aliasing: the coverage of a pixel of side `px` by a straight edge at signed
/// distance `d` from its centre is ≈ clamp(0.5 + d/px).
fn cover(d: f64, px: f64) -> f64 {
    (0.5 + d / px).clamp(0.0, 1.0)
}

/// The robot of a known shape in the shipped serpentine phantom: it lies on the lumen's
/// centerline up to a base 5 mm before the first bend, and its 25 mm free part bends 20 %
/// more than the lumen (class L C L), drifting toward the outer wall.
pub struct SerpentineCase {
    pub scene: Scene,
    /// The shipped image (lumen = 255).
    pub mask: GrayImage,
    /// The shipped image loaded as a phantom.
    pub phantom: Phantom,
    pub base: Point2<f64>,
    pub heading: f64,
    pub free: Vec<Point2<f64>>,
    /// The analytic serpentine the image was rendered from.
    pub tube: SynthTube,
}

pub fn serpentine_case() -> SerpentineCase {
    serpentine_case_at(None, 1.2)
}

/// The robot in the shipped serpentine with its base at arc length `s_base` along the
/// lumen (default: 5 mm before the first bend) and a free part bending `overshoot` times
/// as much as the lumen there; the body behind the base lies on the lumen's centerline
/// back to the image's edge.
pub fn serpentine_case_at(s_base: Option<f64>, overshoot: f64) -> SerpentineCase {
    let tube = shipped::serpentine_tube(3.0);
    let lumen: Vec<Point2<f64>> = tube
        .centerline_mm
        .iter()
        .map(|p| Point2::new(p[0] * MM, p[1] * MM))
        .collect();
    // Curvature of the lumen along its arc length, from heading changes over ±0.5 mm.
    let heading_at = |s: f64| {
        let d = point_at(&lumen, s + 0.01 * MM) - point_at(&lumen, (s - 0.01 * MM).max(0.0));
        d.y.atan2(d.x)
    };
    let kappa_lumen = |s: f64| {
        let a = heading_at(s + 0.5 * MM) - heading_at(s - 0.5 * MM);
        a.sin().atan2(a.cos()) / (1.0 * MM)
    };
    let s_bend = || {
        (0..)
            .map(|i| 2.0 * MM + i as f64 * 0.1 * MM)
            .find(|&s| kappa_lumen(s).abs() > 10.0)
            .unwrap()
    };
    let s_base = s_base.unwrap_or_else(|| s_bend() - 5.0 * MM);
    let base = point_at(&lumen, s_base);
    let heading = heading_at(s_base);
    let free = integrate(base, heading, FREE, |s| overshoot * kappa_lumen(s_base + s));
    // The robot lies on the lumen's centerline up to the base (clamped by the introducer).
    let mut s_acc = 0.0;
    let mut robot = vec![lumen[0]];
    for w in lumen.windows(2) {
        s_acc += (w[1] - w[0]).norm();
        if s_acc >= s_base {
            break;
        }
        robot.push(w[1]);
    }
    robot.extend_from_slice(&free);

    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("phantoms");
    let mask = image::open(dir.join("serpentine.png"))
        .unwrap()
        .into_luma8();
    let phantom = Phantom::load(&dir.join("serpentine.png"), &PhantomOverrides::default()).unwrap();
    SerpentineCase {
        scene: Scene {
            width: mask.width(),
            height: mask.height(),
            mm_per_px: phantom.mm_per_px(),
            tube: Tube {
                pieces: vec![],
                half_width: 0.0,
            },
            robot,
            radius: 0.3 * MM,
        },
        mask,
        phantom,
        base,
        heading,
        free,
        tube,
    }
}

/// What a camera `width` × `height` sees of `img` through the projective map `m` (image
/// pixel → camera pixel, continuous coordinates), bilinear, edges clamped.
pub fn photograph(
    img: &GrayImage,
    m: &nalgebra::Matrix3<f64>,
    width: u32,
    height: u32,
) -> GrayImage {
    let inv = m.try_inverse().unwrap();
    let (w, h) = (f64::from(img.width()), f64::from(img.height()));
    let bilinear = |u: f64, v: f64| {
        let (c0, r0) = (u.floor().clamp(0.0, w - 2.0), v.floor().clamp(0.0, h - 2.0));
        let (fu, fv) = ((u - c0).clamp(0.0, 1.0), (v - r0).clamp(0.0, 1.0));
        let g = |dc: f64, dr: f64| f64::from(img.get_pixel((c0 + dc) as u32, (r0 + dr) as u32)[0]);
        (g(0.0, 0.0) * (1.0 - fu) + g(1.0, 0.0) * fu) * (1.0 - fv)
            + (g(0.0, 1.0) * (1.0 - fu) + g(1.0, 1.0) * fu) * fv
    };
    GrayImage::from_fn(width, height, |cc, rr| {
        let v = inv * nalgebra::Vector3::new(f64::from(cc), f64::from(rr), 1.0);
        Luma([bilinear(v.x / v.z, v.y / v.z).round() as u8])
    })
}

/// A slight rotation, scale, shift and tilt: phantom-image pixel → camera pixel.
pub fn camera_tilt() -> nalgebra::Matrix3<f64> {
    let (a, k) = (0.05f64, 1.08);
    nalgebra::Matrix3::new(
        k * a.cos(),
        -k * a.sin(),
        25.0,
        k * a.sin(),
        k * a.cos(),
        8.0,
        4e-5,
        -3e-5,
        1.0,
    )
}

/// `frame` photographed through [`camera_tilt`] by a 500 × 320 camera and registered back
/// onto its own grid by its four corners (every pixel lands inside the photograph).
pub fn through_tilted_camera(frame: &GrayImage) -> GrayImage {
    let m = camera_tilt();
    let camera = photograph(frame, &m, 500, 320);
    let (w, h) = (
        f64::from(frame.width()) - 1.0,
        f64::from(frame.height()) - 1.0,
    );
    let corners = [[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]];
    let marked = corners.map(|p| {
        let v = m * nalgebra::Vector3::new(p[0], p[1], 1.0);
        [v.x / v.z, v.y / v.z]
    });
    let (registered, outside) = magplan::measure::Homography::from_points(&corners, &marked)
        .unwrap()
        .warp(&camera, frame.width(), frame.height());
    assert_eq!(outside, 0, "the tilted camera sees the whole frame");
    registered
}

//! Phantom images: loading, lumen segmentation, centerline, half-width and walls.
//!
//! [`Phantom::load`] reads a PNG or JPEG and its optional sidecar (SPEC §3) and runs the
//! whole pipeline once:
//!
//! 1. segmentation: local (Otsu-per-block) threshold against uneven lighting, Gaussian
//!    smoothing, the component holding the entry, small holes filled ([`segment`]);
//! 2. walls: the sub-pixel 0.5 level by marching squares; openings on the image border
//!    are not walls, because the lumen is continued straight on beyond the border;
//! 3. skeleton: Guo-Hall thinning, spur pruning relative to the local radius, the path
//!    from entry to target along it;
//! 4. centerline: each point moved along its normal onto the medial ridge (largest exact
//!    distance to the walls), smoothed and resampled; half-width = distance to the walls.
//!
//! Everything the planner asks afterwards ([`Phantom::centerline`],
//! [`Phantom::wall_distance`]) is precomputed. All geometry is in the phantom frame,
//! metres (SPEC §2).

//!
//! The files follow the stages: `spec` and `sidecar` (what is known besides the pixels),
//! `image_file` (decoding), `pipeline` (the stages in order), `lumen` (the component
//! chosen), `openings` (on the border), `route` (along the skeleton), and the lumen
//! `mask` helpers.

pub mod builtin;
mod centerline;
mod distance;
mod error;
mod image_file;
mod lumen;
mod mask;
mod openings;
mod overlay;
mod pipeline;
mod raster;
mod route;
pub mod s_bend;
pub mod segment;
mod sidecar;
mod skeleton;
mod spec;
pub mod synthetic;
mod walls;

use std::path::Path;

use image::GrayImage;
use nalgebra::Point2;
use parry2d_f64::math::Vector as PVec;
use parry2d_f64::query::PointQuery;
use parry2d_f64::shape::Polyline;

pub use centerline::{Centerline, RefineSettings};
pub use error::PhantomError;
pub use segment::SegmentationSettings;
pub use spec::{PhantomOverrides, PhantomSpec, Sourced};

use distance::NearestWall;
use image_file::{decode_image, read_image};
use raster::{Frame, Grid};
use sidecar::{parse_sidecar, read_sidecar};
use spec::spec_of;
use walls::WallSegments;

/// Settings of the whole pipeline.
#[derive(Debug, Clone, PartialEq)]
pub struct PhantomSettings {
    /// Largest accepted image side, pixels (decoding limit).
    pub max_side_px: u32,
    /// Largest decoder allocation, bytes.
    pub max_alloc_bytes: u64,
    /// Segmentation.
    pub segmentation: SegmentationSettings,
    /// A spur is pruned when its length plus its end radius is at most this many times
    /// the radius at its junction.
    pub spur_factor: f64,
    /// Centerline refinement.
    pub refine: RefineSettings,
    /// Spacing of the output centerline, mm (SPEC §7: at most 0.5).
    pub spacing_mm: f64,
    /// The fast wall distance covers the lumen and this many pixels around it; farther
    /// out, [`Phantom::wall_distance`] falls back to the exact query. `None` (the
    /// default): the whole working raster, so that the magnets' keep-out
    /// ([`crate::plan::keep_out`]), which asks about points millimetres to centimetres
    /// outside the lumen for every condition the planner looks at, is as fast as the
    /// robot's own clearance (beyond the raster the exact query still answers).
    pub exact_band_px: Option<usize>,
}

impl Default for PhantomSettings {
    fn default() -> Self {
        PhantomSettings {
            max_side_px: 16_384,
            max_alloc_bytes: 1 << 30,
            segmentation: SegmentationSettings::default(),
            spur_factor: 2.0,
            refine: RefineSettings::default(),
            spacing_mm: 0.25,
            exact_band_px: None,
        }
    }
}

/// The pruned skeleton of the lumen (phantom frame, m).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SkeletonSummary {
    /// Every skeleton pixel centre.
    pub points: Vec<Point2<f64>>,
    /// Skeleton pixels inside the image with a single neighbour.
    pub free_ends: Vec<Point2<f64>>,
    /// Skeleton pixels inside the image with three or more neighbours.
    pub junctions: Vec<Point2<f64>>,
}

/// A phantom ready for planning: centerline, walls and a fast wall-distance query.
pub struct Phantom {
    name: String,
    frame: Frame,
    gray: GrayImage,
    lumen_bright: bool,
    centerline: Centerline,
    /// Wall polylines clipped to the image (openings excluded), m.
    walls: Vec<Polyline>,
    /// All wall segments including their continuation beyond the openings, m.
    exact: Polyline,
    segs: WallSegments,
    nearest: NearestWall,
    field: Grid<f32>,
    /// Lumen mask of the working raster (1 = lumen).
    mask: Grid<u8>,
    /// Skeleton pixels after pruning, working pixel coordinates.
    skeleton: Vec<[usize; 2]>,
    /// The coarse skeleton path, working pixel coordinates.
    path_px: Vec<[f64; 2]>,
}

impl std::fmt::Debug for Phantom {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Phantom")
            .field("name", &self.name)
            .field("size_px", &self.size_px())
            .field("mm_per_px", &self.frame.mm_per_px)
            .field("centerline_length_m", &self.centerline.length())
            .finish_non_exhaustive()
    }
}

impl Phantom {
    /// Loads `path` (PNG or JPEG), its sidecar if present, applies `overrides` and
    /// extracts the centerline and walls with default settings.
    pub fn load(path: &Path, overrides: &PhantomOverrides) -> Result<Phantom, PhantomError> {
        Self::load_with(path, overrides, &PhantomSettings::default())
    }

    /// [`Phantom::load`] with explicit settings.
    pub fn load_with(
        path: &Path,
        overrides: &PhantomOverrides,
        settings: &PhantomSettings,
    ) -> Result<Phantom, PhantomError> {
        let gray = read_image(path, settings)?;
        let sidecar = read_sidecar(path)?;
        let spec = spec_of(&path.display().to_string(), sidecar, overrides);
        Self::from_image(gray, &spec, settings)
    }

    /// [`Phantom::load_with`] from an image and its sidecar held in memory (as the
    /// built-in default phantom is, [`builtin`]); `name` names both in errors, as a path
    /// would (its sidecar as `name` with the extension `.json`).
    pub fn from_bytes(
        name: &str,
        image: &[u8],
        sidecar: Option<&str>,
        overrides: &PhantomOverrides,
        settings: &PhantomSettings,
    ) -> Result<Phantom, PhantomError> {
        let path = Path::new(name);
        let gray = decode_image(image, path, settings)?;
        let sidecar_path = path.with_extension("json");
        let sidecar = match sidecar {
            Some(text) => Some((sidecar_path.clone(), parse_sidecar(text, &sidecar_path)?)),
            None => None,
        };
        let spec = spec_of(name, sidecar, overrides);
        Self::from_image(gray, &spec, settings)
    }

    /// The image's name (its path when loaded from a file).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The centerline from entry to target.
    pub fn centerline(&self) -> &Centerline {
        &self.centerline
    }

    /// The wall polylines inside the image (phantom frame, m); border openings are not walls.
    pub fn walls(&self) -> &[Polyline] {
        &self.walls
    }

    /// Entry, snapped to the centerline (phantom frame, m).
    pub fn entry(&self) -> Point2<f64> {
        self.centerline.points()[0]
    }

    /// Target, snapped to the centerline (phantom frame, m).
    pub fn target(&self) -> Point2<f64> {
        *self.centerline.points().last().unwrap()
    }

    /// Scale, mm per pixel.
    pub fn mm_per_px(&self) -> f64 {
        self.frame.mm_per_px
    }

    /// Image size, pixels (width, height).
    pub fn size_px(&self) -> (u32, u32) {
        (self.frame.width as u32, self.frame.height as u32)
    }

    /// Image size, m (width, height).
    pub fn size_m(&self) -> (f64, f64) {
        (
            self.frame.width as f64 * self.frame.m_per_px(),
            self.frame.height as f64 * self.frame.m_per_px(),
        )
    }

    /// Whether the lumen is the bright class of the image.
    pub fn lumen_is_bright(&self) -> bool {
        self.lumen_bright
    }

    /// Whether `p` (m) lies in the lumen.
    pub fn in_lumen(&self, p: &Point2<f64>) -> bool {
        let q = self.frame.to_px(p);
        self.field.bilinear(q[0], q[1]) >= 0.5
    }

    /// Signed distance from `p` (m) to the nearest wall, m: positive inside the lumen,
    /// negative outside. Walls continue straight on beyond the border openings. Fast
    /// (a few segment distances): use it in optimisers.
    ///
    /// Equals [`Phantom::wall_distance_exact`] wherever the nearest wall segment is one
    /// stored at a neighbouring pixel, i.e. everywhere but at sharp wall corners; on the
    /// shipped serpentine the two differ by less than 0.2 µm.
    #[inline]
    pub fn wall_distance(&self, p: &Point2<f64>) -> f64 {
        let q = self.frame.to_px(p);
        match self.nearest.distance_px(&self.segs, q) {
            Some(d) => {
                let d = d * self.frame.m_per_px();
                if self.field.bilinear(q[0], q[1]) >= 0.5 {
                    d
                } else {
                    -d
                }
            }
            None => self.wall_distance_exact(p),
        }
    }

    /// [`Phantom::wall_distance`] by an exact query against all wall segments (BVH).
    pub fn wall_distance_exact(&self, p: &Point2<f64>) -> f64 {
        let d = self
            .exact
            .distance_to_local_point(PVec::new(p.x, p.y), false);
        if self.in_lumen(p) { d } else { -d }
    }

    /// The nearest point of the walls to `p` (m): fast, as [`Phantom::wall_distance`]
    /// finds it, or by the exact query against all wall segments (BVH) outside the band
    /// near the walls that the fast one covers.
    pub fn nearest_wall_point(&self, p: &Point2<f64>) -> Point2<f64> {
        let q = self.frame.to_px(p);
        match self.nearest.nearest_point_px(&self.segs, q) {
            Some(w) => self.frame.to_m(w[0], w[1]),
            None => {
                let w = self
                    .exact
                    .project_local_point(PVec::new(p.x, p.y), false)
                    .point;
                Point2::new(w.x, w.y)
            }
        }
    }

    /// The pruned skeleton, and its free ends and junctions inside the image (m). Free
    /// ends in the image are spurs: a clean vessel has none (its ends run out through the
    /// openings).
    pub fn skeleton(&self) -> SkeletonSummary {
        let w = self.mask.width;
        let on: std::collections::HashSet<usize> =
            self.skeleton.iter().map(|q| q[1] * w + q[0]).collect();
        let mut out = SkeletonSummary::default();
        for q in &self.skeleton {
            let p = self.frame.to_m(q[0] as f64, q[1] as f64);
            out.points.push(p);
            if !self.frame.inside_image(q[0] as f64, q[1] as f64) {
                continue;
            }
            let i = q[1] * w + q[0];
            let n = segment::NEIGHBOURS8
                .iter()
                .filter(|(dx, dy)| on.contains(&((i as isize + dy * w as isize + dx) as usize)))
                .count();
            match n {
                0 | 1 => out.free_ends.push(p),
                2 => {}
                _ => out.junctions.push(p),
            }
        }
        out
    }

    /// A picture of the image with the lumen, skeleton, chosen path and walls drawn over it.
    pub fn picture(&self) -> image::RgbImage {
        overlay::draw(self)
    }
}

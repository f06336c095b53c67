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

pub mod builtin;
mod centerline;
mod distance;
mod error;
mod overlay;
mod raster;
pub mod segment;
mod skeleton;
pub mod synthetic;
mod walls;

use std::io::Cursor;
use std::path::{Path, PathBuf};

use image::GrayImage;
use nalgebra::Point2;
use parry2d_f64::math::Vector as PVec;
use parry2d_f64::query::PointQuery;
use parry2d_f64::shape::Polyline;

pub use centerline::{Centerline, RefineSettings};
pub use error::PhantomError;
pub use segment::SegmentationSettings;

use distance::NearestWall;
use raster::{Frame, Grid};
use walls::WallSegments;

/// Values given on the command line; each overrides the sidecar (SPEC §3).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PhantomOverrides {
    /// Scale, mm per pixel.
    pub mm_per_px: Option<f64>,
    /// Entry, phantom frame, mm.
    pub entry_mm: Option<[f64; 2]>,
    /// Target, phantom frame, mm.
    pub target_mm: Option<[f64; 2]>,
}

/// A value and where it came from (for error messages).
#[derive(Debug, Clone, PartialEq)]
pub struct Sourced<T> {
    /// The value.
    pub value: T,
    /// Where it came from, e.g. `--entry` or `serpentine.json key "entry_mm"`.
    pub origin: String,
}

/// Everything known about a phantom besides its pixels.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PhantomSpec {
    /// The image's name for messages (usually its path).
    pub name: String,
    /// Scale, mm per pixel (default: the image is 120 mm wide).
    pub mm_per_px: Option<Sourced<f64>>,
    /// Entry, mm (default: the border opening with the smallest x, ties: largest y).
    pub entry_mm: Option<Sourced<[f64; 2]>>,
    /// Target, mm (default: the border opening farthest from the entry along the lumen).
    pub target_mm: Option<Sourced<[f64; 2]>>,
}

impl PhantomSpec {
    /// A spec from plain values, each marked as given by `origin`.
    pub fn from_overrides(name: &str, o: &PhantomOverrides, origin: &str) -> PhantomSpec {
        let src = |what: &str| format!("{origin} {what}");
        PhantomSpec {
            name: name.to_string(),
            mm_per_px: o.mm_per_px.map(|value| Sourced {
                value,
                origin: src("mm_per_px"),
            }),
            entry_mm: o.entry_mm.map(|value| Sourced {
                value,
                origin: src("entry"),
            }),
            target_mm: o.target_mm.map(|value| Sourced {
                value,
                origin: src("target"),
            }),
        }
    }
}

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

/// The sidecar JSON (SPEC §3): every key optional.
#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct SidecarFile {
    mm_per_px: Option<f64>,
    entry_mm: Option<[f64; 2]>,
    target_mm: Option<[f64; 2]>,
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

/// Reads an image's header and pixels with decoding limits.
fn read_image(path: &Path, settings: &PhantomSettings) -> Result<GrayImage, PhantomError> {
    let bytes = std::fs::read(path).map_err(|source| PhantomError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    decode_image(&bytes, path, settings)
}

/// Decodes a PNG or JPEG held in memory (`path` names it in errors) to grey, within the
/// settings' size limits.
fn decode_image(
    bytes: &[u8],
    path: &Path,
    settings: &PhantomSettings,
) -> Result<GrayImage, PhantomError> {
    let not_image = |detail: String| PhantomError::NotAnImage {
        path: path.to_path_buf(),
        detail,
    };
    let reader = || {
        image::ImageReader::new(Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| not_image(e.to_string()))
    };
    let r = reader()?;
    match r.format() {
        Some(image::ImageFormat::Png) | Some(image::ImageFormat::Jpeg) => {}
        Some(f) => return Err(not_image(format!("it is {f:?}, not PNG or JPEG"))),
        None => return Err(not_image("unrecognised file signature".into())),
    }
    let (width, height) = r.into_dimensions().map_err(|e| not_image(e.to_string()))?;
    let max = settings.max_side_px;
    if width > max || height > max {
        return Err(PhantomError::TooLarge {
            path: path.to_path_buf(),
            width,
            height,
            max,
        });
    }
    let mut r = reader()?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(max);
    limits.max_image_height = Some(max);
    limits.max_alloc = Some(settings.max_alloc_bytes);
    r.limits(limits);
    let img = r.decode().map_err(|e| match e {
        image::ImageError::Limits(_) => PhantomError::TooLarge {
            path: path.to_path_buf(),
            width,
            height,
            max,
        },
        e => not_image(e.to_string()),
    })?;
    if img.width() < 8 || img.height() < 8 {
        return Err(PhantomError::NoLumen {
            image: path.display().to_string(),
            detail: format!(
                "the image is only {}x{} pixels; give a phantom image at least 8x8",
                img.width(),
                img.height()
            ),
        });
    }
    Ok(img.into_luma8())
}

/// The sidecar beside `image` (`x.png` → `x.json`), if any.
fn read_sidecar(image: &Path) -> Result<Option<(PathBuf, SidecarFile)>, PhantomError> {
    let path = image.with_extension("json");
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => {
            return Err(PhantomError::Sidecar {
                path,
                detail: e.to_string(),
            });
        }
    };
    let parsed = parse_sidecar(&text, &path)?;
    Ok(Some((path, parsed)))
}

/// Parses a sidecar's text (`path` names it in errors).
fn parse_sidecar(text: &str, path: &Path) -> Result<SidecarFile, PhantomError> {
    serde_json::from_str(text).map_err(|e| PhantomError::Sidecar {
        path: path.to_path_buf(),
        detail: e.to_string(),
    })
}

/// The phantom's specification from its sidecar (if any) and the command line's
/// overrides, each value recording where it came from.
fn spec_of(
    name: &str,
    sidecar: Option<(PathBuf, SidecarFile)>,
    overrides: &PhantomOverrides,
) -> PhantomSpec {
    let mut spec = PhantomSpec {
        name: name.to_string(),
        ..Default::default()
    };
    if let Some((sp, side)) = sidecar {
        let file = sp
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default();
        let src = |k: &str| format!("{file} key \"{k}\"");
        spec.mm_per_px = side.mm_per_px.map(|value| Sourced {
            value,
            origin: src("mm_per_px"),
        });
        spec.entry_mm = side.entry_mm.map(|value| Sourced {
            value,
            origin: src("entry_mm"),
        });
        spec.target_mm = side.target_mm.map(|value| Sourced {
            value,
            origin: src("target_mm"),
        });
    }
    if let Some(value) = overrides.mm_per_px {
        spec.mm_per_px = Some(Sourced {
            value,
            origin: "--mm-per-px".into(),
        });
    }
    if let Some(value) = overrides.entry_mm {
        spec.entry_mm = Some(Sourced {
            value,
            origin: "--entry".into(),
        });
    }
    if let Some(value) = overrides.target_mm {
        spec.target_mm = Some(Sourced {
            value,
            origin: "--target".into(),
        });
    }
    spec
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

    /// Runs the pipeline on a grey image.
    pub fn from_image(
        gray: GrayImage,
        spec: &PhantomSpec,
        settings: &PhantomSettings,
    ) -> Result<Phantom, PhantomError> {
        let (w, h) = (gray.width() as usize, gray.height() as usize);
        let name = spec.name.clone();
        let mm_per_px = match &spec.mm_per_px {
            Some(s) if !(s.value.is_finite() && s.value > 0.0) => {
                return Err(PhantomError::BadScale {
                    origin: s.origin.clone(),
                    value: s.value,
                });
            }
            Some(s) => s.value,
            None => 120.0 / w as f64,
        };
        let mut frame = Frame {
            width: w,
            height: h,
            mm_per_px,
            pad: 0,
        };
        let half_w = w as f64 * mm_per_px / 2.0;
        let half_h = h as f64 * mm_per_px / 2.0;
        let image_px =
            |which: &'static str, p: &Sourced<[f64; 2]>| -> Result<[f64; 2], PhantomError> {
                let [x, y] = p.value;
                if !(x.is_finite() && y.is_finite() && x.abs() <= half_w && y.abs() <= half_h) {
                    return Err(PhantomError::OutsideImage {
                        which,
                        origin: p.origin.clone(),
                        x_mm: x,
                        y_mm: y,
                        half_w_mm: half_w,
                        half_h_mm: half_h,
                    });
                }
                Ok(frame.to_px(&Point2::new(x * 1e-3, y * 1e-3)))
            };
        let entry_img = spec
            .entry_mm
            .as_ref()
            .map(|p| image_px("entry", p))
            .transpose()?;
        let target_img = spec
            .target_mm
            .as_ref()
            .map(|p| image_px("target", p))
            .transpose()?;
        let to_pixel = |p: [f64; 2]| {
            (
                (p[0].round().max(0.0) as usize).min(w - 1),
                (p[1].round().max(0.0) as usize).min(h - 1),
            )
        };

        // 1. Lumen-ness field and polarity.
        let seg = segment::lumen_field(&gray, &settings.segmentation).map_err(|e| match e {
            segment::SegmentFailure::NoContrast { contrast } => PhantomError::NoLumen {
                image: name.clone(),
                detail: format!(
                    "the image is nearly uniform (contrast {:.1}% of full scale); give an image in which the \
                     lumen is clearly brighter or darker than its surroundings",
                    100.0 * contrast
                ),
            },
        })?;

        // Pad so lumen openings continue straight on beyond the border.
        let lumen_bright = seg.lumen_bright;
        let widest = widest_border_run(&seg);
        let pad = (widest + 16).max(16);
        frame.pad = pad;
        let field = raster::padded_gaussian_blur_rows(
            w,
            h,
            |y, out| seg.row(y, out),
            pad,
            settings.segmentation.smoothing_px,
        );
        let (pw, ph) = (field.width, field.height);
        let comps = segment::label_rows(
            pw,
            ph,
            |y, runs| {
                let row = &field.data[y * pw..(y + 1) * pw];
                runs.extend(segment::lumen_runs(row).map(|(a, b)| (a as u32, b as u32)));
            },
            false,
        );
        let areas = &comps.areas;
        let in_image = |i: usize| {
            let (x, y) = (i % pw, i / pw);
            x >= pad && y >= pad && x < pad + w && y < pad + h
        };
        let lumen_label = if let Some(e) = entry_img {
            let (c, r) = to_pixel(e);
            let l = comps.label_at(c + pad, r + pad);
            if l == 0 {
                return Err(outside_lumen(
                    "entry",
                    spec.entry_mm.as_ref().unwrap(),
                    &name,
                    &Grid {
                        width: pw,
                        height: ph,
                        data: field.data.iter().map(|&v| (v > 0.5) as u8).collect(),
                    },
                    &frame,
                    e,
                ));
            }
            l
        } else {
            let mut touching = vec![false; areas.len()];
            for (x, y) in image_border(&frame) {
                touching[comps.label_at(x, y) as usize] = true;
            }
            touching[0] = false;
            match (1..areas.len())
                .filter(|&l| touching[l])
                .max_by_key(|&l| areas[l])
            {
                Some(l) => l as u32,
                None if areas.len() > 1 => {
                    return Err(PhantomError::NoOpening {
                        image: name.clone(),
                    });
                }
                None => {
                    return Err(PhantomError::NoLumen {
                        image: name.clone(),
                        detail: "no region separates from the background; give an image in which the lumen is \
                                 clearly brighter or darker than its surroundings"
                            .into(),
                    });
                }
            }
        };
        let mut mask = comps.mask_of(lumen_label);
        let hole_px = (settings.segmentation.max_hole_mm2 / (mm_per_px * mm_per_px)) as usize;
        let filled = segment::fill_small_holes(&mut mask, hole_px);
        // The field agrees with the mask: other components go to 0, filled holes to 1.
        // Both are runs: the field exceeds 0.5 exactly on the labelled runs.
        let mut field = field;
        for (y, x0, x1, l) in comps.runs() {
            if l != lumen_label {
                let (g, m) = (
                    &mut field.data[y * pw + x0..y * pw + x1],
                    &mask.data[y * pw + x0..y * pw + x1],
                );
                g.iter_mut()
                    .zip(m)
                    .filter(|(_, m)| **m == 0)
                    .for_each(|(g, _)| *g = 0.0);
            }
        }
        for (y, x0, x1) in filled {
            let g = &mut field.data[y * pw + x0..y * pw + x1];
            g.iter_mut().filter(|g| **g <= 0.5).for_each(|g| *g = 1.0);
        }
        if let Some(t) = target_img {
            let (c, r) = to_pixel(t);
            let i = (r + pad) * pw + c + pad;
            if mask.data[i] == 0 && comps.label_of(i) != 0 {
                let e = frame.to_m(
                    entry_img.map_or(0.0, |e| e[0] + pad as f64),
                    entry_img.map_or(0.0, |e| e[1] + pad as f64),
                );
                let t = frame.to_m(t[0] + pad as f64, t[1] + pad as f64);
                return Err(PhantomError::NoPath {
                    image: name.clone(),
                    entry_x_mm: e.x * 1e3,
                    entry_y_mm: e.y * 1e3,
                    target_x_mm: t.x * 1e3,
                    target_y_mm: t.y * 1e3,
                    detail: "the target lies in a vessel that is not connected to the entry's; move the target \
                             into the entry's vessel or the entry into the target's"
                        .into(),
                });
            }
            if mask.data[i] == 0 {
                return Err(outside_lumen(
                    "target",
                    spec.target_mm.as_ref().unwrap(),
                    &name,
                    &mask,
                    &frame,
                    t,
                ));
            }
        }

        // Openings on the image border.
        let openings = border_openings(&mask, &frame);
        let entry_px = match entry_img {
            Some(e) => [e[0] + pad as f64, e[1] + pad as f64],
            None => {
                let best = openings
                    .iter()
                    .map(|o| (o, frame.to_m(o[0], o[1])))
                    .min_by(|a, b| a.1.x.total_cmp(&b.1.x).then(b.1.y.total_cmp(&a.1.y)))
                    .ok_or_else(|| PhantomError::NoOpening {
                        image: name.clone(),
                    })?;
                *best.0
            }
        };

        // 3. Walls and the distance field.
        let segs = walls::marching_squares(&field);
        let band = match settings.exact_band_px {
            Some(r) => dilate(&mask, r),
            None => Grid::new(mask.width, mask.height, 1u8),
        };
        let nearest = NearestWall::new(&segs, &band);

        // 4. Skeleton, pruned; protect ends in the padding (they run out of openings).
        let mut skel = skeleton::thin(&mask);
        let margin = 6usize;
        clear_outside(
            &mut skel,
            (pad.saturating_sub(margin), pad + w + margin),
            (pad.saturating_sub(margin), pad + h + margin),
        );
        let radius = |i: usize| {
            nearest
                .distance_px(&segs, [(i % pw) as f64, (i / pw) as f64])
                .unwrap_or(0.0)
        };
        if skeleton::prune_spurs(&mut skel, radius, |i| !in_image(i), settings.spur_factor) > 0 {
            // Thin again: a pruned spur can leave a clump of pixels at its junction.
            skel = skeleton::thin(&skel);
            skeleton::prune_spurs(&mut skel, radius, |i| !in_image(i), settings.spur_factor);
        }
        let skel_px = skeleton::nonzero_indices(&skel.data);
        let snap = |p: [f64; 2], among: &dyn Fn(usize) -> bool| -> Option<usize> {
            skel_px
                .iter()
                .copied()
                .filter(|&i| among(i))
                .min_by(|&a, &b| d2(p, a, pw).total_cmp(&d2(p, b, pw)))
        };
        let entry_m = frame.to_m(entry_px[0], entry_px[1]);
        let no_path = |t: Point2<f64>, detail: &str| PhantomError::NoPath {
            image: name.clone(),
            entry_x_mm: entry_m.x * 1e3,
            entry_y_mm: entry_m.y * 1e3,
            target_x_mm: t.x * 1e3,
            target_y_mm: t.y * 1e3,
            detail: detail.to_string(),
        };
        let start = snap(entry_px, &|i| {
            comps.label_of(i) == lumen_label || mask.data[i] != 0
        })
        .ok_or_else(|| {
            no_path(
                entry_m,
                "the lumen has no centerline (it is too thin); give a sharper image",
            )
        })?;
        let geo = skeleton::Geodesic::from(&skel, start);
        let reachable = |i: usize| geo.dist.contains_key(&i);
        let (target_px, end) = match target_img {
            Some(t) => {
                let t = [t[0] + pad as f64, t[1] + pad as f64];
                let end = snap(t, &reachable)
                    .ok_or_else(|| no_path(frame.to_m(t[0], t[1]), "the lumen is not connected"))?;
                (t, end)
            }
            None => {
                let entry_snap_d = |o: &[f64; 2]| d2(*o, start, pw);
                let far = openings
                    .iter()
                    .filter(|o| entry_snap_d(o).sqrt() > 2.0 * radius(start) + 2.0)
                    .filter_map(|o| snap(*o, &reachable).map(|e| (*o, e, geo.dist[&e])))
                    .max_by(|a, b| a.2.total_cmp(&b.2))
                    .ok_or_else(|| PhantomError::NoTarget {
                        image: name.clone(),
                    })?;
                (far.0, far.1)
            }
        };
        if end == start {
            return Err(no_path(
                frame.to_m(target_px[0], target_px[1]),
                "entry and target snap to the same centerline point; give a target farther along the lumen",
            ));
        }
        let mut path = geo.path_to(end).ok_or_else(|| {
            no_path(
                frame.to_m(target_px[0], target_px[1]),
                "they lie in different vessels",
            )
        })?;
        skeleton::extend_path(&skel, &mut path, pad);
        path.reverse();
        skeleton::extend_path(&skel, &mut path, pad);
        path.reverse();
        let coarse: Vec<[f64; 2]> = path
            .iter()
            .map(|&i| [(i % pw) as f64, (i / pw) as f64])
            .collect();

        // 5. Sub-pixel centerline.
        let ridge = centerline::Ridge {
            walls: &segs,
            nearest: &nearest,
            field: &field,
        };
        let fine = centerline::refine(&coarse, &ridge, &settings.refine);
        let s0 = centerline::project_px(&fine, entry_px);
        let s1 = centerline::project_px(&fine, target_px);
        if s1 <= s0 {
            return Err(no_path(
                frame.to_m(target_px[0], target_px[1]),
                "the centerline runs the other way; check entry and target",
            ));
        }
        let spacing_px = settings.spacing_mm.min(0.5) / mm_per_px;
        let out = centerline::resample(&fine, s0, s1, spacing_px);

        let m = frame.m_per_px();
        let exact = exact_polyline(&segs, &frame);
        let points: Vec<Point2<f64>> = out.iter().map(|p| frame.to_m(p[0], p[1])).collect();
        let half_width = points
            .iter()
            .map(|p| exact.distance_to_local_point(PVec::new(p.x, p.y), false))
            .collect();
        let centerline = Centerline::from_points(points, half_width);

        let clip = walls::clip_polylines(
            &segs.polylines(),
            pad as f64 - 0.5,
            (pad + w) as f64 - 0.5,
            pad as f64 - 0.5,
            (pad + h) as f64 - 0.5,
        );
        let walls = clip
            .iter()
            .map(|l| {
                Polyline::new(
                    l.iter()
                        .map(|p| {
                            let q = frame.to_m(p[0], p[1]);
                            PVec::new(q.x, q.y)
                        })
                        .collect(),
                    None,
                )
            })
            .collect();
        let _ = m;
        Ok(Phantom {
            name,
            frame,
            gray,
            lumen_bright,
            centerline,
            walls,
            exact,
            segs,
            nearest,
            field,
            mask,
            skeleton: skel_px.iter().map(|&i| [i % pw, i / pw]).collect(),
            path_px: coarse,
        })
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

fn d2(p: [f64; 2], i: usize, w: usize) -> f64 {
    let (x, y) = ((i % w) as f64, (i / w) as f64);
    (x - p[0]).powi(2) + (y - p[1]).powi(2)
}

/// All wall segments (including beyond the openings) as one polyline, m.
fn exact_polyline(segs: &WallSegments, frame: &Frame) -> Polyline {
    let mut v = Vec::with_capacity(segs.segs.len() * 2);
    let mut idx = Vec::with_capacity(segs.segs.len());
    for (k, s) in segs.segs.iter().enumerate() {
        let a = frame.to_m(s[0], s[1]);
        let b = frame.to_m(s[2], s[3]);
        v.push(PVec::new(a.x, a.y));
        v.push(PVec::new(b.x, b.y));
        idx.push([2 * k as u32, 2 * k as u32 + 1]);
    }
    if v.is_empty() {
        v.push(PVec::new(1e9, 1e9));
        v.push(PVec::new(1e9 + 1.0, 1e9));
        idx.push([0, 1]);
    }
    Polyline::new(v, Some(idx))
}

/// Longest run of lumen (f > 0.5) along any side of the image, pixels.
fn widest_border_run(f: &segment::Field) -> usize {
    let (w, h) = (f.width, f.height);
    let sides: [Vec<f32>; 4] = [
        (0..w).map(|x| f.at(x, 0)).collect(),
        (0..w).map(|x| f.at(x, h - 1)).collect(),
        (0..h).map(|y| f.at(0, y)).collect(),
        (0..h).map(|y| f.at(w - 1, y)).collect(),
    ];
    let mut best = 0;
    for s in &sides {
        let mut run = 0;
        for &v in s {
            run = if v > 0.5 { run + 1 } else { 0 };
            best = best.max(run);
        }
    }
    best
}

/// Midpoints of the runs of lumen along the image border, on the image's outer edge
/// (working pixel coordinates). Runs that turn a corner count once.
fn border_openings(mask: &Grid<u8>, frame: &Frame) -> Vec<[f64; 2]> {
    let (w, h, p) = (frame.width, frame.height, frame.pad);
    // Perimeter clockwise from the top-left corner, with the outward edge point of each pixel.
    let mut ring: Vec<([usize; 2], [f64; 2])> = Vec::with_capacity(2 * (w + h));
    let e = 0.5;
    for x in 0..w {
        ring.push(([x, 0], [x as f64, -e]));
    }
    for y in 1..h {
        ring.push(([w - 1, y], [w as f64 - 1.0 + e, y as f64]));
    }
    for x in (0..w - 1).rev() {
        ring.push(([x, h - 1], [x as f64, h as f64 - 1.0 + e]));
    }
    for y in (1..h - 1).rev() {
        ring.push(([0, y], [-e, y as f64]));
    }
    let on: Vec<bool> = ring
        .iter()
        .map(|(q, _)| mask.at(q[0] + p, q[1] + p) != 0)
        .collect();
    let n = ring.len();
    let Some(start) = (0..n).find(|&i| !on[i]) else {
        return Vec::new(); // the lumen fills the border: no distinct openings
    };
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        let k = (start + i) % n;
        if on[k] {
            let mut run = Vec::new();
            while i < n && on[(start + i) % n] {
                run.push((start + i) % n);
                i += 1;
            }
            let mid = ring[run[run.len() / 2]].1;
            // The midpoint between the run's two end points when it lies on one side.
            let (a, b) = (ring[run[0]].1, ring[*run.last().unwrap()].1);
            let pt = if a[0] == b[0] || a[1] == b[1] {
                [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0]
            } else {
                mid
            };
            out.push([pt[0] + p as f64, pt[1] + p as f64]);
        } else {
            i += 1;
        }
    }
    out
}

/// The pixels of the image's outermost ring, working pixel coordinates.
fn image_border(frame: &Frame) -> impl Iterator<Item = (usize, usize)> {
    let (w, h, p) = (frame.width, frame.height, frame.pad);
    let rows = (p..p + w).flat_map(move |x| [(x, p), (x, p + h - 1)]);
    let cols = (p..p + h).flat_map(move |y| [(p, y), (p + w - 1, y)]);
    rows.chain(cols)
}

/// Sets every pixel outside `xs.0..xs.1` × `ys.0..ys.1` to 0, a row slice at a time.
fn clear_outside(g: &mut Grid<u8>, xs: (usize, usize), ys: (usize, usize)) {
    let w = g.width;
    for (y, row) in g.data.chunks_exact_mut(w).enumerate() {
        if y < ys.0 || y >= ys.1 {
            row.fill(0);
        } else {
            row[..xs.0.min(w)].fill(0);
            row[xs.1.min(w)..].fill(0);
        }
    }
}

/// The mask grown by `r` pixels (square): each lumen run, widened by `r`, is written
/// into the `2r + 1` rows around it (the same as growing every pixel, but run by run).
fn dilate(mask: &Grid<u8>, r: usize) -> Grid<u8> {
    let (w, h) = (mask.width, mask.height);
    let mut out = Grid::new(w, h, 0u8);
    for (y, row) in mask.data.chunks_exact(w).enumerate() {
        for (x0, x1) in segment::row_runs(row, 1) {
            let (a, b) = (x0.saturating_sub(r), (x1 + r).min(w));
            for yy in y.saturating_sub(r)..(y + r + 1).min(h) {
                out.data[yy * w + a..yy * w + b].fill(1);
            }
        }
    }
    out
}

/// The error for an entry or target that is not in the lumen, with the nearest lumen point.
fn outside_lumen(
    which: &'static str,
    given: &Sourced<[f64; 2]>,
    image: &str,
    mask: &Grid<u8>,
    frame: &Frame,
    px_img: [f64; 2],
) -> PhantomError {
    let p = [px_img[0] + frame.pad as f64, px_img[1] + frame.pad as f64];
    let near = (0..mask.data.len())
        .filter(|&i| {
            mask.data[i] != 0
                && frame.inside_image((i % mask.width) as f64, (i / mask.width) as f64)
        })
        .min_by(|&a, &b| d2(p, a, mask.width).total_cmp(&d2(p, b, mask.width)));
    let (nx, ny, d) = match near {
        Some(i) => {
            let q = frame.to_m((i % mask.width) as f64, (i / mask.width) as f64);
            (
                q.x * 1e3,
                q.y * 1e3,
                d2(p, i, mask.width).sqrt() * frame.mm_per_px,
            )
        }
        None => (f64::NAN, f64::NAN, f64::NAN),
    };
    PhantomError::OutsideLumen {
        which,
        origin: given.origin.clone(),
        image: image.to_string(),
        x_mm: given.value[0],
        y_mm: given.value[1],
        near_x_mm: nx,
        near_y_mm: ny,
        distance_mm: d,
    }
}

//! The pipeline from a grey image to a [`Phantom`], stage by stage (see the module's
//! documentation of [`super`]).

use image::GrayImage;
use nalgebra::Point2;
use parry2d_f64::math::Vector as PVec;
use parry2d_f64::query::PointQuery;
use parry2d_f64::shape::Polyline;

use super::distance::NearestWall;
use super::lumen::{Given, Lumen};
use super::mask::dilate;
use super::openings::{border_openings, widest_border_run};
use super::raster::{self, Frame, Grid};
use super::route::{Ground, NoPath, Route};
use super::walls::{self, WallSegments};
use super::{
    Centerline, Phantom, PhantomError, PhantomSettings, PhantomSpec, Sourced, centerline, segment,
};

impl Phantom {
    /// Runs the pipeline on a grey image.
    pub fn from_image(
        gray: GrayImage,
        spec: &PhantomSpec,
        settings: &PhantomSettings,
    ) -> Result<Phantom, PhantomError> {
        let (w, h) = (gray.width() as usize, gray.height() as usize);
        let name = spec.name.clone();
        let mut frame = Frame {
            width: w,
            height: h,
            mm_per_px: scale_of(spec, w)?,
            pad: 0,
        };
        let given = Given {
            entry: given_px("entry", spec.entry_mm.as_ref(), &frame)?,
            target: given_px("target", spec.target_mm.as_ref(), &frame)?,
        };

        // 1. Lumen-ness field and polarity, padded so lumen openings continue straight
        //    on beyond the border.
        let seg = lumen_field(&gray, settings, &name)?;
        let lumen_bright = seg.lumen_bright;
        frame.pad = (widest_border_run(&seg) + 16).max(16);
        let field = raster::padded_gaussian_blur_rows(
            w,
            h,
            |y, out| seg.row(y, out),
            frame.pad,
            settings.segmentation.smoothing_px,
        );

        // 2. The lumen, its openings on the image border and the entry.
        let seg_settings = &settings.segmentation;
        let lumen = Lumen::select(field, &frame, spec, given, seg_settings.max_hole_mm2)?;
        let openings = border_openings(&lumen.mask, &frame);
        let entry_px = entry_px(given.entry, &openings, &frame, &name)?;

        // 3. Walls and the distance field.
        let segs = walls::marching_squares(&lumen.field);
        let band = match settings.exact_band_px {
            Some(r) => dilate(&lumen.mask, r),
            None => Grid::new(lumen.mask.width, lumen.mask.height, 1u8),
        };
        let nearest = NearestWall::new(&segs, &band);

        // 4. Skeleton, pruned, and the route along it from entry to target.
        let ground = Ground {
            name: &name,
            frame: &frame,
            lumen: &lumen,
            segs: &segs,
            nearest: &nearest,
            openings: &openings,
        };
        let route = ground.route(entry_px, given.target, settings.spur_factor)?;

        // 5. Sub-pixel centerline.
        let exact = exact_polyline(&segs, &frame);
        let centerline = centerline_of(&ground, &route, entry_px, &exact, settings)?;
        let walls = clipped_walls(&segs, &frame);
        let pw = lumen.mask.width;
        let Lumen { mask, field, .. } = lumen;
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
            skeleton: route.skeleton.iter().map(|&i| [i % pw, i / pw]).collect(),
            path_px: route.coarse,
        })
    }
}

/// The scale, mm per pixel: the spec's, or the image 120 mm wide (`w` pixels).
fn scale_of(spec: &PhantomSpec, w: usize) -> Result<f64, PhantomError> {
    match &spec.mm_per_px {
        Some(s) if !(s.value.is_finite() && s.value > 0.0) => Err(PhantomError::BadScale {
            origin: s.origin.clone(),
            value: s.value,
        }),
        Some(s) => Ok(s.value),
        None => Ok(120.0 / w as f64),
    }
}

/// A given entry or target (mm) in image pixel coordinates (`frame` unpadded), checked
/// to lie in the image.
fn given_px(
    which: &'static str,
    given: Option<&Sourced<[f64; 2]>>,
    frame: &Frame,
) -> Result<Option<[f64; 2]>, PhantomError> {
    let Some(p) = given else {
        return Ok(None);
    };
    let half_w = frame.width as f64 * frame.mm_per_px / 2.0;
    let half_h = frame.height as f64 * frame.mm_per_px / 2.0;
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
    Ok(Some(frame.to_px(&Point2::new(x * 1e-3, y * 1e-3))))
}

/// The lumen-ness field of `gray` and its polarity (`name`: the image, for errors).
fn lumen_field<'a>(
    gray: &'a GrayImage,
    settings: &PhantomSettings,
    name: &str,
) -> Result<segment::Field<'a>, PhantomError> {
    segment::lumen_field(gray, &settings.segmentation).map_err(|e| match e {
        segment::SegmentFailure::NoContrast { contrast } => PhantomError::NoLumen {
            image: name.to_string(),
            detail: format!(
                "the image is nearly uniform (contrast {:.1}% of full scale); give an image in which the \
                 lumen is clearly brighter or darker than its surroundings",
                100.0 * contrast
            ),
        },
    })
}

/// The entry, working pixel coordinates: the given one (image pixels), or the border
/// opening with the smallest x (ties: the largest y).
fn entry_px(
    given: Option<[f64; 2]>,
    openings: &[[f64; 2]],
    frame: &Frame,
    name: &str,
) -> Result<[f64; 2], PhantomError> {
    let pad = frame.pad as f64;
    match given {
        Some(e) => Ok([e[0] + pad, e[1] + pad]),
        None => {
            let best = openings
                .iter()
                .map(|o| (o, frame.to_m(o[0], o[1])))
                .min_by(|a, b| a.1.x.total_cmp(&b.1.x).then(b.1.y.total_cmp(&a.1.y)))
                .ok_or_else(|| PhantomError::NoOpening {
                    image: name.to_string(),
                })?;
            Ok(*best.0)
        }
    }
}

/// The route refined onto the medial ridge, cut at the entry and target, resampled and
/// given its half-width (the exact distance to the walls).
fn centerline_of(
    ground: &Ground,
    route: &Route,
    entry_px: [f64; 2],
    exact: &Polyline,
    settings: &PhantomSettings,
) -> Result<Centerline, PhantomError> {
    let frame = ground.frame;
    let ridge = centerline::Ridge {
        walls: ground.segs,
        nearest: ground.nearest,
        field: &ground.lumen.field,
    };
    let fine = centerline::refine(&route.coarse, &ridge, &settings.refine);
    let s0 = centerline::project_px(&fine, entry_px);
    let s1 = centerline::project_px(&fine, route.target_px);
    if s1 <= s0 {
        let no_path = NoPath {
            image: ground.name,
            entry: frame.to_m(entry_px[0], entry_px[1]),
        };
        return Err(no_path.to(
            frame.to_m(route.target_px[0], route.target_px[1]),
            "the centerline runs the other way; check entry and target",
        ));
    }
    let spacing_px = settings.spacing_mm.min(0.5) / frame.mm_per_px;
    let out = centerline::resample(&fine, s0, s1, spacing_px);
    let points: Vec<Point2<f64>> = out.iter().map(|p| frame.to_m(p[0], p[1])).collect();
    let half_width = points
        .iter()
        .map(|p| exact.distance_to_local_point(PVec::new(p.x, p.y), false))
        .collect();
    Ok(Centerline::from_points(points, half_width))
}

/// The wall polylines clipped to the image (openings excluded), m.
fn clipped_walls(segs: &WallSegments, frame: &Frame) -> Vec<Polyline> {
    let (w, h, pad) = (frame.width, frame.height, frame.pad);
    let clip = walls::clip_polylines(
        &segs.polylines(),
        pad as f64 - 0.5,
        (pad + w) as f64 - 0.5,
        pad as f64 - 0.5,
        (pad + h) as f64 - 0.5,
    );
    clip.iter()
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
        .collect()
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

//! The lumen: the connected component of the smoothed lumen-ness field that holds the
//! entry (without one, the largest that touches the image border), its small holes
//! filled, and the field made to agree with it.

use super::mask::d2;
use super::openings::image_border;
use super::raster::{Frame, Grid};
use super::route::NoPath;
use super::segment::{self, Components};
use super::{PhantomError, PhantomSpec, Sourced};

/// The entry and target the spec gives, image pixel coordinates (the padding not
/// counted); `None`: found on the border later.
#[derive(Debug, Clone, Copy)]
pub(super) struct Given {
    pub entry: Option<[f64; 2]>,
    pub target: Option<[f64; 2]>,
}

/// The chosen lumen on the padded working raster.
pub(super) struct Lumen {
    /// The field's components (its runs above 0.5).
    pub comps: Components,
    /// The lumen's label among them.
    pub label: u32,
    /// Lumen mask (1 = lumen), small holes filled.
    pub mask: Grid<u8>,
    /// The field, agreeing with the mask: 0 on the other components, above 0.5 in the
    /// filled holes.
    pub field: Grid<f32>,
}

impl Lumen {
    /// Chooses the lumen in `field` (the padded, smoothed lumen-ness field), fills its
    /// holes of at most `max_hole_mm2`, and checks that a given target lies in it.
    pub fn select(
        field: Grid<f32>,
        frame: &Frame,
        spec: &PhantomSpec,
        given: Given,
        max_hole_mm2: f64,
    ) -> Result<Lumen, PhantomError> {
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
        let label = match given.entry {
            Some(e) => entry_label(&comps, &field, frame, spec, e)?,
            None => border_label(&comps, frame, &spec.name)?,
        };
        let mut mask = comps.mask_of(label);
        let mm_per_px = frame.mm_per_px;
        let hole_px = (max_hole_mm2 / (mm_per_px * mm_per_px)) as usize;
        let filled = segment::fill_small_holes(&mut mask, hole_px);
        let field = agreeing_field(field, &comps, label, &mask, &filled);
        let lumen = Lumen {
            comps,
            label,
            mask,
            field,
        };
        if let Some(t) = given.target {
            lumen.check_target(t, given.entry, frame, spec)?;
        }
        Ok(lumen)
    }

    /// An error unless the given target `t` (image pixels) lies in the lumen: in another
    /// vessel, or outside every vessel.
    fn check_target(
        &self,
        t: [f64; 2],
        entry: Option<[f64; 2]>,
        frame: &Frame,
        spec: &PhantomSpec,
    ) -> Result<(), PhantomError> {
        let (pad, pw) = (frame.pad, self.mask.width);
        let (c, r) = image_pixel(t, frame);
        let i = (r + pad) * pw + c + pad;
        if self.mask.data[i] == 0 && self.comps.label_of(i) != 0 {
            let e = frame.to_m(
                entry.map_or(0.0, |e| e[0] + pad as f64),
                entry.map_or(0.0, |e| e[1] + pad as f64),
            );
            let t = frame.to_m(t[0] + pad as f64, t[1] + pad as f64);
            let no_path = NoPath {
                image: &spec.name,
                entry: e,
            };
            return Err(no_path.to(
                t,
                "the target lies in a vessel that is not connected to the entry's; move the target \
                 into the entry's vessel or the entry into the target's",
            ));
        }
        if self.mask.data[i] == 0 {
            return Err(outside_lumen(
                "target",
                spec.target_mm.as_ref().unwrap(),
                &spec.name,
                &self.mask,
                frame,
                t,
            ));
        }
        Ok(())
    }
}

/// The image pixel (column, row) holding `p` (image pixel coordinates), clamped to the
/// image.
fn image_pixel(p: [f64; 2], frame: &Frame) -> (usize, usize) {
    (
        (p[0].round().max(0.0) as usize).min(frame.width - 1),
        (p[1].round().max(0.0) as usize).min(frame.height - 1),
    )
}

/// The label of the component holding the given entry `e` (image pixels).
fn entry_label(
    comps: &Components,
    field: &Grid<f32>,
    frame: &Frame,
    spec: &PhantomSpec,
    e: [f64; 2],
) -> Result<u32, PhantomError> {
    let pad = frame.pad;
    let (c, r) = image_pixel(e, frame);
    let l = comps.label_at(c + pad, r + pad);
    if l == 0 {
        return Err(outside_lumen(
            "entry",
            spec.entry_mm.as_ref().unwrap(),
            &spec.name,
            &Grid {
                width: field.width,
                height: field.height,
                data: field.data.iter().map(|&v| (v > 0.5) as u8).collect(),
            },
            frame,
            e,
        ));
    }
    Ok(l)
}

/// The label of the largest component that touches the image border (`name`: the
/// image, for errors).
fn border_label(comps: &Components, frame: &Frame, name: &str) -> Result<u32, PhantomError> {
    let areas = &comps.areas;
    let mut touching = vec![false; areas.len()];
    for (x, y) in image_border(frame) {
        touching[comps.label_at(x, y) as usize] = true;
    }
    touching[0] = false;
    match (1..areas.len())
        .filter(|&l| touching[l])
        .max_by_key(|&l| areas[l])
    {
        Some(l) => Ok(l as u32),
        None if areas.len() > 1 => Err(PhantomError::NoOpening {
            image: name.to_string(),
        }),
        None => Err(PhantomError::NoLumen {
            image: name.to_string(),
            detail: "no region separates from the background; give an image in which the lumen is \
                     clearly brighter or darker than its surroundings"
                .into(),
        }),
    }
}

/// The field made to agree with the mask: other components go to 0, filled holes
/// (`filled`, row runs) to 1. Both are runs: the field exceeds 0.5 exactly on the
/// labelled runs.
fn agreeing_field(
    mut field: Grid<f32>,
    comps: &Components,
    label: u32,
    mask: &Grid<u8>,
    filled: &[(usize, usize, usize)],
) -> Grid<f32> {
    let pw = field.width;
    for (y, x0, x1, l) in comps.runs() {
        if l != label {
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
    for &(y, x0, x1) in filled {
        let g = &mut field.data[y * pw + x0..y * pw + x1];
        g.iter_mut().filter(|g| **g <= 0.5).for_each(|g| *g = 1.0);
    }
    field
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

//! What can be wrong with a phantom: each message names the input, what is wrong and
//! the fix.

use std::path::PathBuf;

/// A phantom that cannot be loaded or has no usable lumen.
#[derive(Debug, thiserror::Error)]
pub enum PhantomError {
    /// The image file cannot be read.
    #[error("cannot read phantom image {path}: {source}; check the path and permissions")]
    Read {
        /// The image path.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not a PNG or JPEG the decoder can read.
    #[error(
        "{path} is not a readable PNG or JPEG image ({detail}); give a PNG or JPEG phantom image"
    )]
    NotAnImage {
        /// The image path.
        path: PathBuf,
        /// What the decoder said.
        detail: String,
    },
    /// The image claims more pixels than magplan decodes.
    #[error(
        "{path} claims {width}x{height} pixels, more than the {max}x{max} magplan decodes; \
         downscale the image (and give the new --mm-per-px)"
    )]
    TooLarge {
        /// The image path.
        path: PathBuf,
        /// Claimed width, pixels.
        width: u32,
        /// Claimed height, pixels.
        height: u32,
        /// Largest accepted side, pixels.
        max: u32,
    },
    /// The sidecar JSON is malformed.
    #[error(
        "bad phantom sidecar {path}: {detail}; fix it (keys: \"mm_per_px\": number, \
         \"entry_mm\": [x, y], \"target_mm\": [x, y]) or remove it"
    )]
    Sidecar {
        /// The sidecar path.
        path: PathBuf,
        /// What is wrong, with line and column.
        detail: String,
    },
    /// The scale is not a positive finite number.
    #[error(
        "{origin}: mm_per_px must be a positive number, got {value}; give the image scale in millimetres per pixel"
    )]
    BadScale {
        /// Where the value came from (flag or sidecar key).
        origin: String,
        /// The value given.
        value: f64,
    },
    /// Entry or target outside the image.
    #[error(
        "{which} ({origin}) at ({x_mm}, {y_mm}) mm is outside the image, which spans x in \
         [-{half_w_mm}, {half_w_mm}] and y in [-{half_h_mm}, {half_h_mm}] mm (phantom frame, \
         origin at the image centre, y up); give a point inside the lumen"
    )]
    OutsideImage {
        /// "entry" or "target".
        which: &'static str,
        /// Where the value came from.
        origin: String,
        /// Given x, mm.
        x_mm: f64,
        /// Given y, mm.
        y_mm: f64,
        /// Half the image width, mm.
        half_w_mm: f64,
        /// Half the image height, mm.
        half_h_mm: f64,
    },
    /// Entry or target not in the lumen.
    #[error(
        "{which} ({origin}) at ({x_mm}, {y_mm}) mm is not inside the lumen of {image}; the \
         nearest lumen point is ({near_x_mm:.2}, {near_y_mm:.2}) mm, {distance_mm:.2} mm away; \
         move the point into the lumen"
    )]
    OutsideLumen {
        /// "entry" or "target".
        which: &'static str,
        /// Where the value came from.
        origin: String,
        /// The image.
        image: String,
        /// Given x, mm.
        x_mm: f64,
        /// Given y, mm.
        y_mm: f64,
        /// Nearest lumen point x, mm.
        near_x_mm: f64,
        /// Nearest lumen point y, mm.
        near_y_mm: f64,
        /// Distance to it, mm.
        distance_mm: f64,
    },
    /// No lumen in the image.
    #[error("{image}: no lumen found: {detail}")]
    NoLumen {
        /// The image.
        image: String,
        /// What was found instead, and the fix.
        detail: String,
    },
    /// The lumen does not reach the border, and no entry was given.
    #[error(
        "{image}: the lumen does not reach the image border, so it has no opening for the \
         default entry; give the entry with --entry X,Y (mm) or \"entry_mm\" in the sidecar"
    )]
    NoOpening {
        /// The image.
        image: String,
    },
    /// No second opening for the default target.
    #[error(
        "{image}: the lumen has no opening on the image border other than the entry, so \
         there is no default target; give it with --target X,Y (mm) or \"target_mm\" in the sidecar"
    )]
    NoTarget {
        /// The image.
        image: String,
    },
    /// Entry and target are not joined by the lumen.
    #[error(
        "{image}: no path along the lumen joins the entry ({entry_x_mm:.2}, {entry_y_mm:.2}) mm \
         and the target ({target_x_mm:.2}, {target_y_mm:.2}) mm; {detail}"
    )]
    NoPath {
        /// The image.
        image: String,
        /// Entry, mm.
        entry_x_mm: f64,
        /// Entry, mm.
        entry_y_mm: f64,
        /// Target, mm.
        target_x_mm: f64,
        /// Target, mm.
        target_y_mm: f64,
        /// Why, and the fix.
        detail: String,
    },
}

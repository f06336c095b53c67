//! Reading a phantom image: PNG or JPEG, decoded to grey within the size limits.

use std::io::Cursor;
use std::path::Path;

use image::GrayImage;

use super::{PhantomError, PhantomSettings};

/// Reads an image's header and pixels with decoding limits.
pub(super) fn read_image(
    path: &Path,
    settings: &PhantomSettings,
) -> Result<GrayImage, PhantomError> {
    let bytes = std::fs::read(path).map_err(|source| PhantomError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    decode_image(&bytes, path, settings)
}

/// Decodes a PNG or JPEG held in memory (`path` names it in errors) to grey, within the
/// settings' size limits.
pub(super) fn decode_image(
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

//! The default phantom, built into the library (and so into the binary): the shipped
//! `phantoms/serpentine.png` and its sidecar, so that `magplan plan` with no image works
//! from any directory and after `cargo install`.
//!
//! ```
//! use magplan::phantom::builtin;
//! use magplan::phantom::PhantomOverrides;
//!
//! let phantom = builtin::load(&PhantomOverrides::default()).unwrap();
//! assert!((phantom.mm_per_px() - 0.1).abs() < 1e-12); // the sidecar's scale
//! ```

use super::{Phantom, PhantomError, PhantomOverrides, PhantomSettings};

/// The name the built-in phantom goes by in messages, plan.json and output paths.
pub const NAME: &str = "serpentine.png";

/// The built-in phantom's image (PNG), byte for byte the shipped file.
pub const IMAGE_PNG: &[u8] = include_bytes!("../../phantoms/serpentine.png");

/// The built-in phantom's sidecar (SPEC §3), the shipped file's text.
pub const SIDECAR_JSON: &str = include_str!("../../phantoms/serpentine.json");

/// Loads the built-in phantom with `overrides` and default settings.
pub fn load(overrides: &PhantomOverrides) -> Result<Phantom, PhantomError> {
    Phantom::from_bytes(
        NAME,
        IMAGE_PNG,
        Some(SIDECAR_JSON),
        overrides,
        &PhantomSettings::default(),
    )
}

/// The built-in phantom's image, decoded to grey (as [`load`] reads it).
pub fn image() -> Result<image::GrayImage, PhantomError> {
    super::decode_image(
        IMAGE_PNG,
        std::path::Path::new(NAME),
        &PhantomSettings::default(),
    )
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;

    /// The embedded phantom is the shipped one: the same pipeline result as loading the
    /// files from the tree.
    #[test]
    fn the_builtin_is_the_shipped_serpentine() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("phantoms");
        let shipped = Phantom::load(&dir.join(NAME), &PhantomOverrides::default()).unwrap();
        let built_in = load(&PhantomOverrides::default()).unwrap();
        assert_eq!(shipped.mm_per_px(), built_in.mm_per_px());
        assert_eq!(
            shipped.centerline().points(),
            built_in.centerline().points()
        );
        assert_eq!(image().unwrap().dimensions(), (1200, 1200));
    }

    /// The sidecar held in memory is validated as a file would be, naming it.
    #[test]
    fn a_bad_sidecar_text_names_the_sidecar() {
        let e = Phantom::from_bytes(
            "mine.png",
            IMAGE_PNG,
            Some(r#"{"mm_per_pixel": 0.1}"#),
            &PhantomOverrides::default(),
            &PhantomSettings::default(),
        )
        .unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("mine.json") && text.contains("mm_per_pixel"),
            "{text}"
        );
    }
}

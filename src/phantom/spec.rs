//! What is known about a phantom besides its pixels: the scale, entry and target, each
//! with where it came from (the sidecar or the command line, SPEC §3).

use std::path::PathBuf;

use super::sidecar::SidecarFile;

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

/// The phantom's specification from its sidecar (if any) and the command line's
/// overrides, each value recording where it came from.
pub(super) fn spec_of(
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

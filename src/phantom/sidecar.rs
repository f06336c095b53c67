//! The sidecar JSON beside a phantom image (SPEC §3): `x.png` → `x.json`.

use std::path::{Path, PathBuf};

use super::PhantomError;

/// The sidecar JSON (SPEC §3): every key optional.
#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SidecarFile {
    pub(super) mm_per_px: Option<f64>,
    pub(super) entry_mm: Option<[f64; 2]>,
    pub(super) target_mm: Option<[f64; 2]>,
}

/// The sidecar beside `image` (`x.png` → `x.json`), if any.
pub(super) fn read_sidecar(image: &Path) -> Result<Option<(PathBuf, SidecarFile)>, PhantomError> {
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
pub(super) fn parse_sidecar(text: &str, path: &Path) -> Result<SidecarFile, PhantomError> {
    serde_json::from_str(text).map_err(|e| PhantomError::Sidecar {
        path: path.to_path_buf(),
        detail: e.to_string(),
    })
}

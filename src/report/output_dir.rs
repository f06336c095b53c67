//! An output directory written as one set: a reader sees all the old files or all the new
//! ones, never a mix, and whatever else the user keeps in the directory stays.

use std::path::{Path, PathBuf};

use super::WriteError;

/// Writes `files` (name, contents) into `dir` as one set. They are written into a sibling
/// directory staged beside `dir`, into which the user's other entries are carried (files
/// hard-linked, or copied where links fail; directories moved, and moved back if the swap
/// fails); then `dir` is renamed aside, the stage renamed into its place, and the old one
/// removed. On any failure before the swap `dir` is left as it was.
///
/// ```
/// let root = tempfile::tempdir().unwrap();
/// let dir = root.path().join("out");
/// magplan::report::write_set(&dir, &[("a.csv", b"1\n")]).unwrap();
/// std::fs::write(dir.join("notes.txt"), "mine").unwrap();
/// magplan::report::write_set(&dir, &[("a.csv", b"2\n")]).unwrap();
/// assert_eq!(std::fs::read_to_string(dir.join("a.csv")).unwrap(), "2\n");
/// assert_eq!(std::fs::read_to_string(dir.join("notes.txt")).unwrap(), "mine");
/// ```
pub fn write_set(dir: &Path, files: &[(&str, &[u8])]) -> Result<(), WriteError> {
    let io_err = |source| WriteError::Io {
        path: dir.to_path_buf(),
        source,
    };
    let parent = match dir.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(parent).map_err(io_err)?;
    let stage = tempfile::Builder::new()
        .prefix(".magplan-stage-")
        .tempdir_in(parent)
        .map_err(io_err)?;
    for (name, bytes) in files {
        std::fs::write(stage.path().join(name), bytes).map_err(io_err)?;
    }
    // tempfile makes 0700 directories; an output directory gets the ordinary permissions.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = match std::fs::metadata(dir) {
            Ok(m) => m.permissions().mode() & 0o7777,
            Err(_) => 0o755,
        };
        std::fs::set_permissions(stage.path(), std::fs::Permissions::from_mode(mode))
            .map_err(io_err)?;
    }
    if !dir.exists() {
        std::fs::rename(stage.path(), dir).map_err(io_err)?;
        let _ = stage.keep();
        return Ok(());
    }
    let moved = carry_over(dir, stage.path(), files).map_err(io_err)?;
    let aside = tempfile::Builder::new()
        .prefix(".magplan-old-")
        .tempdir_in(parent)
        .map_err(io_err)?;
    let old = aside.path().join("set");
    let swapped = std::fs::rename(dir, &old).and_then(|()| {
        std::fs::rename(stage.path(), dir).inspect_err(|_| {
            let _ = std::fs::rename(&old, dir);
        })
    });
    if let Err(e) = swapped {
        for name in &moved {
            let _ = std::fs::rename(stage.path().join(name), dir.join(name));
        }
        return Err(io_err(e));
    }
    // The stage is `dir` now; the old set goes with `aside`.
    let _ = stage.keep();
    Ok(())
}

/// Carries the entries of `dir` that are not in `files` into `stage`: files hard-linked
/// (copied if that fails), directories moved; returns the moved directories' names. On
/// failure the moved ones are put back.
fn carry_over(dir: &Path, stage: &Path, files: &[(&str, &[u8])]) -> std::io::Result<Vec<PathBuf>> {
    let mut moved: Vec<PathBuf> = Vec::new();
    let result = (|| {
        for entry in std::fs::read_dir(dir)? {
            let entry = entry?;
            let name = entry.file_name();
            if files.iter().any(|(n, _)| std::ffi::OsStr::new(n) == name) {
                continue;
            }
            let (from, to) = (entry.path(), stage.join(&name));
            if entry.file_type()?.is_dir() {
                std::fs::rename(&from, &to)?;
                moved.push(name.into());
            } else if std::fs::hard_link(&from, &to).is_err() {
                std::fs::copy(&from, &to)?;
            }
        }
        Ok(())
    })();
    if let Err(e) = result {
        for name in &moved {
            let _ = std::fs::rename(stage.join(name), dir.join(name));
        }
        return Err(e);
    }
    Ok(moved)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_set_replaces_its_files_and_keeps_the_users_others() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("out");
        write_set(&dir, &[("a.csv", b"1"), ("b.png", b"2")]).unwrap();
        std::fs::write(dir.join("notes.txt"), b"mine").unwrap();
        std::fs::create_dir(dir.join("sub")).unwrap();
        std::fs::write(dir.join("sub/x"), b"x").unwrap();
        write_set(&dir, &[("a.csv", b"new"), ("b.png", b"new2")]).unwrap();
        assert_eq!(std::fs::read(dir.join("a.csv")).unwrap(), b"new");
        assert_eq!(std::fs::read(dir.join("b.png")).unwrap(), b"new2");
        assert_eq!(std::fs::read(dir.join("notes.txt")).unwrap(), b"mine");
        assert_eq!(std::fs::read(dir.join("sub/x")).unwrap(), b"x");
        let left: Vec<_> = std::fs::read_dir(root.path()).unwrap().collect();
        assert_eq!(left.len(), 1, "nothing staged is left beside it: {left:?}");
    }

    #[test]
    fn a_set_that_cannot_be_written_leaves_the_old_one() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("out");
        write_set(&dir, &[("a.csv", b"1")]).unwrap();
        // A name that cannot be a file fails the staging, before anything is swapped.
        assert!(write_set(&dir, &[("a.csv", b"2"), ("no/such/b", b"3")]).is_err());
        assert_eq!(std::fs::read(dir.join("a.csv")).unwrap(), b"1");
        assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 1);
    }
}

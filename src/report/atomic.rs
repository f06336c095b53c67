//! Write-then-rename, so a reader never sees a partly written output file.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Failure to write an output file.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// The file (or its temporary sibling) could not be created, written or renamed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The output path the caller asked for.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

/// Writes `path` atomically: `body` fills a temporary file in the same directory, which is
/// renamed over `path` only when `body` and the flush succeed. On any failure the
/// temporary file is removed and `path` is left as it was.
///
/// ```
/// use std::io::Write;
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("out.csv");
/// magplan::report::write_atomic(&path, |w| writeln!(w, "a,b")).unwrap();
/// assert_eq!(std::fs::read_to_string(&path).unwrap(), "a,b\n");
/// ```
pub fn write_atomic<F>(path: &Path, body: F) -> Result<(), WriteError>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    let io_err = |source| WriteError::Io {
        path: path.to_path_buf(),
        source,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir).map_err(io_err)?;
    let tmp = tempfile::Builder::new()
        .prefix(".magplan-")
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(io_err)?;
    {
        let mut w = BufWriter::with_capacity(1 << 16, tmp.as_file());
        body(&mut w).map_err(io_err)?;
        w.flush().map_err(io_err)?;
    }
    // tempfile creates 0600 files; an output should get the ordinary permissions a
    // plain `File::create` would (0666 less the umask), so widen it before the rename.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = 0o666 & !current_umask();
        std::fs::set_permissions(tmp.path(), std::fs::Permissions::from_mode(mode))
            .map_err(io_err)?;
    }
    tmp.persist(path).map_err(|e| io_err(e.error))?;
    Ok(())
}

/// The process umask, read without changing it for more than an instant: there is no
/// portable query, so probe with a throwaway file's permissions.
#[cfg(unix)]
fn current_umask() -> u32 {
    use std::os::unix::fs::PermissionsExt;
    static UMASK: std::sync::OnceLock<u32> = std::sync::OnceLock::new();
    *UMASK.get_or_init(|| {
        let probe = std::env::temp_dir().join(format!(".magplan-umask-{}", std::process::id()));
        let mode = std::fs::File::create(&probe)
            .and_then(|f| f.metadata())
            .map(|m| m.permissions().mode() & 0o777)
            .unwrap_or(0o644);
        let _ = std::fs::remove_file(&probe);
        0o666 & !mode
    })
}

/// Encodes `picture` as PNG and writes it atomically.
pub fn write_png(path: &Path, picture: &image::RgbImage) -> Result<(), WriteError> {
    let mut png = Vec::new();
    picture
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|e| WriteError::Io {
            path: path.to_path_buf(),
            source: std::io::Error::other(e),
        })?;
    write_atomic_bytes(path, &png)
}

/// [`write_atomic`] for a ready buffer.
pub fn write_atomic_bytes(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// Writes `files` (name, contents) into the directory `dir` as one set: a reader sees the
/// old set or the new one, never a mix or a part. The files are written into a sibling
/// directory staged beside `dir`, which then takes its place; whatever else the user keeps
/// in `dir` is carried over (files hard-linked or copied, directories moved). On any
/// failure `dir` is left as it was.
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
        .prefix(".magplan-set-")
        .tempdir_in(parent)
        .map_err(io_err)?;
    for (name, bytes) in files {
        std::fs::write(stage.path().join(name), bytes).map_err(io_err)?;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = 0o777 & !current_umask();
        std::fs::set_permissions(stage.path(), std::fs::Permissions::from_mode(mode))
            .map_err(io_err)?;
    }
    if !dir.exists() {
        return std::fs::rename(stage.path(), dir).map_err(io_err);
    }
    // Carry over the user's other entries; directories are moved, so they go back if the
    // swap fails.
    let mut moved: Vec<PathBuf> = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io_err)? {
        let entry = entry.map_err(io_err)?;
        let name = entry.file_name();
        if files.iter().any(|(n, _)| std::ffi::OsStr::new(n) == name) {
            continue;
        }
        let (from, to) = (entry.path(), stage.path().join(&name));
        if entry.file_type().map_err(io_err)?.is_dir() {
            std::fs::rename(&from, &to).map_err(io_err)?;
            moved.push(name.into());
        } else if std::fs::hard_link(&from, &to).is_err() {
            std::fs::copy(&from, &to).map_err(io_err)?;
        }
    }
    let old = tempfile::Builder::new()
        .prefix(".magplan-old-")
        .tempdir_in(parent)
        .map_err(io_err)?;
    let backup = old.path().join("set");
    let swapped = std::fs::rename(dir, &backup).and_then(|()| {
        std::fs::rename(stage.path(), dir).inspect_err(|_| {
            let _ = std::fs::rename(&backup, dir);
        })
    });
    if let Err(e) = swapped {
        for name in &moved {
            let _ = std::fs::rename(stage.path().join(name), dir.join(name));
        }
        return Err(io_err(e));
    }
    // The stage is now `dir`: keep it; the old set goes with `old`.
    let _ = stage.keep();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failing_body_leaves_no_file_behind() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("plan.csv");
        let err = write_atomic(&path, |w| {
            w.write_all(b"half a row")?;
            Err(std::io::Error::other("simulated failure"))
        });
        assert!(err.is_err());
        assert!(!path.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[cfg(unix)]
    #[test]
    fn output_gets_ordinary_permissions_not_tempfiles_0600() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let plain = dir.path().join("plain.txt");
        std::fs::write(&plain, b"x").unwrap();
        let atomic = dir.path().join("atomic.txt");
        write_atomic_bytes(&atomic, b"x").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&atomic), mode(&plain));
    }

    #[test]
    fn png_reads_back_pixel_for_pixel() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.png");
        let pic =
            image::RgbImage::from_fn(7, 5, |x, y| image::Rgb([x as u8 * 30, y as u8 * 50, 9]));
        write_png(&path, &pic).unwrap();
        assert_eq!(image::open(&path).unwrap().to_rgb8(), pic);
    }

    #[test]
    fn replaces_an_existing_file_whole() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        write_atomic_bytes(&path, b"old").unwrap();
        write_atomic_bytes(&path, b"new contents").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new contents");
    }
    #[test]
    fn a_set_replaces_its_files_and_keeps_the_users_others() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("out");
        write_set(&dir, &[("a.json", b"1"), ("b.png", b"2")]).unwrap();
        assert_eq!(std::fs::read(dir.join("a.json")).unwrap(), b"1");
        std::fs::write(dir.join("notes.txt"), b"mine").unwrap();
        std::fs::create_dir(dir.join("sub")).unwrap();
        std::fs::write(dir.join("sub/x"), b"x").unwrap();
        write_set(&dir, &[("a.json", b"new"), ("b.png", b"new2")]).unwrap();
        assert_eq!(std::fs::read(dir.join("a.json")).unwrap(), b"new");
        assert_eq!(std::fs::read(dir.join("b.png")).unwrap(), b"new2");
        assert_eq!(std::fs::read(dir.join("notes.txt")).unwrap(), b"mine");
        assert_eq!(std::fs::read(dir.join("sub/x")).unwrap(), b"x");
        // Nothing staged is left beside it.
        let names: Vec<_> = std::fs::read_dir(root.path()).unwrap().collect();
        assert_eq!(names.len(), 1, "{names:?}");
    }

    #[test]
    fn a_set_that_cannot_be_written_leaves_the_old_one() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("out");
        write_set(&dir, &[("a.json", b"1")]).unwrap();
        // A name that cannot be a file fails the staging, before anything is swapped.
        assert!(write_set(&dir, &[("a.json", b"2"), ("no/such/dir/b", b"3")]).is_err());
        assert_eq!(std::fs::read(dir.join("a.json")).unwrap(), b"1");
        assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 1);
    }
}

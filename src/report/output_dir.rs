//! An output directory written as a set: a reader (or the rig) finds it either as it was
//! or holding the new result complete, never a mix of the two (issue 22, defect 5).
//!
//! A command that writes a directory ([`OutputDir::stage`]) writes every file into a
//! hidden sibling directory on the same filesystem ([`OutputDir::path`]), then
//! [`OutputDir::commit`] swaps that into place:
//!
//! 1. the files of the old directory that are not the command's own kind
//!    ([`OwnFiles`]: a user's notes, another command's outputs) are hard-linked (copied
//!    where links fail) into the staged directory, subdirectories and all, so they are in
//!    both before anything moves;
//! 2. the staged directory and the old one are exchanged in one step (Linux
//!    `renameat2(RENAME_EXCHANGE)`; elsewhere, or where the filesystem refuses it, the old
//!    directory is renamed aside and the staged one renamed in, which leaves a moment
//!    without the directory);
//! 3. the old directory, now at the sibling's name, is removed.
//!
//! Killed before the exchange, the directory is exactly as it was (a hidden
//! `.NAME.magplan-staged-*` sibling may be left behind); killed after it, the directory is
//! the new result, with every file the user had in it. Files of the command's own kind
//! from an earlier result (for example `step_20.png` of a 20-step plan beside a new 8-step
//! plan) never survive: only what this command wrote is there of its kind.
//!
//! Dropping an [`OutputDir`] without committing it (an error part-way, a panic) removes
//! the staged directory and leaves the old one untouched.
//!
//! ```
//! use magplan::report::{OutputDir, OwnFiles, write_atomic_bytes};
//! let root = tempfile::tempdir().unwrap();
//! let dir = root.path().join("out");
//! std::fs::create_dir(&dir).unwrap();
//! std::fs::write(dir.join("notes.txt"), "mine").unwrap();
//! std::fs::write(dir.join("step_09.png"), "an old plan's").unwrap();
//! let own = OwnFiles::new(&["plan.json", "step_*.png"]);
//! let out = OutputDir::stage(&dir, own).unwrap();
//! write_atomic_bytes(&out.path().join("plan.json"), b"{}").unwrap();
//! write_atomic_bytes(&out.path().join("step_01.png"), b"new").unwrap();
//! out.commit().unwrap();
//! let mut names: Vec<String> = std::fs::read_dir(&dir).unwrap()
//!     .map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
//! names.sort();
//! assert_eq!(names, ["notes.txt", "plan.json", "step_01.png"]);
//! ```

use std::path::{Path, PathBuf};

use super::WriteError;

/// The files `magplan plan` writes into its directory.
pub const PLAN_FILES: &[&str] = &[
    "plan.json",
    "plan.csv",
    "program.csv",
    "overview.png",
    "clearance.png",
    "step_*.png",
];

/// The files `magplan bench` writes into its directory.
pub const BENCH_FILES: &[&str] = &["bench.json", "bench.md", "bench.png"];

/// The names of a command's own output files: exact names or patterns with one `*`
/// (`step_*.png`). Of these, only the ones the command writes survive its commit; every
/// other file of the directory is carried over. Names that start with `.magplan-` (the
/// temporary files of [`super::write_atomic`] left by a killed process) count as own.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OwnFiles {
    patterns: Vec<String>,
}

impl OwnFiles {
    /// The patterns, each an exact file name or one with a single `*`.
    pub fn new(patterns: &[&str]) -> Self {
        Self {
            patterns: patterns.iter().map(|p| p.to_string()).collect(),
        }
    }

    /// Whether `name` (a file name, no directory) is of this kind.
    pub fn contains(&self, name: &str) -> bool {
        name.starts_with(".magplan-")
            || self.patterns.iter().any(|p| match p.split_once('*') {
                Some((head, tail)) => {
                    name.len() >= head.len() + tail.len()
                        && name.starts_with(head)
                        && name.ends_with(tail)
                }
                None => name == p,
            })
    }
}

/// An output directory being written as a set (see the module's documentation).
#[derive(Debug)]
pub struct OutputDir {
    /// The directory the result goes to.
    target: PathBuf,
    /// The hidden sibling written into; `None` once committed.
    staged: Option<PathBuf>,
    own: OwnFiles,
}

impl OutputDir {
    /// Starts writing `dir` (created with its parents at [`OutputDir::commit`] if it does
    /// not exist) as a set of files of the kind `own`: makes the staged sibling
    /// directory. `dir` must not be an existing file.
    pub fn stage(dir: &Path, own: OwnFiles) -> Result<Self, WriteError> {
        let io_err = |source| WriteError::Io {
            path: dir.to_path_buf(),
            source,
        };
        if dir.exists() && !dir.is_dir() {
            return Err(io_err(std::io::Error::other(
                "it is a file, not a directory; give a directory with --out",
            )));
        }
        let (parent, name) = split(dir);
        std::fs::create_dir_all(&parent).map_err(io_err)?;
        let staged = tempfile::Builder::new()
            .prefix(&format!(".{name}.magplan-staged-"))
            .tempdir_in(&parent)
            .map_err(io_err)?
            .keep();
        Ok(Self {
            target: dir.to_path_buf(),
            staged: Some(staged),
            own,
        })
    }

    /// Where to write the files: the staged directory.
    pub fn path(&self) -> &Path {
        self.staged
            .as_deref()
            .expect("an OutputDir is used only before commit")
    }

    /// The directory the result goes to.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Swaps the staged directory into place, carrying over the old directory's files that
    /// are not of the command's own kind (see the module's documentation). On failure
    /// before the swap, the directory is left as it was.
    pub fn commit(mut self) -> Result<(), WriteError> {
        let staged = self.staged.take().expect("committed once");
        let io_err = |path: &Path| {
            let path = path.to_path_buf();
            move |source| WriteError::Io { path, source }
        };
        let result = (|| {
            if !self.target.exists() {
                return std::fs::rename(&staged, &self.target).map_err(io_err(&self.target));
            }
            carry_over(&self.target, &staged, &self.own).map_err(io_err(&self.target))?;
            swap(&staged, &self.target).map_err(io_err(&self.target))?;
            // `staged` now names the old directory.
            std::fs::remove_dir_all(&staged).map_err(io_err(&staged))
        })();
        if result.is_err() && staged.exists() && !self.target.exists() {
            // The fallback's two renames failed between them: put the old one back.
            let _ = std::fs::rename(&staged, &self.target);
        }
        if staged.exists() && self.target.exists() {
            let _ = std::fs::remove_dir_all(&staged);
        }
        result
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if let Some(staged) = self.staged.take() {
            let _ = std::fs::remove_dir_all(staged);
        }
    }
}

/// The parent directory (`.` for a bare name) and the last component of `dir`.
fn split(dir: &Path) -> (PathBuf, String) {
    let name = dir
        .file_name()
        .map_or("out".into(), |n| n.to_string_lossy().into_owned());
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    (parent, name)
}

/// Links (or copies) every entry of `old` that is not of the kind `own`, and that the new
/// result does not itself hold, into `staged`, subdirectories recursively.
fn carry_over(old: &Path, staged: &Path, own: &OwnFiles) -> std::io::Result<()> {
    for entry in std::fs::read_dir(old)? {
        let entry = entry?;
        let name = entry.file_name();
        let to = staged.join(&name);
        if own.contains(&name.to_string_lossy()) || to.symlink_metadata().is_ok() {
            continue;
        }
        link_tree(&entry.path(), &to)?;
    }
    Ok(())
}

/// `from` made to exist at `to` too: files hard-linked (copied where that fails),
/// directories recreated with their contents, symbolic links recreated.
fn link_tree(from: &Path, to: &Path) -> std::io::Result<()> {
    let kind = from.symlink_metadata()?.file_type();
    if kind.is_dir() {
        std::fs::create_dir(to)?;
        for entry in std::fs::read_dir(from)? {
            let entry = entry?;
            link_tree(&entry.path(), &to.join(entry.file_name()))?;
        }
        return Ok(());
    }
    #[cfg(unix)]
    if kind.is_symlink() {
        return std::os::unix::fs::symlink(std::fs::read_link(from)?, to);
    }
    if std::fs::hard_link(from, to).is_err() {
        std::fs::copy(from, to)?;
    }
    Ok(())
}

/// Exchanges the directories at `a` and `b`: at once where the system can, else by two
/// renames (through a third name).
fn swap(a: &Path, b: &Path) -> std::io::Result<()> {
    #[cfg(target_os = "linux")]
    if exchange(a, b).is_ok() {
        return Ok(());
    }
    swap_by_renames(a, b)
}

/// [`swap`] by three renames, for systems without an atomic exchange: `b` is missing for
/// a moment.
fn swap_by_renames(a: &Path, b: &Path) -> std::io::Result<()> {
    let aside = a.with_extension("aside");
    std::fs::rename(b, &aside)?;
    if let Err(e) = std::fs::rename(a, b) {
        let _ = std::fs::rename(&aside, b);
        return Err(e);
    }
    std::fs::rename(&aside, a)
}

/// Linux's atomic exchange of two paths (`renameat2` with `RENAME_EXCHANGE`).
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    let c = |p: &Path| {
        CString::new(p.as_os_str().as_bytes()).map_err(|_| std::io::Error::other("NUL in path"))
    };
    let (ca, cb) = (c(a)?, c(b)?);
    // SAFETY: both are valid NUL-terminated paths that live across the call; the call
    // only reads them.
    let rc = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            ca.as_ptr(),
            libc::AT_FDCWD,
            cb.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// Writes `files` (name, bytes) into `dir` as one set ([`OutputDir`]): the named files are
/// the command's own kind, every other entry of `dir` is kept.
///
/// ```
/// let root = tempfile::tempdir().unwrap();
/// let dir = root.path().join("run");
/// magplan::report::write_set(&dir, &[("run.csv", b"frame\n"), ("run.png", b"png")]).unwrap();
/// assert_eq!(std::fs::read(dir.join("run.csv")).unwrap(), b"frame\n");
/// ```
pub fn write_set(dir: &Path, files: &[(&str, &[u8])]) -> Result<(), WriteError> {
    let names: Vec<&str> = files.iter().map(|(name, _)| *name).collect();
    let out = OutputDir::stage(dir, OwnFiles::new(&names))?;
    for (name, bytes) in files {
        super::write_atomic_bytes(&out.path().join(name), bytes)?;
    }
    out.commit()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::write_atomic_bytes;

    fn names(dir: &Path) -> Vec<String> {
        let mut n: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        n.sort();
        n
    }

    fn own() -> OwnFiles {
        OwnFiles::new(&["plan.json", "plan.csv", "step_*.png"])
    }

    /// A directory holding an "old" plan of `steps` steps and a user's files.
    fn old_plan(dir: &Path, steps: usize) {
        std::fs::create_dir_all(dir.join("notes")).unwrap();
        std::fs::write(dir.join("notes/lab.txt"), "mine").unwrap();
        std::fs::write(dir.join("README"), "mine too").unwrap();
        std::fs::write(dir.join("plan.json"), "old").unwrap();
        std::fs::write(dir.join("plan.csv"), "old").unwrap();
        for k in 1..=steps {
            std::fs::write(dir.join(format!("step_{k:02}.png")), "old").unwrap();
        }
    }

    #[test]
    fn patterns_match_names_of_the_kind_only() {
        let o = own();
        for n in ["plan.json", "step_01.png", "step_.png", ".magplan-x.tmp"] {
            assert!(o.contains(n), "{n}");
        }
        for n in ["plan.json.bak", "notes.txt", "step_01.jpg", "xstep_01.png"] {
            assert!(!o.contains(n), "{n}");
        }
    }

    #[test]
    fn a_new_directory_is_created_whole() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("a/b");
        let out = OutputDir::stage(&dir, own()).unwrap();
        write_atomic_bytes(&out.path().join("plan.json"), b"new").unwrap();
        assert!(!dir.exists(), "nothing shows before the commit");
        out.commit().unwrap();
        assert_eq!(names(&dir), ["plan.json"]);
        assert_eq!(names(&root.path().join("a")), ["b"]);
    }

    #[test]
    fn the_old_result_goes_and_the_users_files_stay() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("out");
        old_plan(&dir, 20);
        let out = OutputDir::stage(&dir, own()).unwrap();
        for f in ["plan.json", "plan.csv", "step_01.png", "step_02.png"] {
            write_atomic_bytes(&out.path().join(f), b"new").unwrap();
        }
        out.commit().unwrap();
        assert_eq!(
            names(&dir),
            [
                "README",
                "notes",
                "plan.csv",
                "plan.json",
                "step_01.png",
                "step_02.png"
            ]
        );
        assert_eq!(std::fs::read(dir.join("plan.json")).unwrap(), b"new");
        assert_eq!(
            std::fs::read_to_string(dir.join("notes/lab.txt")).unwrap(),
            "mine"
        );
        // Nothing is left beside it.
        assert_eq!(names(root.path()), ["out"]);
    }

    #[test]
    fn a_failure_between_files_leaves_the_directory_as_it_was() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("out");
        old_plan(&dir, 3);
        let before: Vec<(String, Vec<u8>)> = names(&dir)
            .into_iter()
            .filter(|n| n != "notes")
            .map(|n| (n.clone(), std::fs::read(dir.join(&n)).unwrap()))
            .collect();
        let write = || -> Result<(), WriteError> {
            let out = OutputDir::stage(&dir, own())?;
            write_atomic_bytes(&out.path().join("plan.csv"), b"new")?;
            write_atomic_bytes(&out.path().join("step_01.png"), b"new")?;
            // A failure between files (here, a directory where a file must go).
            std::fs::create_dir(out.path().join("plan.json")).unwrap();
            write_atomic_bytes(&out.path().join("plan.json"), b"new")?;
            out.commit()
        };
        assert!(write().is_err());
        for (n, bytes) in before {
            assert_eq!(std::fs::read(dir.join(&n)).unwrap(), bytes, "{n}");
        }
        assert_eq!(
            names(root.path()),
            ["out"],
            "the staged directory is removed"
        );
    }

    #[test]
    fn a_file_in_the_way_is_refused_by_name() {
        let root = tempfile::tempdir().unwrap();
        let file = root.path().join("out");
        std::fs::write(&file, "x").unwrap();
        let err = OutputDir::stage(&file, own()).unwrap_err().to_string();
        assert!(
            err.contains("out") && err.contains("not a directory"),
            "{err}"
        );
    }

    #[test]
    fn both_swaps_exchange_the_directories() {
        let root = tempfile::tempdir().unwrap();
        let (a, b) = (root.path().join("a"), root.path().join("b"));
        std::fs::create_dir(&a).unwrap();
        std::fs::create_dir(&b).unwrap();
        std::fs::write(a.join("x"), "a").unwrap();
        std::fs::write(b.join("y"), "b").unwrap();
        swap(&a, &b).unwrap();
        assert_eq!((names(&a), names(&b)), (vec!["y".into()], vec!["x".into()]));
        swap_by_renames(&a, &b).unwrap();
        assert_eq!((names(&a), names(&b)), (vec!["x".into()], vec!["y".into()]));
        assert_eq!(names(root.path()), ["a", "b"]);
    }
}

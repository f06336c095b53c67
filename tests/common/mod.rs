//! Helpers shared by the command-line tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// A temporary directory that tests write input files into and read outputs from.
pub struct Dir(tempfile::TempDir);

impl Dir {
    /// A fresh, empty directory, removed when dropped.
    pub fn new() -> Self {
        Self(tempfile::tempdir().unwrap())
    }

    /// Writes `text` to `name` inside the directory and returns its path.
    pub fn file(&self, name: &str, text: &str) -> PathBuf {
        let p = self.path(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    /// The path of `name` inside the directory (not created).
    pub fn path(&self, name: &str) -> PathBuf {
        self.0.path().join(name)
    }
}

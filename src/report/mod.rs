//! Outputs: atomic file writing, full-precision numbers, plan files and pictures.

mod atomic;
mod number;

pub use atomic::{WriteError, write_atomic, write_atomic_bytes, write_png};
pub use number::{push_f64, push_f64_mm_from_m};

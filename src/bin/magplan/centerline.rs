//! `magplan centerline` (SPEC §7).

use crate::exit::{Failure, internal};

/// Arguments of `magplan centerline`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs the command.
pub fn run(_args: Args) -> Result<(), Failure> {
    Err(internal(anyhow::anyhow!(
        "`magplan centerline` is not implemented yet"
    )))
}

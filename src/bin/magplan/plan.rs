//! `magplan plan` (SPEC §7).

use crate::exit::{Failure, internal};

/// Arguments of `magplan plan`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs the command.
pub fn run(_args: Args) -> Result<(), Failure> {
    Err(internal(anyhow::anyhow!(
        "`magplan plan` is not implemented yet"
    )))
}

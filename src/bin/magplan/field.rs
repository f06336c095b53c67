//! `magplan field` (SPEC §7).

use crate::exit::{Failure, internal};

/// Arguments of `magplan field`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs the command.
pub fn run(_args: Args) -> Result<(), Failure> {
    Err(internal(anyhow::anyhow!(
        "`magplan field` is not implemented yet"
    )))
}

// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps ht4d` (placeholder until its issue lands).

use crate::error::{CliError, CliResult};

/// Arguments of `uvdar-hps ht4d`.
#[derive(Debug, clap::Args)]
pub struct Ht4dArgs {}

/// Run the subcommand.
pub fn run(_args: Ht4dArgs) -> CliResult {
    Err(CliError::failure("not implemented yet"))
}

// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps detect` (placeholder until its issue lands).

use crate::error::{CliError, CliResult};

/// Arguments of `uvdar-hps detect`.
#[derive(Debug, clap::Args)]
pub struct DetectArgs {}

/// Run the subcommand.
pub fn run(_args: DetectArgs) -> CliResult {
    Err(CliError::failure("not implemented yet"))
}

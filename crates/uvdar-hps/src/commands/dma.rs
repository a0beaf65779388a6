// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps dma` (placeholder until its issue lands).

use crate::error::{CliError, CliResult};

/// Arguments of `uvdar-hps dma`.
#[derive(Debug, clap::Args)]
pub struct DmaArgs {}

/// Run the subcommand.
pub fn run(_args: DmaArgs) -> CliResult {
    Err(CliError::failure("not implemented yet"))
}

// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps config check FILE`: parse and validate a configuration file.

use std::path::PathBuf;

use crate::config::Config;
use crate::error::{CliError, CliResult};

/// Arguments of `uvdar-hps config`.
#[derive(Debug, clap::Args)]
pub struct ConfigArgs {
    /// What to do.
    #[command(subcommand)]
    pub action: ConfigAction,
}

/// `config` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum ConfigAction {
    /// Check FILE: exit 0 and print `FILE: ok`, or exit 3 with the error and its line/column.
    Check {
        /// The TOML file.
        file: PathBuf,
    },
}

/// Run the subcommand.
pub fn run(args: ConfigArgs) -> CliResult {
    match args.action {
        ConfigAction::Check { file } => match Config::load(&file) {
            Ok(_) => {
                println!("{}: ok", file.display());
                Ok(())
            }
            Err(e @ crate::config::ConfigError::Read { .. }) => {
                Err(CliError::failure(crate::error::chain(&e)))
            }
            Err(e) => Err(CliError::bad_data(crate::error::chain(&e))),
        },
    }
}

// SPDX-License-Identifier: MIT OR Apache-2.0
//! Command-line parsing (clap derive) and dispatch. Each subcommand lives in [`crate::commands`].

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::commands;
use crate::error::{CliError, Exit};

const EXIT_CODES: &str = "\
Exit codes:
  0  success
  1  runtime failure (I/O, device, internal error)
  2  usage error (bad arguments)
  3  bad input data (malformed file, configuration or stream)
  4  daemon unavailable (control socket)
  5  a check failed (outputs differ, self-test failure)";

/// UVDAR on the DE10-Nano: the daemon, its control client and offline tools.
#[derive(Debug, Parser)]
#[command(name = "uvdar-hps", version, after_help = EXIT_CODES)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// All subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// HT4D blinker tracker tools: replay a point stream, benchmark the engines.
    Ht4d(commands::ht4d::Ht4dArgs),
    /// Run the FAST-like detector on a 752×480 8-bit grey PNG and print the detections as JSON.
    Detect(commands::detect::DetectArgs),
    /// DMA-330 microcode tools: assemble and disassemble.
    Dma(commands::dma::DmaArgs),
    /// Offline review of MCAP recordings: info, export, sheet, rerun, recover.
    Review(commands::review::ReviewArgs),
}

/// Parse the command line, run the subcommand and map its result to an exit code.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => Exit::Ok.into(),
        Err(e) => report(&e),
    }
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Ht4d(a) => commands::ht4d::run(a),
        Command::Detect(a) => commands::detect::run(a),
        Command::Dma(a) => commands::dma::run(a),
        Command::Review(a) => commands::review::run(a),
    }
}

fn report(e: &CliError) -> ExitCode {
    eprintln!("uvdar-hps: {}", e.message);
    e.exit.into()
}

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
    /// Run the daemon (board devices, --twin, or --devroot DIR).
    Run(commands::run::RunArgs),
    /// Show the daemon's state and figures.
    Status(commands::status::StatusArgs),
    /// Get or set the FAST thresholds of the FPGA.
    Threshold(commands::threshold::ThresholdArgs),
    /// Capture camera frames into an MCAP file or PNG folder.
    Grab(commands::grab::GrabArgs),
    /// Replay recorded frames through the FPGA (HPS replay source).
    Play(commands::play::PlayArgs),
    /// Start or stop MCAP recording.
    Record(commands::record::RecordArgs),
    /// MT9V034 camera settings (exposure, AEC, flip).
    Camera(commands::camera::CameraArgs),
    /// Configuration file tools.
    Config(commands::config::ConfigArgs),
    /// Bring-up self-test: design ID, bridges, interrupt lines, DMA loopback, u-dma-buf, camera.
    Selftest(commands::selftest::SelftestArgs),
    /// Twin, daemon, HT4D and recorder in one process, scored against the twin's ground truth.
    #[cfg(feature = "twin")]
    Demo(commands::demo::DemoArgs),
    /// Run the FPGA twin as its own process behind a device root (for `run --devroot DIR`).
    #[cfg(feature = "twin")]
    Twin(commands::twin::TwinArgs),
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
        Command::Run(a) => commands::run::run(a),
        Command::Status(a) => commands::status::run(a),
        Command::Threshold(a) => commands::threshold::run(a),
        Command::Grab(a) => commands::grab::run(a),
        Command::Play(a) => commands::play::run(a),
        Command::Record(a) => commands::record::run(a),
        Command::Camera(a) => commands::camera::run(a),
        Command::Config(a) => commands::config::run(a),
        Command::Selftest(a) => commands::selftest::run(a),
        #[cfg(feature = "twin")]
        Command::Demo(a) => commands::demo::run(a),
        #[cfg(feature = "twin")]
        Command::Twin(a) => commands::twin::run(a),
    }
}

fn report(e: &CliError) -> ExitCode {
    eprintln!("uvdar-hps: {}", e.message);
    e.exit.into()
}

// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps run`: the daemon.
//!
//! On the board it reads `/etc/uvdar/uvdar.toml`; `--twin` starts an in-process twin (60 FPS
//! scene), `--devroot DIR` attaches to a separate `uvdar-hps twin --devroot DIR` process.

use std::path::PathBuf;

use crate::error::{CliError, CliResult};
use crate::runner::{self, Setup, Target};

/// Default configuration file on the board.
pub const BOARD_CONFIG: &str = "/etc/uvdar/uvdar.toml";

/// Arguments of `uvdar-hps run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Start an in-process FPGA twin (synthetic scene at 60 FPS) and drive it.
    #[cfg(feature = "twin")]
    #[arg(long, conflicts_with = "devroot")]
    pub twin: bool,
    /// Scene seed of `--twin`.
    #[cfg(feature = "twin")]
    #[arg(long, default_value_t = 1, requires = "twin")]
    pub seed: u64,
    /// Attach to the devroot of a separate `uvdar-hps twin` process.
    #[arg(long, value_name = "DIR")]
    pub devroot: Option<PathBuf>,
    /// Configuration file (default: /etc/uvdar/uvdar.toml on the board, built-in defaults with
    /// --twin/--devroot).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Directory for recordings (overrides recording.directory).
    #[arg(long, value_name = "DIR")]
    pub recordings: Option<PathBuf>,
    /// Control socket (overrides control.socket).
    #[arg(long, value_name = "PATH")]
    pub control_socket: Option<PathBuf>,
    /// The outputs that can be switched on from the command line.
    #[command(flatten)]
    pub outputs: super::common::OutputArgs,
}

/// Run the subcommand.
pub fn run(args: RunArgs) -> CliResult {
    crate::logging::init();
    #[cfg(feature = "twin")]
    let on_twin = args.twin;
    #[cfg(not(feature = "twin"))]
    let on_twin = false;
    let target = match (&args.devroot, on_twin) {
        (Some(d), _) => Target::Devroot(d.clone()),
        #[cfg(feature = "twin")]
        (None, true) => Target::Twin {
            seed: args.seed,
            fast: false,
        },
        _ => Target::Board,
    };
    let config_path = match (&args.config, &target) {
        (Some(p), _) => Some(p.clone()),
        (None, Target::Board) => Some(PathBuf::from(BOARD_CONFIG)),
        (None, _) => None,
    };
    let mut config = runner::load_config(config_path.as_deref())?;
    if let Some(dir) = args.recordings {
        config.recording.directory = dir;
    }
    args.outputs.apply(&mut config)?;
    let socket = args
        .control_socket
        .unwrap_or_else(|| config.control.socket.clone());
    if let Some(parent) = socket.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| {
            CliError::failure(format!(
                "cannot create {}: {e}",
                parent.display(),
                e = crate::error::chain(&e)
            ))
        })?;
    }
    let setup = Setup {
        config,
        config_path,
        socket,
        signals: true,
        observer: None,
    };
    let prepared = runner::prepare(setup, target)?;
    let summary = prepared
        .daemon
        .run()
        .map_err(|e| CliError::failure(crate::error::chain(&e)))?;
    tracing::info!(
        frames = summary.frames,
        dropped = summary.dropped,
        "daemon stopped"
    );
    for f in &summary.recordings {
        tracing::info!(file = %f.display(), "recording finalised");
    }
    #[cfg(feature = "twin")]
    drop(prepared.twin);
    Ok(())
}

// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps camera exposure|aec|flip …`: the MT9V034 over I2C, through the daemon.
//!
//! Not implemented in this build: the daemon answers `unavailable` and this command exits 1.

use serde_json::json;

use super::common::{ControlArgs, TIMEOUT};
use crate::error::CliResult;

/// Arguments of `uvdar-hps camera`.
#[derive(Debug, clap::Args)]
pub struct CameraArgs {
    /// What to change.
    #[command(subcommand)]
    pub action: CameraAction,
}

/// `camera` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum CameraAction {
    /// Exposure time in rows (MT9V034 register 0x0B); without a value, print it.
    Exposure {
        /// New value (1–32765).
        #[arg(value_parser = clap::value_parser!(u16).range(1..=32765))]
        rows: Option<u16>,
        /// Control socket.
        #[command(flatten)]
        control: ControlArgs,
    },
    /// Automatic exposure control on or off.
    Aec {
        /// `on` or `off`.
        #[arg(value_parser = ["on", "off"])]
        state: String,
        /// Control socket.
        #[command(flatten)]
        control: ControlArgs,
    },
    /// Image flip.
    Flip {
        /// `none`, `h`, `v` or `hv`.
        #[arg(value_parser = ["none", "h", "v", "hv"])]
        mode: String,
        /// Control socket.
        #[command(flatten)]
        control: ControlArgs,
    },
}

/// Run the subcommand.
pub fn run(args: CameraArgs) -> CliResult {
    let (cmd, a, control) = match args.action {
        CameraAction::Exposure { rows, control } => {
            ("camera.exposure", json!({ "rows": rows }), control)
        }
        CameraAction::Aec { state, control } => {
            ("camera.aec", json!({ "on": state == "on" }), control)
        }
        CameraAction::Flip { mode, control } => ("camera.flip", json!({ "mode": mode }), control),
    };
    let v = control.call(cmd, a, TIMEOUT)?;
    super::common::print_json(&v)?;
    Ok(())
}

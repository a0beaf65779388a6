// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps camera exposure|aec|flip …`: the MT9V034 over I2C, through the daemon.
//!
//! The daemon owns the sensor (`device.i2c`, or the twin's `DEVROOT/i2c-1.sock`); every
//! subcommand prints the camera's settings afterwards as one JSON line:
//! `{"chip_version":"0x1324","exposure_rows":N,"aec":bool,"flip":"none|h|v|hv"}`.
//! Exit codes: 2 for a refused value, 1 when the camera is unavailable or the bus fails.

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
    /// Automatic exposure control on or off (MT9V034 register 0xAF bit 0); without a value,
    /// print it.
    Aec {
        /// `on` or `off`.
        #[arg(value_parser = ["on", "off"])]
        state: Option<String>,
        /// Control socket.
        #[command(flatten)]
        control: ControlArgs,
    },
    /// Image flip (register 0x0D: `h` column flip, `v` row flip); without a value, print it.
    Flip {
        /// `none`, `h`, `v` or `hv`.
        #[arg(value_parser = ["none", "h", "v", "hv"])]
        mode: Option<String>,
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
            let on = state.map(|s| s == "on");
            ("camera.aec", json!({ "on": on }), control)
        }
        CameraAction::Flip { mode, control } => ("camera.flip", json!({ "mode": mode }), control),
    };
    let v = control.call(cmd, a, TIMEOUT)?;
    super::common::print_json(&v)?;
    Ok(())
}

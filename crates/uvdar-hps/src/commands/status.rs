// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps status [--json] [--watch]`: the daemon's state and figures.

use std::time::Duration;

use serde_json::Value;

use super::common::{map_error, ControlArgs, TIMEOUT};
use crate::error::{CliError, CliResult};
use crate::status::Status;

/// Arguments of `uvdar-hps status`.
#[derive(Debug, clap::Args)]
pub struct StatusArgs {
    /// One JSON object per report (keys: docs/control-protocol.md).
    #[arg(long)]
    pub json: bool,
    /// Report again every second until interrupted.
    #[arg(long)]
    pub watch: bool,
    /// Control socket.
    #[command(flatten)]
    pub control: ControlArgs,
}

/// Run the subcommand.
pub fn run(args: StatusArgs) -> CliResult {
    match report(&args) {
        // `status --watch | head`: the reader is gone, which ends a watch normally.
        Err(e) if e.message == super::common::CLOSED => Ok(()),
        other => other,
    }
}

fn report(args: &StatusArgs) -> CliResult {
    let mut client = args.control.connect(TIMEOUT)?;
    loop {
        let v = client.call("status", Value::Null).map_err(map_error)?;
        if args.json {
            super::common::print_json(&v)?;
        } else {
            let s: Status = serde_json::from_value(v).map_err(|e| {
                CliError::failure(format!(
                    "malformed status from the daemon: {e}",
                    e = crate::error::chain(&e)
                ))
            })?;
            super::common::write_out(&s.render())?;
        }
        if !args.watch {
            return Ok(());
        }
        if !args.json {
            super::common::write_out("\n")?;
        }
        std::thread::sleep(Duration::from_secs(1));
    }
}

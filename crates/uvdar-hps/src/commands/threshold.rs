// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps threshold get [--json]` and `threshold set --marker N [--diff N] [--sun N]`.

use serde_json::{json, Value};

use super::common::{ControlArgs, TIMEOUT};
use crate::error::{CliError, CliResult};
use fpga_regs::Thresholds;

/// Arguments of `uvdar-hps threshold`.
#[derive(Debug, clap::Args)]
pub struct ThresholdArgs {
    /// get or set.
    #[command(subcommand)]
    pub action: ThresholdAction,
}

/// `threshold` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum ThresholdAction {
    /// Print the thresholds in effect.
    Get {
        /// As JSON: {"marker":N,"diff":N,"sun":N}.
        #[arg(long)]
        json: bool,
        /// Control socket.
        #[command(flatten)]
        control: ControlArgs,
    },
    /// Change thresholds (0–255 each, diff <= marker < sun); nothing changes on error.
    Set {
        /// Marker threshold.
        #[arg(long, allow_negative_numbers = true)]
        marker: i64,
        /// Contrast threshold.
        #[arg(long, allow_negative_numbers = true)]
        diff: Option<i64>,
        /// Sun threshold.
        #[arg(long, allow_negative_numbers = true)]
        sun: Option<i64>,
        /// Control socket.
        #[command(flatten)]
        control: ControlArgs,
    },
}

fn print(v: &Value, as_json: bool) -> CliResult {
    let t: Thresholds = serde_json::from_value(v.clone()).map_err(|e| {
        CliError::failure(format!(
            "malformed thresholds from the daemon: {e}",
            e = crate::error::chain(&e)
        ))
    })?;
    if as_json {
        super::common::print_json(v)?;
    } else {
        println!("marker {} diff {} sun {}", t.marker, t.diff, t.sun);
    }
    Ok(())
}

/// Run the subcommand.
pub fn run(args: ThresholdArgs) -> CliResult {
    match args.action {
        ThresholdAction::Get { json, control } => {
            print(&control.call("threshold.get", Value::Null, TIMEOUT)?, json)
        }
        ThresholdAction::Set {
            marker,
            diff,
            sun,
            control,
        } => {
            // Ranges are checked here too, so a typo fails without a daemon; the relations are
            // the daemon's to check (it knows the values that are not given).
            for (name, v) in [("marker", Some(marker)), ("diff", diff), ("sun", sun)] {
                if let Some(v) = v.filter(|v| !(0..=255).contains(v)) {
                    return Err(CliError::usage(format!(
                        "{name} threshold {v} is outside 0..=255"
                    )));
                }
            }
            let mut a = json!({ "marker": marker });
            if let Some(d) = diff {
                a["diff"] = d.into();
            }
            if let Some(s) = sun {
                a["sun"] = s.into();
            }
            print(&control.call("threshold.set", a, TIMEOUT)?, false)
        }
    }
}

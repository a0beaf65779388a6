// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps record start [--out DIR]` and `record stop`.

use std::path::PathBuf;

use serde_json::{json, Value};

use super::common::{ControlArgs, TIMEOUT};
use crate::error::CliResult;

/// Arguments of `uvdar-hps record`.
#[derive(Debug, clap::Args)]
pub struct RecordArgs {
    /// start or stop.
    #[command(subcommand)]
    pub action: RecordAction,
}

/// `record` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum RecordAction {
    /// Start recording (MCAP) into DIR (default: recording.directory of the configuration).
    Start {
        /// Output directory, as the daemon sees it.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Control socket.
        #[command(flatten)]
        control: ControlArgs,
    },
    /// Stop recording and finish the file.
    Stop {
        /// Control socket.
        #[command(flatten)]
        control: ControlArgs,
    },
}

/// Run the subcommand.
pub fn run(args: RecordArgs) -> CliResult {
    match args.action {
        RecordAction::Start { out, control } => {
            let a = match out {
                Some(d) => json!({ "dir": absolute(d) }),
                None => Value::Null,
            };
            let v = control.call("record.start", a, TIMEOUT)?;
            println!("recording to {}", v["file"].as_str().unwrap_or("?"));
        }
        RecordAction::Stop { control } => {
            // Finishing a file flushes the last chunk to the card: allow for a slow one.
            let v = control.call("record.stop", Value::Null, TIMEOUT * 6)?;
            for f in v["files"].as_array().into_iter().flatten() {
                println!("finished {}", f.as_str().unwrap_or("?"));
            }
        }
    }
    Ok(())
}

/// The daemon resolves paths against its own working directory: send absolute ones.
pub fn absolute(p: PathBuf) -> PathBuf {
    std::path::absolute(&p).unwrap_or(p)
}

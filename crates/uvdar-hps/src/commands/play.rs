// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps play FILE.mcap|DIR [--loop] [--fps N]` and `play --stop`.

use std::path::PathBuf;

use serde_json::{json, Value};

use super::common::{ControlArgs, TIMEOUT};
use super::record::absolute;
use crate::error::{CliError, CliResult};

/// Arguments of `uvdar-hps play`.
#[derive(Debug, clap::Args)]
pub struct PlayArgs {
    /// An MCAP recording with /camera/image, or a folder of 752×480 grey PNGs.
    #[arg(required_unless_present = "stop")]
    pub input: Option<PathBuf>,
    /// Start again at the end.
    #[arg(long = "loop")]
    pub looped: bool,
    /// Replay rate limit (frames per second); default: as the FPGA consumes them.
    #[arg(long)]
    pub fps: Option<f64>,
    /// Stop a replay and switch back to the camera.
    #[arg(long, conflicts_with_all = ["input", "looped", "fps"])]
    pub stop: bool,
    /// Control socket.
    #[command(flatten)]
    pub control: ControlArgs,
}

/// Run the subcommand.
pub fn run(args: PlayArgs) -> CliResult {
    if args.stop {
        let v = args.control.call("play.stop", Value::Null, TIMEOUT)?;
        println!(
            "{}",
            if v["stopped"].as_bool() == Some(true) {
                "stopped"
            } else {
                "not playing"
            }
        );
        return Ok(());
    }
    let input = args
        .input
        .ok_or_else(|| CliError::usage("play needs FILE.mcap or DIR"))?;
    let mut a = json!({ "path": absolute(input), "loop": args.looped });
    if let Some(f) = args.fps {
        a["fps"] = f.into();
    }
    let v = args.control.call("play", a, TIMEOUT * 6)?;
    println!(
        "playing {} frames{}",
        v["frames"],
        if args.looped { " in a loop" } else { "" }
    );
    Ok(())
}

// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps grab --frames N | --seconds S [--out FILE.mcap | --png DIR]`.

use std::path::PathBuf;
use std::time::Duration;

use serde_json::json;

use super::common::{map_error, ControlArgs, TIMEOUT};
use super::record::absolute;
use crate::error::{CliError, CliResult};

/// Arguments of `uvdar-hps grab`.
#[derive(Debug, clap::Args)]
#[command(group = clap::ArgGroup::new("amount").required(true).args(["frames", "seconds"]))]
#[command(group = clap::ArgGroup::new("dest").args(["out", "png"]))]
pub struct GrabArgs {
    /// Number of frames (1–1000).
    #[arg(long)]
    pub frames: Option<u64>,
    /// Capture for this many seconds (at most 16.6).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Write one MCAP file with /camera/image (default: grab.mcap in the daemon's recordings
    /// directory; paths must lie inside it).
    #[arg(long, value_name = "FILE.mcap")]
    pub out: Option<PathBuf>,
    /// Write frame_NNNNNN.png files into DIR instead.
    #[arg(long, value_name = "DIR")]
    pub png: Option<PathBuf>,
    /// Control socket.
    #[command(flatten)]
    pub control: ControlArgs,
}

/// Run the subcommand.
pub fn run(args: GrabArgs) -> CliResult {
    let mut a = json!({});
    if let Some(n) = args.frames {
        a["frames"] = n.into();
    }
    if let Some(s) = args.seconds {
        a["seconds"] = s.into();
    }
    match (args.out, args.png) {
        (_, Some(d)) => a["png"] = json!(absolute(d)),
        (Some(f), None) => a["out"] = json!(absolute(f)),
        // Relative: the daemon puts it in its recordings directory.
        (None, None) => a["out"] = json!("grab.mcap"),
    }
    let mut client = args.control.connect(TIMEOUT)?;
    // The reply comes when the frames are written: up to ~17 s of frames plus encoding.
    client
        .set_timeout(Duration::from_secs(60))
        .map_err(map_error)?;
    let v = client.call("grab", a).map_err(map_error)?;
    let frames = v["frames"].as_u64().unwrap_or(0);
    println!(
        "grabbed {frames} frames to {} ({} skipped)",
        v["path"].as_str().unwrap_or("?"),
        v["skipped"].as_u64().unwrap_or(0)
    );
    if frames == 0 {
        return Err(CliError::failure(
            "no frames arrived (is the camera running?)",
        ));
    }
    Ok(())
}

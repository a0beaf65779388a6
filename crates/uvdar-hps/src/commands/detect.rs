// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps detect IMAGE.png [--config CONFIG.json]`: run the FAST-like detector on one
//! 752×480 8-bit grey PNG and print the detections in the shared vectors' `expected.json` form:
//! `{"points": [[x, y], ...], "sun_points": [[x, y], ...], "published": bool}`.
//!
//! The configuration file is the vectors' `config.json`: optional `threshold` (default 200;
//! `threshold_diff` follows as threshold / 2), `threshold_diff`, `threshold_sun` (default 150)
//! and `mask` (a PNG path relative to the configuration file; 0 = ignore the pixel as a centre).

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use fast_detect::{DetectError, Detections, Detector, DetectorConfig, Point};
use fpga_regs::map::{FRAME_HEIGHT, FRAME_WIDTH};

use crate::error::{CliError, CliResult};
use crate::input::{load_frame_png, read_regular, InputError};

/// Arguments of `uvdar-hps detect`.
#[derive(Debug, clap::Args)]
pub struct DetectArgs {
    /// The frame: a 752×480 8-bit greyscale PNG.
    pub image: PathBuf,
    /// Detector configuration (JSON: threshold, threshold_diff, threshold_sun, mask).
    #[arg(long, value_name = "CONFIG.json")]
    pub config: Option<PathBuf>,
}

/// Errors of `uvdar-hps detect`.
#[derive(Debug, thiserror::Error)]
pub enum DetectCmdError {
    /// The image, the mask or the configuration file was refused (cannot be read: exit 1;
    /// not a regular file, too large, not a 752×480 grey PNG: exit 3).
    #[error(transparent)]
    Input(#[from] InputError),
    /// The configuration is not valid JSON of the expected shape (exit 3).
    #[error("bad detector configuration {}: {reason}", path.display())]
    Config {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A threshold is outside 0..=255 (exit 3).
    #[error("{key} = {value} is outside 0..=255")]
    ThresholdRange {
        /// The configuration key.
        key: &'static str,
        /// The value given.
        value: i64,
    },
    /// The detector refused the input (exit 3).
    #[error("detector")]
    Detect(#[source] DetectError),
}

impl From<DetectCmdError> for CliError {
    fn from(e: DetectCmdError) -> Self {
        let message = crate::error::chain(&e);
        match e {
            DetectCmdError::Input(InputError::Io { .. }) => CliError::failure(message),
            _ => CliError::bad_data(message),
        }
    }
}

/// Largest detector configuration file read.
const CONFIG_MAX_BYTES: u64 = 64 << 10;

#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig {
    threshold: Option<i64>,
    threshold_diff: Option<i64>,
    threshold_sun: Option<i64>,
    mask: Option<PathBuf>,
}

fn threshold(key: &'static str, value: i64) -> Result<u8, DetectCmdError> {
    u8::try_from(value).map_err(|_| DetectCmdError::ThresholdRange { key, value })
}

/// Read a configuration file: the detector configuration and the mask path, if any.
fn load_config(path: &Path) -> Result<(DetectorConfig, Option<PathBuf>), DetectCmdError> {
    let bytes = read_regular(path, CONFIG_MAX_BYTES)?;
    let raw: RawConfig = serde_json::from_slice(&bytes).map_err(|e| DetectCmdError::Config {
        path: path.into(),
        reason: crate::error::chain(&e),
    })?;
    let t = raw
        .threshold
        .map_or(Ok(DetectorConfig::DEFAULT_THRESHOLD), |v| {
            threshold("threshold", v)
        })?;
    let mut cfg = DetectorConfig::from_threshold(t);
    if let Some(v) = raw.threshold_diff {
        cfg.threshold_diff = threshold("threshold_diff", v)?;
    }
    if let Some(v) = raw.threshold_sun {
        cfg.threshold_sun = threshold("threshold_sun", v)?;
    }
    let base = path.parent().unwrap_or(Path::new("."));
    Ok((cfg, raw.mask.map(|m| base.join(m))))
}

/// Detect on the frame at `image` with an optional configuration file.
pub fn detect_file(image: &Path, config: Option<&Path>) -> Result<Detections, DetectCmdError> {
    let (cfg, mask_path) = match config {
        Some(p) => load_config(p)?,
        None => (DetectorConfig::default(), None),
    };
    let frame = load_frame_png(image)?;
    let mask = mask_path.as_deref().map(load_frame_png).transpose()?;
    let mut detector =
        Detector::new(cfg, FRAME_WIDTH, FRAME_HEIGHT).map_err(DetectCmdError::Detect)?;
    detector
        .detect(&frame, mask.as_deref())
        .map_err(DetectCmdError::Detect)
}

fn json_points(out: &mut String, points: &[Point]) {
    out.push('[');
    for (k, p) in points.iter().enumerate() {
        if k > 0 {
            out.push_str(", ");
        }
        out.push_str(&format!("[{}, {}]", p.x, p.y));
    }
    out.push(']');
}

/// The detections as one line of JSON, formatted exactly like the vectors' `expected.json`.
pub fn to_json(d: &Detections) -> String {
    let mut s = String::from("{\"points\": ");
    json_points(&mut s, &d.points);
    s.push_str(", \"sun_points\": ");
    json_points(&mut s, &d.sun_points);
    s.push_str(&format!(", \"published\": {}}}", d.published));
    s
}

/// Run the subcommand.
pub fn run(args: DetectArgs) -> CliResult {
    let detections = detect_file(&args.image, args.config.as_deref())?;
    let mut stdout = io::stdout().lock();
    match writeln!(stdout, "{}", to_json(&detections)).and_then(|()| stdout.flush()) {
        // A closed pipe (`| head`) is not a failure of the command.
        Err(e) if e.kind() != io::ErrorKind::BrokenPipe => Err(CliError::failure(format!(
            "cannot write to stdout: {e}",
            e = crate::error::chain(&e)
        ))),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_matches_the_vector_format() {
        let d = Detections {
            points: vec![Point { x: 1, y: 2 }, Point { x: 30, y: 40 }],
            sun_points: vec![],
            published: true,
            raw_markers: vec![],
        };
        assert_eq!(
            to_json(&d),
            r#"{"points": [[1, 2], [30, 40]], "sun_points": [], "published": true}"#
        );
    }

    #[test]
    fn threshold_range_and_exit_codes() {
        assert_eq!(threshold("threshold", 255).unwrap(), 255);
        let e = threshold("threshold_sun", 256).unwrap_err();
        assert_eq!(
            crate::error::chain(&e),
            "threshold_sun = 256 is outside 0..=255"
        );
        assert_eq!(CliError::from(e).exit, crate::error::Exit::BadData);
        let e = detect_file(Path::new("/nonexistent/frame.png"), None).unwrap_err();
        let cli = CliError::from(e);
        assert_eq!(cli.exit, crate::error::Exit::Failure);
        assert!(
            cli.message
                .starts_with("cannot read /nonexistent/frame.png: "),
            "{}",
            cli.message
        );
        assert!(threshold("threshold", -1).is_err());
    }
}

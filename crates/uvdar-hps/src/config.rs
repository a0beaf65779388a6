// SPDX-License-Identifier: MIT OR Apache-2.0
//! The daemon's configuration file (`/etc/uvdar/uvdar.toml` on the board).
//!
//! TOML through serde with unknown keys rejected, so a typo is an error instead of a silently
//! ignored setting. Every field has a default; `config/uvdar.toml` in the repository documents
//! them and is checked against [`Config::default`] by the tests. Parse errors carry the line and
//! column of the offending text.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::thresholds::Thresholds;

/// Errors of loading or validating a configuration.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The TOML is malformed, has unknown keys or a value of the wrong type.
    #[error("{path}:{line}:{column}: {message}")]
    Parse {
        /// The file (or `<string>`).
        path: PathBuf,
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        column: usize,
        /// What is wrong, from the TOML parser.
        message: String,
    },
    /// A value is well-formed but not acceptable.
    #[error("{path}: {key} = {value}: {reason}")]
    Invalid {
        /// The file (or `<string>`).
        path: PathBuf,
        /// The dotted key.
        key: &'static str,
        /// The value given, as text.
        value: String,
        /// Why it is refused.
        reason: &'static str,
    },
}

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Device nodes of the hardware backend.
    pub device: DeviceConfig,
    /// FAST thresholds written to the FPGA at start and on SIGHUP.
    pub thresholds: Thresholds,
    /// Post-processing of the FPGA's detection words.
    pub detection: DetectionConfig,
    /// HT4D blinker tracker.
    pub tracker: TrackerConfig,
    /// MCAP recording.
    pub recording: RecordingConfig,
    /// The control socket.
    pub control: ControlConfig,
    /// Queue and ring sizes, timeouts.
    pub pipeline: PipelineConfig,
    /// The MT9V034 camera's control interface.
    pub camera: CameraConfig,
}

/// The MT9V034 on `device.i2c`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraConfig {
    /// 7-bit I²C address of the sensor.
    pub address: u8,
    /// Refuse to start when the sensor is missing or its chip version is not 0x1324 (else a
    /// warning, and the `camera` commands answer `unavailable`).
    pub required: bool,
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            address: crate::camera::mt9v034::DEFAULT_ADDRESS,
            required: false,
        }
    }
}

/// Device nodes used on the board (the twin's devroot replaces all of them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DeviceConfig {
    /// The uvdar_irq kernel module's character device.
    pub irq: PathBuf,
    /// Physical memory, for the register windows (needs CAP_SYS_RAWIO).
    pub mem: PathBuf,
    /// The u-dma-buf device name (`/dev/<name>`, `/sys/class/u-dma-buf/<name>`).
    pub udmabuf: String,
    /// How the u-dma-buf is mapped: its device node, cached with explicit syncs (`device`), or
    /// `/dev/mem` uncached (`mem`, the bring-up fallback).
    pub udmabuf_access: UdmabufAccess,
    /// The I²C bus of the MT9V034 camera.
    pub i2c: PathBuf,
}

impl Default for DeviceConfig {
    fn default() -> Self {
        Self {
            irq: "/dev/uvdar-irq".into(),
            mem: "/dev/mem".into(),
            udmabuf: "udmabuf0".into(),
            udmabuf_access: UdmabufAccess::Device,
            i2c: "/dev/i2c-1".into(),
        }
    }
}

/// How the daemon maps the u-dma-buf (docs/daemon.md, "u-dma-buf access").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum UdmabufAccess {
    /// `/dev/<udmabuf>` without `O_SYNC` (cached), synced per transfer by ioctl.
    Device,
    /// `/dev/mem` at the buffer's `phys_addr` with `O_SYNC` (uncached, slower reads).
    Mem,
}

/// Post-processing of the detection words, as the FPGA ROS driver does it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectionConfig {
    /// Markers closer than this (px) are merged into one.
    pub concentration_distance: u32,
    /// Markers closer than this (px) to a sun point are dropped.
    pub sun_distance: u32,
    /// At most this many markers per frame go to the tracker.
    pub max_markers: usize,
    /// At most this many sun points per frame are used.
    pub max_sun_points: usize,
}

impl Default for DetectionConfig {
    fn default() -> Self {
        Self {
            concentration_distance: 5,
            sun_distance: 8,
            max_markers: 30,
            max_sun_points: 6000,
        }
    }
}

/// HT4D parameters (the FPGA launch file's values by default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerConfig {
    /// Frames kept in the accumulator.
    pub accumulator_length: usize,
    /// Speed bins.
    pub pitch_steps: usize,
    /// Direction bins.
    pub yaw_steps: usize,
    /// Maximum expected motion, px per frame.
    pub max_pixel_shift: usize,
    /// Half side of the suppression square around known points.
    pub nullify_radius: usize,
    /// Outlier distance in signal retrieval.
    pub reasonable_radius: usize,
    /// Allowed bit errors when matching a sequence.
    pub allowed_ber_per_seq: usize,
    /// Interpret the sequence file as Manchester code.
    pub manchester_code: bool,
    /// Blink sequences, upstream file format (the twin supplies its own in `run --twin`).
    pub sequence_file: PathBuf,
    /// Compute results every N frames (1 = every frame; upstream ran at 10 Hz ≈ every 6).
    pub results_every: u32,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            accumulator_length: 14,
            pitch_steps: 16,
            yaw_steps: 16,
            max_pixel_shift: 4,
            nullify_radius: 5,
            reasonable_radius: 6,
            allowed_ber_per_seq: 0,
            manchester_code: false,
            sequence_file: "/etc/uvdar/sequences.txt".into(),
            results_every: 1,
        }
    }
}

/// MCAP recording settings (reloaded on SIGHUP; they apply from the next file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecordingConfig {
    /// Start recording as soon as frames flow.
    pub autostart: bool,
    /// Where recordings go.
    pub directory: PathBuf,
    /// Record every Nth camera image (detections and blinkers are always recorded).
    pub image_every: u32,
    /// Chunk compression: `lz4`, `zstd` or `none`.
    pub compression: String,
    /// Start a new file after this many MiB (0 = never).
    pub rotate_mib: u64,
    /// Start a new file after this many seconds (0 = never).
    pub rotate_seconds: u64,
    /// Stop recording when the file system has less free space than this (MiB).
    pub min_free_mib: u64,
}

impl Default for RecordingConfig {
    fn default() -> Self {
        Self {
            autostart: false,
            directory: "/var/lib/uvdar/recordings".into(),
            image_every: 2,
            compression: "lz4".into(),
            rotate_mib: 1024,
            rotate_seconds: 0,
            min_free_mib: 256,
        }
    }
}

/// The control socket.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlConfig {
    /// Socket path (overridden by `--control-socket`).
    pub socket: PathBuf,
    /// Largest request line accepted, in bytes.
    pub max_request_bytes: usize,
    /// A client that sends no complete request for this long is disconnected.
    pub client_timeout_ms: u64,
    /// Further connections beyond this many are refused (after the longest-idle client made
    /// room).
    pub max_clients: usize,
    /// Members of this group (name or numeric gid; empty: none) may change state over the
    /// socket, besides root and the daemon's own user. Reading state needs the socket's group.
    pub admin_group: String,
    /// `play` reads replay input from here (or from the recordings directory).
    pub replay_directory: PathBuf,
}

impl Default for ControlConfig {
    fn default() -> Self {
        Self {
            socket: "/run/uvdar/control.sock".into(),
            max_request_bytes: 64 * 1024,
            client_timeout_ms: 5000,
            max_clients: 16,
            admin_group: String::new(),
            replay_directory: "/var/lib/uvdar/replay".into(),
        }
    }
}

/// Queue and ring sizes and timeouts of the pipeline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PipelineConfig {
    /// Frame slots in the u-dma-buf ring.
    pub ring_slots: usize,
    /// Frames waiting for the tracker; more are dropped and counted.
    pub tracker_queue: usize,
    /// Messages waiting for the recorder; more are dropped and counted.
    pub recorder_queue: usize,
    /// No frame for this long means the pipeline is degraded (and the watchdog is not fed).
    pub frame_timeout_ms: u64,
}

impl Default for PipelineConfig {
    fn default() -> Self {
        Self {
            ring_slots: 8,
            tracker_queue: 4,
            recorder_queue: 64,
            frame_timeout_ms: 500,
        }
    }
}

impl Config {
    /// Read and validate a configuration file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_owned(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parse and validate configuration text; `path` is only used in messages.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ConfigError> {
        let config: Config = toml::from_str(text).map_err(|e| {
            let (line, column) = e.span().map_or((1, 1), |s| line_column(text, s.start));
            ConfigError::Parse {
                path: path.to_owned(),
                line,
                column,
                message: e.message().trim_end_matches('.').to_owned(),
            }
        })?;
        config.validate(path)?;
        Ok(config)
    }

    /// Check the relations that serde cannot express.
    pub fn validate(&self, path: &Path) -> Result<(), ConfigError> {
        let invalid = |key, value: &dyn std::fmt::Display, reason| ConfigError::Invalid {
            path: path.to_owned(),
            key,
            value: value.to_string(),
            reason,
        };
        let d = &self.detection;
        if d.max_markers == 0 {
            return Err(invalid(
                "detection.max_markers",
                &d.max_markers,
                "must be at least 1",
            ));
        }
        let t = &self.tracker;
        if t.results_every == 0 {
            return Err(invalid(
                "tracker.results_every",
                &t.results_every,
                "must be at least 1",
            ));
        }
        if t.pitch_steps * t.yaw_steps > 256 {
            return Err(invalid(
                "tracker.pitch_steps",
                &t.pitch_steps,
                "pitch_steps × yaw_steps must not exceed 256",
            ));
        }
        let r = &self.recording;
        if !matches!(r.compression.as_str(), "lz4" | "zstd" | "none") {
            return Err(invalid(
                "recording.compression",
                &r.compression,
                "use lz4, zstd or none",
            ));
        }
        if r.image_every == 0 {
            return Err(invalid(
                "recording.image_every",
                &r.image_every,
                "must be at least 1",
            ));
        }
        let c = &self.control;
        if c.max_request_bytes < 256 {
            return Err(invalid(
                "control.max_request_bytes",
                &c.max_request_bytes,
                "must be at least 256",
            ));
        }
        if c.max_clients == 0 {
            return Err(invalid(
                "control.max_clients",
                &c.max_clients,
                "must be at least 1",
            ));
        }
        let p = &self.pipeline;
        if p.ring_slots < 2 {
            return Err(invalid(
                "pipeline.ring_slots",
                &p.ring_slots,
                "must be at least 2",
            ));
        }
        if p.tracker_queue == 0 || p.recorder_queue == 0 {
            return Err(invalid(
                "pipeline.tracker_queue",
                &p.tracker_queue,
                "queues need 1 slot",
            ));
        }
        if p.frame_timeout_ms < 20 {
            return Err(invalid(
                "pipeline.frame_timeout_ms",
                &p.frame_timeout_ms,
                "must be at least 20 (one frame is 16.7 ms)",
            ));
        }
        if self.camera.address > 0x7F {
            return Err(invalid(
                "camera.address",
                &self.camera.address,
                "must be a 7-bit i2c address (0x00-0x7f)",
            ));
        }
        Ok(())
    }
}

/// 1-based line and column of byte offset `at` in `text` (columns count characters).
fn line_column(text: &str, at: usize) -> (usize, usize) {
    let at = at.min(text.len());
    let before = text.get(..at).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Config, ConfigError> {
        Config::parse(text, Path::new("test.toml"))
    }

    #[test]
    fn empty_file_gives_defaults() {
        assert_eq!(parse("").unwrap(), Config::default());
    }

    #[test]
    fn documented_default_file_matches_the_defaults() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/uvdar.toml");
        let c = Config::load(&path).unwrap();
        assert_eq!(c, Config::default());
    }

    #[test]
    fn unknown_key_is_rejected_with_line_and_column() {
        let e = parse("[tracker]\naccumulator_length = 14\n  pich_steps = 3\n").unwrap_err();
        match e {
            ConfigError::Parse {
                line,
                column,
                message,
                ..
            } => {
                assert_eq!((line, column), (3, 3), "{message}");
                assert!(message.contains("pich_steps"), "{message}");
            }
            other => panic!("unexpected {other}"),
        }
    }

    #[test]
    fn wrong_type_and_bad_thresholds_are_parse_errors() {
        let e = parse("[pipeline]\nring_slots = \"eight\"\n").unwrap_err();
        assert!(matches!(e, ConfigError::Parse { line: 2, .. }), "{e}");
        let e = parse("[thresholds]\nmarker = 100\ndiff = 120\nsun = 240\n").unwrap_err();
        assert!(e.to_string().contains("diff threshold 120"), "{e}");
    }

    #[test]
    fn invalid_values_name_the_key() {
        let e = parse("[recording]\ncompression = \"gzip\"\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "test.toml: recording.compression = gzip: use lz4, zstd or none"
        );
        let e = parse("[tracker]\npitch_steps = 32\nyaw_steps = 16\n").unwrap_err();
        assert!(e.to_string().contains("tracker.pitch_steps"), "{e}");
        let e = parse("[pipeline]\nring_slots = 1\n").unwrap_err();
        assert!(e.to_string().contains("pipeline.ring_slots"), "{e}");
    }

    #[test]
    fn line_column_counts_from_one() {
        assert_eq!(line_column("abc", 0), (1, 1));
        assert_eq!(line_column("a\nbc", 3), (2, 2));
        assert_eq!(line_column("a\nbc", 99), (2, 3));
    }
}

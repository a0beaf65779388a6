// SPDX-License-Identifier: MIT OR Apache-2.0
//! The daemon's configuration file (`/etc/uvdar/uvdar.toml` on the board).
//!
//! TOML through serde with unknown keys rejected, so a typo is an error instead of a silently
//! ignored setting. Every field has a default; `config/uvdar.toml` in the repository documents
//! them and is checked against [`Config::default`] by the tests. Parse errors carry the line and
//! column of the offending text.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use fpga_regs::Thresholds;

/// Errors of loading or validating a configuration.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read {path}")]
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
        reason: String,
    },
    /// The `[ros]` section is not acceptable.
    #[error("{path}")]
    Ros {
        /// The file (or `<string>`).
        path: PathBuf,
        /// What is wrong.
        #[source]
        source: RosSectionError,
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
    /// ROS 1 output to the flight computer (docs/ros.md).
    pub ros: RosSection,
    /// The live view: a Foxglove WebSocket server (docs/live-view.md).
    pub live: uvdar_live::LiveConfig,
}

/// `[ros]`: the ROS 1 publisher (a drop-in for uvdar_core's blink processor, docs/ros.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RosSection {
    /// Publish to the flight computer's ROS (also enabled by `--ros-master`).
    pub enabled: bool,
    /// The flight computer's master, `http://host:port/`.
    pub master_uri: String,
    /// The UAV's name: the topics are `/<uav_name>/uvdar/...`.
    pub uav_name: String,
    /// The node's global name; empty: `/<uav_name>/uvdar_hps`.
    pub node_name: String,
    /// The host written into the node's URIs (ROS_IP / ROS_HOSTNAME semantics): the board's
    /// address on the link to the flight computer, or a name the flight computer resolves.
    pub advertise: String,
    /// The address the node listens on; empty: `advertise` (resolved). Never 0.0.0.0.
    pub bind: String,
    /// Slave-API (XML-RPC) port; 0: any free port.
    pub xmlrpc_port: u16,
    /// TCPROS port; 0: any free port.
    pub tcpros_port: u16,
    /// Camera images per second on `image_topic`; 0: the image topic is off.
    pub image_hz: f64,
    /// Topic of the blinkers; empty: `/<uav_name>/uvdar/blinkers_seen`.
    pub blinkers_topic: String,
    /// Topic of the frame-rate estimate; empty: `/<uav_name>/uvdar/estimated_framerate`.
    pub framerate_topic: String,
    /// Topic of the per-frame markers.
    pub markers_topic: String,
    /// Topic of the per-frame sun points.
    pub sun_pts_topic: String,
    /// Topic of the camera images.
    pub image_topic: String,
}

impl Default for RosSection {
    fn default() -> Self {
        let t = uvdar_ros::RosTopics::defaults("uav1");
        Self {
            enabled: false,
            master_uri: "http://127.0.0.1:11311/".into(),
            uav_name: "uav1".into(),
            node_name: String::new(),
            advertise: "127.0.0.1".into(),
            bind: String::new(),
            xmlrpc_port: 0,
            tcpros_port: 0,
            image_hz: 0.0,
            blinkers_topic: String::new(),
            framerate_topic: String::new(),
            markers_topic: t.markers,
            sun_pts_topic: t.sun_pts,
            image_topic: t.image,
        }
    }
}

impl RosSection {
    /// `--ros-master URI --uav-name NAME`: enabled with that master and UAV name, validated.
    pub fn enable(&mut self, master_uri: &str, uav_name: &str) -> Result<(), RosSectionError> {
        self.enabled = true;
        self.master_uri = master_uri.to_owned();
        self.uav_name = uav_name.to_owned();
        self.validate()
    }

    /// Checks the names, addresses and rates (whether or not the section is enabled).
    pub fn validate(&self) -> Result<(), RosSectionError> {
        // The sensor's size only enters the messages.
        self.to_ros_config(1, 1).map(|_| ())
    }

    /// The node's settings for a `width`×`height` sensor, validated (names, addresses, rates).
    pub fn to_ros_config(
        &self,
        width: u32,
        height: u32,
    ) -> Result<uvdar_ros::RosConfig, RosSectionError> {
        if !uvdar_ros::config::is_uav_name(&self.uav_name) {
            return Err(RosSectionError::Ros(uvdar_ros::ConfigError::UavName(
                self.uav_name.clone(),
            )));
        }
        let mut c = uvdar_ros::RosConfig::new(&self.master_uri, &self.uav_name, width, height);
        if !self.node_name.is_empty() {
            c.node_name.clone_from(&self.node_name);
        }
        c.advertise.clone_from(&self.advertise);
        if !self.bind.is_empty() {
            c.bind = Some(
                self.bind
                    .parse()
                    .map_err(|_| RosSectionError::Bind(self.bind.clone()))?,
            );
        }
        c.xmlrpc_port = self.xmlrpc_port;
        c.tcpros_port = self.tcpros_port;
        c.image_hz = self.image_hz;
        for (dst, src) in [
            (&mut c.topics.blinkers, &self.blinkers_topic),
            (&mut c.topics.framerate, &self.framerate_topic),
            (&mut c.topics.markers, &self.markers_topic),
            (&mut c.topics.sun_pts, &self.sun_pts_topic),
            (&mut c.topics.image, &self.image_topic),
        ] {
            if !src.is_empty() {
                dst.clone_from(src);
            }
        }
        c.validate()?;
        Ok(c)
    }
}

/// Why the `[ros]` section is not acceptable.
#[derive(Debug, thiserror::Error)]
pub enum RosSectionError {
    /// `bind` is not an IP address.
    #[error("ros.bind = {0:?} is not an IP address")]
    Bind(String),
    /// A setting the node refuses.
    #[error("[ros]")]
    Ros(#[from] uvdar_ros::ConfigError),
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
    /// How the register windows, the frame BRAM and the DMA-330 are mapped: through the
    /// kernel module's windows (`kmod`, the default) or `/dev/mem` (`devmem`, bring-up only).
    pub access: MemAccess,
    /// Physical memory, used only with `access = "devmem"` or `udmabuf_access = "mem"`
    /// (needs CAP_SYS_RAWIO).
    pub mem: PathBuf,
    /// The u-dma-buf device name (`/dev/<name>`, `/sys/class/u-dma-buf/<name>`).
    pub udmabuf: String,
    /// How the u-dma-buf is mapped: its device node, cached with explicit syncs (`device`), or
    /// `/dev/mem` uncached (`mem`, the bring-up fallback).
    pub udmabuf_access: UdmabufAccess,
    /// The I²C bus of the MT9V034 camera.
    pub i2c: PathBuf,
    /// A frame copy not complete after this many milliseconds is a DMA fault (the channel is
    /// killed and the next frame starts afresh); 34 to 2000 (2 to 120 frame periods).
    pub dma_timeout_ms: u64,
}

/// Allowed `device.dma_timeout_ms`.
pub const DMA_TIMEOUT_MS: std::ops::RangeInclusive<u64> = 34..=2000;

/// How the daemon maps physical windows (docs/daemon.md, "Device access").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MemAccess {
    /// mmap() of `device.irq` at the offsets of the windows the module declares.
    Kmod,
    /// `device.mem` (`/dev/mem`) at physical addresses: bring-up fallback, logged and reported.
    Devmem,
}

impl Default for DeviceConfig {
    fn default() -> Self {
        Self {
            irq: "/dev/uvdar-irq".into(),
            mem: "/dev/mem".into(),
            udmabuf: "udmabuf0".into(),
            udmabuf_access: UdmabufAccess::Device,
            i2c: "/dev/i2c-1".into(),
            access: MemAccess::Kmod,
            dma_timeout_ms: 100,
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
    /// HT4D's own defaults (`ht4d::Params::default()`, the one place they are written), plus
    /// the daemon's settings.
    fn default() -> Self {
        let p = ht4d::Params::default();
        // u32 → usize cannot lose bits on the 32- and 64-bit targets we build for.
        let wide = |v: u32| v as usize;
        Self {
            accumulator_length: p.accumulator_length,
            pitch_steps: p.pitch_steps,
            yaw_steps: p.yaw_steps,
            max_pixel_shift: wide(p.max_pixel_shift),
            nullify_radius: wide(p.nullify_radius),
            reasonable_radius: wide(p.reasonable_radius),
            allowed_ber_per_seq: wide(p.allowed_ber_per_seq),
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
    /// LZ4's fast-mode acceleration, 1-64 (1 = liblz4's default; higher: less CPU, slightly
    /// bigger files). Only with `compression = "lz4"`.
    pub lz4_acceleration: u32,
    /// CRC32 of every chunk, which readers and `review recover` check (a damaged chunk is told
    /// from a good one). On an A9 without CRC instructions the mcap writer's two CRC passes are
    /// 93 % of an uncompressed image's cost (docs/performance.md, "Recorder"): the lever when the
    /// CPU is short.
    pub chunk_crcs: bool,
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
            // The board's budget (docs/performance.md): uncompressed chunks, every 3rd image.
            image_every: 3,
            compression: "none".into(),
            lz4_acceleration: 1,
            chunk_crcs: true,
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
        let bytes = std::fs::read(path).map_err(|source| ConfigError::Read {
            path: path.to_owned(),
            source,
        })?;
        let text = std::str::from_utf8(&bytes).map_err(|e| {
            let good = bytes.get(..e.valid_up_to()).unwrap_or_default();
            // The valid prefix is UTF-8 by definition.
            let (line, column) = line_column(std::str::from_utf8(good).unwrap_or(""), good.len());
            ConfigError::Parse {
                path: path.to_owned(),
                line,
                column,
                message: "not valid UTF-8".into(),
            }
        })?;
        Self::parse(text, path)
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

    /// The one validation of a parsed configuration, used by `config check`, `run` and
    /// SIGHUP alike: every numeric key is checked against its documented range
    /// (`config/uvdar.toml`), then the relations between keys. Each section validates itself;
    /// a new section adds its own `validate` and one line here.
    pub fn validate(&self, path: &Path) -> Result<(), ConfigError> {
        let mut c = Check { path };
        self.device.validate(&mut c)?;
        self.detection.validate(&mut c)?;
        self.tracker.validate(&mut c)?;
        self.recording.validate(&mut c)?;
        self.control.validate(&mut c)?;
        self.pipeline.validate(&mut c)?;
        self.camera.validate(&mut c)?;
        // The sensor's size only enters the messages; the names and addresses are what is checked.
        self.ros
            .to_ros_config(1, 1)
            .map_err(|source| ConfigError::Ros {
                path: path.to_owned(),
                source,
            })?;
        self.live
            .validate()
            .map_err(|e| c.invalid(e.key, &e.value, e.allowed))?;
        Ok(())
    }
}

/// Validation context: builds [`ConfigError::Invalid`] for one file.
#[derive(Debug)]
pub struct Check<'a> {
    path: &'a Path,
}

impl Check<'_> {
    /// The error for `key = value`.
    pub fn invalid(
        &self,
        key: &'static str,
        value: &dyn std::fmt::Display,
        reason: impl Into<String>,
    ) -> ConfigError {
        ConfigError::Invalid {
            path: self.path.to_owned(),
            key,
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// `key = value` must lie in `lo..=hi`.
    pub fn range<T>(&self, key: &'static str, value: T, lo: T, hi: T) -> Result<(), ConfigError>
    where
        T: PartialOrd + std::fmt::Display + Copy,
    {
        if value < lo || value > hi {
            return Err(self.invalid(key, &value, format!("must be in {lo}..={hi}")));
        }
        Ok(())
    }
}

impl DeviceConfig {
    /// Ranges of `[device]`.
    pub fn validate(&self, c: &mut Check<'_>) -> Result<(), ConfigError> {
        c.range(
            "device.dma_timeout_ms",
            self.dma_timeout_ms,
            *DMA_TIMEOUT_MS.start(),
            *DMA_TIMEOUT_MS.end(),
        )
    }
}

impl DetectionConfig {
    /// Ranges of `[detection]`.
    pub fn validate(&self, c: &mut Check<'_>) -> Result<(), ConfigError> {
        let side = u32::try_from(fpga_regs::map::FRAME_WIDTH).unwrap_or(u32::MAX);
        c.range(
            "detection.concentration_distance",
            self.concentration_distance,
            0,
            side,
        )?;
        c.range("detection.sun_distance", self.sun_distance, 0, side)?;
        c.range("detection.max_markers", self.max_markers, 1, 4096)?;
        c.range("detection.max_sun_points", self.max_sun_points, 0, 65_536)
    }
}

impl TrackerConfig {
    /// The HT4D parameters of this section (narrowing checked).
    pub fn ht4d_params(&self) -> Result<ht4d::Params, String> {
        let narrow = |name: &str, v: usize| {
            u32::try_from(v).map_err(|_| format!("tracker.{name} = {v} is too large"))
        };
        Ok(ht4d::Params {
            accumulator_length: self.accumulator_length,
            pitch_steps: self.pitch_steps,
            yaw_steps: self.yaw_steps,
            max_pixel_shift: narrow("max_pixel_shift", self.max_pixel_shift)?,
            nullify_radius: narrow("nullify_radius", self.nullify_radius)?,
            reasonable_radius: narrow("reasonable_radius", self.reasonable_radius)?,
            allowed_ber_per_seq: narrow("allowed_ber_per_seq", self.allowed_ber_per_seq)?,
            ..ht4d::Params::default()
        })
    }

    /// Ranges of `[tracker]`, then the HT4D engine's own parameter checks (the sequences are
    /// checked when the sequence file is read).
    pub fn validate(&self, c: &mut Check<'_>) -> Result<(), ConfigError> {
        c.range(
            "tracker.accumulator_length",
            self.accumulator_length,
            2,
            ht4d::config::MAX_ACCUMULATOR_LENGTH,
        )?;
        c.range(
            "tracker.pitch_steps",
            self.pitch_steps,
            1,
            ht4d::config::MAX_CELLS,
        )?;
        c.range(
            "tracker.yaw_steps",
            self.yaw_steps,
            1,
            ht4d::config::MAX_CELLS,
        )?;
        if self.pitch_steps * self.yaw_steps > ht4d::config::MAX_CELLS {
            return Err(c.invalid(
                "tracker.pitch_steps",
                &self.pitch_steps,
                "pitch_steps × yaw_steps must not exceed 256",
            ));
        }
        c.range("tracker.max_pixel_shift", self.max_pixel_shift, 1, 24)?;
        c.range("tracker.nullify_radius", self.nullify_radius, 0, 64)?;
        c.range("tracker.reasonable_radius", self.reasonable_radius, 0, 64)?;
        c.range(
            "tracker.allowed_ber_per_seq",
            self.allowed_ber_per_seq,
            0,
            ht4d::config::MAX_ACCUMULATOR_LENGTH,
        )?;
        c.range("tracker.results_every", self.results_every, 1, 600)?;
        let params = self
            .ht4d_params()
            .map_err(|e| c.invalid("tracker", &"parameters", e))?;
        // The engine's checks on the parameters alone: one sequence as long as the
        // accumulator stands in for the file.
        let probe = vec![vec![true; self.accumulator_length]];
        ht4d::Config::new(params, probe)
            .map_err(|e| c.invalid("tracker", &"parameters", crate::error::chain(&e)))?;
        Ok(())
    }
}

impl RecordingConfig {
    /// Ranges of `[recording]`.
    pub fn validate(&self, c: &mut Check<'_>) -> Result<(), ConfigError> {
        if !matches!(self.compression.as_str(), "lz4" | "zstd" | "none") {
            return Err(c.invalid(
                "recording.compression",
                &self.compression,
                "use lz4, zstd or none",
            ));
        }
        c.range("recording.image_every", self.image_every, 1, 3600)?;
        c.range("recording.lz4_acceleration", self.lz4_acceleration, 1, 64)?;
        c.range("recording.rotate_mib", self.rotate_mib, 0, 1 << 20)?;
        c.range(
            "recording.rotate_seconds",
            self.rotate_seconds,
            0,
            7 * 86_400,
        )?;
        c.range("recording.min_free_mib", self.min_free_mib, 0, 1 << 20)
    }
}

impl ControlConfig {
    /// Ranges of `[control]`; the admin group must exist.
    pub fn validate(&self, c: &mut Check<'_>) -> Result<(), ConfigError> {
        c.range(
            "control.max_request_bytes",
            self.max_request_bytes,
            256,
            16 << 20,
        )?;
        c.range(
            "control.client_timeout_ms",
            self.client_timeout_ms,
            100,
            3_600_000,
        )?;
        c.range("control.max_clients", self.max_clients, 1, 1024)?;
        crate::control::auth::resolve_group(&self.admin_group)
            .map_err(|e| c.invalid("control.admin_group", &self.admin_group, e))?;
        Ok(())
    }
}

impl PipelineConfig {
    /// Ranges of `[pipeline]`.
    pub fn validate(&self, c: &mut Check<'_>) -> Result<(), ConfigError> {
        c.range("pipeline.ring_slots", self.ring_slots, 2, 64)?;
        c.range("pipeline.tracker_queue", self.tracker_queue, 1, 1024)?;
        c.range("pipeline.recorder_queue", self.recorder_queue, 1, 65_536)?;
        c.range(
            "pipeline.frame_timeout_ms",
            self.frame_timeout_ms,
            20,
            60_000,
        )
    }
}

impl CameraConfig {
    /// Ranges of `[camera]`.
    pub fn validate(&self, c: &mut Check<'_>) -> Result<(), ConfigError> {
        if self.address > 0x7F {
            return Err(c.invalid(
                "camera.address",
                &self.address,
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
        let mut c = Config::load(&path).unwrap();
        // The board image serves the live view; the built-in default does not.
        assert!(c.live.enabled && !Config::default().live.enabled);
        c.live.enabled = false;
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
        assert!(
            matches!(e, ConfigError::Parse { line: 2, .. }),
            "{e}",
            e = crate::error::chain(&e)
        );
        let e = parse("[thresholds]\nmarker = 100\ndiff = 120\nsun = 240\n").unwrap_err();
        assert!(
            crate::error::chain(&e).contains("diff threshold 120"),
            "{e}",
            e = crate::error::chain(&e)
        );
    }

    #[test]
    fn invalid_values_name_the_key() {
        let e = parse("[recording]\ncompression = \"gzip\"\n").unwrap_err();
        assert_eq!(
            crate::error::chain(&e),
            "test.toml: recording.compression = gzip: use lz4, zstd or none"
        );
        let e = parse("[tracker]\npitch_steps = 32\nyaw_steps = 16\n").unwrap_err();
        assert!(
            crate::error::chain(&e).contains("tracker.pitch_steps"),
            "{e}",
            e = crate::error::chain(&e)
        );
        let e = parse("[pipeline]\nring_slots = 1\n").unwrap_err();
        assert!(
            crate::error::chain(&e).contains("pipeline.ring_slots"),
            "{e}",
            e = crate::error::chain(&e)
        );
        for bad in [0, 33, 2001, i64::MAX.unsigned_abs()] {
            let e = parse(&format!("[device]\ndma_timeout_ms = {bad}\n")).unwrap_err();
            assert!(
                crate::error::chain(&e).contains("device.dma_timeout_ms"),
                "{e}",
                e = crate::error::chain(&e)
            );
        }
        let c = parse("[device]\ndma_timeout_ms = 34\naccess = \"devmem\"\n").unwrap();
        assert_eq!(
            (c.device.dma_timeout_ms, c.device.access),
            (34, MemAccess::Devmem)
        );
        assert!(parse("[device]\naccess = \"mem\"\n").is_err());
    }

    /// Every numeric key with its documented range: the bounds pass, one beyond fails naming
    /// the key.
    const RANGES: &[(&str, &str, u64, u64)] = &[
        ("detection", "concentration_distance", 0, 752),
        ("detection", "sun_distance", 0, 752),
        ("detection", "max_markers", 1, 4096),
        ("detection", "max_sun_points", 0, 65_536),
        ("tracker", "accumulator_length", 2, 64),
        ("tracker", "max_pixel_shift", 1, 24),
        ("tracker", "nullify_radius", 0, 64),
        ("tracker", "reasonable_radius", 0, 64),
        ("tracker", "allowed_ber_per_seq", 0, 64),
        ("tracker", "results_every", 1, 600),
        ("recording", "image_every", 1, 3600),
        ("recording", "lz4_acceleration", 1, 64),
        ("recording", "rotate_mib", 0, 1 << 20),
        ("recording", "rotate_seconds", 0, 604_800),
        ("recording", "min_free_mib", 0, 1 << 20),
        ("control", "max_request_bytes", 256, 16 << 20),
        ("control", "client_timeout_ms", 100, 3_600_000),
        ("control", "max_clients", 1, 1024),
        ("pipeline", "ring_slots", 2, 64),
        ("pipeline", "tracker_queue", 1, 1024),
        ("pipeline", "recorder_queue", 1, 65_536),
        ("pipeline", "frame_timeout_ms", 20, 60_000),
        ("camera", "address", 0, 0x7f),
        ("device", "dma_timeout_ms", 34, 2000),
    ];

    #[test]
    fn every_numeric_key_is_range_checked() {
        for &(section, key, lo, hi) in RANGES {
            for ok in [lo, hi] {
                let text = format!("[{section}]\n{key} = {ok}\n");
                parse(&text).unwrap_or_else(|e| panic!("{text}: {e}", e = crate::error::chain(&e)));
            }
            let mut bad = vec![hi + 1, 1_000_000_000_000];
            if lo > 0 {
                bad.push(lo - 1);
            }
            for v in bad {
                let text = format!("[{section}]\n{key} = {v}\n");
                let e = parse(&text).expect_err(&text).to_string();
                // Out of range names the key; beyond the type, the parser points at its line.
                let named =
                    e.contains(&format!("{section}.{key}")) || e.starts_with("test.toml:2:");
                assert!(named, "{text}: {e}");
            }
        }
        for (pitch, yaw) in [(0u64, 16u64), (16, 0), (1u64 << 33, 1u64 << 33), (32, 16)] {
            let text = format!("[tracker]\npitch_steps = {pitch}\nyaw_steps = {yaw}\n");
            let e = parse(&text).expect_err(&text).to_string();
            assert!(e.contains("tracker."), "{text}: {e}");
        }
    }

    #[test]
    fn partial_thresholds_take_the_other_defaults() {
        let c = parse("[thresholds]\nmarker = 100\n").unwrap();
        assert_eq!((c.thresholds.marker, c.thresholds.diff), (100, 60));
        assert_eq!(c.thresholds.sun, 240);
        let e = parse("[thresholds]\nmarker = 50\n").unwrap_err();
        assert!(
            crate::error::chain(&e).contains("diff threshold 60"),
            "{e}",
            e = crate::error::chain(&e)
        );
    }

    #[test]
    fn a_non_utf8_file_is_a_parse_error_with_its_position() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("bad.toml");
        std::fs::write(&p, b"[tracker]\nsequence_file = \"\xff\"\n").unwrap();
        match Config::load(&p).unwrap_err() {
            ConfigError::Parse {
                line,
                column,
                message,
                ..
            } => assert_eq!((line, column, message.as_str()), (2, 18, "not valid UTF-8")),
            other => panic!("unexpected {other}"),
        }
    }

    #[test]
    fn ros_section_is_validated() {
        let c = parse(
            "[ros]\nenabled = true\nmaster_uri = \"http://10.0.0.1:11311/\"\nuav_name = \"uav3\"\n",
        )
        .unwrap();
        let r = c.ros.to_ros_config(752, 480).unwrap();
        assert_eq!(r.topics.blinkers, "/uav3/uvdar/blinkers_seen");
        assert_eq!(r.node_name, "/uav3/uvdar_hps");
        for (text, what) in [
            ("[ros]\nmaster_uri = \"10.0.0.1\"\n", "master_uri"),
            ("[ros]\nuav_name = \"uav 3\"\n", "uav_name"),
            ("[ros]\nbind = \"0.0.0.0\"\n", "every interface"),
            ("[ros]\nbind = \"board\"\n", "ros.bind"),
            ("[ros]\nmarkers_topic = \"markers\"\n", "markers topic"),
            ("[ros]\nimage_hz = 100.0\n", "image_hz"),
        ] {
            let e = parse(text).unwrap_err();
            let chain = format!(
                "{e}: {}",
                std::error::Error::source(&e)
                    .map(|s| {
                        let inner = std::error::Error::source(s)
                            .map(ToString::to_string)
                            .unwrap_or_default();
                        format!("{s}: {inner}")
                    })
                    .unwrap_or_default(),
                e = crate::error::chain(&e)
            );
            assert!(chain.contains(what), "{text}: {chain}");
        }
    }

    #[test]
    fn line_column_counts_from_one() {
        assert_eq!(line_column("abc", 0), (1, 1));
        assert_eq!(line_column("a\nbc", 3), (2, 2));
        assert_eq!(line_column("a\nbc", 99), (2, 3));
    }
}

// SPDX-License-Identifier: MIT OR Apache-2.0
//! What the daemon hands the recorder for each frame.
//!
//! These are plain data types with no dependency on the tracker or the twin, so the daemon (and
//! the offline `rerun` tool) can fill them from whatever produced the values.

use fpga_regs::detection as det;
pub use fpga_regs::Thresholds;
use std::collections::BTreeMap;

/// Image width of the MT9V034 sensor / FPGA frame buffer (defined in `fpga_regs::map`).
#[allow(clippy::cast_possible_truncation)] // 752 fits u32
pub const FRAME_WIDTH: u32 = fpga_regs::map::FRAME_WIDTH as u32;
/// Image height of the MT9V034 sensor / FPGA frame buffer.
#[allow(clippy::cast_possible_truncation)] // 480 fits u32
pub const FRAME_HEIGHT: u32 = fpga_regs::map::FRAME_HEIGHT as u32;

/// Bytes reserved in front of an image's pixels for the protobuf header of `foxglove.RawImage`,
/// so the encoder can hand the MCAP writer one contiguous slice without copying the pixels.
pub(crate) const IMAGE_HEADROOM: usize = 96;

/// A mono8 image, stored with headroom for the message header in front of the pixels.
#[derive(Clone, PartialEq, Eq)]
pub struct Image {
    width: u32,
    height: u32,
    buf: Vec<u8>,
}

impl std::fmt::Debug for Image {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Image({}x{} mono8)", self.width, self.height)
    }
}

impl Image {
    /// A black image of `width`×`height`; fill it through [`Image::pixels_mut`] (one copy from
    /// the DMA ring slot, which the encoder then never copies again).
    pub fn zeroed(width: u32, height: u32) -> Self {
        let len = width as usize * height as usize;
        Self {
            width,
            height,
            buf: vec![0; IMAGE_HEADROOM + len],
        }
    }

    /// An image from its pixels in row order, `width` bytes per row.
    ///
    /// Returns `None` when `pixels.len()` is not `width * height`.
    pub fn from_pixels(width: u32, height: u32, pixels: &[u8]) -> Option<Self> {
        if pixels.len() != width as usize * height as usize {
            return None;
        }
        let mut img = Self::zeroed(width, height);
        img.pixels_mut().copy_from_slice(pixels);
        Some(img)
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The pixels, row by row.
    pub fn pixels(&self) -> &[u8] {
        &self.buf[IMAGE_HEADROOM..]
    }

    /// The pixels, writable.
    pub fn pixels_mut(&mut self) -> &mut [u8] {
        &mut self.buf[IMAGE_HEADROOM..]
    }

    /// The whole buffer including the headroom (for the encoder).
    pub(crate) fn buffer_mut(&mut self) -> &mut [u8] {
        &mut self.buf
    }
}

/// One FPGA detection word as read from the detection buffer, kept raw so that a recording
/// holds exactly what the FPGA wrote (malformed words included). The layout is
/// [`fpga_regs::detection`]'s; these accessors only read its fields.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DetectionWord {
    /// The word as read from the detection buffer.
    pub raw: u32,
}

impl DetectionWord {
    /// Wraps a raw word.
    pub fn from_raw(raw: u32) -> Self {
        Self { raw }
    }

    /// Builds the word the FPGA would write for a point (x and y are masked to the coordinate
    /// fields).
    pub fn new(x: u16, y: u16, marker: bool, sun: bool) -> Self {
        let mask = u32::from(det::COORD_MAX);
        let flag = |on: bool, bit: u32| if on { bit } else { 0 };
        let raw = (u32::from(x) & mask) << det::X_LSB
            | (u32::from(y) & mask) << det::Y_LSB
            | flag(marker, det::MARKER_FLAG)
            | flag(sun, det::SUN_FLAG);
        Self { raw }
    }

    /// Column.
    pub fn x(self) -> u32 {
        (self.raw >> det::X_LSB) & u32::from(det::COORD_MAX)
    }

    /// Row.
    pub fn y(self) -> u32 {
        (self.raw >> det::Y_LSB) & u32::from(det::COORD_MAX)
    }

    /// Marker flag.
    pub fn marker(self) -> bool {
        self.raw & det::MARKER_FLAG != 0
    }

    /// Sun flag.
    pub fn sun(self) -> bool {
        self.raw & det::SUN_FLAG != 0
    }
}

/// A pixel position.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Pixel {
    /// Column.
    pub x: i32,
    /// Row.
    pub y: i32,
}

/// Which kind of HT4D origin a blinker came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BlinkerSource {
    /// A point of the current frame.
    Visible,
    /// A peak of the Hough accumulator (the LED is off in this frame).
    Hough,
}

impl BlinkerSource {
    /// The string written to recordings.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Visible => "visible",
            Self::Hough => "hough",
        }
    }

    /// Parses [`BlinkerSource::as_str`]'s output.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "visible" => Some(Self::Visible),
            "hough" => Some(Self::Hough),
            _ => None,
        }
    }
}

/// One tracker result.
#[derive(Debug, Clone, PartialEq)]
pub struct BlinkerRecord {
    /// Origin column.
    pub x: i32,
    /// Origin row.
    pub y: i32,
    /// Matched sequence index, −1 when unmatched.
    pub id: i32,
    /// Retrieved blink signal, oldest bit first.
    pub signal: Vec<bool>,
    /// Average image yaw (rad), `None` when the signal is empty or all zero.
    pub yaw: Option<f64>,
    /// Average image pitch (rad), same rule.
    pub pitch: Option<f64>,
    /// Visible point or Hough peak.
    pub source: BlinkerSource,
}

/// One emitter of the twin's scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmitterRecord {
    /// Sequence index the emitter blinks.
    pub id: i32,
    /// Column (sub-pixel).
    pub x: f64,
    /// Row (sub-pixel).
    pub y: f64,
    /// Whether it is lit and inside the image in this frame.
    pub visible: bool,
}

/// Daemon health, recorded on `/uvdar/status` (about once a second).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StatusRecord {
    /// Daemon state ("running", "degraded", ...).
    pub state: String,
    /// Frames per second over the last interval.
    pub fps: f64,
    /// Frames processed since start.
    pub frames: u64,
    /// Frames dropped since start.
    pub dropped_frames: u64,
    /// Interrupts missed (sequence gaps) since start.
    pub missed_interrupts: u64,
    /// Mean markers per frame over the last interval.
    pub markers_per_frame: f64,
    /// Blinker ids identified in the last interval.
    pub ids: Vec<i32>,
    /// HT4D latency median (ms).
    pub ht4d_p50_ms: f64,
    /// HT4D latency 99th percentile (ms).
    pub ht4d_p99_ms: f64,
    /// Interrupt-to-blinkers latency 99th percentile (ms).
    pub latency_p99_ms: f64,
    /// Thresholds in force.
    pub thresholds: Thresholds,
    /// FPGA design id.
    pub fpga_design_id: String,
}

/// Everything recorded for one frame; all its messages share `log_time_ns`.
#[derive(Debug, Clone, Default)]
pub struct FrameRecord {
    /// Frame number (the FPGA's frame counter).
    pub frame: u64,
    /// Log time of every message of this frame, nanoseconds (clock: see docs/recordings.md).
    pub log_time_ns: u64,
    /// The camera image, when the daemon has one for this frame (decimation is the recorder's
    /// job: pass every image you have).
    pub image: Option<Image>,
    /// Every detection word of the frame, in buffer order.
    pub words: Vec<DetectionWord>,
    /// Markers after merging and sun filtering.
    pub markers: Vec<Pixel>,
    /// Sun points.
    pub sun_points: Vec<Pixel>,
    /// Tracker results, when computed for this frame.
    pub blinkers: Option<Vec<BlinkerRecord>>,
    /// Ground truth on the twin.
    pub truth: Option<Vec<EmitterRecord>>,
    /// Daemon status (attach about once a second).
    pub status: Option<StatusRecord>,
}

/// Log severity on `/log`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogLevel {
    /// Debug.
    Debug,
    /// Information.
    Info,
    /// Warning.
    Warning,
    /// Error.
    Error,
}

/// A line for `/log`.
#[derive(Debug, Clone, PartialEq)]
pub struct LogRecord {
    /// Log time (ns).
    pub log_time_ns: u64,
    /// Severity.
    pub level: LogLevel,
    /// The message.
    pub message: String,
    /// Component that logged it.
    pub name: String,
}

/// The metadata record written at the start of every file (MCAP metadata named `uvdar`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RecordingMetadata {
    /// Daemon version.
    pub daemon_version: String,
    /// The configuration in force (TOML text).
    pub config: String,
    /// Thresholds at start.
    pub thresholds: Thresholds,
    /// FPGA design id (e.g. `0x55564452 v1.0`).
    pub fpga_design_id: String,
    /// The twin's scene seed, when running on the twin.
    pub scene_seed: Option<u64>,
    /// Anything else worth keeping (clock name, host, ...).
    pub extra: BTreeMap<String, String>,
}

impl RecordingMetadata {
    /// The key/value map written to the file.
    pub fn to_map(&self) -> BTreeMap<String, String> {
        let mut m = self.extra.clone();
        m.insert("daemon_version".into(), self.daemon_version.clone());
        m.insert("config".into(), self.config.clone());
        let t = self.thresholds;
        m.insert(
            "thresholds".into(),
            format!("marker={} diff={} sun={}", t.marker, t.diff, t.sun),
        );
        m.insert("fpga_design_id".into(), self.fpga_design_id.clone());
        if let Some(seed) = self.scene_seed {
            m.insert("scene_seed".into(), seed.to_string());
        }
        m
    }

    /// The inverse of [`RecordingMetadata::to_map`] (unknown keys go to `extra`; a malformed
    /// thresholds or seed value is kept in `extra` as text rather than lost).
    pub fn from_map(map: &BTreeMap<String, String>) -> Self {
        let mut extra = map.clone();
        let mut take = |k: &str| extra.remove(k).unwrap_or_default();
        let mut md = Self {
            daemon_version: take("daemon_version"),
            config: take("config"),
            fpga_design_id: take("fpga_design_id"),
            ..Default::default()
        };
        if let Some(t) = map.get("thresholds").and_then(|t| parse_thresholds(t)) {
            md.thresholds = t;
            extra.remove("thresholds");
        }
        if let Some(seed) = map.get("scene_seed").and_then(|s| s.parse().ok()) {
            md.scene_seed = Some(seed);
            extra.remove("scene_seed");
        }
        md.extra = extra;
        md
    }
}

fn parse_thresholds(s: &str) -> Option<Thresholds> {
    let mut t = Thresholds::default();
    for part in s.split_whitespace() {
        let (k, v) = part.split_once('=')?;
        let v: u8 = v.parse().ok()?;
        match k {
            "marker" => t.marker = v,
            "diff" => t.diff = v,
            "sun" => t.sun = v,
            _ => return None,
        }
    }
    Some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detection_word_reads_what_fpga_regs_encodes() {
        for (x, y) in [(0, 1), (751, 479), (0x7fff, 0x7fff), (12, 0)] {
            let raw = fpga_regs::Detection::marker(x, y).encode().unwrap();
            let w = DetectionWord::from_raw(raw);
            assert_eq!(
                (w.x(), w.y(), w.marker(), w.sun()),
                (x.into(), y.into(), true, false)
            );
            assert_eq!(DetectionWord::new(x, y, true, false).raw, raw);
            let sun = fpga_regs::Detection::sun(x, y).encode().unwrap();
            assert_eq!(DetectionWord::new(x, y, false, true).raw, sun);
        }
    }

    #[test]
    fn detection_word_round_trips_fields() {
        let w = DetectionWord::new(751, 479, true, false);
        assert_eq!((w.x(), w.y(), w.marker(), w.sun()), (751, 479, true, false));
        let s = DetectionWord::from_raw(w.raw | 1 << 31);
        assert!(s.sun() && s.marker());
        assert_eq!(DetectionWord::new(0x7fff, 0, false, false).raw, 0x7fff);
        assert_eq!(DetectionWord::new(0, 1, false, false).raw, 1 << 15);
    }

    #[test]
    fn image_keeps_pixels_behind_headroom() {
        assert!(Image::from_pixels(4, 2, &[1; 7]).is_none());
        let img = Image::from_pixels(4, 2, &[1, 2, 3, 4, 5, 6, 7, 8]).expect("size matches");
        assert_eq!(img.pixels(), &[1, 2, 3, 4, 5, 6, 7, 8]);
        assert_eq!(img.buf.len(), IMAGE_HEADROOM + 8);
    }

    #[test]
    fn metadata_survives_a_map_round_trip() {
        let mut md = RecordingMetadata {
            daemon_version: "0.1.0".into(),
            config: "[a]\nb = 1\n".into(),
            thresholds: Thresholds {
                marker: 120,
                diff: 60,
                sun: 240,
            },
            fpga_design_id: "0x55564452".into(),
            scene_seed: Some(9),
            extra: BTreeMap::new(),
        };
        md.extra.insert("clock".into(), "realtime".into());
        assert_eq!(RecordingMetadata::from_map(&md.to_map()), md);
        let mut odd = md.to_map();
        odd.insert("thresholds".into(), "marker=999".into());
        assert_eq!(
            RecordingMetadata::from_map(&odd).extra["thresholds"],
            "marker=999"
        );
    }

    #[test]
    fn metadata_map_has_seed_only_on_twin() {
        let mut md = RecordingMetadata {
            daemon_version: "0.1.0".into(),
            ..Default::default()
        };
        assert!(!md.to_map().contains_key("scene_seed"));
        md.scene_seed = Some(42);
        assert_eq!(md.to_map()["scene_seed"], "42");
    }
}

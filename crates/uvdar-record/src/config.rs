// SPDX-License-Identifier: MIT OR Apache-2.0
//! Recorder settings, chosen for a Cortex-A9 writing to an SD card (docs/performance.md).

use std::path::PathBuf;
use std::time::Duration;

use crate::error::RecordError;

/// Smallest chunk size allowed (1 MiB): smaller chunks cost index records and compressor resets.
pub const MIN_CHUNK_SIZE: u64 = 1 << 20;
/// Largest chunk size allowed (4 MiB): a crash loses at most one open chunk, and the chunk
/// buffer must stay small on a 1 GiB board.
pub const MAX_CHUNK_SIZE: u64 = 4 << 20;

/// Largest LZ4 acceleration accepted ([`WriterSettings::lz4_acceleration`]).
pub const MAX_LZ4_ACCELERATION: u32 = 64;

/// Chunk compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    /// No compression (cheapest CPU, most SD bandwidth).
    None,
    /// LZ4 frames: the default; fast enough on one A9 core.
    Lz4,
    /// zstd (single-threaded here): better ratio, roughly 4× the CPU of LZ4 on 32-bit ARM.
    Zstd,
}

impl Compression {
    /// Parses `none`, `lz4` or `zstd`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "none" => Some(Self::None),
            "lz4" => Some(Self::Lz4),
            "zstd" => Some(Self::Zstd),
            _ => None,
        }
    }

    pub(crate) fn to_mcap(self) -> Option<mcap::Compression> {
        match self {
            Self::None => None,
            Self::Lz4 => Some(mcap::Compression::Lz4),
            Self::Zstd => Some(mcap::Compression::Zstd),
        }
    }
}

/// How the writer lays out one file.
#[derive(Debug, Clone, PartialEq)]
pub struct WriterSettings {
    /// Chunk compression.
    pub compression: Compression,
    /// LZ4's "fast" acceleration, 1..=[`MAX_LZ4_ACCELERATION`] (1 = liblz4's default fast mode;
    /// higher skips ahead faster where nothing matches: less CPU, a little less compression).
    /// Only used with [`Compression::Lz4`]; the files stay plain LZ4 frames.
    pub lz4_acceleration: u32,
    /// Uncompressed chunk size at which a chunk is closed, [`MIN_CHUNK_SIZE`]..=[`MAX_CHUNK_SIZE`].
    pub chunk_size: u64,
    /// Longest time (wall clock, and log time) between two flushes; at most one second.
    pub flush_interval: Duration,
    /// Record every Nth image (1 = all); detections, blinkers and annotations are always kept.
    pub image_every: u32,
    /// Chunk CRCs (crc32 costs CPU on an A9 without CRC instructions; on by default so readers
    /// and `recover` can tell a torn chunk from a good one).
    pub chunk_crcs: bool,
    /// `fdatasync` on every flush so a power cut loses at most one flush interval.
    pub sync_on_flush: bool,
}

impl Default for WriterSettings {
    fn default() -> Self {
        Self {
            compression: Compression::Lz4,
            lz4_acceleration: 1,
            chunk_size: 2 << 20,
            flush_interval: Duration::from_secs(1),
            image_every: 2,
            chunk_crcs: true,
            sync_on_flush: true,
        }
    }
}

impl WriterSettings {
    /// Checks every value.
    pub fn validate(&self) -> Result<(), RecordError> {
        if !(MIN_CHUNK_SIZE..=MAX_CHUNK_SIZE).contains(&self.chunk_size) {
            return Err(invalid(
                "chunk_size",
                self.chunk_size,
                "must be 1 MiB to 4 MiB",
            ));
        }
        if self.flush_interval.is_zero() || self.flush_interval > Duration::from_secs(1) {
            return Err(invalid(
                "flush_interval",
                format!("{:?}", self.flush_interval),
                "must be more than 0 and at most 1 s",
            ));
        }
        if self.image_every == 0 {
            return Err(invalid("image_every", 0, "must be at least 1"));
        }
        if !(1..=MAX_LZ4_ACCELERATION).contains(&self.lz4_acceleration) {
            return Err(invalid(
                "lz4_acceleration",
                self.lz4_acceleration,
                "must be 1 to 64",
            ));
        }
        Ok(())
    }
}

/// Settings of the file-level recorder (directory, rotation, free-space floor, queue).
#[derive(Debug, Clone, PartialEq)]
pub struct RecorderConfig {
    /// Directory the recordings go to (created if missing).
    pub dir: PathBuf,
    /// File name prefix: files are `<prefix>-<UTC start>-<part>.mcap`.
    pub prefix: String,
    /// Per-file layout.
    pub writer: WriterSettings,
    /// Start a new file once the current one reaches this many bytes.
    pub rotate_bytes: Option<u64>,
    /// Start a new file once the current one spans this much log time.
    pub rotate_duration: Option<Duration>,
    /// Stop recording cleanly when the file system has fewer free bytes than this.
    pub free_space_floor: u64,
    /// Frames the queue to the recorder thread holds before it drops.
    pub queue_depth: usize,
}

impl RecorderConfig {
    /// Defaults for `dir`: LZ4, 2 MiB chunks, 1 s flush, every 2nd image, 1 GiB or 10 min files,
    /// a 256 MiB floor and a 2-second queue at 60 FPS.
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self {
            dir: dir.into(),
            prefix: "uvdar".into(),
            writer: WriterSettings::default(),
            rotate_bytes: Some(1 << 30),
            rotate_duration: Some(Duration::from_secs(600)),
            free_space_floor: 256 << 20,
            queue_depth: 120,
        }
    }

    /// Checks every value.
    pub fn validate(&self) -> Result<(), RecordError> {
        self.writer.validate()?;
        if self.prefix.is_empty() || self.prefix.contains('/') {
            return Err(invalid(
                "prefix",
                &self.prefix,
                "must be a non-empty file name part",
            ));
        }
        if let Some(b) = self.rotate_bytes {
            if b < 4 * MAX_CHUNK_SIZE {
                return Err(invalid("rotate_bytes", b, "must be at least 16 MiB"));
            }
        }
        if let Some(d) = self.rotate_duration {
            if d < Duration::from_secs(1) {
                return Err(invalid(
                    "rotate_duration",
                    format!("{d:?}"),
                    "must be at least 1 s",
                ));
            }
        }
        if self.queue_depth == 0 {
            return Err(invalid("queue_depth", 0, "must be at least 1"));
        }
        Ok(())
    }
}

fn invalid(name: &'static str, value: impl ToString, reason: &'static str) -> RecordError {
    RecordError::InvalidSetting {
        name,
        value: value.to_string(),
        reason,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        RecorderConfig::new("/tmp/x")
            .validate()
            .expect("defaults validate");
    }

    #[test]
    fn out_of_range_values_are_refused_by_name() {
        let base = RecorderConfig::new("/tmp/x");
        let cases: Vec<(&str, RecorderConfig)> = vec![
            ("chunk_size", {
                let mut c = base.clone();
                c.writer.chunk_size = 512 << 10;
                c
            }),
            ("chunk_size", {
                let mut c = base.clone();
                c.writer.chunk_size = 5 << 20;
                c
            }),
            ("flush_interval", {
                let mut c = base.clone();
                c.writer.flush_interval = Duration::from_millis(1500);
                c
            }),
            ("image_every", {
                let mut c = base.clone();
                c.writer.image_every = 0;
                c
            }),
            ("lz4_acceleration", {
                let mut c = base.clone();
                c.writer.lz4_acceleration = 0;
                c
            }),
            ("lz4_acceleration", {
                let mut c = base.clone();
                c.writer.lz4_acceleration = 65;
                c
            }),
            ("rotate_bytes", {
                let mut c = base.clone();
                c.rotate_bytes = Some(1 << 20);
                c
            }),
            ("queue_depth", {
                let mut c = base.clone();
                c.queue_depth = 0;
                c
            }),
            ("prefix", {
                let mut c = base.clone();
                c.prefix = "a/b".into();
                c
            }),
        ];
        for (want, cfg) in cases {
            match cfg.validate() {
                Err(RecordError::InvalidSetting { name, .. }) => assert_eq!(name, want),
                other => panic!("{want}: expected InvalidSetting, got {other:?}"),
            }
        }
    }

    #[test]
    fn compression_names_parse() {
        assert_eq!(Compression::parse("lz4"), Some(Compression::Lz4));
        assert_eq!(Compression::parse("zstd"), Some(Compression::Zstd));
        assert_eq!(Compression::parse("none"), Some(Compression::None));
        assert_eq!(Compression::parse("gzip"), None);
    }
}

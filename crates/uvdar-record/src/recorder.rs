// SPDX-License-Identifier: MIT OR Apache-2.0
//! The file-level recorder: rotation by size or duration, the free-space floor, clean stops.

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use crate::config::RecorderConfig;
use crate::error::RecordError;
use crate::record::{FrameRecord, LogLevel, LogRecord, RecordingMetadata};
use crate::storage::{Counted, Sink, Storage};
use crate::writer::{RecordingWriter, WriterStats};

/// Write buffer in front of the file: large writes suit the SD card and keep syscalls rare.
const WRITE_BUFFER: usize = 256 << 10;
/// Counters tried on the first part's name before creating a recording fails.
const MAX_NAME_ATTEMPTS: u32 = 1000;

type FileWriter = RecordingWriter<BufWriter<Counted<Box<dyn Sink>>>>;

/// Why the recorder is no longer recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StopReason {
    /// `stop` was called (or the daemon got SIGTERM).
    Requested,
    /// Free space fell below the floor; the last file was finished cleanly.
    FreeSpace {
        /// Bytes free when it was noticed.
        free: u64,
        /// The floor.
        floor: u64,
    },
    /// A write failed (disk full, I/O error); the file is left for `review recover`.
    WriteFailed {
        /// The error, as text.
        message: String,
    },
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Requested => write!(f, "stopped on request"),
            Self::FreeSpace { free, floor } => {
                write!(
                    f,
                    "stopped: free space {free} bytes below the floor of {floor} bytes"
                )
            }
            Self::WriteFailed { message } => write!(f, "stopped: {message}"),
        }
    }
}

/// Where the recorder is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RecorderState {
    /// Writing this file.
    Recording {
        /// The current file.
        path: PathBuf,
    },
    /// Not recording any more.
    Stopped {
        /// Why.
        reason: StopReason,
    },
}

/// What a recording session produced.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordingSummary {
    /// Every file written, in order.
    pub files: Vec<PathBuf>,
    /// Frames written over all files.
    pub frames: u64,
    /// Images written (after decimation).
    pub images: u64,
    /// Frames dropped at the queue (as counted by the handle).
    pub dropped: u64,
    /// Why it ended.
    pub reason: StopReason,
}

struct OpenFile {
    writer: FileWriter,
    path: PathBuf,
    size: Arc<AtomicU64>,
    first_log_ns: Option<u64>,
}

/// Writes frames into rotating files in a [`Storage`], synchronously.
pub struct Recorder<S: Storage> {
    config: RecorderConfig,
    storage: S,
    meta: RecordingMetadata,
    stem: String,
    part: u32,
    open: Option<OpenFile>,
    files: Vec<PathBuf>,
    totals: WriterStats,
    last_flushes: u64,
    /// The queue's drop count as of the last frame (for end-of-file metadata).
    dropped: u64,
    stopped: Option<StopReason>,
}

impl<S: Storage> std::fmt::Debug for Recorder<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("files", &self.files)
            .finish_non_exhaustive()
    }
}

impl<S: Storage> Recorder<S> {
    /// Validates the settings, checks the free-space floor and opens the first file.
    pub fn start(
        config: RecorderConfig,
        storage: S,
        meta: RecordingMetadata,
    ) -> Result<Self, RecordError> {
        config.validate()?;
        let stem = format!("{}-{}", config.prefix, utc_stamp(SystemTime::now()));
        let mut r = Self {
            config,
            storage,
            meta,
            stem,
            part: 0,
            open: None,
            files: Vec::new(),
            totals: WriterStats::default(),
            last_flushes: 0,
            dropped: 0,
            stopped: None,
        };
        let free = r.free_bytes()?;
        if free < r.config.free_space_floor {
            return Err(RecordError::BelowFloor {
                free,
                floor: r.config.free_space_floor,
            });
        }
        r.open_next()?;
        Ok(r)
    }

    /// Create the next part's file, never over an existing one: when the first part's name is
    /// taken (two recordings started within one second), the stem gets a counter (`-1`, `-2`…).
    fn create_part(&mut self) -> Result<(PathBuf, Box<dyn Sink>), RecordError> {
        let base = self.stem.clone();
        let mut attempt = 0u32;
        loop {
            let name = format!("{}-{:03}.mcap", self.stem, self.part);
            let path = self.storage.path_of(&name);
            match self.storage.create(&name) {
                Ok(sink) => return Ok((path, sink)),
                Err(e)
                    if e.kind() == std::io::ErrorKind::AlreadyExists
                        && self.part == 0
                        && attempt < MAX_NAME_ATTEMPTS =>
                {
                    attempt += 1;
                    self.stem = format!("{base}-{attempt}");
                }
                Err(source) => return Err(RecordError::Create { path, source }),
            }
        }
    }

    fn free_bytes(&self) -> Result<u64, RecordError> {
        self.storage
            .free_bytes()
            .map_err(|source| RecordError::FreeSpace {
                path: self.config.dir.clone(),
                source,
            })
    }

    fn open_next(&mut self) -> Result<(), RecordError> {
        let (path, sink) = self.create_part()?;
        let (counted, size) = Counted::new(sink);
        let mut meta = self.meta.clone();
        meta.extra.insert("part".into(), self.part.to_string());
        let writer = RecordingWriter::new(
            BufWriter::with_capacity(WRITE_BUFFER, counted),
            &self.config.writer,
            &meta,
        )
        .map_err(|source| RecordError::Write {
            path: path.clone(),
            source,
        })?;
        self.part += 1;
        self.files.push(path.clone());
        self.open = Some(OpenFile {
            writer,
            path,
            size,
            first_log_ns: None,
        });
        self.last_flushes = 0;
        Ok(())
    }

    /// The current state.
    pub fn state(&self) -> RecorderState {
        match (&self.stopped, &self.open) {
            (Some(reason), _) => RecorderState::Stopped {
                reason: reason.clone(),
            },
            (None, Some(o)) => RecorderState::Recording {
                path: o.path.clone(),
            },
            (None, None) => RecorderState::Stopped {
                reason: StopReason::Requested,
            },
        }
    }

    /// Changes whenever [`Recorder::state`] does (a new file, a stop), without building the
    /// state: the recorder thread publishes the state only when this changes, so a frame costs
    /// no path clone.
    pub fn state_epoch(&self) -> (usize, bool) {
        (self.files.len(), self.is_recording())
    }

    /// Whether frames are still being written.
    pub fn is_recording(&self) -> bool {
        self.stopped.is_none() && self.open.is_some()
    }

    /// Records one frame; `dropped` is the queue's drop count for the status message.
    ///
    /// After the recorder stopped (free space, write failure) frames are ignored. A write
    /// failure stops it and is returned once.
    pub fn record(&mut self, rec: &mut FrameRecord, dropped: u64) -> Result<(), RecordError> {
        if !self.is_recording() {
            return Ok(());
        }
        self.dropped = dropped;
        self.rotate_if_due(rec.log_time_ns)?;
        let Some(open) = self.open.as_mut() else {
            return Ok(());
        };
        open.first_log_ns.get_or_insert(rec.log_time_ns);
        if let Err(source) = open.writer.write_frame(rec, dropped, "") {
            return Err(self.fail(source));
        }
        self.after_write(rec.log_time_ns)
    }

    /// Writes a `/log` line.
    pub fn log(&mut self, rec: &LogRecord) -> Result<(), RecordError> {
        let Some(open) = self.open.as_mut().filter(|_| self.stopped.is_none()) else {
            return Ok(());
        };
        if let Err(source) = open.writer.write_log(rec) {
            return Err(self.fail(source));
        }
        Ok(())
    }

    /// Flushes if frames have been waiting for a flush interval (call when the queue is idle).
    pub fn tick(&mut self) -> Result<(), RecordError> {
        let Some(open) = self.open.as_mut().filter(|_| self.stopped.is_none()) else {
            return Ok(());
        };
        match open.writer.flush_if_stale() {
            Ok(true) => self.after_write(0),
            Ok(false) => Ok(()),
            Err(source) => Err(self.fail(source)),
        }
    }

    fn fail(&mut self, source: mcap::McapError) -> RecordError {
        let path = self
            .open
            .as_ref()
            .map(|o| o.path.clone())
            .unwrap_or_default();
        let err = RecordError::Write { path, source };
        self.stopped = Some(StopReason::WriteFailed {
            message: err.to_string(),
        });
        // The file is torn: no finish (it would fail the same way); `recover` salvages it.
        if let Some(open) = self.open.take() {
            self.add_totals(open.writer.stats());
            // Dropping the mcap writer tries a finish and ignores its errors; whatever it manages
            // to append lies behind the torn chunk, where `recover` stops anyway.
            drop(open.writer);
        }
        err
    }

    fn add_totals(&mut self, s: WriterStats) {
        self.totals.frames += s.frames;
        self.totals.images += s.images;
        self.totals.messages += s.messages;
    }

    /// After each flush (at most once per flush interval): check the free-space floor.
    fn after_write(&mut self, log_time_ns: u64) -> Result<(), RecordError> {
        let Some(open) = self.open.as_ref() else {
            return Ok(());
        };
        let flushes = open.writer.stats().flushes;
        if flushes == self.last_flushes {
            return Ok(());
        }
        self.last_flushes = flushes;
        let free = self.free_bytes()?;
        let floor = self.config.free_space_floor;
        if free < floor {
            let reason = StopReason::FreeSpace { free, floor };
            let line = LogRecord {
                log_time_ns,
                level: LogLevel::Error,
                message: format!("recording {reason}"),
                name: "recorder".into(),
            };
            self.log(&line)?;
            self.finish_open(&reason.to_string(), self.dropped)?;
            self.stopped = Some(reason);
        }
        Ok(())
    }

    fn rotate_if_due(&mut self, log_time_ns: u64) -> Result<(), RecordError> {
        let Some(open) = self.open.as_ref() else {
            return Ok(());
        };
        let by_size = self
            .config
            .rotate_bytes
            .is_some_and(|limit| open.size.load(Ordering::Relaxed) >= limit);
        let by_time = match (self.config.rotate_duration, open.first_log_ns) {
            (Some(d), Some(first)) => Duration::from_nanos(log_time_ns.saturating_sub(first)) >= d,
            _ => false,
        };
        if by_size || by_time {
            self.finish_open("rotated", self.dropped)?;
            self.open_next()?;
        }
        Ok(())
    }

    /// Finishes the open file, with a closing `uvdar.recorder` metadata record (`end`: why).
    fn finish_open(&mut self, end: &str, dropped: u64) -> Result<(), RecordError> {
        let Some(mut open) = self.open.take() else {
            return Ok(());
        };
        let stats = open.writer.stats();
        self.add_totals(stats);
        let map = BTreeMap::from([
            ("frames".to_owned(), stats.frames.to_string()),
            ("images".to_owned(), stats.images.to_string()),
            ("dropped".to_owned(), dropped.to_string()),
            ("end".to_owned(), end.to_owned()),
        ]);
        let path = open.path.clone();
        open.writer
            .write_metadata("uvdar.recorder", map)
            .and_then(|()| open.writer.finish().map(drop))
            .map_err(|source| RecordError::Write { path, source })
    }

    /// Finishes the current file (summary, footer) and reports what was recorded.
    pub fn stop(mut self, dropped: u64) -> Result<RecordingSummary, RecordError> {
        let reason = self.stopped.clone().unwrap_or(StopReason::Requested);
        self.finish_open(&reason.to_string(), dropped)?;
        Ok(RecordingSummary {
            files: std::mem::take(&mut self.files),
            frames: self.totals.frames,
            images: self.totals.images,
            dropped,
            reason,
        })
    }
}

/// `YYYYMMDDTHHMMSSZ` for a time (UTC), for file names.
pub fn utc_stamp(t: SystemTime) -> String {
    let secs = t.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (proleptic Gregorian, 400-year eras).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    let (h, m, s) = (rem / 3600, rem % 3600 / 60, rem % 60);
    format!("{year:04}{month:02}{day:02}T{h:02}{m:02}{s:02}Z")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_stamps_match_known_dates() {
        let at = |s: u64| utc_stamp(UNIX_EPOCH + Duration::from_secs(s));
        assert_eq!(at(0), "19700101T000000Z");
        assert_eq!(at(951_782_400), "20000229T000000Z");
        assert_eq!(at(1_765_622_096), "20251213T103456Z");
        assert_eq!(at(4_107_542_399), "21000228T235959Z");
    }
}

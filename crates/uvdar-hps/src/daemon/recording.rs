// SPDX-License-Identifier: MIT OR Apache-2.0
//! The recording sink: builds frame records and drives `uvdar-record`'s thread.
//!
//! The recorder owns its thread and bounded queue (whose drops it counts); this sink only
//! translates the pipeline's frames, decides which images are kept (`image_every`, applied here
//! and only here, before the image is copied), and keeps the session state that `status`
//! reports. It is always among the pipeline's sinks, as `recording`; between sessions it takes
//! nothing.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use uvdar_record::{
    BlinkerRecord, BlinkerSource, Compression, DetectionWord, FrameRecord, Image, Pixel,
    RecorderConfig, RecorderHandle, RecorderState, RecordingMetadata, StatusRecord,
};

use super::frame::{FrameDetections, ProcessedFrame};
use super::sink::{Delivery, Sink};
use crate::config::RecordingConfig;
use crate::status::{RecordingStatus, Status};
use fpga_regs::Thresholds;

/// Why a recording could not start or stop.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// A session is open.
    #[error("already recording to {}", .0.display())]
    AlreadyRecording(PathBuf),
    /// No session is open.
    #[error("not recording")]
    NotRecording,
    /// The configured compression is not one the recorder knows.
    #[error("unknown compression {0:?}")]
    UnknownCompression(String),
    /// The recorder refused to start or did not finish cleanly.
    #[error("recorder")]
    Recorder(#[from] uvdar_record::RecordError),
}

/// The recording sink's name.
pub const NAME: &str = "recording";

/// Recording session state.
#[derive(Debug, Default)]
pub struct Recording {
    handle: Option<RecorderHandle>,
    /// Keep the image of one frame in this many (by FPGA frame number).
    image_every: u32,
    last_file: Option<PathBuf>,
    reason: Option<String>,
    messages: u64,
    dropped_before: u64,
    /// Buffers of records the recorder gave back, for frames that lack them (see [`refill`]).
    spare: Spare,
}

/// Buffers kept between frames so that refilling a recycled record allocates nothing.
#[derive(Debug, Default)]
struct Spare {
    images: Vec<Image>,
    blinker_lists: Vec<Vec<BlinkerRecord>>,
    blinkers: Vec<BlinkerRecord>,
}

/// Most spare images kept (each 361 KB); the recorder holds the others in its queue.
const SPARE_IMAGES: usize = 2;

/// What the daemon knows when a file starts (the recorder's metadata record).
#[derive(Debug, Clone)]
pub struct SessionInfo {
    /// The configuration in force, TOML.
    pub config_toml: String,
    /// Thresholds in force.
    pub thresholds: Thresholds,
    /// FPGA design id text.
    pub design_id: String,
    /// The twin's scene seed.
    pub scene_seed: Option<u64>,
}

impl Recording {
    /// Whether a session is open (the recorder may still have stopped by itself).
    pub fn is_active(&self) -> bool {
        self.handle.is_some()
    }

    /// Start a session in `dir` with `settings`; refuses when one is open.
    pub fn start(
        &mut self,
        dir: &Path,
        settings: &RecordingConfig,
        queue: usize,
        info: &SessionInfo,
    ) -> Result<PathBuf, RecordingError> {
        if let Some(h) = &self.handle {
            if matches!(h.state(), RecorderState::Recording { .. }) {
                return Err(RecordingError::AlreadyRecording(h.first_file().to_owned()));
            }
            // The recorder stopped by itself (free space, write error): close it first.
            self.stop()?;
        }
        let mut config = RecorderConfig::new(dir);
        config.writer.compression = Compression::parse(&settings.compression)
            .ok_or_else(|| RecordingError::UnknownCompression(settings.compression.clone()))?;
        config.writer.lz4_acceleration = settings.lz4_acceleration;
        config.writer.chunk_crcs = settings.chunk_crcs;
        // The sink picks the images (`wants_image`); the writer keeps all it is given.
        config.writer.image_every = 1;
        config.rotate_bytes = (settings.rotate_mib > 0).then_some(settings.rotate_mib << 20);
        config.rotate_duration =
            (settings.rotate_seconds > 0).then(|| Duration::from_secs(settings.rotate_seconds));
        config.free_space_floor = settings.min_free_mib << 20;
        config.queue_depth = queue;
        let meta = RecordingMetadata {
            daemon_version: env!("CARGO_PKG_VERSION").into(),
            config: info.config_toml.clone(),
            thresholds: info.thresholds,
            fpga_design_id: info.design_id.clone(),
            scene_seed: info.scene_seed,
            extra: [("clock".to_owned(), CLOCK_NOTE.to_owned())].into(),
        };
        let handle = RecorderHandle::spawn(config, meta)?;
        let file = handle.first_file().to_owned();
        tracing::info!(file = %file.display(), "recording started");
        self.last_file = Some(file.clone());
        self.reason = None;
        self.dropped_before = 0;
        self.image_every = settings.image_every.max(1);
        self.handle = Some(handle);
        Ok(file)
    }

    /// Finish the session; returns the files written.
    pub fn stop(&mut self) -> Result<Vec<PathBuf>, RecordingError> {
        let Some(h) = self.handle.take() else {
            return Err(RecordingError::NotRecording);
        };
        self.dropped_before += h.dropped();
        match h.stop() {
            Ok(summary) => {
                tracing::info!(
                    files = summary.files.len(),
                    frames = summary.frames,
                    reason = %summary.reason,
                    "recording finished"
                );
                if let Some(f) = summary.files.last() {
                    self.last_file = Some(f.clone());
                }
                Ok(summary.files)
            }
            Err(e) => {
                self.reason = Some(crate::error::chain(&e));
                Err(e.into())
            }
        }
    }

    /// The recording part of `status`.
    pub fn status(&mut self) -> RecordingStatus {
        let (state, file, dropped) = match &self.handle {
            None => (
                "off".to_owned(),
                self.last_file.clone(),
                self.dropped_before,
            ),
            Some(h) => match h.state() {
                RecorderState::Recording { path } => {
                    self.last_file = Some(path.clone());
                    (
                        "recording".to_owned(),
                        Some(path),
                        self.dropped_before + h.dropped(),
                    )
                }
                RecorderState::Stopped { reason } => {
                    self.reason = Some(reason.to_string());
                    (
                        "stopped".to_owned(),
                        self.last_file.clone(),
                        self.dropped_before + h.dropped(),
                    )
                }
            },
        };
        RecordingStatus {
            state,
            file: file.map(|f| f.display().to_string()),
            reason: self.reason.clone(),
            messages: self.messages,
            dropped,
        }
    }
}

/// What the recordings' metadata says of their clock.
pub const CLOCK_NOTE: &str =
    "log_time: CLOCK_REALTIME of the frame (CLOCK_MONOTONIC interrupt time + an offset sampled once per run)";

impl Sink for Recording {
    fn name(&self) -> &str {
        NAME
    }

    fn wants_image(&mut self, d: &FrameDetections) -> bool {
        self.handle.is_some() && d.frame % self.image_every.max(1) == 0
    }

    fn offer(&mut self, frame: &Arc<ProcessedFrame>) -> Delivery {
        let Some(h) = &self.handle else {
            return Delivery::Skipped;
        };
        // A record the recorder wrote and gave back, refilled in place: once warm, no
        // allocation per frame (the status, once a second, still builds its strings).
        let mut rec = h.recycled().unwrap_or_default();
        // Only the images this sink asked for (`wants_image`): another sink (the live view) may
        // have had the frame's image copied too, and `image_every` holds regardless.
        let keep_image = frame.frame() % self.image_every.max(1) == 0;
        refill(&mut rec, frame, keep_image, &mut self.spare);
        match h.send_boxed(rec) {
            Ok(()) => {
                self.messages += 1;
                Delivery::Taken
            }
            Err(_) => Delivery::Dropped,
        }
    }
}

/// Overwrites `dst` with the record of `p` (what [`frame_record`] builds; without the image
/// unless `keep_image`), reusing its buffers and those in `spare`.
fn refill(dst: &mut FrameRecord, p: &ProcessedFrame, keep_image: bool, spare: &mut Spare) {
    let d = &p.detections;
    dst.frame = u64::from(d.frame);
    dst.log_time_ns = d.wall_ns;
    match p.image.as_deref().filter(|_| keep_image) {
        Some(src) => {
            let same = |i: &Image| i.width() == src.width() && i.height() == src.height();
            if !dst.image.as_ref().is_some_and(same) {
                dst.image = spare.images.pop().filter(|i| same(i));
            }
            match dst.image.as_mut() {
                Some(img) => img.pixels_mut().copy_from_slice(src.pixels()),
                None => dst.image = Some(src.clone()),
            }
        }
        None => {
            if let Some(img) = dst.image.take() {
                if spare.images.len() < SPARE_IMAGES {
                    spare.images.push(img);
                }
            }
        }
    }
    dst.words.clear();
    dst.words
        .extend(d.words.iter().map(|&w| DetectionWord::from_raw(w)));
    refill_pixels(&mut dst.markers, &d.markers);
    refill_pixels(&mut dst.sun_points, &d.sun_points);
    match p.result.as_ref() {
        Some(r) => {
            let list = dst
                .blinkers
                .get_or_insert_with(|| spare.blinker_lists.pop().unwrap_or_default());
            if list.len() > r.blinkers.len() {
                spare.blinkers.extend(list.drain(r.blinkers.len()..));
            }
            for (i, b) in r.blinkers.iter().enumerate() {
                let mut signal = match list.get_mut(i) {
                    Some(old) => std::mem::take(&mut old.signal),
                    None => spare
                        .blinkers
                        .pop()
                        .map(|old| old.signal)
                        .unwrap_or_default(),
                };
                signal.clear();
                signal.extend((0..b.signal.len()).map(|j| b.signal.bit(j)));
                let rec = blinker_record(b, signal);
                match list.get_mut(i) {
                    Some(slot) => *slot = rec,
                    None => list.push(rec),
                }
            }
        }
        None => {
            if let Some(mut list) = dst.blinkers.take() {
                spare.blinkers.append(&mut list);
                spare.blinker_lists.push(list);
            }
        }
    }
    match (dst.truth.as_mut(), p.truth.as_deref()) {
        (Some(d), Some(s)) => d.clone_from(s),
        (_, s) => dst.truth = s.cloned(),
    }
    dst.status = p.status.as_deref().map(status_record);
}

fn refill_pixels(dst: &mut Vec<Pixel>, list: &[(i32, i32)]) {
    dst.clear();
    dst.extend(list.iter().map(|&(x, y)| Pixel { x, y }));
}

fn blinker_record(b: &ht4d::Track, signal: Vec<bool>) -> BlinkerRecord {
    BlinkerRecord {
        x: b.x,
        y: b.y,
        id: b.id.map_or(-1, |i| i32::try_from(i).unwrap_or(i32::MAX)),
        signal,
        yaw: b.yaw,
        pitch: b.pitch,
        source: match b.source {
            ht4d::Source::Visible => BlinkerSource::Visible,
            ht4d::Source::Hough => BlinkerSource::Hough,
        },
    }
}

fn pixels(list: &[(i32, i32)]) -> Vec<Pixel> {
    list.iter().map(|&(x, y)| Pixel { x, y }).collect()
}

/// Build the recorder's record of one frame.
pub fn frame_record(p: &ProcessedFrame) -> FrameRecord {
    // The recorder writes the message header into the image's headroom: its own copy.
    frame_record_with(p, p.image.as_deref().cloned())
}

/// [`frame_record`] with the given image (the live view copies only the images it sends).
pub fn frame_record_with(p: &ProcessedFrame, image: Option<Image>) -> FrameRecord {
    let d = &p.detections;
    let blinkers = p.result.as_ref().map(|r| {
        r.blinkers
            .iter()
            .map(|b| blinker_record(b, (0..b.signal.len()).map(|j| b.signal.bit(j)).collect()))
            .collect()
    });
    FrameRecord {
        frame: u64::from(d.frame),
        log_time_ns: d.wall_ns,
        image,
        words: d
            .words
            .iter()
            .map(|&w| DetectionWord::from_raw(w))
            .collect(),
        markers: pixels(&d.markers),
        sun_points: pixels(&d.sun_points),
        blinkers,
        truth: p.truth.as_deref().cloned(),
        status: p.status.as_deref().map(status_record),
    }
}

fn status_record(s: &Status) -> StatusRecord {
    StatusRecord {
        state: s.state.name().into(),
        fps: s.fps,
        frames: s.frames,
        dropped_frames: s.dropped_frames,
        missed_interrupts: s.missed_interrupts,
        markers_per_frame: s.markers_per_frame,
        ids: s.identified_ids.clone(),
        ht4d_p50_ms: s.ht4d_p50_ms.unwrap_or(0.0),
        ht4d_p99_ms: s.ht4d_p99_ms.unwrap_or(0.0),
        latency_p99_ms: s.latency_p99_ms.unwrap_or(0.0),
        thresholds: s.thresholds,
        fpga_design_id: s.design_id.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::frame::Ht4dResult;

    /// Frames whose image, blinkers, truth and status come and go, with varying list lengths.
    fn frame(n: u32) -> ProcessedFrame {
        let k = (n * 7 % 5) as i32;
        let track = |i: i32| ht4d::Track {
            x: i * 10,
            y: n as i32,
            id: (i != 1).then_some(i as usize + 2),
            source: if i % 2 == 0 {
                ht4d::Source::Visible
            } else {
                ht4d::Source::Hough
            },
            signal: ht4d::Signal::from_chronological(
                &(0..(i as usize * 4 % 15))
                    .map(|b| b % 3 == 0)
                    .collect::<Vec<_>>(),
            ),
            yaw: Some(0.5),
            pitch: None,
            all_culled: false,
            index: 0,
            peak_value: None,
        };
        let image = (n % 3 != 1).then(|| {
            let mut img = Image::zeroed(752, 480);
            img.pixels_mut()[n as usize] = 200;
            Arc::new(img)
        });
        ProcessedFrame {
            detections: FrameDetections {
                frame: n,
                irq_ns: u64::from(n) * 16_666_667,
                wall_ns: 1_765_620_000_000_000_000 + u64::from(n),
                words: (0..k as u32).map(|i| i * 0x1_0003).collect(),
                markers: (0..k).map(|i| (i, i + 1)).collect(),
                sun_points: (0..(n % 2) as i32).map(|i| (i, 9)).collect(),
                truncated: false,
            },
            image,
            image_miss: None,
            result: (n % 4 != 3).then(|| Ht4dResult {
                blinkers: (0..(n * 3 % 5) as i32).map(track).collect(),
                ht4d_ms: 1.0,
            }),
            latency_ms: 0.0,
            fps: 60.0,
            status: None,
            truth: (n % 2 == 0).then(|| {
                Arc::new(vec![uvdar_record::EmitterRecord {
                    id: 1,
                    x: 2.0,
                    y: f64::from(n),
                    visible: true,
                }])
            }),
        }
    }

    #[test]
    fn a_refilled_record_equals_a_fresh_one() {
        let mut spare = Spare::default();
        // Three records in circulation, as if the recorder gave them back in turn.
        let mut pool: Vec<Box<FrameRecord>> = (0..3).map(|_| Box::default()).collect();
        for n in 0..60 {
            let p = frame(n);
            let mut rec = pool.remove(0);
            let keep = n % 4 != 2;
            refill(&mut rec, &p, keep, &mut spare);
            let mut want = frame_record(&p);
            if !keep {
                want.image = None;
            }
            assert_eq!(rec.frame, want.frame);
            assert_eq!(rec.log_time_ns, want.log_time_ns);
            assert_eq!(rec.image, want.image, "image of frame {n}");
            assert_eq!(rec.words, want.words);
            assert_eq!(rec.markers, want.markers);
            assert_eq!(rec.sun_points, want.sun_points);
            assert_eq!(rec.blinkers, want.blinkers, "blinkers of frame {n}");
            assert_eq!(rec.truth, want.truth);
            assert_eq!(rec.status, want.status);
            pool.push(rec);
        }
        assert!(spare.images.len() <= SPARE_IMAGES);
    }
}

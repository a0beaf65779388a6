// SPDX-License-Identifier: MIT OR Apache-2.0
//! The recorder on its own thread, fed by a bounded queue that counts what it drops.
//!
//! The daemon's event loop must never block on the SD card: [`RecorderHandle::send`] only tries
//! to enqueue, and a full queue drops the frame and counts it (reported in `/uvdar/status`).
//!
//! Written frames come back: the thread returns each record (with its image buffer and lists) on
//! a second bounded queue, and [`RecorderHandle::recycled`] hands it out again, so a sender that
//! refills recycled records ([`RecorderHandle::send_boxed`]) allocates nothing per frame once
//! warm (`tests/no_alloc.rs`).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;

use crate::config::RecorderConfig;
use crate::error::RecordError;
use crate::record::{FrameRecord, LogRecord, RecordingMetadata};
use crate::recorder::{Recorder, RecorderState, RecordingSummary, StopReason};
use crate::storage::{DirStorage, Storage};

/// Why a frame was not queued.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DropReason {
    /// The queue was full (the recorder is behind); counted in [`RecorderHandle::dropped`].
    QueueFull,
    /// The recorder has stopped (see [`RecorderHandle::state`]); not counted as a drop.
    NotRecording,
}

/// A frame (or log line) the recorder did not take.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("frame {frame} not recorded ({reason:?})")]
pub struct Dropped {
    /// Frame number (0 for log lines).
    pub frame: u64,
    /// Why.
    pub reason: DropReason,
}

enum Item {
    Frame(Box<FrameRecord>),
    Log(LogRecord),
}

struct Shared {
    dropped: AtomicU64,
    recording: AtomicBool,
    state: Mutex<RecorderState>,
}

impl Shared {
    fn set_state(&self, state: RecorderState) {
        let stopped = matches!(state, RecorderState::Stopped { .. });
        *self.state.lock().unwrap_or_else(PoisonError::into_inner) = state;
        if stopped {
            self.recording.store(false, Ordering::Release);
        }
    }
}

/// The recorder thread and the sending end of its queue.
///
/// Dropping the handle stops the recorder and finishes the file, like [`RecorderHandle::stop`]
/// but discarding the result; call `stop` to learn what was written.
pub struct RecorderHandle {
    recycled: mpsc::Receiver<Box<FrameRecord>>,
    tx: Option<SyncSender<Item>>,
    shared: Arc<Shared>,
    thread: Option<JoinHandle<Result<RecordingSummary, RecordError>>>,
    first_file: PathBuf,
}

impl std::fmt::Debug for RecorderHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RecorderHandle")
            .field("state", &self.state())
            .finish_non_exhaustive()
    }
}

impl RecorderHandle {
    /// Starts recording into `config.dir`. Errors (bad settings, no directory, free space below
    /// the floor) are returned here, before any thread exists.
    pub fn spawn(config: RecorderConfig, meta: RecordingMetadata) -> Result<Self, RecordError> {
        config.validate()?;
        let storage =
            DirStorage::new(&config.dir, config.writer.sync_on_flush).map_err(|source| {
                RecordError::Create {
                    path: config.dir.clone(),
                    source,
                }
            })?;
        Self::spawn_with(config, storage, meta)
    }

    /// Like [`RecorderHandle::spawn`] with any [`Storage`] (tests use failing ones).
    pub fn spawn_with<S: Storage + 'static>(
        config: RecorderConfig,
        storage: S,
        meta: RecordingMetadata,
    ) -> Result<Self, RecordError> {
        let depth = config.queue_depth;
        let idle = config.writer.flush_interval;
        let recorder = Recorder::start(config, storage, meta)?;
        let state = recorder.state();
        let first_file = match &state {
            RecorderState::Recording { path } => path.clone(),
            RecorderState::Stopped { .. } => PathBuf::new(),
        };
        let shared = Arc::new(Shared {
            dropped: AtomicU64::new(0),
            recording: AtomicBool::new(true),
            state: Mutex::new(state),
        });
        let (tx, rx) = mpsc::sync_channel::<Item>(depth);
        // Room for every record in flight: the queue's and the one being written.
        let (recycle, recycled) = mpsc::sync_channel::<Box<FrameRecord>>(depth + 1);
        let worker = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || run(recorder, &rx, &recycle, &worker, idle))
            .map_err(|source| RecordError::Spawn { source })?;
        Ok(Self {
            recycled,
            tx: Some(tx),
            shared,
            thread: Some(thread),
            first_file,
        })
    }

    /// Queues a frame without blocking.
    pub fn send(&self, rec: FrameRecord) -> Result<(), Dropped> {
        self.send_boxed(Box::new(rec))
    }

    /// Queues a boxed frame without blocking; fill a [`RecorderHandle::recycled`] record to
    /// allocate nothing.
    pub fn send_boxed(&self, rec: Box<FrameRecord>) -> Result<(), Dropped> {
        let frame = rec.frame;
        self.enqueue(Item::Frame(rec), frame)
    }

    /// A record the thread has written and given back (with its buffers), to refill and send
    /// again; `None` when none is waiting.
    pub fn recycled(&self) -> Option<Box<FrameRecord>> {
        self.recycled.try_recv().ok()
    }

    /// Queues a `/log` line without blocking.
    pub fn log(&self, rec: LogRecord) -> Result<(), Dropped> {
        self.enqueue(Item::Log(rec), 0)
    }

    fn enqueue(&self, item: Item, frame: u64) -> Result<(), Dropped> {
        let not_recording = Dropped {
            frame,
            reason: DropReason::NotRecording,
        };
        if !self.shared.recording.load(Ordering::Acquire) {
            return Err(not_recording);
        }
        let Some(tx) = &self.tx else {
            return Err(not_recording);
        };
        match tx.try_send(item) {
            Ok(()) => Ok(()),
            Err(TrySendError::Full(_)) => {
                self.shared.dropped.fetch_add(1, Ordering::Relaxed);
                Err(Dropped {
                    frame,
                    reason: DropReason::QueueFull,
                })
            }
            Err(TrySendError::Disconnected(_)) => Err(not_recording),
        }
    }

    /// Frames dropped because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.shared.dropped.load(Ordering::Relaxed)
    }

    /// Recording (and which file) or stopped (and why) — for the daemon's status.
    pub fn state(&self) -> RecorderState {
        self.shared
            .state
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// The first file of this session.
    pub fn first_file(&self) -> &std::path::Path {
        &self.first_file
    }

    /// Drains the queue, finishes the file and joins the thread (call it on SIGTERM).
    pub fn stop(mut self) -> Result<RecordingSummary, RecordError> {
        self.shutdown()
    }

    fn shutdown(&mut self) -> Result<RecordingSummary, RecordError> {
        // Closing the channel makes the thread finish after the frames already queued.
        drop(self.tx.take());
        let Some(thread) = self.thread.take() else {
            return Err(RecordError::Panicked {
                path: self.first_file.clone(),
            });
        };
        let result = thread.join().unwrap_or_else(|_| {
            Err(RecordError::Panicked {
                path: self.first_file.clone(),
            })
        });
        let reason = match &result {
            Ok(s) => s.reason.clone(),
            Err(e) => StopReason::WriteFailed {
                message: e.to_string(),
            },
        };
        self.shared.set_state(RecorderState::Stopped { reason });
        result
    }
}

impl Drop for RecorderHandle {
    fn drop(&mut self) {
        if self.thread.is_some() {
            // Errors were already reported through `state`; nothing else can be done here.
            let _ = self.shutdown();
        }
    }
}

fn run<S: Storage>(
    mut recorder: Recorder<S>,
    rx: &mpsc::Receiver<Item>,
    recycle: &SyncSender<Box<FrameRecord>>,
    shared: &Shared,
    idle: std::time::Duration,
) -> Result<RecordingSummary, RecordError> {
    let mut epoch = recorder.state_epoch();
    loop {
        let step = match rx.recv_timeout(idle) {
            Ok(Item::Frame(mut rec)) => {
                let step = recorder.record(&mut rec, shared.dropped.load(Ordering::Relaxed));
                // Back to the sender for reuse; a full return queue (a sender that does not
                // take them) just frees it.
                let _ = recycle.try_send(rec);
                step
            }
            Ok(Item::Log(line)) => recorder.log(&line),
            Err(RecvTimeoutError::Timeout) => recorder.tick(),
            Err(RecvTimeoutError::Disconnected) => break,
        };
        let now = recorder.state_epoch();
        let stopped = !now.1;
        if now != epoch {
            epoch = now;
            shared.set_state(recorder.state());
        }
        if step.is_err() || stopped {
            // Write failure or free-space stop: the state says why; the daemon keeps running.
            break;
        }
    }
    recorder.stop(shared.dropped.load(Ordering::Relaxed))
}

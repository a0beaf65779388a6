// SPDX-License-Identifier: MIT OR Apache-2.0
//! MCAP recordings of UVDAR for offline review: Foxglove-ready, crash-safe.
//!
//! The daemon builds a [`FrameRecord`] per frame and hands it to a [`RecorderHandle`], whose
//! thread owns the file: protobuf messages with Foxglove schemas (`/camera/image`,
//! `/uvdar/annotations`, `/log`) and our own (`/uvdar/detections`, `/uvdar/blinkers`,
//! `/uvdar/status`, `/twin/truth`), LZ4 chunks flushed at least once a second, rotation and a
//! free-space floor. Below it, [`RecordingWriter`] writes one file synchronously.
//!
//! The reading side backs `uvdar-hps review`: [`read`] (records in file order, decoded
//! messages, frames), [`recover`] (salvage a file cut at any byte), [`info`], [`render`]
//! (annotated PNGs, contact sheets) and [`rerun`] (HT4D again over recorded detections).
//! Channels, settings and crash safety are described in `docs/recordings.md`.

// The board is 32-bit: every narrowing or sign-changing cast is checked (issue 14); the few
// that remain say why they cannot lose bits. Test code is exempt.
#![cfg_attr(
    not(test),
    warn(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_possible_wrap
    )
)]

pub mod channels;
pub mod config;
pub mod encode;
pub mod error;
mod font;
pub mod handle;
pub mod info;
pub mod proto;
pub mod read;
pub mod record;
pub mod recorder;
pub mod recover;
pub mod render;
pub mod rerun;
pub mod storage;
pub mod writer;

pub use channels::{channel_defs, ChannelDef, FRAME_TOPICS};
pub use config::{Compression, RecorderConfig, WriterSettings};
pub use error::RecordError;
pub use handle::{DropReason, Dropped, RecorderHandle};
pub use record::{
    BlinkerRecord, BlinkerSource, DetectionWord, EmitterRecord, FrameRecord, Image, LogLevel,
    LogRecord, Pixel, RecordingMetadata, StatusRecord, Thresholds, FRAME_HEIGHT, FRAME_WIDTH,
};
pub use recorder::{Recorder, RecorderState, RecordingSummary, StopReason};
pub use storage::{DirStorage, Sink, Storage};
pub use writer::{RecordingWriter, Topic, WriterStats};

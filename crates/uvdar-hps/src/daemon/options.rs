// SPDX-License-Identifier: MIT OR Apache-2.0
//! The daemon's option, error and handle types.

use std::io;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::sync::Arc;

use mio::Waker;
use serde_json::Value;

use super::backend::BackendError;
use super::frame::ProcessedFrame;
use super::pipeline::{PipelineError, TruthFn};
use crate::config::Config;
use crate::control::server::ClientId;
use crate::control::ControlError;

/// Errors that end the daemon.
#[derive(Debug, thiserror::Error)]
pub enum DaemonError {
    /// The FPGA backend failed at start-up or fatally while running.
    #[error(transparent)]
    Backend(#[from] BackendError),
    /// The control socket could not be created.
    #[error("control socket {path}")]
    Control {
        /// Socket path.
        path: PathBuf,
        /// Why.
        source: io::Error,
    },
    /// The event loop's own plumbing (poll, signals, threads) failed.
    #[error("event loop")]
    Loop(#[from] io::Error),
    /// The pipeline could not be set up.
    #[error("pipeline")]
    Pipeline(#[from] PipelineError),
    /// The ROS sink (`[ros] enabled`) could not start.
    #[error("ROS output")]
    Ros(#[from] super::sink_ros::RosSinkError),
}

/// How to run the daemon.
pub struct Options {
    /// The configuration (validated).
    pub config: Config,
    /// Where it came from, for SIGHUP reloads.
    pub config_path: Option<PathBuf>,
    /// Control socket path.
    pub control_socket: PathBuf,
    /// Handle SIGTERM/SIGINT/SIGHUP (off for in-process use in tests).
    pub signals: bool,
    /// Receives every processed frame (demo scoring, tests), through a bounded sink
    /// (`observer` in `status --json`, which counts what it drops).
    pub observer: Option<Sender<Arc<ProcessedFrame>>>,
    /// Ground truth for recordings (twin).
    pub truth: Option<TruthFn>,
    /// The twin's scene seed, for the recording metadata.
    pub scene_seed: Option<u64>,
    /// Number of blink sequences HT4D matches (the ROS sink's value rule).
    pub sequences: usize,
}

impl std::fmt::Debug for Options {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Options")
            .field("control_socket", &self.control_socket)
            .field("config_path", &self.config_path)
            .finish_non_exhaustive()
    }
}

/// Stops a running daemon from another thread (demo, tests).
#[derive(Debug, Clone)]
pub struct StopHandle {
    pub(super) flag: Arc<AtomicBool>,
    pub(super) waker: Arc<Waker>,
}

impl StopHandle {
    /// Ask the daemon to stop (like SIGTERM).
    pub fn stop(&self) {
        self.flag.store(true, Ordering::SeqCst);
        let _ = self.waker.wake();
    }
}

/// A reply that a helper thread delivers later.
pub type Completion = (ClientId, Option<u64>, Result<Value, ControlError>);

/// What a finished run reports.
#[derive(Debug, Clone, Default)]
pub struct RunSummary {
    /// Frames processed.
    pub frames: u64,
    /// Frames dropped for any reason.
    pub dropped: u64,
    /// Recording files finished at shutdown.
    pub recordings: Vec<PathBuf>,
}

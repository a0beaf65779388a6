// SPDX-License-Identifier: MIT OR Apache-2.0
//! Assembling a daemon: configuration, backend (board, devroot or in-process twin), HT4D.
//!
//! Shared by `run` and `demo` so that both go through exactly the same start-up checks.

use std::path::{Path, PathBuf};
use std::sync::mpsc::Sender;
use std::sync::Arc;

use crate::config::Config;
use crate::daemon::frame::ProcessedFrame;
use crate::daemon::ht4d_engine::Ht4dEngine;
use crate::daemon::{Daemon, Options};
use crate::error::CliError;
use crate::hw::{DevicePaths, HwBackend};

/// Which FPGA to drive.
#[derive(Debug, Clone)]
pub enum Target {
    /// The board's devices from the configuration.
    Board,
    /// A separate `uvdar-hps twin` process's devroot.
    Devroot(PathBuf),
    /// An in-process twin (`fast`: stepped clock driven by the caller).
    #[cfg(feature = "twin")]
    Twin {
        /// Scene seed.
        seed: u64,
        /// Stepped clock instead of 60 FPS real time.
        fast: bool,
    },
}

/// A daemon ready to run, with the twin it drives (if in-process).
#[derive(Debug)]
pub struct Prepared {
    /// The daemon.
    pub daemon: Daemon<HwBackend>,
    /// The in-process twin; must outlive the daemon's run.
    #[cfg(feature = "twin")]
    pub twin: Option<crate::twin_env::TwinEnv>,
}

/// Everything `prepare` needs besides the target.
#[derive(Debug)]
pub struct Setup {
    /// The configuration (validated).
    pub config: Config,
    /// Its file, for SIGHUP.
    pub config_path: Option<PathBuf>,
    /// Control socket.
    pub socket: PathBuf,
    /// Handle signals.
    pub signals: bool,
    /// Receives processed frames.
    pub observer: Option<Sender<Arc<ProcessedFrame>>>,
}

fn sequences_for(config: &Config, twin_fallback: bool) -> Result<String, CliError> {
    // Without the twin (the board binary) there is no built-in set to fall back to.
    #[cfg(not(feature = "twin"))]
    let _ = twin_fallback;
    let path = &config.tracker.sequence_file;
    match std::fs::read_to_string(path) {
        Ok(t) => Ok(t),
        #[cfg(feature = "twin")]
        Err(e) if twin_fallback => {
            tracing::warn!(path = %path.display(), error = %e, "using the built-in sequence set");
            Ok(crate::sequences::text())
        }
        Err(e) => Err(CliError::failure(format!(
            "cannot read the sequence file {}: {e} (set tracker.sequence_file)",
            path.display(),
            e = crate::error::chain(&e)
        ))),
    }
}

/// Open the backend and build the daemon.
pub fn prepare(setup: Setup, target: Target) -> Result<Prepared, CliError> {
    #[cfg(feature = "twin")]
    let mut twin = None;
    // Only the in-process twin knows its ground truth and seed.
    #[cfg_attr(not(feature = "twin"), allow(unused_mut))]
    let mut truth = None;
    #[cfg_attr(not(feature = "twin"), allow(unused_mut))]
    let mut scene_seed = None;
    let (paths, sequences) = match &target {
        Target::Board => (
            DevicePaths::board(&setup.config.device),
            sequences_for(&setup.config, false)?,
        ),
        Target::Devroot(root) => (
            DevicePaths::devroot(root).with_settings(&setup.config.device),
            sequences_for(&setup.config, true)?,
        ),
        #[cfg(feature = "twin")]
        Target::Twin { seed, fast } => {
            let env = crate::twin_env::TwinEnv::start(*seed, *fast, None)
                .map_err(|e| CliError::failure(crate::error::chain(&e)))?;
            let paths = DevicePaths::devroot(&env.devroot).with_settings(&setup.config.device);
            let seqs = env.sequences.clone();
            truth = Some(env.truth_fn());
            scene_seed = Some(env.seed);
            twin = Some(env);
            (paths, seqs)
        }
    };
    let engine = Ht4dEngine::new(&setup.config.tracker, &sequences).map_err(CliError::bad_data)?;
    let backend = HwBackend::open(&paths, setup.config.pipeline.ring_slots)
        .map_err(|e| CliError::failure(format!("start-up refused: {}", crate::error::chain(&e))))?;
    let opts = Options {
        sequences: engine.sequences(),
        config: setup.config,
        config_path: setup.config_path,
        control_socket: setup.socket,
        signals: setup.signals,
        observer: setup.observer,
        truth,
        scene_seed,
    };
    let camera = open_camera(&paths.i2c, &opts.config.camera)?;
    let mut daemon = Daemon::new(backend, Box::new(engine), opts)
        .map_err(|e| CliError::failure(crate::error::chain(&e)))?;
    daemon.attach_camera(camera);
    Ok(Prepared {
        daemon,
        #[cfg(feature = "twin")]
        twin,
    })
}

/// Open the MT9V034 and check its chip version: refuse per `camera.required`, else warn.
fn open_camera(
    path: &Path,
    c: &crate::config::CameraConfig,
) -> Result<crate::daemon::camera::CameraLink, CliError> {
    let (link, checked) = crate::daemon::camera::CameraLink::open(path, c.address);
    match checked {
        Ok(()) => tracing::info!(bus = %path.display(), address = c.address, "mt9v034 found"),
        Err(e) if c.required => {
            return Err(CliError::failure(format!(
                "start-up refused: {e} (camera.required is set)",
                e = crate::error::chain(&e)
            )))
        }
        Err(e) => tracing::warn!(error = %e, "camera control unavailable"),
    }
    Ok(link)
}

/// Load the configuration file, or the defaults when none is given.
pub fn load_config(path: Option<&Path>) -> Result<Config, CliError> {
    match path {
        Some(p) => Config::load(p).map_err(|e| CliError::bad_data(crate::error::chain(&e))),
        None => Ok(Config::default()),
    }
}

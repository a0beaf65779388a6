// SPDX-License-Identifier: MIT OR Apache-2.0
//! The in-process twin for `run --twin` and `demo` (feature `twin`).
//!
//! The twin runs on its own thread behind a devroot in a private temporary directory; the
//! daemon opens that devroot with exactly the code it uses on the board.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use fpga_twin::{Clock, FrameSource, Scene, SceneConfig, Sequences, Twin, TwinConfig, TwinHandle};
use uvdar_record::EmitterRecord;

use crate::daemon::TruthFn;

/// Errors of starting the in-process twin.
#[derive(Debug, thiserror::Error)]
pub enum TwinEnvError {
    /// The sequence set or scene was refused.
    #[error("twin scene: {message}")]
    Scene {
        /// Why.
        message: String,
    },
    /// The twin did not start.
    #[error("twin: {message}")]
    Start {
        /// Why.
        message: String,
    },
}

/// A running in-process twin.
#[derive(Debug)]
pub struct TwinEnv {
    /// The twin.
    pub handle: Arc<TwinHandle>,
    /// Its devroot.
    pub devroot: PathBuf,
    /// The sequence set its scene blinks (upstream file format).
    pub sequences: String,
    /// Scene seed.
    pub seed: u64,
    /// LEDs in the scene.
    pub emitters: usize,
    _dir: Option<tempfile::TempDir>,
}

impl TwinEnv {
    /// Start a default scene (3 drones × 3 LEDs, reflections, noise) with the built-in sequence
    /// set; `fast` selects the stepped clock (as fast as the caller steps), else 60 FPS.
    pub fn start(seed: u64, fast: bool, devroot: Option<&Path>) -> Result<Self, TwinEnvError> {
        let sequences = crate::sequences::text();
        let seqs = Sequences::parse(&sequences, false).map_err(|e| TwinEnvError::Scene {
            message: e.to_string(),
        })?;
        let scene = Scene::new(SceneConfig::new(seed, seqs)).map_err(|e| TwinEnvError::Scene {
            message: e.to_string(),
        })?;
        let emitters = scene.truth(0).emitters.len();
        let (dir, root) = match devroot {
            Some(p) => (None, p.to_owned()),
            None => {
                let d = tempfile::Builder::new()
                    .prefix("uvdar-twin-")
                    .tempdir()
                    .map_err(|e| TwinEnvError::Start {
                        message: e.to_string(),
                    })?;
                let root = d.path().join("devroot");
                (Some(d), root)
            }
        };
        let mut cfg = TwinConfig::new(&root, FrameSource::Scene(Box::new(scene)));
        if fast {
            cfg.clock = Clock::Stepped;
        }
        let handle = Twin::start(cfg).map_err(|e| TwinEnvError::Start {
            message: e.to_string(),
        })?;
        Ok(Self {
            handle: Arc::new(handle),
            devroot: root,
            sequences,
            seed,
            emitters,
            _dir: dir,
        })
    }

    /// The ground truth of `frame` (every emitter, lit or not), if the twin still holds it.
    pub fn truth(&self, frame: u32) -> Option<Vec<EmitterRecord>> {
        emitter_records(&self.handle, frame)
    }

    /// A ground-truth function for the recorder (`/twin/truth`).
    pub fn truth_fn(&self) -> TruthFn {
        let h = self.handle.clone();
        Box::new(move |frame| emitter_records(&h, frame).unwrap_or_default())
    }
}

/// The twin's truth of `frame` in the recorder's form.
fn emitter_records(handle: &TwinHandle, frame: u32) -> Option<Vec<EmitterRecord>> {
    handle.truth(frame).map(|t| {
        t.emitters
            .iter()
            .map(|e| EmitterRecord {
                id: i32::try_from(e.id).unwrap_or(-1),
                x: e.x,
                y: e.y,
                visible: e.visible(),
            })
            .collect()
    })
}

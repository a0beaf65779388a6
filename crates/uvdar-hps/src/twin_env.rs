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

/// Prefix of the twin's temporary directories.
const PREFIX: &str = "uvdar-twin-";
/// The owner record in a twin directory: `PID START_TIME` (start time in clock ticks since
/// boot, `/proc/PID/stat` field 22, so a reused pid is not mistaken for the owner).
const OWNER_FILE: &str = "owner";

/// `PID START_TIME` of a live process, None when it does not exist.
fn process_identity(pid: u32) -> Option<String> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) may hold spaces and parentheses: fields after its last ')'.
    let rest = stat.get(stat.rfind(')')? + 1..)?;
    let start = rest.split_whitespace().nth(19)?;
    Some(format!("{pid} {start}"))
}

/// Remove twin directories in `tmp` whose owner process is gone (left by SIGKILL or an abort,
/// each holding a 4 GiB sparse memory file). Directories without an owner record are left
/// alone.
pub fn remove_stale(tmp: &Path) {
    let Ok(entries) = std::fs::read_dir(tmp) else {
        return;
    };
    for e in entries.filter_map(Result::ok) {
        if !e.file_name().to_string_lossy().starts_with(PREFIX)
            || !e.file_type().is_ok_and(|t| t.is_dir())
        {
            continue;
        }
        let Ok(owner) = std::fs::read_to_string(e.path().join(OWNER_FILE)) else {
            continue;
        };
        let alive = owner
            .split_whitespace()
            .next()
            .and_then(|p| p.parse::<u32>().ok())
            .and_then(process_identity)
            .is_some_and(|now| now == owner.trim());
        if !alive {
            tracing::info!(dir = %e.path().display(), "removing a stale twin directory");
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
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
            message: crate::error::chain(&e),
        })?;
        let scene = Scene::new(SceneConfig::new(seed, seqs)).map_err(|e| TwinEnvError::Scene {
            message: crate::error::chain(&e),
        })?;
        let emitters = scene.truth(0).emitters.len();
        let (dir, root) = match devroot {
            Some(p) => (None, p.to_owned()),
            None => {
                remove_stale(&std::env::temp_dir());
                let d = tempfile::Builder::new()
                    .prefix(PREFIX)
                    .tempdir()
                    .map_err(|e| TwinEnvError::Start {
                        message: crate::error::chain(&e),
                    })?;
                // Who owns it, so that a later start can remove it if this process dies
                // without cleaning up (SIGKILL, abort).
                if let Some(owner) = process_identity(std::process::id()) {
                    let _ = std::fs::write(d.path().join(OWNER_FILE), owner);
                }
                let root = d.path().join("devroot");
                (Some(d), root)
            }
        };
        let mut cfg = TwinConfig::new(&root, FrameSource::Scene(Box::new(scene)));
        if fast {
            cfg.clock = Clock::Stepped;
        }
        let handle = Twin::start(cfg).map_err(|e| TwinEnvError::Start {
            message: crate::error::chain(&e),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stale_twin_directories_of_dead_processes_are_removed() {
        let tmp = tempfile::tempdir().unwrap();
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        let stale = tmp.path().join("uvdar-twin-stale");
        std::fs::create_dir(&stale).unwrap();
        std::fs::write(stale.join(OWNER_FILE), format!("{dead} 1")).unwrap();
        std::fs::write(stale.join("memory"), b"x").unwrap();
        let live = tmp.path().join("uvdar-twin-live");
        std::fs::create_dir(&live).unwrap();
        std::fs::write(
            live.join(OWNER_FILE),
            process_identity(std::process::id()).unwrap(),
        )
        .unwrap();
        let unknown = tmp.path().join("uvdar-twin-unknown");
        std::fs::create_dir(&unknown).unwrap();
        remove_stale(tmp.path());
        assert!(!stale.exists(), "a dead owner's directory is removed");
        assert!(live.exists() && unknown.exists(), "others are kept");
    }
}

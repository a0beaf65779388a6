// SPDX-License-Identifier: MIT OR Apache-2.0
//! Control requests: dispatch, validation and the status report.
//!
//! Every handler validates all of its arguments before it changes anything, so a refused
//! request leaves the daemon exactly as it was.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde_json::{json, Value};

use super::backend::Backend;
use super::frame::ImageMiss;
use super::grab::{Grab, GrabOutput};
use super::play::Player;
use super::recording::{self, Recording, SessionInfo};
use super::{grab, Daemon};
use crate::control::auth::confine;
use crate::control::protocol::{
    Command, ControlError, GrabArgs, PlayArgs, RecordStartArgs, ThresholdSetArgs, PROTOCOL_VERSION,
};
use crate::control::server::{ClientId, Incoming};
use crate::status::Status;

/// Most frames one `grab` may take (about 17 s at 60 FPS; keeps a mistyped number harmless).
const GRAB_MAX_FRAMES: u64 = 1000;

impl<B: Backend> Daemon<B> {
    pub(super) fn handle_request(&mut self, r: Incoming, now: Instant) {
        tracing::debug!(cmd = r.command.name(), "control request");
        let outcome = match r.command {
            Command::Hello(_) => Ok(json!({
                "protocol": PROTOCOL_VERSION,
                "version": env!("CARGO_PKG_VERSION"),
                "pid": std::process::id(),
            })),
            Command::Status(_) => serde_json::to_value(self.status(now))
                .map_err(|e| ControlError::failed(crate::error::chain(&e))),
            Command::ThresholdGet(_) => Ok(thresholds_json(self.thresholds)),
            Command::ThresholdSet(a) => self.cmd_threshold_set(a),
            Command::RecordStart(a) => self.cmd_record_start(a),
            Command::RecordStop(_) => self.cmd_record_stop(),
            Command::Grab(a) => match self.cmd_grab(a, r.client, r.id, now) {
                Ok(()) => {
                    self.server.defer(r.client);
                    return;
                }
                Err(e) => Err(e),
            },
            Command::Play(a) => match self.cmd_play(a, r.client, r.id) {
                // Answered when the first frame is submitted (`feed_replay`).
                Ok(()) => {
                    self.server.defer(r.client);
                    return;
                }
                Err(e) => Err(e),
            },
            Command::PlayStop(_) => {
                let was = self.playing();
                self.stop_play();
                Ok(json!({ "stopped": was }))
            }
            Command::Reload(_) => {
                self.reload();
                Ok(thresholds_json(self.thresholds))
            }
            c @ (Command::CameraGet(_)
            | Command::CameraExposure(_)
            | Command::CameraAec(_)
            | Command::CameraFlip(_)) => self.cmd_camera(c),
        };
        self.server
            .reply(self.poll.registry(), r.client, r.id, outcome);
    }

    fn cmd_threshold_set(&mut self, a: ThresholdSetArgs) -> Result<Value, ControlError> {
        if a.marker.is_none() && a.diff.is_none() && a.sun.is_none() {
            return Err(ControlError::invalid(
                "threshold.set needs marker, diff or sun",
            ));
        }
        let t = self
            .thresholds
            .with(a.marker, a.diff, a.sun)
            .map_err(|e| ControlError::invalid(crate::error::chain(&e)))?;
        self.apply_thresholds(t)
            .map_err(|e| ControlError::failed(crate::error::chain(&e)))?;
        Ok(thresholds_json(t))
    }

    fn cmd_record_start(&mut self, a: RecordStartArgs) -> Result<Value, ControlError> {
        let base = self.opts.config.recording.directory.clone();
        let dir = match a.dir {
            Some(d) => confine(&base, &d, "record.start dir")?,
            None => base,
        };
        let file = self
            .start_recording(&dir)
            .map_err(ControlError::unavailable)?;
        Ok(json!({ "file": file.display().to_string() }))
    }

    fn recording(&mut self) -> &mut Recording {
        self.pipeline
            .sinks()
            .get_mut::<Recording>(recording::NAME)
            .expect("the recording sink is added at start and never removed")
    }

    fn cmd_record_stop(&mut self) -> Result<Value, ControlError> {
        if !self.recording().is_active() {
            return Err(ControlError::unavailable("not recording"));
        }
        let files = self
            .recording()
            .stop()
            .map_err(|e| ControlError::failed(crate::error::chain(&e)))?;
        let files: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
        Ok(json!({ "files": files }))
    }

    pub(super) fn start_recording(&mut self, dir: &Path) -> Result<PathBuf, String> {
        let info = SessionInfo {
            config_toml: toml::to_string(&self.opts.config).unwrap_or_default(),
            thresholds: self.thresholds,
            design_id: format!("{:#010x}", self.backend.design_id()),
            scene_seed: self.opts.scene_seed,
        };
        let rec = self.opts.config.recording.clone();
        let queue = self.opts.config.pipeline.recorder_queue;
        self.recording()
            .start(dir, &rec, queue, &info)
            .map_err(|e| crate::error::chain(&e))
    }

    fn cmd_grab(
        &mut self,
        a: GrabArgs,
        client: ClientId,
        id: Option<u64>,
        now: Instant,
    ) -> Result<(), ControlError> {
        if self.pipeline.sinks().contains(grab::NAME) {
            return Err(ControlError::unavailable("a grab is already running"));
        }
        let (frames, seconds) = match (a.frames, a.seconds) {
            (Some(n), None) if (1..=GRAB_MAX_FRAMES).contains(&n) => (n, None),
            (Some(n), None) => {
                return Err(ControlError::invalid(format!(
                    "frames {n} is outside 1..={GRAB_MAX_FRAMES}"
                )))
            }
            (None, Some(s)) if s > 0.0 && s <= GRAB_MAX_FRAMES as f64 / 60.0 => {
                (GRAB_MAX_FRAMES, Some(s))
            }
            (None, Some(s)) => {
                return Err(ControlError::invalid(format!(
                    "seconds {s} is outside (0, 16.6]"
                )))
            }
            _ => {
                return Err(ControlError::invalid(
                    "give exactly one of frames or seconds",
                ))
            }
        };
        let base = self.opts.config.recording.directory.clone();
        let output = match (a.out, a.png) {
            (Some(_), Some(_)) => return Err(ControlError::invalid("give either out or png")),
            (Some(f), None) => GrabOutput::Mcap(confine(&base, &f, "grab out")?),
            (None, Some(d)) => GrabOutput::Png(confine(&base, &d, "grab png")?),
            (None, None) => return Err(ControlError::invalid("grab needs out or png")),
        };
        let mut g = Grab::start(
            output,
            frames,
            seconds,
            now,
            self.completions.0.clone(),
            self.waker.clone(),
        )
        .map_err(ControlError::invalid)?;
        g.set_requester(client, id);
        if self.pipeline.add_sink(Box::new(g)).is_err() {
            return Err(ControlError::unavailable("a grab is already running"));
        }
        Ok(())
    }

    pub(super) fn finish_grab(&mut self) {
        if let Some(g) = self.pipeline.sinks().take::<Grab>(grab::NAME) {
            g.finish();
        }
    }

    fn cmd_play(
        &mut self,
        a: PlayArgs,
        client: ClientId,
        id: Option<u64>,
    ) -> Result<(), ControlError> {
        // Replays come from the replay directory or from the daemon's own recordings.
        let c = &self.opts.config;
        let path = confine(&c.control.replay_directory, &a.path, "play path")
            .or_else(|e| confine(&c.recording.directory, &a.path, "play path").map_err(|_| e))?;
        if let Some(fps) = a.fps {
            if !(fps > 0.0 && fps <= 240.0) {
                return Err(ControlError::invalid(format!(
                    "fps {fps} is outside (0, 240]"
                )));
            }
        }
        if self.play.is_some() {
            return Err(ControlError::unavailable(
                "already playing; play.stop first",
            ));
        }
        // Opens without reading; the reader thread streams the input (`play.rs`).
        let player = Player::open(&path, a.looped, a.fps, (client, id), self.waker.clone())?;
        self.play = Some(player);
        Ok(())
    }

    pub(super) fn stop_play(&mut self) {
        let Some(mut p) = self.play.take() else {
            return;
        };
        if let Some((client, id)) = p.take_requester() {
            // Stopped before its first frame: the camera stayed on.
            let e = ControlError::unavailable("the replay was stopped before it started");
            self.server
                .complete(self.poll.registry(), client, id, Err(e));
            return;
        }
        if let Err(e) = self.backend.set_replay(false) {
            tracing::error!(error = %crate::error::chain(&e), "cannot switch back to the camera");
        }
        self.pipeline.camera_resumed(Instant::now());
    }

    /// The status report at `now`.
    pub fn status(&mut self, now: Instant) -> Status {
        let camera = !self.playing();
        let (state, reason) = self.pipeline.state(now, camera);
        let fps = self.pipeline.fps(now);
        let (markers, suns) = self.pipeline.per_frame();
        let (h50, h99) = self.pipeline.ht4d_ms();
        let (l50, l99) = self.pipeline.latency_ms();
        let mut ids: Vec<i32> = self
            .pipeline
            .blinkers
            .iter()
            .filter_map(|b| b.id.and_then(|i| i32::try_from(i).ok()))
            .collect();
        ids.sort_unstable();
        ids.dedup();
        let c = self.pipeline.counters.clone();
        let recording = self.recording().status();
        let sinks = self.pipeline.sinks().reports();
        let mut details = self.pipeline.sinks().details();
        Status {
            state,
            reason,
            backend: self.backend.kind().into(),
            source: if camera { "camera" } else { "replay" }.into(),
            fps,
            frames: c.frames,
            last_frame: self.pipeline.last_frame(),
            dropped_frames: self.dropped_total(),
            tracker_drops: c.tracker_drops,
            interrupts: c.interrupts,
            missed_interrupts: c.missed,
            detection_overflows: c.overflows,
            dma_faults: c.dma_faults,
            markers_per_frame: markers,
            sun_points_per_frame: suns,
            blinkers: self.pipeline.blinkers.len(),
            identified_ids: ids,
            ht4d_p50_ms: h50,
            ht4d_p99_ms: h99,
            latency_p50_ms: l50,
            latency_p99_ms: l99,
            recording,
            images_stored: c.images,
            images_missed: ImageMiss::ALL
                .iter()
                .map(|m| {
                    (
                        m.name().to_owned(),
                        c.images_missed.get(m).copied().unwrap_or(0),
                    )
                })
                .collect(),
            stale_records: c.stale_records,
            sinks,
            ros: details.remove("ros"),
            live: details.remove("live"),
            thresholds: self.thresholds,
            design_id: format!("{:#010x}", self.backend.design_id()),
            watchdog_pings: self.notifier.pings(),
            uptime_s: now.duration_since(self.started).as_secs_f64(),
            dma_timeouts: self.backend.dma_timeouts(),
            dev_mem: self.backend.dev_mem(),
            camera: self.camera.status(now),
        }
    }
}

fn thresholds_json(t: fpga_regs::Thresholds) -> Value {
    json!({ "marker": t.marker, "diff": t.diff, "sun": t.sun })
}

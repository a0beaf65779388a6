// SPDX-License-Identifier: MIT OR Apache-2.0
//! The daemon: one mio event loop over the FPGA backend, the control socket, signals and timers.
//!
//! ```text
//!  irq endpoint ─► Backend::ready ─► HwEvent ─► Pipeline ─► TrackJob ─► [ht4d thread]
//!  control socket ─► ControlServer ─► requests ─► control.rs            │ TrackResult + wake
//!  signals (TERM, INT, HUP) ─► stop / reload          Pipeline::on_result ◄┘
//!  timer (250 ms) ─► state, STATUS=, watchdog,        └─► recorder thread, grab, observers
//!                    client timeouts
//! ```
//!
//! Nothing in the loop blocks: the tracker and the recorder have their own threads behind
//! bounded queues, and slow work requested over the socket (`grab` output) runs on a helper
//! thread that answers through [`Completion`].

pub mod backend;
pub mod camera;
mod control;
mod grab;
pub mod ht4d_engine;
pub mod notify;
mod options;
pub mod pipeline;
mod play;
pub mod recording;
pub mod tracker;

use std::io;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, Sender};
use std::sync::Arc;
use std::time::{Duration, Instant};

use mio::{Events, Poll, Token, Waker};
use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
use signal_hook_mio::v1_0::Signals;

use self::backend::{Backend, BackendError, HwEvent};
use self::notify::Notifier;
pub use self::options::{Completion, DaemonError, Options, RunSummary, StopHandle, TruthFn};
use self::pipeline::Pipeline;
use self::recording::Recording;
use self::tracker::{Engine, TrackerWorker};
use crate::config::Config;
use crate::control::server::{ControlServer, Limits};
use crate::thresholds::Thresholds;

const IRQ: Token = Token(0);
const SIGNALS: Token = Token(1);
const WAKE: Token = Token(2);
const CONTROL: Token = Token(16);
/// Housekeeping period: state, STATUS=, watchdog, client timeouts.
const TICK: Duration = Duration::from_millis(250);

/// The daemon over a backend.
pub struct Daemon<B: Backend> {
    poll: Poll,
    backend: B,
    server: ControlServer,
    signals: Option<Signals>,
    waker: Arc<Waker>,
    stop: Arc<AtomicBool>,
    tracker: Option<TrackerWorker>,
    pipeline: Pipeline,
    recording: Recording,
    notifier: Notifier,
    opts: Options,
    thresholds: Thresholds,
    completions: (Sender<Completion>, Receiver<Completion>),
    grab: Option<grab::Grab>,
    play: Option<play::Player>,
    last_status_record: Instant,
    started: Instant,
    camera: camera::CameraLink,
}

impl<B: Backend> std::fmt::Debug for Daemon<B> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Daemon")
            .field("opts", &self.opts)
            .finish_non_exhaustive()
    }
}

impl<B: Backend> Daemon<B> {
    /// Set up the loop: thresholds to the FPGA, control socket, signals, HT4D thread.
    pub fn new(
        mut backend: B,
        engine: Box<dyn Engine>,
        opts: Options,
    ) -> Result<Self, DaemonError> {
        let poll = Poll::new()?;
        let waker = Arc::new(Waker::new(poll.registry(), WAKE)?);
        backend.register(poll.registry(), IRQ)?;
        let thresholds = opts.config.thresholds;
        backend.set_thresholds(thresholds)?;
        let c = &opts.config.control;
        let limits = Limits {
            max_request_bytes: c.max_request_bytes,
            client_timeout: Duration::from_millis(c.client_timeout_ms),
            max_clients: c.max_clients,
            admin_gid: crate::control::auth::resolve_group(&c.admin_group)
                .map_err(DaemonError::Config)?,
        };
        let server = ControlServer::bind(&opts.control_socket, limits, poll.registry(), CONTROL)
            .map_err(|source| DaemonError::Control {
                path: opts.control_socket.clone(),
                source,
            })?;
        let signals = if opts.signals {
            let mut s = Signals::new([SIGTERM, SIGINT, SIGHUP])?;
            poll.registry()
                .register(&mut s, SIGNALS, mio::Interest::READABLE)?;
            Some(s)
        } else {
            None
        };
        let w = waker.clone();
        let tracker = TrackerWorker::spawn(
            engine,
            opts.config.pipeline.tracker_queue,
            Arc::new(move || {
                let _ = w.wake();
            }),
        )?;
        let now = Instant::now();
        let pipeline = Pipeline::new(&opts.config, now).map_err(DaemonError::Config)?;
        tracing::info!(
            backend = backend.kind(),
            design_id = format!("{:#010x}", backend.design_id()),
            socket = %opts.control_socket.display(),
            "daemon started"
        );
        Ok(Self {
            poll,
            backend,
            server,
            signals,
            waker,
            stop: Arc::new(AtomicBool::new(false)),
            tracker: Some(tracker),
            pipeline,
            recording: Recording::default(),
            notifier: Notifier::from_env(),
            opts,
            thresholds,
            completions: mpsc::channel(),
            grab: None,
            play: None,
            last_status_record: now,
            started: now,
            camera: camera::CameraLink::absent("no camera bus attached"),
        })
    }

    /// Attach the camera (opened and checked by the caller, see [`camera::CameraLink::open`]).
    pub fn attach_camera(&mut self, link: camera::CameraLink) {
        self.camera = link;
    }

    /// A handle that stops the loop from another thread.
    pub fn stop_handle(&self) -> StopHandle {
        StopHandle {
            flag: self.stop.clone(),
            waker: self.waker.clone(),
        }
    }

    /// Run until SIGTERM/SIGINT or [`StopHandle::stop`]; finalises the recording.
    pub fn run(mut self) -> Result<RunSummary, DaemonError> {
        if self.opts.config.recording.autostart {
            let dir = self.opts.config.recording.directory.clone();
            if let Err(e) = self.start_recording(&dir) {
                tracing::error!(error = %e, "recording autostart failed");
            }
        }
        // Publish "starting" before the first event is handled: however fast the first frame
        // arrives, systemd sees the daemon start before it sees it ready.
        self.tick(Instant::now());
        let mut events = Events::with_capacity(64);
        let mut hw = Vec::new();
        let mut next_tick = Instant::now();
        let mut irq_pending = false;
        let result = loop {
            let now = Instant::now();
            let mut deadline = if irq_pending { now } else { next_tick };
            if let Some(d) = self.server.next_deadline() {
                deadline = deadline.min(d);
            }
            if let Some(p) = self.backend.poll_interval() {
                deadline = deadline.min(now + p);
            }
            if let Some(due) = self.play.as_ref().and_then(play::Player::due) {
                deadline = deadline.min(due);
            }
            if let Err(e) = self
                .poll
                .poll(&mut events, Some(deadline.saturating_duration_since(now)))
            {
                if e.kind() != io::ErrorKind::Interrupted {
                    break Err(DaemonError::Loop(e));
                }
            }
            let now = Instant::now();
            // Clients cut at their per-turn budget or rate go on (`next_deadline` woke us).
            let mut requests = self.server.resume(self.poll.registry(), now);
            let mut fatal = None;
            let mut irq_ready = std::mem::take(&mut irq_pending);
            for ev in events.iter() {
                match ev.token() {
                    IRQ => irq_ready = true,
                    SIGNALS => self.on_signals(),
                    WAKE => {}
                    t if self.server.owns(t) => {
                        requests.extend(self.server.ready(self.poll.registry(), t, now));
                    }
                    _ => {}
                }
            }
            if irq_ready {
                match self.backend.ready(&mut hw) {
                    Ok(more) => irq_pending = more,
                    Err(e) => fatal = Some(e),
                }
            }
            if let Some(e) = fatal {
                break Err(DaemonError::Backend(e));
            }
            if self.backend.poll_interval().is_some() {
                if let Err(e) = self.backend.poll(&mut hw) {
                    break Err(DaemonError::Backend(e));
                }
            }
            for ev in hw.drain(..) {
                self.on_hw_event(ev, now);
            }
            self.feed_replay(now);
            self.drain_results();
            for r in requests {
                self.handle_request(r, now);
            }
            while let Ok((client, id, outcome)) = self.completions.1.try_recv() {
                self.server
                    .complete(self.poll.registry(), client, id, outcome);
            }
            if now >= next_tick {
                self.tick(now);
                next_tick = now + TICK;
            }
            if self.stop.load(Ordering::SeqCst) {
                break Ok(());
            }
        };
        let summary = self.shutdown();
        result.map(|()| summary)
    }

    fn on_signals(&mut self) {
        let Some(signals) = self.signals.as_mut() else {
            return;
        };
        let pending: Vec<i32> = signals.pending().collect();
        for sig in pending {
            match sig {
                SIGHUP => self.reload(),
                _ => {
                    tracing::info!(signal = sig, "stopping on signal");
                    self.stop.store(true, Ordering::SeqCst);
                }
            }
        }
    }

    fn on_hw_event(&mut self, ev: HwEvent, now: Instant) {
        match &ev {
            HwEvent::Frame { frame, slot } => {
                if let Some(g) = self.grab.as_mut() {
                    if let Some(px) = self.backend.frame(*slot) {
                        g.offer(*frame, &px);
                    }
                }
            }
            HwEvent::ReplayConsumed { .. } => {
                if let Some(p) = self.play.as_mut() {
                    p.consumed();
                }
                self.feed_replay(now);
            }
            _ => {}
        }
        if let Some(job) = self.pipeline.on_event(ev, now) {
            let Some(tracker) = self.tracker.as_ref() else {
                return;
            };
            if let Err(job) = tracker.submit(job) {
                self.pipeline.dropped_job(job.frame);
            }
        }
    }

    /// Submit the next replay frame if the FPGA took the last one and the `--fps` pace allows.
    fn feed_replay(&mut self, now: Instant) {
        let Some(p) = self.play.as_mut() else { return };
        if !p.ready(now) {
            return;
        }
        if let Err(e) = p.next(&mut self.backend, now) {
            tracing::error!(error = %e, "replay ended, back to the camera");
            self.stop_play();
        }
    }

    fn drain_results(&mut self) {
        let Some(tracker) = self.tracker.as_ref() else {
            return;
        };
        let results = tracker.drain();
        for r in results {
            self.on_result(r);
        }
    }

    fn on_result(&mut self, r: tracker::TrackResult) {
        let now_ns = monotonic_ns();
        let Some(p) = self.pipeline.on_result(r, now_ns) else {
            return;
        };
        if self.recording.is_active() {
            let frame = p.detections.frame;
            // Reading a slot costs a 360 KB copy: only for the images the recorder keeps.
            let every = self.opts.config.recording.image_every.max(1);
            let image = self
                .pipeline
                .slot_of(frame)
                .filter(|_| self.recording.keep_image(every))
                .and_then(|s| self.backend.frame(s));
            let truth = self.opts.truth.as_ref().map(|f| f(frame));
            let status = if self.last_status_record.elapsed() >= Duration::from_secs(1) {
                self.last_status_record = Instant::now();
                Some(self.status(Instant::now()))
            } else {
                None
            };
            self.recording
                .submit(&p, image.as_deref(), truth, status.as_ref());
        }
        if let Some(obs) = &self.opts.observer {
            if obs.send(p).is_err() {
                self.opts.observer = None;
            }
        }
    }

    fn tick(&mut self, now: Instant) {
        self.server.expire(self.poll.registry(), now);
        let camera = self.play.is_none();
        let (state, reason) = self.pipeline.state(now, camera);
        let healthy = state == crate::status::State::Running;
        let line = match &reason {
            Some(r) => format!("{}: {r}", state.name()),
            None => format!("{}: {:.1} fps", state.name(), self.pipeline.fps(now)),
        };
        // The status line goes first, so systemd (and `systemctl status`) never shows READY
        // next to a stale "starting" line.
        self.notifier.status(&line);
        if healthy {
            self.notifier.ready();
        }
        self.notifier.tick(now, healthy);
        if let Some(g) = self.grab.as_mut() {
            if g.expired(now) {
                self.finish_grab();
            }
        }
    }

    fn shutdown(mut self) -> RunSummary {
        self.notifier.stopping();
        tracing::info!("shutting down");
        self.stop_play();
        self.backend.stop();
        if let Some(t) = self.tracker.take() {
            for r in t.shutdown() {
                self.on_result(r);
            }
        }
        let mut summary = RunSummary {
            frames: self.pipeline.counters.frames,
            dropped: self.dropped_total(),
            recordings: Vec::new(),
        };
        if self.recording.is_active() {
            match self.recording.stop() {
                Ok(files) => summary.recordings = files,
                Err(e) => tracing::error!(error = %e, "recording did not finish cleanly"),
            }
        }
        if self.grab.is_some() {
            self.finish_grab();
        }
        summary
    }

    fn dropped_total(&self) -> u64 {
        let c = &self.pipeline.counters;
        self.backend.fpga_dropped() + c.tracker_drops + c.frame_gaps
    }

    /// SIGHUP: re-read thresholds and recording settings from the config file.
    fn reload(&mut self) {
        self.notifier.reloading(false);
        let Some(path) = self.opts.config_path.clone() else {
            tracing::warn!("SIGHUP without a configuration file: nothing to reload");
            self.notifier.reloading(true);
            return;
        };
        match Config::load(&path) {
            Ok(new) => {
                if let Err(e) = self.apply_thresholds(new.thresholds) {
                    tracing::error!(error = %e, "reload: thresholds not applied");
                }
                self.opts.config.recording = new.recording;
                tracing::info!(path = %path.display(), "configuration reloaded");
            }
            Err(e) => tracing::error!(error = %e, "reload failed, keeping the old configuration"),
        }
        self.notifier.reloading(true);
    }

    fn apply_thresholds(&mut self, t: Thresholds) -> Result<(), BackendError> {
        self.backend.set_thresholds(t)?;
        self.thresholds = t;
        self.opts.config.thresholds = t;
        tracing::info!(
            marker = t.marker(),
            diff = t.diff(),
            sun = t.sun(),
            "thresholds set"
        );
        Ok(())
    }
}

/// CLOCK_MONOTONIC now, in ns (the clock of the interrupt timestamps).
pub fn monotonic_ns() -> u64 {
    use nix::time::{clock_gettime, ClockId};
    clock_gettime(ClockId::CLOCK_MONOTONIC)
        .map(|t| t.tv_sec() as u64 * 1_000_000_000 + t.tv_nsec() as u64)
        .unwrap_or(0)
}

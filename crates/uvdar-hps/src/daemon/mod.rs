// SPDX-License-Identifier: MIT OR Apache-2.0
//! The daemon: one mio event loop that routes — the FPGA backend's events to the pipeline,
//! control requests to their handlers (`control.rs`), signals and timers to housekeeping.
//!
//! ```text
//!  irq endpoint ─► Backend::ready ─► HwEvent::Frame ─► Pipeline (frame path, pipeline.rs)
//!  waker (ht4d result) ─────────────► Pipeline::drain_results ─► sinks (sink.rs)
//!  control socket ─► ControlServer ─► requests ─► control.rs
//!  signals (TERM, INT, HUP) ─► stop / reload
//!  timer (250 ms) ─► state, STATUS=, watchdog, client timeouts, the status for recordings
//! ```
//!
//! Nothing in the loop blocks: HT4D and every sink have their own threads behind bounded
//! queues, and slow work requested over the socket (`grab` output) runs on a helper thread that
//! answers through [`Completion`].

pub mod backend;
pub mod camera;
mod control;
pub mod frame;
mod grab;
pub mod ht4d_engine;
pub mod notify;
mod options;
pub mod pipeline;
mod play;
pub mod recording;
pub mod sink;
pub mod sink_live;
pub mod sink_ros;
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
pub use self::options::{Completion, DaemonError, Options, RunSummary, StopHandle};
use self::pipeline::Pipeline;
pub use self::pipeline::TruthFn;
use self::recording::Recording;
use self::sink::{QueuedSink, Sink};
use self::tracker::Engine;
use crate::config::Config;
use crate::control::server::{ControlServer, Limits};
use fpga_regs::Thresholds;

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
    pipeline: Pipeline,
    notifier: Notifier,
    opts: Options,
    thresholds: Thresholds,
    completions: (Sender<Completion>, Receiver<Completion>),
    play: Option<play::Player>,
    last_status_record: Instant,
    started: Instant,
    camera: camera::CameraLink,
}

/// Frames an observer sink (`Options::observer`) may hold before it drops.
const OBSERVER_QUEUE: usize = 4096;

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
            admin_gid: crate::control::auth::resolve_group(&c.admin_group).map_err(|e| {
                DaemonError::Control {
                    path: opts.control_socket.clone(),
                    source: io::Error::new(io::ErrorKind::InvalidInput, e),
                }
            })?,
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
        let wake = Arc::new(move || {
            let _ = w.wake();
        });
        let now = Instant::now();
        let mut opts = opts;
        let on_twin = opts.truth.is_some();
        let mut pipeline = Pipeline::new(&opts.config, engine, wake, opts.truth.take(), now)?;
        let recording: Box<dyn Sink> = Box::new(Recording::default());
        let _ = pipeline.add_sink(recording);
        if opts.config.ros.enabled {
            let (w, h) = (fpga_regs::map::FRAME_WIDTH, fpga_regs::map::FRAME_HEIGHT);
            let (w, h) = (
                u32::try_from(w).unwrap_or(u32::MAX),
                u32::try_from(h).unwrap_or(u32::MAX),
            );
            let ros = sink_ros::RosSink::new(&opts.config.ros, w, h, opts.sequences)?;
            let _ = pipeline.add_sink(Box::new(ros));
        }
        if opts.config.live.enabled {
            let live = sink_live::LiveSink::start(&opts.config.live, on_twin)?;
            tracing::info!(listening = %live.local_addr(), "live view started");
            let _ = pipeline.add_sink(Box::new(live));
        }
        if let Some(tx) = opts.observer.take() {
            let sink = QueuedSink::forward("observer", OBSERVER_QUEUE, tx)?;
            let _ = pipeline.add_sink(Box::new(sink));
        }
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
            pipeline,
            notifier: Notifier::from_env(),
            opts,
            thresholds,
            completions: mpsc::channel(),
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
            let finished = self.pipeline.drain_results(monotonic_ns());
            self.on_finished_sinks(finished);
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
        if let HwEvent::ReplayConsumed { .. } = &ev {
            if let Some(p) = self.play.as_mut() {
                p.consumed();
            }
            self.feed_replay(now);
        }
        self.pipeline.on_event(ev, &self.backend, now);
    }

    /// Sinks that finished by themselves (a `grab` that has its frames).
    fn on_finished_sinks(&mut self, finished: Vec<Box<dyn Sink>>) {
        for sink in finished {
            if let Ok(g) = sink.into_any().downcast::<grab::Grab>() {
                g.finish();
            }
        }
    }

    /// Submit the next replay frame if the FPGA took the last one, the `--fps` pace allows
    /// and the reader thread has queued it (never waits for it); the first one answers the
    /// `play` request.
    fn feed_replay(&mut self, now: Instant) {
        let Some(p) = self.play.as_mut() else { return };
        match p.step(&mut self.backend, now) {
            play::Step::Idle => {}
            play::Step::Started {
                requester: (client, id),
                frames,
                looped,
            } => {
                let reply = Ok(serde_json::json!({ "frames": frames, "loop": looped }));
                self.server
                    .complete(self.poll.registry(), client, id, reply);
            }
            play::Step::Refused {
                requester: (client, id),
                error,
            } => {
                self.play = None;
                self.server
                    .complete(self.poll.registry(), client, id, Err(error));
            }
            play::Step::Ended(Ok(())) => {
                tracing::info!("end of replay input, back to the camera");
                self.stop_play();
            }
            play::Step::Ended(Err(e)) => {
                tracing::error!(error = %e, "replay ended, back to the camera");
                self.stop_play();
            }
        }
    }

    /// Whether the FPGA is on the replay source (a `play` started and not ended).
    fn playing(&self) -> bool {
        self.play.as_ref().is_some_and(play::Player::started)
    }

    fn tick(&mut self, now: Instant) {
        self.server.expire(self.poll.registry(), now);
        let camera = !self.playing();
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
        let grab_expired = self
            .pipeline
            .sinks()
            .get_mut::<grab::Grab>(grab::NAME)
            .is_some_and(|g| g.expired(now));
        if grab_expired {
            self.finish_grab();
        }
        // About once a second the next frame carries the status (recordings' /uvdar/status).
        if now.duration_since(self.last_status_record) >= Duration::from_secs(1) {
            self.last_status_record = now;
            let status = self.status(now);
            self.pipeline.attach_status(status);
        }
    }

    fn shutdown(mut self) -> RunSummary {
        self.notifier.stopping();
        tracing::info!("shutting down");
        self.stop_play();
        self.backend.stop();
        let sinks = self.pipeline.shutdown(monotonic_ns());
        let mut summary = RunSummary {
            frames: self.pipeline.counters.frames,
            dropped: self.dropped_total(),
            recordings: Vec::new(),
        };
        // Every sink is finalised here, on the loop's thread, newest first.
        for sink in sinks {
            let sink = sink.into_any();
            let sink = match sink.downcast::<Recording>() {
                Ok(mut rec) => {
                    if rec.is_active() {
                        match rec.stop() {
                            Ok(files) => summary.recordings = files,
                            Err(e) => {
                                tracing::error!(error = %e, "recording did not finish cleanly")
                            }
                        }
                    }
                    continue;
                }
                Err(other) => other,
            };
            if let Ok(g) = sink.downcast::<grab::Grab>() {
                g.finish();
            }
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
                    tracing::error!(error = %crate::error::chain(&e), "reload: thresholds not applied");
                }
                self.opts.config.recording = new.recording;
                // A running session keeps its settings; the next one starts with these.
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
            marker = t.marker,
            diff = t.diff,
            sun = t.sun,
            "thresholds set"
        );
        Ok(())
    }
}

/// CLOCK_MONOTONIC now, in ns (the clock of the interrupt timestamps).
pub fn monotonic_ns() -> u64 {
    use nix::time::{clock_gettime, ClockId};
    clock_gettime(ClockId::CLOCK_MONOTONIC)
        // CLOCK_MONOTONIC is never negative (time_t is 32 bits on the board, hence the widening).
        .map(|t| {
            // time_t and c_long are i32 on armv7, i64 on the host.
            #[allow(clippy::useless_conversion)]
            let (s, ns) = (i64::from(t.tv_sec()), i64::from(t.tv_nsec()));
            u64::try_from(s * 1_000_000_000 + ns).unwrap_or(0)
        })
        .unwrap_or(0)
}

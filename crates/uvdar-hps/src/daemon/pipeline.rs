// SPDX-License-Identifier: MIT OR Apache-2.0
//! The per-frame flow, end to end, and the counters behind `status`.
//!
//! [`HwFrame`] (detections + image lease) → post-processing (merging, sun filter;
//! `fpga_regs::postprocess`) → the image copied once if a sink wants it → the HT4D worker →
//! its result → one `Arc<ProcessedFrame>` offered to every [`Sink`](super::sink::Sink).
//! Nothing here waits: HT4D and every sink run behind bounded queues that count their drops.
//! The pipeline needs no event loop (tests drive it directly); the daemon forwards events to it
//! and calls [`Pipeline::drain_results`] when the worker wakes it.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use fpga_regs::postprocess::{PostConfig, PostOutput, PostProcessor};
use uvdar_record::{EmitterRecord, Image, FRAME_HEIGHT, FRAME_WIDTH};

use super::backend::{HwEvent, ImageSource};
use super::frame::{FrameClock, FrameDetections, Ht4dResult, HwFrame, ImageMiss, ProcessedFrame};
use super::sink::{Sink, Sinks};
use super::tracker::{Engine, TrackJob, TrackResult, TrackerWorker};
use crate::config::Config;
use crate::stats::{RateMeter, Window};
use crate::status::{State, Status};

/// Samples kept for percentiles (about 17 s at 60 FPS).
const WINDOW: usize = 1024;
/// Frame period assumed for the tracker's gap logic (the camera runs at 60 FPS).
pub const FRAME_PERIOD_NS: u64 = 16_666_667;
/// Tracker time of frame 0: upstream's gap logic breaks at t = 0 (ht4d-reference §3).
const T0_NS: u64 = 1_000_000_000_000;

/// Ground truth of a frame for the recording (twin only).
pub type TruthFn = Box<dyn Fn(u32) -> Vec<EmitterRecord> + Send>;

/// Errors of the pipeline's set-up.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// The post-processing parameters are unusable.
    #[error("detection post-processing")]
    Post(#[source] fpga_regs::postprocess::PostprocessError),
    /// The HT4D thread could not be started.
    #[error("cannot start the ht4d thread")]
    Thread(#[source] std::io::Error),
}

/// A frame waiting for its HT4D result.
#[derive(Debug)]
struct Pending {
    detections: FrameDetections,
    image: Option<Arc<Image>>,
    image_miss: Option<ImageMiss>,
}

/// The per-frame flow and its counters.
pub struct Pipeline {
    post: PostProcessor,
    out: PostOutput,
    results_every: u32,
    frame_timeout: Duration,
    clock: FrameClock,
    tracker: Option<TrackerWorker>,
    /// Frames waiting for their HT4D result (bounded by the tracker queue + 2).
    pending: BTreeMap<u32, Pending>,
    pending_cap: usize,
    last_det_frame: Option<u32>,
    sinks: Sinks,
    truth: Option<TruthFn>,
    /// The status to attach to the next frame (`/uvdar/status` in recordings).
    status_due: Option<Arc<Status>>,
    /// Counters.
    pub counters: Counters,
    fps: RateMeter,
    markers: Window,
    suns: Window,
    ht4d: Window,
    latency: Window,
    last_detections: Option<Instant>,
    last_image: Option<Instant>,
    started: Instant,
    /// The latest computed blinkers.
    pub blinkers: Vec<ht4d::Track>,
}

impl std::fmt::Debug for Pipeline {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pipeline")
            .field("counters", &self.counters)
            .field("sinks", &self.sinks)
            .finish_non_exhaustive()
    }
}

/// Plain counters of the status report.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Counters {
    /// Frames whose detections were processed.
    pub frames: u64,
    /// Frames whose image reached a ring slot.
    pub images: u64,
    /// Images not stored, by cause (each such frame counted once).
    pub images_missed: BTreeMap<ImageMiss, u64>,
    /// Frames dropped because the tracker queue was full.
    pub tracker_drops: u64,
    /// Frames missing from the detection sequence (missed interrupts or FPGA drops).
    pub frame_gaps: u64,
    /// Detection records of a frame already processed (records that queued up while the
    /// daemon was not running read the newest slot): not frames, not losses.
    pub stale_records: u64,
    /// Interrupts per line.
    pub interrupts: BTreeMap<String, u64>,
    /// Missed interrupts (sequence gaps).
    pub missed: u64,
    /// Truncated detection lists.
    pub overflows: u64,
    /// DMA faults recovered.
    pub dma_faults: u64,
    /// HT4D errors.
    pub tracker_errors: u64,
}

impl Pipeline {
    /// A pipeline for `config` (validated) with its HT4D worker; `wake` is called from the
    /// worker after each result (the daemon's mio waker).
    pub fn new(
        config: &Config,
        engine: Box<dyn Engine>,
        wake: Arc<dyn Fn() + Send + Sync>,
        truth: Option<TruthFn>,
        now: Instant,
    ) -> Result<Self, PipelineError> {
        let d = &config.detection;
        let post = PostProcessor::new(PostConfig {
            merge_distance: d.concentration_distance,
            sun_distance: d.sun_distance,
            max_markers: d.max_markers,
            max_sun_points: d.max_sun_points,
            ..PostConfig::default()
        })
        .map_err(PipelineError::Post)?;
        let tracker = TrackerWorker::spawn(engine, config.pipeline.tracker_queue, wake)
            .map_err(PipelineError::Thread)?;
        Ok(Self {
            post,
            out: PostOutput::default(),
            results_every: config.tracker.results_every.max(1),
            frame_timeout: Duration::from_millis(config.pipeline.frame_timeout_ms),
            clock: FrameClock::sample(),
            tracker: Some(tracker),
            pending: BTreeMap::new(),
            pending_cap: config.pipeline.tracker_queue + 2,
            last_det_frame: None,
            sinks: Sinks::default(),
            truth,
            status_due: None,
            counters: Counters::default(),
            fps: RateMeter::new(Duration::from_secs(1), 256),
            markers: Window::new(WINDOW),
            suns: Window::new(WINDOW),
            ht4d: Window::new(WINDOW),
            latency: Window::new(WINDOW),
            last_detections: None,
            last_image: None,
            started: now,
            blinkers: Vec::new(),
        })
    }

    /// The running sinks.
    pub fn sinks(&mut self) -> &mut Sinks {
        &mut self.sinks
    }

    /// Add a sink (refused, and given back, when one of its name runs).
    pub fn add_sink(&mut self, sink: Box<dyn Sink>) -> Result<(), Box<dyn Sink>> {
        self.sinks.add(sink)
    }

    /// Attach `status` to the next frame offered to the sinks.
    pub fn attach_status(&mut self, status: Status) {
        self.status_due = Some(Arc::new(status));
    }

    /// Account for one backend event; a frame goes on to HT4D.
    pub fn on_event(&mut self, ev: HwEvent, images: &dyn ImageSource, now: Instant) {
        match ev {
            HwEvent::Interrupt { line } => {
                *self.counters.interrupts.entry(line).or_default() += 1;
            }
            HwEvent::Missed { line, count } => {
                tracing::warn!(line, count, "interrupts missed");
                self.counters.missed += count;
            }
            HwEvent::Frame(f) => self.on_frame(f, images, now),
            HwEvent::ReplayConsumed { .. } => {}
            HwEvent::DmaFault { message } => {
                tracing::warn!(%message, "dma fault recovered");
                self.counters.dma_faults += 1;
            }
        }
    }

    fn on_frame(&mut self, f: HwFrame, images: &dyn ImageSource, now: Instant) {
        frame_marker();
        let d = f.detections;
        if let Some(prev) = self.last_det_frame {
            let gap = d.frame.wrapping_sub(prev);
            if gap == 0 || gap >= 1 << 31 {
                self.counters.stale_records += 1;
                return;
            }
            // A huge "gap" is a counter reset (RUN toggled), not lost frames.
            if gap > 1 && gap < 1 << 20 {
                self.counters.frame_gaps += u64::from(gap - 1);
            }
        }
        self.last_det_frame = Some(d.frame);
        if d.truncated {
            self.counters.overflows += 1;
        }
        match f.image {
            Ok(_) => {
                self.counters.images += 1;
                self.last_image = Some(now);
            }
            Err(cause) => *self.counters.images_missed.entry(cause).or_default() += 1,
        }
        self.post.process_into(&d.words, &mut self.out);
        let pt = |p: &fpga_regs::postprocess::Point| (i32::from(p.x), i32::from(p.y));
        let markers: Vec<(i32, i32)> = self.out.markers.iter().map(pt).collect();
        let sun_points: Vec<(i32, i32)> = self.out.sun_points.iter().map(pt).collect();
        self.counters.frames += 1;
        self.fps.tick(now);
        self.last_detections = Some(now);
        self.markers.push(markers.len() as f64);
        self.suns.push(sun_points.len() as f64);
        let det = FrameDetections {
            frame: d.frame,
            irq_ns: d.irq_ns,
            wall_ns: self.clock.wall_ns(d.irq_ns),
            words: d.words,
            markers,
            sun_points,
            truncated: d.truncated,
        };
        // The one copy out of the ring slot, now, while the lease holds.
        let image = match f.image {
            Ok(lease) if self.sinks.want_image(&det) => {
                let mut img = Image::zeroed(FRAME_WIDTH, FRAME_HEIGHT);
                images
                    .read_image(lease, img.pixels_mut())
                    .then(|| Arc::new(img))
            }
            _ => None,
        };
        let job = TrackJob {
            frame: d.frame,
            irq_ns: d.irq_ns,
            t_ns: T0_NS + u64::from(d.camera_frame) * FRAME_PERIOD_NS,
            points: det.markers.clone(),
            compute: d.frame % self.results_every == 0,
        };
        let Some(tracker) = self.tracker.as_ref() else {
            return;
        };
        if tracker.submit(job).is_err() {
            self.counters.tracker_drops += 1;
            return;
        }
        if self.pending.len() >= self.pending_cap {
            self.pending.pop_first();
        }
        let pending = Pending {
            detections: det,
            image,
            image_miss: f.image.err(),
        };
        self.pending.insert(d.frame, pending);
    }

    /// Hand the HT4D results that are ready to the sinks; returns the sinks that finished.
    pub fn drain_results(&mut self, now_ns: u64) -> Vec<Box<dyn Sink>> {
        let Some(tracker) = self.tracker.as_ref() else {
            return Vec::new();
        };
        let mut done = Vec::new();
        for r in tracker.drain() {
            done.extend(self.on_result(r, now_ns));
        }
        done
    }

    fn on_result(&mut self, r: TrackResult, now_ns: u64) -> Vec<Box<dyn Sink>> {
        let Some(p) = self.pending.remove(&r.frame) else {
            return Vec::new();
        };
        if let Some(e) = &r.error {
            self.counters.tracker_errors += 1;
            tracing::warn!(frame = r.frame, error = %e, "ht4d failed on a frame");
        }
        let latency_ms = now_ns.saturating_sub(r.irq_ns) as f64 / 1e6;
        let result = r.blinkers.map(|blinkers| Ht4dResult {
            blinkers,
            ht4d_ms: r.ht4d_ms,
        });
        if let Some(res) = &result {
            self.ht4d.push(res.ht4d_ms);
            self.latency.push(latency_ms);
            self.blinkers.clone_from(&res.blinkers);
        }
        let frame = p.detections.frame;
        let processed = Arc::new(ProcessedFrame {
            detections: p.detections,
            image: p.image,
            image_miss: p.image_miss,
            result,
            latency_ms,
            fps: self.fps.rate(Instant::now()),
            status: self.status_due.take(),
            truth: self.truth.as_ref().map(|t| Arc::new(t(frame))),
        });
        self.sinks.offer(&processed)
    }

    /// Finish the queued HT4D jobs, hand their results on, then stop and return every sink
    /// (the caller finalises them).
    pub fn shutdown(&mut self, now_ns: u64) -> Vec<Box<dyn Sink>> {
        let mut all = Vec::new();
        if let Some(t) = self.tracker.take() {
            for r in t.shutdown() {
                all.extend(self.on_result(r, now_ns));
            }
        }
        all.extend(self.sinks.drain());
        all
    }

    /// The pipeline state and its reason at `now`; `camera` when images are expected.
    pub fn state(&self, now: Instant, camera: bool) -> (State, Option<String>) {
        let stale = |t: Option<Instant>| match t {
            None => Some(now.duration_since(self.started)),
            Some(t) if now.duration_since(t) > self.frame_timeout => Some(now.duration_since(t)),
            Some(_) => None,
        };
        // Detections (PIO + interrupt) can arrive before DMA has stored the first image: the
        // start-up grace lasts until both have been seen once.
        let first_detections_pending = self.counters.frames == 0 && self.last_detections.is_none();
        let first_image_pending = camera && self.last_image.is_none();
        if (first_detections_pending || first_image_pending)
            && now.duration_since(self.started) <= self.frame_timeout * 4
        {
            return (State::Starting, Some("waiting for the first frame".into()));
        }
        if first_detections_pending {
            return (State::Degraded, Some("no frame since start".into()));
        }
        if let Some(age) = stale(self.last_detections) {
            let ms = age.as_millis();
            return (
                State::Degraded,
                Some(format!("no detections interrupt for {ms} ms")),
            );
        }
        if camera {
            if let Some(age) = stale(self.last_image) {
                let ms = age.as_millis();
                return (
                    State::Degraded,
                    Some(format!("no frame stored for {ms} ms")),
                );
            }
        }
        (State::Running, None)
    }

    /// The camera is the source again (a replay ended): its images are expected from `now` on,
    /// so the time without a stored image counts from here, not from before the replay.
    pub fn camera_resumed(&mut self, now: Instant) {
        self.last_image = Some(now);
    }

    /// The FPGA frame number of the newest processed frame.
    pub fn last_frame(&self) -> Option<u32> {
        self.last_det_frame
    }

    /// Frames per second now.
    pub fn fps(&mut self, now: Instant) -> f64 {
        self.fps.rate(now)
    }

    /// (mean markers, mean sun points) per frame over the window.
    pub fn per_frame(&self) -> (f64, f64) {
        (
            self.markers.mean().unwrap_or(0.0),
            self.suns.mean().unwrap_or(0.0),
        )
    }

    /// HT4D (p50, p99) ms.
    pub fn ht4d_ms(&self) -> (Option<f64>, Option<f64>) {
        (self.ht4d.quantile(0.5), self.ht4d.quantile(0.99))
    }

    /// Latency (p50, p99) ms.
    pub fn latency_ms(&self) -> (Option<f64>, Option<f64>) {
        (self.latency.quantile(0.5), self.latency.quantile(0.99))
    }

    /// Seconds since start.
    pub fn uptime(&self, now: Instant) -> f64 {
        now.duration_since(self.started).as_secs_f64()
    }
}

/// The per-frame marker: one `getppid(2)` at the start of every frame's work on the loop's
/// thread. `scripts/measure-board-budget`'s QEMU plugin (`scripts/setup.d/insn-threads.c`) cuts
/// its per-frame windows at these calls, so each window holds exactly one frame. Always on: one
/// syscall without side effects per frame (about a microsecond on the A9, under 0.01 % of a core
/// at 60 FPS); nothing else in the daemon calls `getppid`.
#[inline(never)]
fn frame_marker() {
    std::hint::black_box(std::os::unix::process::parent_id());
}

#[cfg(test)]
mod tests {
    use super::super::frame::{DetectionFrame, SlotLease};
    use super::super::sink::{Delivery, QueuedSink};
    use super::super::tracker::tests::track;
    use super::super::tracker::EngineError;
    use super::*;
    use fpga_regs::detection::{Detection, Kind};
    use std::sync::mpsc;

    /// Echoes each frame's markers as blinkers, matched to id 0.
    struct Echo;

    impl Engine for Echo {
        fn step(
            &mut self,
            _t: u64,
            p: &[(i32, i32)],
            compute: bool,
        ) -> Result<Option<Vec<ht4d::Track>>, EngineError> {
            Ok(compute.then(|| p.iter().map(|&(x, y)| track(x, y, Some(0))).collect()))
        }
    }

    /// Ring slots whose pixels are all `slot`.
    struct Ring;

    impl ImageSource for Ring {
        fn read_image(&self, lease: SlotLease, into: &mut [u8]) -> bool {
            into.fill(lease.slot as u8);
            true
        }
    }

    /// Wants the image of even frames.
    #[derive(Debug)]
    struct EvenImages(mpsc::Sender<Arc<ProcessedFrame>>);

    impl Sink for EvenImages {
        fn name(&self) -> &str {
            "even"
        }
        fn wants_image(&mut self, d: &FrameDetections) -> bool {
            d.frame % 2 == 0
        }
        fn offer(&mut self, f: &Arc<ProcessedFrame>) -> Delivery {
            let _ = self.0.send(f.clone());
            Delivery::Taken
        }
    }

    fn word(x: u16, y: u16) -> u32 {
        Detection {
            x,
            y,
            kind: Kind::Marker,
        }
        .encode()
        .unwrap()
    }

    fn frame(n: u32, words: Vec<u32>, image: Result<SlotLease, ImageMiss>) -> HwEvent {
        HwEvent::Frame(HwFrame {
            detections: DetectionFrame {
                frame: n,
                camera_frame: n,
                irq_ns: 1_000,
                words,
                truncated: false,
            },
            image,
        })
    }

    fn lease(n: u32) -> Result<SlotLease, ImageMiss> {
        Ok(SlotLease {
            slot: n as usize % 3,
            frame: n,
        })
    }

    fn pipeline(cfg: &Config) -> Pipeline {
        Pipeline::new(cfg, Box::new(Echo), Arc::new(|| {}), None, Instant::now()).unwrap()
    }

    /// Drain until `n` frames reached the sinks (the worker runs on its thread).
    fn settle(
        p: &mut Pipeline,
        rx: &mpsc::Receiver<Arc<ProcessedFrame>>,
        n: usize,
    ) -> Vec<Arc<ProcessedFrame>> {
        let mut got = Vec::new();
        for _ in 0..500 {
            p.drain_results(3_001_000);
            got.extend(rx.try_iter());
            if got.len() >= n {
                return got;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        panic!("only {} of {n} frames", got.len());
    }

    #[test]
    fn a_frame_flows_to_every_sink_with_its_image_copied_once_when_wanted() {
        let mut p = pipeline(&Config::default());
        let (tx, rx) = mpsc::channel();
        p.add_sink(Box::new(EvenImages(tx))).unwrap();
        let (otx, orx) = mpsc::channel();
        p.add_sink(Box::new(QueuedSink::forward("observer", 8, otx).unwrap()))
            .unwrap();
        let t0 = Instant::now();
        p.on_event(
            frame(
                6,
                vec![word(100, 100), word(102, 101), word(300, 200)],
                lease(6),
            ),
            &Ring,
            t0,
        );
        p.on_event(frame(7, vec![word(10, 10)], lease(7)), &Ring, t0);
        p.on_event(frame(8, vec![], Err(ImageMiss::DmaBusy)), &Ring, t0);
        let got = settle(&mut p, &rx, 3);
        assert_eq!(got[0].frame(), 6);
        assert_eq!(got[0].detections.markers.len(), 2, "merged");
        assert_eq!(got[0].blinkers().len(), 2);
        assert_eq!(got[0].blinkers()[0].id, Some(0));
        let img = got[0].image.as_ref().expect("even frame, stored: copied");
        assert!(img.pixels().iter().all(|&v| v == 0), "slot 0's pixels");
        assert!(got[1].image.is_none(), "nobody wanted frame 7's image");
        assert_eq!(got[2].image_miss, Some(ImageMiss::DmaBusy));
        assert!((got[0].latency_ms - 3.0).abs() < 1e-9);
        assert_eq!(got[0].detections.wall_ns, p.clock.wall_ns(1_000));
        // The observer saw the same Arc'd frames.
        let seen: Vec<u32> = settle(&mut p, &orx, 3).iter().map(|f| f.frame()).collect();
        assert_eq!(seen, vec![6, 7, 8]);
        assert_eq!(p.counters.images, 2);
        assert_eq!(p.counters.images_missed[&ImageMiss::DmaBusy], 1);
        assert_eq!(p.sinks().reports()["observer"].offered, 3);
        assert!(p.ht4d_ms().0.is_some());
    }

    #[test]
    fn each_lost_frame_is_counted_once_and_stale_records_are_not_frames() {
        let mut p = pipeline(&Config::default());
        let t0 = Instant::now();
        p.on_event(frame(1, vec![], lease(1)), &Ring, t0);
        p.on_event(frame(4, vec![], lease(4)), &Ring, t0);
        // Records that queued up while the daemon was stopped read the newest slot again.
        p.on_event(frame(4, vec![], Err(ImageMiss::DmaBusy)), &Ring, t0);
        p.on_event(frame(3, vec![], lease(3)), &Ring, t0);
        p.on_event(
            HwEvent::Missed {
                line: "frame".into(),
                count: 2,
            },
            &Ring,
            t0,
        );
        p.on_event(
            HwEvent::Interrupt {
                line: "frame".into(),
            },
            &Ring,
            t0,
        );
        let c = &p.counters;
        assert_eq!(
            (c.frames, c.frame_gaps, c.stale_records, c.missed, c.images),
            (2, 2, 2, 2, 2)
        );
        assert!(c.images_missed.is_empty(), "stale records miss no image");
        assert_eq!(c.interrupts["frame"], 1);
    }

    #[test]
    fn state_follows_frames_and_images() {
        let t0 = Instant::now();
        let cfg = Config::default();
        let mut p = Pipeline::new(&cfg, Box::new(Echo), Arc::new(|| {}), None, t0).unwrap();
        assert_eq!(p.state(t0, true).0, State::Starting);
        assert_eq!(
            p.state(t0 + Duration::from_secs(3), true).0,
            State::Degraded
        );
        p.on_event(frame(0, vec![], lease(0)), &Ring, t0);
        assert_eq!(
            p.state(t0 + Duration::from_millis(100), true),
            (State::Running, None)
        );
        let later = t0 + Duration::from_millis(400);
        p.on_event(frame(1, vec![], Err(ImageMiss::Late)), &Ring, later);
        let (s, why) = p.state(t0 + Duration::from_millis(700), true);
        assert_eq!(s, State::Degraded);
        assert!(
            why.unwrap().starts_with("no frame stored"),
            "images stopped"
        );
        assert_eq!(
            p.state(t0 + Duration::from_millis(700), false).0,
            State::Running
        );
        // A replay (no camera images expected) ends: the camera gets a frame timeout from the
        // switch back before the missing images count, then they count again.
        let back = t0 + Duration::from_millis(900);
        p.on_event(frame(2, vec![], Err(ImageMiss::Replay)), &Ring, back);
        p.camera_resumed(back);
        assert_eq!(
            p.state(back + Duration::from_millis(100), true),
            (State::Running, None)
        );
        p.on_event(
            frame(3, vec![], Err(ImageMiss::Late)),
            &Ring,
            back + Duration::from_millis(300),
        );
        assert_eq!(
            p.state(back + Duration::from_millis(600), true).0,
            State::Degraded
        );
    }

    #[test]
    fn detections_before_the_first_image_are_still_starting_not_degraded() {
        let t0 = Instant::now();
        let cfg = Config::default();
        let mut p = Pipeline::new(&cfg, Box::new(Echo), Arc::new(|| {}), None, t0).unwrap();
        p.on_event(frame(0, vec![], Err(ImageMiss::Late)), &Ring, t0);
        assert_eq!(
            p.state(t0, true),
            (State::Starting, Some("waiting for the first frame".into()))
        );
        assert_eq!(p.state(t0, false), (State::Running, None));
        let (s, why) = p.state(t0 + Duration::from_secs(3), true);
        assert_eq!(s, State::Degraded, "the grace ends: {why:?}");
    }

    #[test]
    fn results_every_n_frames() {
        let mut cfg = Config::default();
        cfg.tracker.results_every = 3;
        cfg.pipeline.tracker_queue = 16;
        let mut p = pipeline(&cfg);
        let (tx, rx) = mpsc::channel();
        p.add_sink(Box::new(QueuedSink::forward("observer", 8, tx).unwrap()))
            .unwrap();
        for f in 0..6 {
            p.on_event(
                frame(f + 1, vec![word(5, 5)], lease(f)),
                &Ring,
                Instant::now(),
            );
        }
        let computed: Vec<bool> = settle(&mut p, &rx, 6)
            .iter()
            .map(|f| f.result.is_some())
            .collect();
        assert_eq!(computed, vec![false, false, true, false, false, true]);
    }
}

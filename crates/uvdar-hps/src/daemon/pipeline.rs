// SPDX-License-Identifier: MIT OR Apache-2.0
//! Per-frame work of the event loop and the counters behind `status`.
//!
//! Detection words → post-processing (merging, sun filter; `fpga_regs::postprocess`) → HT4D job.
//! HT4D result → latency and timing figures, the latest blinkers, the recorder. Every collection
//! here is bounded by the configuration (ring slots, statistics windows).

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use fpga_regs::postprocess::{PostConfig, PostOutput, PostProcessor};

use super::backend::{DetectionFrame, HwEvent};
use super::tracker::{Blinker, TrackJob, TrackResult};
use crate::config::Config;
use crate::stats::{RateMeter, Window};
use crate::status::State;

/// Samples kept for percentiles (about 17 s at 60 FPS).
const WINDOW: usize = 1024;
/// Frame period assumed for the tracker's gap logic (the camera runs at 60 FPS).
pub const FRAME_PERIOD_NS: u64 = 16_666_667;
/// Tracker time of frame 0: upstream's gap logic breaks at t = 0 (ht4d-reference §3).
const T0_NS: u64 = 1_000_000_000_000;

/// Post-processed detections of one frame, kept until its HT4D result arrives.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrameDetections {
    /// FPGA frame number.
    pub frame: u32,
    /// Interrupt time (CLOCK_MONOTONIC ns).
    pub irq_ns: u64,
    /// The raw words.
    pub words: Vec<u32>,
    /// Markers after merging and the sun filter.
    pub markers: Vec<(i32, i32)>,
    /// Sun points.
    pub sun_points: Vec<(i32, i32)>,
    /// The FPGA truncated the list.
    pub truncated: bool,
}

/// A frame with its HT4D result, for the recorder, `grab` and observers.
#[derive(Debug, Clone, PartialEq)]
pub struct Processed {
    /// The detections.
    pub detections: FrameDetections,
    /// The blinkers (empty when results were not computed for this frame).
    pub blinkers: Vec<Blinker>,
    /// Whether results were computed for this frame.
    pub computed: bool,
    /// HT4D time, ms.
    pub ht4d_ms: f64,
    /// Interrupt-to-blinkers latency, ms.
    pub latency_ms: f64,
}

/// Counters and the per-frame state machine.
#[derive(Debug)]
pub struct Pipeline {
    post: PostProcessor,
    out: PostOutput,
    results_every: u32,
    frame_timeout: Duration,
    /// Detections waiting for their HT4D result (bounded by the tracker queue + 1).
    pending: BTreeMap<u32, FrameDetections>,
    pending_cap: usize,
    /// Frame number held by each ring slot.
    slot_frame: Vec<Option<u32>>,
    last_det_frame: Option<u32>,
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
    pub blinkers: Vec<Blinker>,
}

/// Plain counters of the status report.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Counters {
    /// Frames whose detections were processed.
    pub frames: u64,
    /// Frames whose image reached a ring slot.
    pub images: u64,
    /// Images not copied because the DMA was busy.
    pub images_skipped: u64,
    /// Frames dropped because the tracker queue was full.
    pub tracker_drops: u64,
    /// Frames missing from the detection sequence (missed interrupts or FPGA drops).
    pub frame_gaps: u64,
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
    /// A pipeline for `config` (validated).
    pub fn new(config: &Config, now: Instant) -> Result<Self, String> {
        let d = &config.detection;
        let post = PostProcessor::new(PostConfig {
            merge_distance: d.concentration_distance,
            sun_distance: d.sun_distance,
            max_markers: d.max_markers,
            max_sun_points: d.max_sun_points,
            ..PostConfig::default()
        })
        .map_err(|e| e.to_string())?;
        Ok(Self {
            post,
            out: PostOutput::default(),
            results_every: config.tracker.results_every.max(1),
            frame_timeout: Duration::from_millis(config.pipeline.frame_timeout_ms),
            pending: BTreeMap::new(),
            pending_cap: config.pipeline.tracker_queue + 2,
            slot_frame: vec![None; config.pipeline.ring_slots],
            last_det_frame: None,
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

    /// Account for one backend event; returns an HT4D job for detections.
    pub fn on_event(&mut self, ev: HwEvent, now: Instant) -> Option<TrackJob> {
        match ev {
            HwEvent::Interrupt { line } => {
                *self.counters.interrupts.entry(line).or_default() += 1;
            }
            HwEvent::Missed { line, count } => {
                tracing::warn!(line, count, "interrupts missed");
                self.counters.missed += count;
            }
            HwEvent::Frame { frame, slot } => {
                if let Some(s) = self.slot_frame.get_mut(slot) {
                    *s = Some(frame);
                }
                self.counters.images += 1;
                self.last_image = Some(now);
            }
            HwEvent::FrameSkipped { .. } => self.counters.images_skipped += 1,
            HwEvent::Detections(d) => return Some(self.on_detections(d, now)),
            HwEvent::ReplayConsumed { .. } => {}
            HwEvent::DmaFault { message } => {
                tracing::warn!(%message, "dma fault recovered");
                self.counters.dma_faults += 1;
            }
        }
        None
    }

    fn on_detections(&mut self, d: DetectionFrame, now: Instant) -> TrackJob {
        if let Some(prev) = self.last_det_frame {
            let gap = d.frame.wrapping_sub(prev).wrapping_sub(1);
            // A huge "gap" is a counter reset (RUN toggled), not lost frames.
            if gap > 0 && gap < 1 << 20 {
                self.counters.frame_gaps += u64::from(gap);
            }
        }
        self.last_det_frame = Some(d.frame);
        if d.truncated {
            self.counters.overflows += 1;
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
        let job = TrackJob {
            frame: d.frame,
            irq_ns: d.irq_ns,
            t_ns: T0_NS + u64::from(d.camera_frame) * FRAME_PERIOD_NS,
            points: markers.clone(),
            compute: d.frame % self.results_every == 0,
        };
        if self.pending.len() >= self.pending_cap {
            self.pending.pop_first();
        }
        let det = FrameDetections {
            frame: d.frame,
            irq_ns: d.irq_ns,
            words: d.words,
            markers,
            sun_points,
            truncated: d.truncated,
        };
        self.pending.insert(d.frame, det);
        job
    }

    /// The tracker could not take the job of `frame`.
    pub fn dropped_job(&mut self, frame: u32) {
        self.counters.tracker_drops += 1;
        self.pending.remove(&frame);
    }

    /// Account for an HT4D result; `now_ns` is CLOCK_MONOTONIC now.
    pub fn on_result(&mut self, r: TrackResult, now_ns: u64) -> Option<Processed> {
        let det = self.pending.remove(&r.frame)?;
        if let Some(e) = &r.error {
            self.counters.tracker_errors += 1;
            tracing::warn!(frame = r.frame, error = %e, "ht4d failed on a frame");
        }
        let latency_ms = now_ns.saturating_sub(r.irq_ns) as f64 / 1e6;
        let computed = r.blinkers.is_some();
        if computed {
            self.ht4d.push(r.ht4d_ms);
            self.latency.push(latency_ms);
        }
        let blinkers = r.blinkers.unwrap_or_default();
        if computed {
            self.blinkers.clone_from(&blinkers);
        }
        Some(Processed {
            detections: det,
            blinkers,
            computed,
            ht4d_ms: r.ht4d_ms,
            latency_ms,
        })
    }

    /// Which frame ring slot `slot` holds, if any.
    pub fn slot_frame(&self, slot: usize) -> Option<u32> {
        self.slot_frame.get(slot).copied().flatten()
    }

    /// The ring slot holding `frame`, if it is still there.
    pub fn slot_of(&self, frame: u32) -> Option<usize> {
        self.slot_frame.iter().position(|&f| f == Some(frame))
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

#[cfg(test)]
mod tests {
    use super::*;
    use fpga_regs::detection::{Detection, Kind};

    fn word(x: u16, y: u16) -> u32 {
        Detection {
            x,
            y,
            kind: Kind::Marker,
        }
        .encode()
        .unwrap()
    }

    fn det(frame: u32, words: Vec<u32>) -> HwEvent {
        HwEvent::Detections(DetectionFrame {
            frame,
            camera_frame: frame,
            irq_ns: 1_000,
            words,
            truncated: false,
        })
    }

    #[test]
    fn detections_are_merged_and_become_jobs() {
        let t0 = Instant::now();
        let mut p = Pipeline::new(&Config::default(), t0).unwrap();
        let job = p.on_event(
            det(6, vec![word(100, 100), word(102, 101), word(300, 200)]),
            t0,
        );
        let job = job.unwrap();
        assert_eq!(job.points.len(), 2, "{:?}", job.points);
        assert!(job.compute);
        assert_eq!(job.t_ns, T0_NS + 6 * FRAME_PERIOD_NS);
        let r = TrackResult {
            frame: 6,
            irq_ns: 1_000,
            blinkers: Some(vec![]),
            ht4d_ms: 2.0,
            error: None,
        };
        let done = p.on_result(r, 3_001_000).unwrap();
        assert_eq!(done.detections.markers.len(), 2);
        assert!((done.latency_ms - 3.0).abs() < 1e-9);
        assert_eq!(p.latency_ms().1, Some(3.0));
        assert_eq!(p.ht4d_ms().0, Some(2.0));
    }

    #[test]
    fn gaps_overflows_and_drops_are_counted() {
        let t0 = Instant::now();
        let mut p = Pipeline::new(&Config::default(), t0).unwrap();
        p.on_event(det(1, vec![]), t0);
        p.on_event(det(4, vec![]), t0);
        let ev = DetectionFrame {
            frame: 5,
            camera_frame: 7,
            irq_ns: 0,
            words: vec![],
            truncated: true,
        };
        p.on_event(HwEvent::Detections(ev), t0);
        p.dropped_job(5);
        p.on_event(
            HwEvent::Missed {
                line: "frame".into(),
                count: 2,
            },
            t0,
        );
        p.on_event(
            HwEvent::Interrupt {
                line: "frame".into(),
            },
            t0,
        );
        let c = &p.counters;
        assert_eq!(
            (
                c.frames,
                c.frame_gaps,
                c.overflows,
                c.tracker_drops,
                c.missed
            ),
            (3, 2, 1, 1, 2)
        );
        assert_eq!(c.interrupts["frame"], 1);
        let r = TrackResult {
            frame: 5,
            irq_ns: 0,
            blinkers: None,
            ht4d_ms: 0.0,
            error: None,
        };
        assert!(
            p.on_result(r, 0).is_none(),
            "a dropped job has no pending detections"
        );
    }

    #[test]
    fn state_follows_frames_and_images() {
        let t0 = Instant::now();
        let cfg = Config::default();
        let mut p = Pipeline::new(&cfg, t0).unwrap();
        assert_eq!(p.state(t0, true).0, State::Starting);
        assert_eq!(
            p.state(t0 + Duration::from_secs(3), true).0,
            State::Degraded
        );
        p.on_event(det(0, vec![]), t0);
        p.on_event(HwEvent::Frame { frame: 0, slot: 0 }, t0);
        assert_eq!(
            p.state(t0 + Duration::from_millis(100), true),
            (State::Running, None)
        );
        let later = t0 + Duration::from_millis(400);
        p.on_event(det(1, vec![]), later);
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
        assert_eq!(p.slot_of(0), Some(0));
        assert_eq!(p.slot_frame(1), None);
    }

    #[test]
    fn detections_before_the_first_image_are_still_starting_not_degraded() {
        let t0 = Instant::now();
        let cfg = Config::default();
        let mut p = Pipeline::new(&cfg, t0).unwrap();
        p.on_event(det(0, vec![]), t0);
        assert_eq!(
            p.state(t0, true),
            (State::Starting, Some("waiting for the first frame".into()))
        );
        assert_eq!(p.state(t0, false), (State::Running, None));
        let (s, why) = p.state(t0 + Duration::from_secs(3), true);
        assert_eq!(s, State::Degraded, "the grace ends: {why:?}");
        p.on_event(
            HwEvent::Frame { frame: 0, slot: 0 },
            t0 + Duration::from_secs(3),
        );
        assert_eq!(
            p.state(t0 + Duration::from_secs(3), true).0,
            State::Degraded,
            "detections are stale by now"
        );
    }

    #[test]
    fn results_every_n_frames() {
        let mut cfg = Config::default();
        cfg.tracker.results_every = 3;
        let t0 = Instant::now();
        let mut p = Pipeline::new(&cfg, t0).unwrap();
        let computes: Vec<bool> = (0..6)
            .map(|f| p.on_event(det(f, vec![]), t0).unwrap().compute)
            .collect();
        assert_eq!(computes, vec![true, false, false, true, false, false]);
    }
}

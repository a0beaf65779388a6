// SPDX-License-Identifier: MIT OR Apache-2.0
//! One frame, from the backend to every sink: the types that travel along the frame path.
//!
//! ```text
//!  HwBackend ──► HwFrame (detections + image slot lease or why there is none)
//!                  │
//!  Pipeline ──► post-processing, image copy (once, if a sink wants it) ──► HT4D worker
//!                  │                                                          │
//!                  └──────────── Arc<ProcessedFrame> ◄── result ──────────────┘
//!                                        │
//!                          Sinks (recorder, grab, observers, ROS, live view)
//! ```

use std::sync::Arc;

use uvdar_record::{EmitterRecord, Image};

use crate::status::Status;

/// Ring slot `slot` holds the image of `frame` until the ring wraps: read it before the next
/// `ring_slots − 1` frames are stored (the pipeline reads it as soon as the frame arrives).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SlotLease {
    /// The ring slot.
    pub slot: usize,
    /// The frame it holds.
    pub frame: u32,
}

/// Why a frame reaches the pipeline without an image. Every image not stored is counted under
/// exactly one of these.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ImageMiss {
    /// The DMA channel was still copying the previous frame.
    DmaBusy,
    /// The DMA copy faulted (or its cache sync failed) and was recovered.
    DmaFault,
    /// The copy did not complete in time, or the frame interrupt never came: the detections
    /// went on without their image.
    Late,
    /// A replayed frame: the image came from the HPS (`play`), the FPGA stores none.
    Replay,
}

impl ImageMiss {
    /// Every cause, in report order.
    pub const ALL: [ImageMiss; 4] = [
        ImageMiss::DmaBusy,
        ImageMiss::DmaFault,
        ImageMiss::Late,
        ImageMiss::Replay,
    ];

    /// The name in `status --json` (`images_missed.<name>`) and in the recordings.
    pub fn name(self) -> &'static str {
        match self {
            ImageMiss::DmaBusy => "dma_busy",
            ImageMiss::DmaFault => "dma_fault",
            ImageMiss::Late => "late",
            ImageMiss::Replay => "replay",
        }
    }
}

/// Detection words of one frame, as read from the DDR slot.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DetectionFrame {
    /// The FPGA's frame number (frames it processed).
    pub frame: u32,
    /// Camera frames since start, including those the FPGA dropped: the tracker's clock
    /// (an LED's blink advances with every camera frame, processed or not).
    pub camera_frame: u32,
    /// CLOCK_MONOTONIC time of the detections-ready interrupt, ns.
    pub irq_ns: u64,
    /// The raw detection words (terminator excluded).
    pub words: Vec<u32>,
    /// The FPGA had to cut the list short.
    pub truncated: bool,
}

/// One frame as the backend delivers it: its detections joined with its stored image.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HwFrame {
    /// The detections.
    pub detections: DetectionFrame,
    /// Where its image is, or why there is none.
    pub image: Result<SlotLease, ImageMiss>,
}

/// Post-processed detections of one frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrameDetections {
    /// FPGA frame number.
    pub frame: u32,
    /// Interrupt time (CLOCK_MONOTONIC ns): the base of the latency figures.
    pub irq_ns: u64,
    /// The frame's wall-clock time (UNIX epoch ns): `irq_ns` plus the run's clock offset
    /// ([`FrameClock`]). Every output (recordings, ROS, live view) stamps the frame with it.
    pub wall_ns: u64,
    /// The raw words.
    pub words: Vec<u32>,
    /// Markers after merging and the sun filter.
    pub markers: Vec<(i32, i32)>,
    /// Sun points.
    pub sun_points: Vec<(i32, i32)>,
    /// The FPGA truncated the list.
    pub truncated: bool,
}

/// The HT4D result of a frame whose result was computed.
#[derive(Debug, Clone, PartialEq)]
pub struct Ht4dResult {
    /// The retrieved blinkers (the tracker's own type; `id` is `None` when unmatched).
    pub blinkers: Vec<ht4d::Track>,
    /// HT4D time for this frame (insert + compute), ms.
    pub ht4d_ms: f64,
}

/// A frame with everything the pipeline knows of it: what every sink receives.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessedFrame {
    /// The detections.
    pub detections: FrameDetections,
    /// The image, copied once from its ring slot when some sink wanted it.
    pub image: Option<Arc<Image>>,
    /// Why the frame has no stored image (`None`: stored, or not copied because no sink
    /// wanted it).
    pub image_miss: Option<ImageMiss>,
    /// HT4D's result; `None` when results were not computed for this frame.
    pub result: Option<Ht4dResult>,
    /// Interrupt-to-result latency, ms (HT4D included).
    pub latency_ms: f64,
    /// The frame rate the pipeline measures (frames per second over the last second).
    pub fps: f64,
    /// The daemon's status, on about one frame a second (the recordings' `/uvdar/status`).
    pub status: Option<Arc<Status>>,
    /// The twin's ground truth for this frame (twin runs only).
    pub truth: Option<Arc<Vec<EmitterRecord>>>,
}

impl ProcessedFrame {
    /// The FPGA frame number.
    pub fn frame(&self) -> u32 {
        self.detections.frame
    }

    /// The blinkers of this frame's result (empty when none was computed).
    pub fn blinkers(&self) -> &[ht4d::Track] {
        self.result.as_ref().map_or(&[], |r| r.blinkers.as_slice())
    }
}

/// The run's one conversion from CLOCK_MONOTONIC (interrupt timestamps) to wall-clock time.
///
/// The offset CLOCK_REALTIME − CLOCK_MONOTONIC is sampled once when the pipeline starts, so
/// frame times stay monotonic within a run (and a recording) even if the clock is stepped
/// later; a restart picks up the corrected clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameClock {
    offset_ns: i128,
}

impl FrameClock {
    /// Sample the offset now.
    pub fn sample() -> Self {
        Self::with_offset(realtime_ns() - i128::from(super::monotonic_ns()))
    }

    /// A clock with a known offset (tests).
    pub fn with_offset(offset_ns: i128) -> Self {
        Self { offset_ns }
    }

    /// Wall-clock ns of a CLOCK_MONOTONIC time (0 if the clock is before the epoch).
    pub fn wall_ns(&self, mono_ns: u64) -> u64 {
        u64::try_from(i128::from(mono_ns) + self.offset_ns).unwrap_or(0)
    }
}

fn realtime_ns() -> i128 {
    use nix::time::{clock_gettime, ClockId};
    clock_gettime(ClockId::CLOCK_REALTIME).map_or(0, |t| {
        i128::from(t.tv_sec()) * 1_000_000_000 + i128::from(t.tv_nsec())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_clock_adds_the_sampled_offset() {
        let c = FrameClock::with_offset(1_700_000_000_000_000_000);
        assert_eq!(c.wall_ns(5), 1_700_000_000_000_000_005);
        assert_eq!(FrameClock::with_offset(-10).wall_ns(3), 0);
        let now = FrameClock::sample();
        let wall = now.wall_ns(super::super::monotonic_ns());
        let real = u64::try_from(realtime_ns()).unwrap();
        assert!(real.abs_diff(wall) < 1_000_000_000, "{real} vs {wall}");
    }
}

// SPDX-License-Identifier: MIT OR Apache-2.0
//! Joining a frame's two halves: its detections (detections interrupt) and its image (frame
//! interrupt, then the DMA copy into a ring slot), keyed by the FPGA frame number.
//!
//! Both halves come once per frame and in frame order, but either may come first and the image
//! may never come (DMA busy, a fault, a lost interrupt). Detections wait for their image at most
//! `wait` — the DMA copy takes about a millisecond on the board — and never behind a newer
//! frame, so frames leave in order and nothing waits without bound: at most [`MAX_HELD`] of
//! each half are held.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use crate::daemon::frame::{DetectionFrame, HwFrame, ImageMiss, SlotLease};

/// Most halves of each kind held while waiting for the other (a few frames of slack).
const MAX_HELD: usize = 4;

/// The joiner.
#[derive(Debug)]
pub struct FrameJoin {
    wait: Duration,
    /// Image outcomes whose detections have not come yet, oldest first.
    images: VecDeque<(u32, Result<SlotLease, ImageMiss>)>,
    /// Detections waiting for their image, oldest first, with their deadline.
    waiting: VecDeque<(DetectionFrame, Instant)>,
}

/// Is `a` older than `b` in the FPGA's wrapping frame counter?
fn older(a: u32, b: u32) -> bool {
    let d = b.wrapping_sub(a);
    d != 0 && d < 1 << 31
}

impl FrameJoin {
    /// A joiner whose detections wait at most `wait` for their image.
    pub fn new(wait: Duration) -> Self {
        Self {
            wait,
            images: VecDeque::with_capacity(MAX_HELD),
            waiting: VecDeque::with_capacity(MAX_HELD),
        }
    }

    /// The image of `frame` is stored (`Ok`) or will not be (`Err`).
    pub fn image(
        &mut self,
        frame: u32,
        outcome: Result<SlotLease, ImageMiss>,
        out: &mut Vec<HwFrame>,
    ) {
        // Images come in frame order: detections older than this one's lost their image.
        while let Some((d, _)) = self.waiting.front() {
            if d.frame == frame {
                let (detections, _) = self.waiting.pop_front().expect("front exists");
                out.push(HwFrame {
                    detections,
                    image: outcome,
                });
                return;
            }
            if !older(d.frame, frame) {
                break;
            }
            self.flush_front(out);
        }
        if self.images.len() == MAX_HELD {
            // Its detections never came (a lost interrupt, counted as a frame gap).
            self.images.pop_front();
        }
        self.images.push_back((frame, outcome));
    }

    /// The detections of a frame arrived at `now`.
    pub fn detections(&mut self, d: DetectionFrame, now: Instant, out: &mut Vec<HwFrame>) {
        // A newer frame's detections: anything still waiting is late.
        while self.waiting.front().is_some() {
            self.flush_front(out);
        }
        // Image outcomes of older frames belong to frames whose detections were lost.
        while self.images.front().is_some_and(|(f, _)| older(*f, d.frame)) {
            self.images.pop_front();
        }
        if self.images.front().is_some_and(|(f, _)| *f == d.frame) {
            let (_, image) = self.images.pop_front().expect("front exists");
            out.push(HwFrame {
                detections: d,
                image,
            });
            return;
        }
        self.waiting.push_back((d, now + self.wait));
    }

    /// Detections that have no image to wait for (a replayed frame: the HPS supplied it).
    pub fn alone(&mut self, d: DetectionFrame, cause: ImageMiss, out: &mut Vec<HwFrame>) {
        while self.waiting.front().is_some() {
            self.flush_front(out);
        }
        self.images.clear();
        out.push(HwFrame {
            detections: d,
            image: Err(cause),
        });
    }

    /// Let the detections whose wait is over go on without their image.
    pub fn expire(&mut self, now: Instant, out: &mut Vec<HwFrame>) {
        while self.waiting.front().is_some_and(|(_, t)| *t <= now) {
            self.flush_front(out);
        }
    }

    /// When [`FrameJoin::expire`] must run next, if anything waits.
    pub fn deadline(&self) -> Option<Instant> {
        self.waiting.front().map(|(_, t)| *t)
    }

    fn flush_front(&mut self, out: &mut Vec<HwFrame>) {
        if let Some((detections, _)) = self.waiting.pop_front() {
            out.push(HwFrame {
                detections,
                image: Err(ImageMiss::Late),
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(frame: u32) -> DetectionFrame {
        DetectionFrame {
            frame,
            camera_frame: frame,
            irq_ns: u64::from(frame),
            words: vec![frame],
            truncated: false,
        }
    }

    fn lease(frame: u32) -> Result<SlotLease, ImageMiss> {
        Ok(SlotLease {
            slot: frame as usize % 4,
            frame,
        })
    }

    fn summary(out: &[HwFrame]) -> Vec<(u32, Result<SlotLease, ImageMiss>)> {
        out.iter().map(|f| (f.detections.frame, f.image)).collect()
    }

    #[test]
    fn either_half_may_come_first() {
        let t = Instant::now();
        let mut j = FrameJoin::new(Duration::from_millis(20));
        let mut out = Vec::new();
        j.image(1, lease(1), &mut out);
        assert!(out.is_empty());
        j.detections(det(1), t, &mut out);
        j.detections(det(2), t, &mut out);
        assert_eq!(j.deadline(), Some(t + Duration::from_millis(20)));
        j.image(2, Err(ImageMiss::DmaBusy), &mut out);
        assert_eq!(
            summary(&out),
            vec![(1, lease(1)), (2, Err(ImageMiss::DmaBusy))]
        );
        assert_eq!(j.deadline(), None);
    }

    #[test]
    fn detections_go_on_without_a_late_image_and_in_order() {
        let t = Instant::now();
        let mut j = FrameJoin::new(Duration::from_millis(20));
        let mut out = Vec::new();
        j.detections(det(5), t, &mut out);
        j.expire(t + Duration::from_millis(19), &mut out);
        assert!(out.is_empty());
        // The next frame's detections push the waiting one out first.
        j.detections(det(6), t + Duration::from_millis(17), &mut out);
        j.image(6, lease(6), &mut out);
        // 5's image after 6's: a lease nobody joins, dropped when 7 arrives.
        j.image(7, lease(7), &mut out);
        j.detections(det(8), t, &mut out);
        j.expire(t + Duration::from_secs(1), &mut out);
        assert_eq!(
            summary(&out),
            vec![
                (5, Err(ImageMiss::Late)),
                (6, lease(6)),
                (8, Err(ImageMiss::Late))
            ]
        );
    }

    #[test]
    fn an_image_after_newer_detections_wait_releases_the_older_ones_late() {
        let t = Instant::now();
        let mut j = FrameJoin::new(Duration::from_secs(1));
        let mut out = Vec::new();
        j.detections(det(10), t, &mut out);
        // The image of 10 was lost; 11's image arrives before 11's detections.
        j.image(11, lease(11), &mut out);
        assert_eq!(summary(&out), vec![(10, Err(ImageMiss::Late))]);
        j.detections(det(11), t, &mut out);
        assert_eq!(out.len(), 2);
        assert_eq!(out[1].image, lease(11));
    }

    #[test]
    fn held_halves_are_bounded_and_the_counter_may_wrap() {
        let t = Instant::now();
        let mut j = FrameJoin::new(Duration::from_secs(1));
        let mut out = Vec::new();
        for f in 0..100 {
            j.image(f, lease(f), &mut out);
        }
        assert!(j.images.len() <= MAX_HELD);
        assert!(out.is_empty());
        let mut j = FrameJoin::new(Duration::from_secs(1));
        j.image(u32::MAX, lease(u32::MAX), &mut out);
        j.detections(det(u32::MAX), t, &mut out);
        j.detections(det(0), t, &mut out);
        j.image(0, lease(0), &mut out);
        assert_eq!(
            summary(&out),
            vec![(u32::MAX, lease(u32::MAX)), (0, lease(0))]
        );
    }
}

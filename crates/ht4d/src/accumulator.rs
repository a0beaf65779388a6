// SPDX-License-Identifier: MIT OR Apache-2.0
//! The accumulator: the last M frames of points, newest first (ht4d-reference §2, §3).
//!
//! Frames live in a ring of reused buffers, so inserting a frame allocates only when a frame is
//! larger than any earlier frame stored in the same slot.

use crate::Point;

/// The last `capacity` frames, age 0 = newest.
#[derive(Debug, Clone)]
pub struct Accumulator {
    slots: Vec<Vec<Point>>,
    /// Slot of the newest frame.
    head: usize,
    len: usize,
}

impl Accumulator {
    /// An empty accumulator holding at most `capacity` (≥ 1) frames.
    pub fn new(capacity: usize) -> Self {
        Self {
            slots: vec![Vec::new(); capacity.max(1)],
            head: 0,
            len: 0,
        }
    }

    /// Insert a frame as the newest; the oldest is dropped when more than `capacity` are held.
    pub fn push(&mut self, points: &[Point]) {
        let cap = self.slots.len();
        self.head = (self.head + cap - 1) % cap;
        let slot = &mut self.slots[self.head];
        slot.clear();
        slot.extend_from_slice(points);
        self.len = (self.len + 1).min(cap);
    }

    /// Insert `n` empty frames. Only the last `capacity` matter, so the work is bounded.
    pub fn push_empty(&mut self, n: u64) {
        let n = usize::try_from(n)
            .unwrap_or(usize::MAX)
            .min(self.slots.len());
        for _ in 0..n {
            self.push(&[]);
        }
    }

    /// Number of frames held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True before the first insertion.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The frame of age `t` (`t < len()`).
    pub fn frame(&self, t: usize) -> &[Point] {
        debug_assert!(t < self.len);
        &self.slots[(self.head + t) % self.slots.len()]
    }

    /// Frames from newest to oldest.
    pub fn frames(&self) -> impl Iterator<Item = &[Point]> + '_ {
        (0..self.len).map(move |t| self.frame(t))
    }

    /// `max(point count over the frames) − point count of the newest frame` (§7 step 2).
    pub fn expected_matches(&self) -> usize {
        if self.is_empty() {
            return 0;
        }
        let max = self.frames().map(<[Point]>::len).max().unwrap_or(0);
        max - self.frame(0).len()
    }

    /// Heap bytes held by the frame buffers.
    pub fn heap_bytes(&self) -> usize {
        self.slots
            .iter()
            .map(|s| s.capacity() * size_of::<Point>())
            .sum::<usize>()
            + self.slots.capacity() * size_of::<Vec<Point>>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: i32) -> Point {
        Point { x, y: 0 }
    }

    #[test]
    fn newest_first_and_bounded() {
        let mut a = Accumulator::new(3);
        assert!(a.is_empty());
        for i in 0..5 {
            a.push(&[p(i)]);
        }
        assert_eq!(a.len(), 3);
        let xs: Vec<i32> = a.frames().map(|f| f[0].x).collect();
        assert_eq!(xs, [4, 3, 2]);
    }

    #[test]
    fn empty_frames_and_expected_matches() {
        let mut a = Accumulator::new(4);
        a.push(&[p(1), p(2), p(3)]);
        a.push_empty(2);
        a.push(&[p(5)]);
        assert_eq!(a.len(), 4);
        assert_eq!(a.frame(1).len(), 0);
        assert_eq!(a.expected_matches(), 2);
        a.push_empty(u64::MAX);
        assert_eq!(a.len(), 4);
        assert_eq!(a.expected_matches(), 0);
    }
}

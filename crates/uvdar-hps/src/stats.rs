// SPDX-License-Identifier: MIT OR Apache-2.0
//! Bounded running statistics for the status report: percentiles over a window, frame rate.
//!
//! Everything here has a fixed size: the daemon runs for months and must not grow.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// Nearest-rank quantile of sorted values: the smallest value with at least q·n values at or
/// below it (`None` for no values; `q` is clamped to 0..=1).
pub fn nearest_rank(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    // q·n is within 0..=n, so the rank fits usize and is never negative.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let rank = (q.clamp(0.0, 1.0) * sorted.len() as f64).ceil() as usize;
    Some(sorted[rank.clamp(1, sorted.len()) - 1])
}

/// The last `capacity` samples of a duration, for percentiles.
#[derive(Debug, Clone)]
pub struct Window {
    samples: VecDeque<f64>,
    capacity: usize,
}

impl Window {
    /// A window of `capacity` samples (at least 1).
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(1);
        Self {
            samples: VecDeque::with_capacity(capacity),
            capacity,
        }
    }

    /// Add a sample, forgetting the oldest when full.
    pub fn push(&mut self, value: f64) {
        if self.samples.len() == self.capacity {
            self.samples.pop_front();
        }
        self.samples.push_back(value);
    }

    /// Number of samples held.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether the window holds no sample.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The `q`-quantile (0.0–1.0, nearest rank) of the samples held, if any.
    pub fn quantile(&self, q: f64) -> Option<f64> {
        if self.samples.is_empty() {
            return None;
        }
        let mut sorted: Vec<f64> = self.samples.iter().copied().collect();
        sorted.sort_by(f64::total_cmp);
        nearest_rank(&sorted, q)
    }

    /// Mean of the samples held, if any.
    pub fn mean(&self) -> Option<f64> {
        if self.samples.is_empty() {
            return None;
        }
        Some(self.samples.iter().sum::<f64>() / self.samples.len() as f64)
    }

    /// Largest sample held, if any.
    pub fn max(&self) -> Option<f64> {
        self.samples.iter().copied().reduce(f64::max)
    }
}

/// Frame rate over the last second or so, from frame arrival times.
#[derive(Debug, Clone)]
pub struct RateMeter {
    arrivals: VecDeque<Instant>,
    span: Duration,
    cap: usize,
}

impl RateMeter {
    /// A meter averaging over `span`, holding at most `cap` arrivals.
    pub fn new(span: Duration, cap: usize) -> Self {
        Self {
            arrivals: VecDeque::with_capacity(cap),
            span,
            cap: cap.max(2),
        }
    }

    /// Record an arrival at `now`.
    pub fn tick(&mut self, now: Instant) {
        if self.arrivals.len() == self.cap {
            self.arrivals.pop_front();
        }
        self.arrivals.push_back(now);
        self.expire(now);
    }

    fn expire(&mut self, now: Instant) {
        while self
            .arrivals
            .front()
            .is_some_and(|&t| now.duration_since(t) > self.span)
        {
            self.arrivals.pop_front();
        }
    }

    /// Events per second at `now` (0 when fewer than two recent arrivals).
    pub fn rate(&mut self, now: Instant) -> f64 {
        self.expire(now);
        match (self.arrivals.front(), self.arrivals.back()) {
            (Some(&first), Some(&last)) if self.arrivals.len() >= 2 && last > first => {
                (self.arrivals.len() - 1) as f64 / last.duration_since(first).as_secs_f64()
            }
            _ => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_use_nearest_rank() {
        let mut w = Window::new(100);
        assert_eq!(w.quantile(0.5), None);
        for v in 1..=100 {
            w.push(f64::from(v));
        }
        assert_eq!(w.quantile(0.5), Some(50.0));
        assert_eq!(w.quantile(0.99), Some(99.0));
        assert_eq!(w.quantile(1.0), Some(100.0));
        assert_eq!(w.quantile(0.0), Some(1.0));
        assert_eq!(w.mean(), Some(50.5));
        assert_eq!(w.max(), Some(100.0));
    }

    #[test]
    fn window_forgets_the_oldest() {
        let mut w = Window::new(3);
        for v in [10.0, 1.0, 2.0, 3.0] {
            w.push(v);
        }
        assert_eq!(w.len(), 3);
        assert_eq!(w.max(), Some(3.0));
    }

    #[test]
    fn rate_meter_measures_and_expires() {
        let t0 = Instant::now();
        let mut m = RateMeter::new(Duration::from_secs(1), 1000);
        assert_eq!(m.rate(t0), 0.0);
        for i in 0..61 {
            m.tick(t0 + Duration::from_micros(i * 16_667));
        }
        let r = m.rate(t0 + Duration::from_millis(1000));
        assert!((r - 60.0).abs() < 0.5, "{r}");
        assert_eq!(m.rate(t0 + Duration::from_secs(5)), 0.0);
    }

    #[test]
    fn rate_meter_is_bounded() {
        let t0 = Instant::now();
        let mut m = RateMeter::new(Duration::from_secs(10), 4);
        for i in 0..10 {
            m.tick(t0 + Duration::from_millis(i * 10));
        }
        assert_eq!(m.arrivals.len(), 4);
        let r = m.rate(t0 + Duration::from_millis(90));
        assert!((r - 100.0).abs() < 1.0, "{r}");
    }
}

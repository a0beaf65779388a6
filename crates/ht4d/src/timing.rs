// SPDX-License-Identifier: MIT OR Apache-2.0
//! blink_processor's frame-gap logic (ht4d-reference §3), kept apart from the tracker.
//!
//! For every point message, blink_processor estimates the framerate every 10 messages and inserts
//! empty frames for gaps longer than 1.5 frame periods. On the very first message the estimate is
//! `1e10 / t0`, which makes it insert 9 empty frames before the first real frame (quirk 7).

/// Convert seconds to integer nanoseconds like the vector oracle: `llround(t · 1e9)`.
///
/// `None` for non-finite or out-of-range values.
pub fn seconds_to_ns(t: f64) -> Option<i64> {
    let ns = (t * 1e9).round();
    // i64::MAX as f64 rounds up to 2^63, so the upper bound is exclusive; within the bounds the
    // rounded value converts exactly.
    #[allow(clippy::cast_possible_truncation)]
    let whole = ns as i64;
    (ns.is_finite() && ns >= i64::MIN as f64 && ns < i64::MAX as f64).then_some(whole)
}

/// The timestamp/gap state of blink_processor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimingFeeder {
    sample_count: u32,
    last_diag_ns: i64,
    framerate_estimate: f64,
    last_sample_ns: i64,
}

impl Default for TimingFeeder {
    fn default() -> Self {
        Self::new()
    }
}

impl TimingFeeder {
    /// The state at node start: counter at 2³²−1, estimate 72 Hz, times 0.
    pub fn new() -> Self {
        Self {
            sample_count: u32::MAX,
            last_diag_ns: 0,
            framerate_estimate: 72.0,
            last_sample_ns: 0,
        }
    }

    /// The current framerate estimate (Hz). Upstream hands it to the tracker, where it has no
    /// effect.
    pub fn framerate_estimate(&self) -> f64 {
        self.framerate_estimate
    }

    /// Account a message stamped `stamp_ns` and return how many empty frames to insert before
    /// its frame. The count saturates at `u64::MAX` (the t0 = 0 case divides by zero upstream).
    pub fn on_message(&mut self, stamp_ns: i64) -> u64 {
        self.sample_count = self.sample_count.wrapping_add(1);
        if self.sample_count % 10 == 0 {
            let span = stamp_ns.wrapping_sub(self.last_diag_ns);
            self.framerate_estimate = 1e10 / span as f64;
            self.sample_count = 0;
            self.last_diag_ns = stamp_ns;
        }
        let dt = ros_duration_seconds(stamp_ns.wrapping_sub(self.last_sample_ns));
        let mut n = 0;
        if dt > 1.5 / self.framerate_estimate {
            // Float-to-int `as` truncates and saturates (NaN → 0), so a huge gap cannot wrap.
            let frames = (dt * self.framerate_estimate + 0.5).trunc() - 1.0;
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let frames = frames as u64;
            n = frames;
        }
        self.last_sample_ns = stamp_ns;
        n
    }
}

/// A nanosecond difference as ROS `Duration::toSec`: whole seconds plus a non-negative
/// nanosecond remainder, `sec + 1e-9 · nsec`.
fn ros_duration_seconds(ns: i64) -> f64 {
    let sec = ns.div_euclid(1_000_000_000);
    let nsec = ns.rem_euclid(1_000_000_000);
    sec as f64 + 1e-9 * nsec as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    const PERIOD: f64 = 1.0 / 60.0;

    fn stamp(i: u32) -> i64 {
        seconds_to_ns(1000.0 + f64::from(i) * PERIOD).unwrap()
    }

    #[test]
    fn quirk_first_message_inserts_nine_empty_frames() {
        let mut f = TimingFeeder::new();
        assert_eq!(f.on_message(stamp(0)), 9);
        assert_eq!(f.framerate_estimate(), 1e10 / stamp(0) as f64);
    }

    #[test]
    fn no_gaps_are_seen_until_the_estimate_is_real() {
        let mut f = TimingFeeder::new();
        f.on_message(stamp(0));
        // Messages 2..10 have a ~0.01 Hz estimate: even a 5-frame gap goes unnoticed.
        assert_eq!(f.on_message(stamp(5)), 0);
        for i in 6..=13 {
            assert_eq!(f.on_message(stamp(i)), 0, "message at frame {i}");
        }
        // Message 11 (frame 14) re-estimates: 10 messages over 14 frame periods.
        assert_eq!(f.on_message(stamp(14)), 0);
        assert!((f.framerate_estimate() - 10.0 / (14.0 * PERIOD)).abs() < 1e-6);
    }

    #[test]
    fn gaps_insert_missing_frames_once_estimated() {
        let mut f = TimingFeeder::new();
        for i in 0..=10 {
            f.on_message(stamp(i));
        }
        assert_eq!(f.on_message(stamp(11)), 0);
        assert_eq!(f.on_message(stamp(13)), 1);
        assert_eq!(f.on_message(stamp(16)), 2);
    }

    #[test]
    fn quirk_t0_zero_breaks_the_gap_logic() {
        let mut f = TimingFeeder::new();
        assert_eq!(f.on_message(0), 0);
        assert_eq!(f.on_message(16_666_667), u64::MAX);
    }

    #[test]
    fn ros_duration_of_negative_differences() {
        assert_eq!(ros_duration_seconds(-1), -1.0 + 1e-9 * 999_999_999.0);
        assert_eq!(
            ros_duration_seconds(1_500_000_000),
            1.0 + 1e-9 * 500_000_000.0
        );
    }

    #[test]
    fn llround_conversion() {
        assert_eq!(seconds_to_ns(1000.016666667), Some(1_000_016_666_667));
        assert_eq!(seconds_to_ns(f64::NAN), None);
        assert_eq!(seconds_to_ns(1e300), None);
    }
}

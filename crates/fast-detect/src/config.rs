// SPDX-License-Identifier: MIT OR Apache-2.0
//! Detector parameters, configured the way upstream `detector.cpp` configures the CPU detector
//! (fast-reference §1).

/// Thresholds and limits of the FAST-like detector.
///
/// The thresholds are 8-bit like upstream's (`unsigned char`), so no out-of-range value can
/// reach the detector; callers reading wider integers must range-check them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DetectorConfig {
    /// A centre pixel must be strictly brighter than this to be examined.
    pub threshold: u8,
    /// Centre minus ring pixel must be at least this for a ring point to pass.
    pub threshold_diff: u8,
    /// A centre pixel strictly brighter than this is a sun candidate.
    pub threshold_sun: u8,
    /// With more markers than this (after the sun filter) the frame is not published.
    pub max_markers: usize,
}

impl DetectorConfig {
    /// `detector.cpp` defaults: threshold 200.
    pub const DEFAULT_THRESHOLD: u8 = 200;
    /// `detector.cpp`'s fixed sun threshold.
    pub const DEFAULT_THRESHOLD_SUN: u8 = 150;
    /// `detector.cpp`'s limit on markers per published frame.
    pub const DEFAULT_MAX_MARKERS: usize = 100;

    /// The configuration `detector.cpp` derives from its `threshold` parameter:
    /// `threshold_diff = threshold / 2`, `threshold_sun = 150`, at most 100 markers.
    pub const fn from_threshold(threshold: u8) -> Self {
        Self {
            threshold,
            threshold_diff: threshold / 2,
            threshold_sun: Self::DEFAULT_THRESHOLD_SUN,
            max_markers: Self::DEFAULT_MAX_MARKERS,
        }
    }
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self::from_threshold(Self::DEFAULT_THRESHOLD)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_follow_detector_cpp() {
        let c = DetectorConfig::default();
        assert_eq!(
            (c.threshold, c.threshold_diff, c.threshold_sun),
            (200, 100, 150)
        );
        let c = DetectorConfig::from_threshold(50);
        assert_eq!(
            (c.threshold, c.threshold_diff, c.threshold_sun),
            (50, 25, 150)
        );
        assert_eq!(DetectorConfig::from_threshold(255).threshold_diff, 127);
        assert_eq!(c.max_markers, 100);
    }
}

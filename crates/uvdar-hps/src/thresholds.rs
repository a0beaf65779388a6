// SPDX-License-Identifier: MIT OR Apache-2.0
//! The three FAST thresholds of the FPGA detector, validated together.
//!
//! The FPGA compares 8-bit pixels, so each threshold is 0–255. The relations are checked
//! because a violating set silently degrades detection instead of failing: a contrast `diff`
//! above `marker` makes `marker` meaningless, and a `sun` level at or below `marker` turns every
//! marker candidate into a sun candidate (the upstream CPU defaults 200/150 do exactly that, which
//! is why the FPGA design moved to 120/60/240).

use serde::{Deserialize, Serialize};

/// Errors of a threshold set.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ThresholdError {
    /// A value does not fit the FPGA's 8-bit comparators.
    #[error("{name} threshold {value} is outside 0..=255")]
    OutOfRange {
        /// Which threshold (`marker`, `diff` or `sun`).
        name: &'static str,
        /// The value given.
        value: i64,
    },
    /// The contrast threshold exceeds the marker threshold.
    #[error("diff threshold {diff} must not exceed the marker threshold {marker}")]
    DiffAboveMarker {
        /// The contrast threshold given.
        diff: u8,
        /// The marker threshold given.
        marker: u8,
    },
    /// The sun threshold is not above the marker threshold.
    #[error("sun threshold {sun} must be above the marker threshold {marker}")]
    SunNotAboveMarker {
        /// The sun threshold given.
        sun: u8,
        /// The marker threshold given.
        marker: u8,
    },
}

/// A validated threshold set (construct with [`Thresholds::new`] or [`Thresholds::from_ints`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "RawThresholds", into = "RawThresholds")]
pub struct Thresholds {
    marker: u8,
    diff: u8,
    sun: u8,
}

/// Unvalidated form used for (de)serialisation; a missing key takes its default (so a
/// `[thresholds]` table may give only some of them).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RawThresholds {
    marker: i64,
    diff: i64,
    sun: i64,
}

impl Default for Thresholds {
    /// The FPGA design's reset values, 120/60/240 (the FPGA ROS driver's defaults).
    fn default() -> Self {
        Self {
            marker: 120,
            diff: 60,
            sun: 240,
        }
    }
}

impl Thresholds {
    /// Validate a threshold set.
    pub fn new(marker: u8, diff: u8, sun: u8) -> Result<Self, ThresholdError> {
        if diff > marker {
            return Err(ThresholdError::DiffAboveMarker { diff, marker });
        }
        if sun <= marker {
            return Err(ThresholdError::SunNotAboveMarker { sun, marker });
        }
        Ok(Self { marker, diff, sun })
    }

    /// Validate a threshold set given as wide integers (from JSON, TOML or the command line).
    pub fn from_ints(marker: i64, diff: i64, sun: i64) -> Result<Self, ThresholdError> {
        let narrow = |name: &'static str, value: i64| {
            u8::try_from(value).map_err(|_| ThresholdError::OutOfRange { name, value })
        };
        Self::new(
            narrow("marker", marker)?,
            narrow("diff", diff)?,
            narrow("sun", sun)?,
        )
    }

    /// A copy with some values replaced, validated as a whole (for `threshold set`).
    pub fn with(
        self,
        marker: Option<i64>,
        diff: Option<i64>,
        sun: Option<i64>,
    ) -> Result<Self, ThresholdError> {
        Self::from_ints(
            marker.unwrap_or(self.marker.into()),
            diff.unwrap_or(self.diff.into()),
            sun.unwrap_or(self.sun.into()),
        )
    }

    /// Marker threshold: minimum centre brightness of a marker.
    pub fn marker(self) -> u8 {
        self.marker
    }

    /// Contrast threshold: how much brighter the centre must be than its ring.
    pub fn diff(self) -> u8 {
        self.diff
    }

    /// Sun threshold: ring brightness that marks a pixel as part of the sun.
    pub fn sun(self) -> u8 {
        self.sun
    }

    /// The FPGA register value, packed as the FPGA ROS driver does: `marker | diff << 8 | sun << 16`.
    pub fn packed(self) -> u32 {
        u32::from(self.marker) | u32::from(self.diff) << 8 | u32::from(self.sun) << 16
    }

    /// Decode a packed register value (bits 24–31 are ignored), validating the relations.
    pub fn from_packed(value: u32) -> Result<Self, ThresholdError> {
        let byte = |shift: u32| ((value >> shift) & 0xff) as u8;
        Self::new(byte(0), byte(8), byte(16))
    }
}

impl Default for RawThresholds {
    fn default() -> Self {
        Thresholds::default().into()
    }
}

impl TryFrom<RawThresholds> for Thresholds {
    type Error = ThresholdError;
    fn try_from(r: RawThresholds) -> Result<Self, Self::Error> {
        Self::from_ints(r.marker, r.diff, r.sun)
    }
}

impl From<Thresholds> for RawThresholds {
    fn from(t: Thresholds) -> Self {
        Self {
            marker: t.marker.into(),
            diff: t.diff.into(),
            sun: t.sun.into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_fpga_reset_values_and_pack_like_the_driver() {
        let t = Thresholds::default();
        assert_eq!((t.marker(), t.diff(), t.sun()), (120, 60, 240));
        assert_eq!(t.packed(), 120 | 60 << 8 | 240 << 16);
        assert_eq!(Thresholds::from_packed(t.packed()), Ok(t));
    }

    #[test]
    fn out_of_range_values_name_the_threshold() {
        assert_eq!(
            Thresholds::from_ints(256, 60, 240),
            Err(ThresholdError::OutOfRange {
                name: "marker",
                value: 256
            })
        );
        assert_eq!(
            Thresholds::from_ints(120, -1, 240),
            Err(ThresholdError::OutOfRange {
                name: "diff",
                value: -1
            })
        );
        assert_eq!(
            Thresholds::from_ints(120, 60, 300),
            Err(ThresholdError::OutOfRange {
                name: "sun",
                value: 300
            })
        );
    }

    #[test]
    fn relations_are_enforced() {
        assert_eq!(
            Thresholds::new(50, 60, 240),
            Err(ThresholdError::DiffAboveMarker {
                diff: 60,
                marker: 50
            })
        );
        assert_eq!(
            Thresholds::new(200, 100, 150),
            Err(ThresholdError::SunNotAboveMarker {
                sun: 150,
                marker: 200
            })
        );
        assert!(Thresholds::new(50, 50, 51).is_ok());
        assert!(Thresholds::new(0, 0, 255).is_ok());
    }

    #[test]
    fn partial_update_validates_the_whole_set() {
        let t = Thresholds::default();
        assert_eq!(t.with(Some(100), None, None).map(|t| t.marker()), Ok(100));
        assert!(t.with(None, Some(130), None).is_err());
        assert_eq!(t.with(None, None, None), Ok(t));
    }

    #[test]
    fn serde_round_trip_validates() {
        let t: Thresholds = serde_json::from_str(r#"{"marker":50,"diff":25,"sun":200}"#).unwrap();
        assert_eq!(t, Thresholds::new(50, 25, 200).unwrap());
        assert!(
            serde_json::from_str::<Thresholds>(r#"{"marker":50,"diff":60,"sun":200}"#).is_err()
        );
        assert!(
            serde_json::from_str::<Thresholds>(r#"{"marker":50,"diff":2,"sun":200,"x":1}"#)
                .is_err()
        );
        let back: Thresholds = serde_json::from_str(&serde_json::to_string(&t).unwrap()).unwrap();
        assert_eq!(back, t);
    }
}

// SPDX-License-Identifier: MIT OR Apache-2.0
//! The three FAST thresholds of [`crate::regmap::THRESHOLDS`]: the one definition used by the
//! register interface, the twin, the daemon, its config, status and the recordings.
//!
//! The FPGA compares 8-bit pixels and applies whatever triple the register holds (the upstream
//! CPU defaults 200/150, whose sun level is below the marker level, are valid register content
//! and appear in the reference vectors). The daemon accepts a triple from outside (config,
//! control socket, command line, a read-back) only through [`Thresholds::new`],
//! [`Thresholds::from_ints`], [`Thresholds::with`], [`Thresholds::validated`] or
//! deserialisation, which check the relations: a contrast `diff` above `marker` makes `marker`
//! meaningless, and a `sun` level at or below `marker` turns every marker candidate into a sun
//! candidate (why the FPGA design moved from 200/150 to 120/60/240).

use crate::regmap::thresholds as field;

/// Errors of a threshold set given from outside.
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

/// The FAST thresholds, as the register holds them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Thresholds {
    /// A centre pixel must be brighter than this to be a candidate.
    pub marker: u8,
    /// Centre minus ring pixel must be at least this for the ring to accept.
    pub diff: u8,
    /// A centre pixel brighter than this may be a sun pixel.
    pub sun: u8,
}

impl Thresholds {
    /// The FPGA launch file's defaults (120 / 60 / 240), also the register's reset value.
    pub const DEFAULT: Thresholds = Thresholds {
        marker: 120,
        diff: 60,
        sun: 240,
    };

    /// A threshold set whose relations hold (see the module documentation).
    pub fn new(marker: u8, diff: u8, sun: u8) -> Result<Self, ThresholdError> {
        Self { marker, diff, sun }.validated()
    }

    /// This set, if its relations hold.
    pub fn validated(self) -> Result<Self, ThresholdError> {
        let Self { marker, diff, sun } = self;
        if diff > marker {
            return Err(ThresholdError::DiffAboveMarker { diff, marker });
        }
        if sun <= marker {
            return Err(ThresholdError::SunNotAboveMarker { sun, marker });
        }
        Ok(self)
    }

    /// A checked set from wide integers (JSON, TOML or the command line).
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

    /// A copy with some values replaced, checked as a whole (for `threshold set`).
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

    /// Decode the raw register value (bits 24–31 are ignored), unchecked: what the FPGA applies.
    pub const fn from_bits(raw: u32) -> Self {
        Self {
            marker: field::MARKER.get_u8(raw),
            diff: field::DIFF.get_u8(raw),
            sun: field::SUN.get_u8(raw),
        }
    }

    /// The raw register value, packed as the FPGA ROS driver does: `marker | diff << 8 | sun << 16`.
    pub const fn to_bits(self) -> u32 {
        let v = field::MARKER.put(0, self.marker as u32);
        let v = field::DIFF.put(v, self.diff as u32);
        field::SUN.put(v, self.sun as u32)
    }
}

impl Default for Thresholds {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// `{"marker": .., "diff": .., "sun": ..}`; deserialising checks the set, and a missing key
/// takes its default (so a `[thresholds]` table may give only some of them).
#[cfg(feature = "serde")]
mod serde_impl {
    use super::{ThresholdError, Thresholds};
    use serde::{Deserialize, Serialize};

    #[derive(Serialize, Deserialize)]
    #[serde(deny_unknown_fields, default)]
    struct Wide {
        marker: i64,
        diff: i64,
        sun: i64,
    }

    impl Default for Wide {
        fn default() -> Self {
            let t = Thresholds::DEFAULT;
            Self {
                marker: t.marker.into(),
                diff: t.diff.into(),
                sun: t.sun.into(),
            }
        }
    }

    impl Serialize for Thresholds {
        fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            Wide {
                marker: self.marker.into(),
                diff: self.diff.into(),
                sun: self.sun.into(),
            }
            .serialize(s)
        }
    }

    impl<'de> Deserialize<'de> for Thresholds {
        fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            let w = Wide::deserialize(d)?;
            Thresholds::from_ints(w.marker, w.diff, w.sun)
                .map_err(|e: ThresholdError| serde::de::Error::custom(e))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::regmap;

    #[test]
    fn defaults_are_the_reset_values_and_pack_like_the_driver() {
        let t = Thresholds::default();
        assert_eq!((t.marker, t.diff, t.sun), (120, 60, 240));
        assert_eq!(t.to_bits(), 120 | 60 << 8 | 240 << 16);
        assert_eq!(t.to_bits(), regmap::THRESHOLDS.reset);
        assert_eq!(Thresholds::from_bits(t.to_bits()), t);
        assert_eq!(Thresholds::from_bits(0xFF33_2211).to_bits(), 0x0033_2211);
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
    fn relations_are_enforced_on_input_but_not_on_register_content() {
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
        // the upstream CPU defaults are register content the FPGA applies
        let cpu = Thresholds::from_bits(200 | 100 << 8 | 150 << 16);
        assert_eq!((cpu.marker, cpu.diff, cpu.sun), (200, 100, 150));
        assert!(cpu.validated().is_err());
    }

    #[test]
    fn partial_update_checks_the_whole_set() {
        let t = Thresholds::default();
        assert_eq!(t.with(Some(100), None, None).map(|t| t.marker), Ok(100));
        assert!(t.with(None, Some(130), None).is_err());
        assert_eq!(t.with(None, None, None), Ok(t));
    }

    #[cfg(feature = "serde")]
    #[test]
    fn serde_round_trip_checks() {
        let t: Thresholds = serde_json::from_str(r#"{"marker":50,"diff":25,"sun":200}"#).unwrap();
        assert_eq!(t, Thresholds::new(50, 25, 200).unwrap());
        let partial: Thresholds = serde_json::from_str(r#"{"marker":100}"#).unwrap();
        assert_eq!(partial, Thresholds::new(100, 60, 240).unwrap());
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

// SPDX-License-Identifier: MIT OR Apache-2.0
//! What one result computation reports (ht4d-reference §7–§9, vectors `expected.jsonl`).

use std::fmt;

/// A retrieved blink signal of at most 64 bits.
///
/// Bits are stored by age (bit `t` = frame of age `t`, so bit 0 is the newest frame); the
/// accessors present them chronologically, oldest first, as upstream's signal vector does.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct Signal {
    by_age: u64,
    len: u8,
}

impl Signal {
    /// A signal of `len` (≤ 64) frames whose bit for age `t` is bit `t` of `by_age`.
    pub fn from_ages(by_age: u64, len: usize) -> Self {
        let len = len.min(64);
        let mask = if len == 64 {
            u64::MAX
        } else {
            (1u64 << len) - 1
        };
        // len ≤ 64 (clamped above).
        #[allow(clippy::cast_possible_truncation)]
        let len = len as u8;
        Self {
            by_age: by_age & mask,
            len,
        }
    }

    /// A signal from bits in chronological order (oldest first), at most 64 are kept.
    pub fn from_chronological(bits: &[bool]) -> Self {
        let len = bits.len().min(64);
        let by_age = bits[..len]
            .iter()
            .enumerate()
            .filter(|(_, &b)| b)
            .fold(0u64, |acc, (i, _)| acc | 1 << (len - 1 - i));
        // len ≤ 64 (clamped above).
        #[allow(clippy::cast_possible_truncation)]
        let len = len as u8;
        Self { by_age, len }
    }

    /// Number of bits (the accumulator size when it was retrieved).
    pub fn len(&self) -> usize {
        usize::from(self.len)
    }

    /// True for an empty signal (nothing accepted during retrieval).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Chronological bit `j` (0 = oldest frame); false past the end.
    pub fn bit(&self, j: usize) -> bool {
        j < self.len() && self.by_age >> (self.len() - 1 - j) & 1 == 1
    }

    /// The bits by age: bit `t` is the frame of age `t` (bit 0 = newest).
    pub fn by_age(&self) -> u64 {
        self.by_age
    }

    /// True if no frame has an accepted point.
    pub fn is_all_zero(&self) -> bool {
        self.by_age == 0
    }
}

impl fmt::Display for Signal {
    /// `0`/`1` characters, oldest first, as in `expected.jsonl`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        (0..self.len()).try_for_each(|j| f.write_str(if self.bit(j) { "1" } else { "0" }))
    }
}

/// Where an origin came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Source {
    /// A point of the newest frame.
    Visible,
    /// A Hough-space peak (a marker that is currently off).
    Hough,
}

impl Source {
    /// `"visible"` or `"hough"`, as in `expected.jsonl`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Visible => "visible",
            Self::Hough => "hough",
        }
    }
}

/// One reported origin with its retrieved signal and matched id.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Track {
    /// Origin x (pixels).
    pub x: i32,
    /// Origin y (pixels).
    pub y: i32,
    /// Matched sequence index (line order of the sequence file), `None` if nothing matched.
    pub id: Option<usize>,
    /// Kind of origin.
    pub source: Source,
    /// Retrieved blink signal, oldest bit first.
    pub signal: Signal,
    /// Average image yaw (rad); `None` if the signal is empty or every point was culled.
    pub yaw: Option<f64>,
    /// Average image pitch (rad); same rule as `yaw`.
    pub pitch: Option<f64>,
    /// Every accepted point was culled as an outlier (upstream's yaw/pitch are then
    /// platform-dependent NaN conversions, ht4d-reference §9).
    pub all_culled: bool,
    /// The (possibly stale) cell index `z = P·yaw + pitch` read at the origin. Diagnostic.
    pub index: u8,
    /// Hough origins: the flattened maximum at the peak. Diagnostic.
    pub peak_value: Option<u32>,
}

impl Track {
    /// The id as upstream reports it: the index, or −1 for no match.
    pub fn id_raw(&self) -> i64 {
        // Ids index the sequence set, which is far below i64::MAX entries.
        self.id.map_or(-1, |i| i64::try_from(i).unwrap_or(i64::MAX))
    }
}

/// Statistics of the flattened Hough space over touched pixels (before nullification).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FlatStats {
    /// Number of touched pixels.
    pub touched: u64,
    /// Sum of the flattened maxima.
    pub maxima_sum: u64,
    /// Largest flattened maximum.
    pub maxima_max: u32,
    /// FNV-1a-style hash over (pixel, maximum, index) in raster order (vectors README).
    pub flat_hash: u64,
}

/// Start value of [`FlatStats::flat_hash`].
pub const FLAT_HASH_START: u64 = 0x1465_0FB0_739D_0383;
const FNV_PRIME: u64 = 0x0000_0100_0000_01B3;

impl FlatStats {
    /// Stats with no touched pixel.
    pub fn new() -> Self {
        Self {
            flat_hash: FLAT_HASH_START,
            ..Self::default()
        }
    }

    /// Account one touched pixel (call in raster order).
    #[inline]
    pub fn add(&mut self, pixel: u64, maximum: u32, index: u8) {
        self.touched += 1;
        self.maxima_sum += u64::from(maximum);
        self.maxima_max = self.maxima_max.max(maximum);
        let mut h = self.flat_hash;
        for v in [pixel, u64::from(maximum), u64::from(index)] {
            for byte in v.to_le_bytes() {
                h ^= u64::from(byte);
                h = h.wrapping_mul(FNV_PRIME);
            }
        }
        self.flat_hash = h;
    }
}

/// Per-computation diagnostics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Diagnostics {
    /// Accumulator size (frames) used by this computation.
    pub acc_size: usize,
    /// Hough peaks searched for: max frame point count − newest frame's count.
    pub expected_matches: usize,
    /// Flattening statistics; `None` if the engine was asked not to compute them.
    pub flat: Option<FlatStats>,
}

/// The output of one result computation: the tracks in reference order (visible points in input
/// order, then Hough peaks in the order found) and the diagnostics.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Results {
    /// The tracks.
    pub tracks: Vec<Track>,
    /// Diagnostics.
    pub diag: Diagnostics,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signal_is_chronological() {
        // Newest frame (age 0) set, age 2 set, length 4: oldest first "0101".
        let s = Signal::from_ages(0b0101, 4);
        assert_eq!(s.to_string(), "0101");
        assert_eq!(Signal::from_chronological(&[false, true, false, true]), s);
        assert!(s.bit(3) && !s.bit(0) && !s.bit(9));
        assert_eq!(Signal::from_ages(u64::MAX, 64).to_string().len(), 64);
        assert_eq!(Signal::from_ages(0b1111, 2), Signal::from_ages(0b11, 2));
    }

    #[test]
    fn empty_hash_is_the_start_value() {
        assert_eq!(FlatStats::new().flat_hash, 0x14650fb0739d0383);
        let mut s = FlatStats::new();
        s.add(3, 2, 1);
        assert_ne!(s.flat_hash, FLAT_HASH_START);
        assert_eq!((s.touched, s.maxima_sum, s.maxima_max), (1, 2, 2));
    }
}

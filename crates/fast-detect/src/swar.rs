// SPDX-License-Identifier: MIT OR Apache-2.0
//! "Is any byte above the threshold?" one machine word of pixels at a time (SWAR).
//!
//! The scan skips dark 32-pixel chunks with this test. A byte-wise maximum vectorises well on
//! x86-64, but Rust's `armv7-unknown-linux-gnueabihf` target does not enable NEON by default,
//! so on the Cortex-A9 it would run one byte at a time; the word trick needs no SIMD unit.
//!
//! Per byte `b` and threshold `t`, with `s = (b & 0x7F) + k` (never carries into the next byte):
//! * `t < 128`, `k = 127 − t`: `b > t` ⟺ bit 7 of `b | s`;
//! * `t ≥ 128`, `k = 255 − t`: `b > t` ⟺ bit 7 of `b & s`.

/// Bytes per machine word: 8 on x86-64, 4 on the Cortex-A9 (u64 arithmetic would cost pairs
/// of instructions there).
const W: usize = std::mem::size_of::<usize>();
const LOW: usize = usize::from_ne_bytes([0x7F; W]);
const HIGH: usize = usize::from_ne_bytes([0x80; W]);
const ONES: usize = usize::from_ne_bytes([0x01; W]);

/// A compiled threshold test.
#[derive(Debug, Clone, Copy)]
pub(crate) struct AnyAbove {
    threshold: u8,
    add: usize,
    high_threshold: bool,
}

impl AnyAbove {
    /// Test for bytes strictly greater than `threshold`.
    pub(crate) fn new(threshold: u8) -> Self {
        let high_threshold = threshold >= 128;
        let k = if high_threshold {
            255 - threshold
        } else {
            127 - threshold
        };
        Self {
            threshold,
            add: usize::from(k) * ONES,
            high_threshold,
        }
    }

    /// Whether any byte of `bytes` is greater than the threshold.
    pub(crate) fn any(&self, bytes: &[u8]) -> bool {
        let mut words = bytes.chunks_exact(W);
        let mut acc = 0;
        // Bit 7 of every lane is masked once at the end: `& HIGH` distributes over `|`.
        let load = |w: &[u8]| usize::from_ne_bytes(w.try_into().unwrap_or([0; W]));
        if self.high_threshold {
            for x in (&mut words).map(load) {
                acc |= x & ((x & LOW) + self.add);
            }
        } else {
            for x in (&mut words).map(load) {
                acc |= x | ((x & LOW) + self.add);
            }
        }
        acc & HIGH != 0 || words.remainder().iter().any(|&b| b > self.threshold)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exhaustive_over_threshold_value_and_lane() {
        for t in 0..=255u8 {
            let test = AnyAbove::new(t);
            for b in 0..=255u8 {
                for lane in 0..8 {
                    let mut bytes = [0u8; 8];
                    bytes[lane] = b;
                    assert_eq!(test.any(&bytes), b > t, "t={t} b={b} lane={lane}");
                    // Every other lane at the threshold itself must not trigger.
                    let mut at = [t; 8];
                    at[lane] = b;
                    assert_eq!(test.any(&at), b > t, "t={t} b={b} lane={lane} (others = t)");
                }
            }
        }
    }

    #[test]
    fn remainder_bytes_are_tested_too() {
        let test = AnyAbove::new(200);
        assert!(!test.any(&[200; 13]));
        let mut v = [0u8; 13];
        v[12] = 201;
        assert!(test.any(&v));
        assert!(!test.any(&[]));
    }
}

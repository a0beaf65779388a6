// SPDX-License-Identifier: MIT OR Apache-2.0
//! Signal-to-sequence matching (ht4d-reference §10).
//!
//! Each sequence is extended cyclically by its own first `len − 1` bits; a signal matches a
//! sequence if, at some shift, it differs in at most `allowed_ber` bits. The first sequence in
//! file order that matches at any shift wins. A validated [`Config`](crate::Config) guarantees
//! that every sequence is at least as long as any signal, so the reference's out-of-range throw
//! cannot happen here.

use crate::result::Signal;

/// The matcher, built once from the sequence list.
#[derive(Debug, Clone)]
pub struct Matcher {
    /// Cyclically extended sequences.
    extended: Vec<Vec<bool>>,
    /// Number of shifts tried: the first sequence's length.
    shifts: usize,
    allowed_ber: u32,
}

impl Matcher {
    /// Build the matcher from sequences in time order.
    pub fn new(sequences: &[Vec<bool>], allowed_ber: u32) -> Self {
        let extended = sequences
            .iter()
            .map(|s| {
                let mut e = s.clone();
                e.extend_from_slice(&s[..s.len().saturating_sub(1)]);
                e
            })
            .collect();
        let shifts = sequences.first().map_or(0, Vec::len);
        Self {
            extended,
            shifts,
            allowed_ber,
        }
    }

    /// Heap bytes held by the extended sequences.
    pub fn heap_bytes(&self) -> usize {
        self.extended.iter().map(Vec::capacity).sum::<usize>()
            + self.extended.capacity() * size_of::<Vec<bool>>()
    }

    /// Index of the first matching sequence, or `None` (upstream −1).
    ///
    /// An empty signal matches sequence 0 (quirk 5).
    pub fn find(&self, signal: &Signal) -> Option<usize> {
        let n = signal.len();
        self.extended.iter().position(|ext| {
            (0..self.shifts).any(|i| {
                let mut errors = 0u32;
                for j in 0..n {
                    // In bounds for validated configurations (len ≥ M ≥ n); an index past the
                    // end is where the reference throws, treated here as a mismatch.
                    if ext.get(i + j).copied() != Some(signal.bit(j)) {
                        errors += 1;
                        if errors > self.allowed_ber {
                            return false;
                        }
                    }
                }
                true
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bits(s: &str) -> Vec<bool> {
        s.bytes().map(|b| b == b'1').collect()
    }

    fn sig(s: &str) -> Signal {
        Signal::from_chronological(&bits(s))
    }

    #[test]
    fn matches_at_a_cyclic_shift() {
        let m = Matcher::new(&[bits("0011"), bits("0111")], 0);
        assert_eq!(m.find(&sig("1001")), Some(0));
        assert_eq!(m.find(&sig("1110")), Some(1));
        assert_eq!(m.find(&sig("1111")), None);
    }

    #[test]
    fn first_sequence_in_file_order_wins() {
        let m = Matcher::new(&[bits("0101"), bits("0011"), bits("1010")], 0);
        assert_eq!(m.find(&sig("1010")), Some(0));
    }

    #[test]
    fn quirk_empty_signal_matches_sequence_zero() {
        let m = Matcher::new(&[bits("0011"), bits("0111")], 0);
        assert_eq!(m.find(&Signal::default()), Some(0));
    }

    #[test]
    fn short_signals_match_permissively() {
        let m = Matcher::new(&[bits("000111"), bits("010101")], 0);
        assert_eq!(m.find(&sig("01")), Some(0));
        assert_eq!(m.find(&sig("1010")), Some(1));
    }

    #[test]
    fn allowed_bit_errors() {
        let m0 = Matcher::new(&[bits("000111")], 0);
        let m1 = Matcher::new(&[bits("000111")], 1);
        assert_eq!(m0.find(&sig("000110")), None);
        assert_eq!(m1.find(&sig("000110")), Some(0));
        assert_eq!(m1.find(&sig("101010")), None);
    }
}

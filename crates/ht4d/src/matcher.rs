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
    sequences: Vec<Shifts>,
    allowed_ber: u32,
}

/// One sequence, cyclically extended, as a window per shift.
#[derive(Debug, Clone)]
struct Shifts {
    /// Length of the extended sequence (`2 · len − 1`).
    ext_len: usize,
    /// Per shift `i`: bit `j` is extended bit `i + j` (0 past its end), so a shift is
    /// compared with a signal in one XOR.
    windows: Vec<u64>,
}

impl Matcher {
    /// Build the matcher from sequences in time order.
    ///
    /// Every sequence gets as many shifts as the first one has bits (the reference's loop
    /// bound; a validated configuration has sequences of one length).
    pub fn new(sequences: &[Vec<bool>], allowed_ber: u32) -> Self {
        let shifts = sequences.first().map_or(0, Vec::len);
        let sequences = sequences
            .iter()
            .map(|s| {
                let mut ext = s.clone();
                ext.extend_from_slice(&s[..s.len().saturating_sub(1)]);
                let windows = (0..shifts)
                    .map(|i| {
                        let bits = ext.get(i..).unwrap_or(&[]).iter().take(64);
                        bits.enumerate()
                            .filter(|&(_, &b)| b)
                            .fold(0u64, |w, (j, _)| w | 1 << j)
                    })
                    .collect();
                Shifts {
                    ext_len: ext.len(),
                    windows,
                }
            })
            .collect();
        Self {
            sequences,
            allowed_ber,
        }
    }

    /// Heap bytes held by the shift windows.
    pub fn heap_bytes(&self) -> usize {
        self.sequences
            .iter()
            .map(|s| s.windows.capacity() * 8)
            .sum::<usize>()
            + self.sequences.capacity() * size_of::<Shifts>()
    }

    /// Index of the first matching sequence, or `None` (upstream −1).
    ///
    /// An empty signal matches sequence 0 (quirk 5). A signal bit compared past the end of an
    /// extended sequence is an error (where the reference throws; validated configurations,
    /// whose sequences are at least as long as any signal, never get there).
    pub fn find(&self, signal: &Signal) -> Option<usize> {
        let n = signal.len();
        let mask = low_bits(n);
        // Chronological bit j (0 = oldest) is bit n − 1 − j of the by-age bits.
        let chrono = match n {
            0 => 0,
            _ => signal.by_age().reverse_bits() >> (64 - n),
        };
        let ber = self.allowed_ber;
        self.sequences.iter().position(|seq| {
            // The shifts whose n bits all lie inside the extended sequence, then the others.
            let inside = (seq.ext_len + 1).saturating_sub(n).min(seq.windows.len());
            let (whole, clipped) = seq.windows.split_at(inside);
            let clipped = clipped.iter().zip(inside..).map(|(&w, i)| {
                let valid = low_bits(seq.ext_len.saturating_sub(i));
                ((w ^ chrono) & valid | !valid) & mask
            });
            let mut whole = whole.iter().map(|&w| (w ^ chrono) & mask);
            if ber == 0 {
                whole.any(|e| e == 0) || { clipped }.any(|e| e == 0)
            } else {
                whole.any(|e| e.count_ones() <= ber) || { clipped }.any(|e| e.count_ones() <= ber)
            }
        })
    }
}

/// A word with its `k` lowest bits set (all for `k ≥ 64`).
fn low_bits(k: usize) -> u64 {
    if k >= 64 {
        u64::MAX
    } else {
        (1u64 << k) - 1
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

    /// §10 literally: every shift of the first sequence's length, bit by bit, past the end
    /// of an extended sequence a mismatch.
    fn find_bitwise(seqs: &[Vec<bool>], ber: u32, signal: &Signal) -> Option<usize> {
        let shifts = seqs.first().map_or(0, Vec::len);
        seqs.iter().position(|s| {
            let mut ext = s.clone();
            ext.extend_from_slice(&s[..s.len().saturating_sub(1)]);
            (0..shifts).any(|i| {
                let errors = (0..signal.len())
                    .filter(|&j| ext.get(i + j).copied() != Some(signal.bit(j)))
                    .count();
                errors <= ber as usize
            })
        })
    }

    #[test]
    fn word_windows_agree_with_bitwise_matching() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move |m: u64| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 33) % m
        };
        let mut matched = 0;
        for _ in 0..3000 {
            // Lengths from 1 to 70 (some unequal, some shorter than the signal), few sequences.
            let first = 1 + next(70) as usize;
            let count = 1 + next(4) as usize;
            let seqs: Vec<Vec<bool>> = (0..count)
                .map(|k| {
                    let len = if k > 0 && next(4) == 0 {
                        1 + next(70) as usize
                    } else {
                        first
                    };
                    (0..len).map(|_| next(2) == 1).collect()
                })
                .collect();
            let ber = next(3) as u32;
            let m = Matcher::new(&seqs, ber);
            for _ in 0..8 {
                // A rotation of a sequence now and then, so matches occur.
                let len = next(65) as usize;
                let bits: Vec<bool> = if next(2) == 0 {
                    let s = &seqs[next(count as u64) as usize];
                    let at = next(s.len() as u64) as usize;
                    (0..len)
                        .map(|j| s[(at + j) % s.len()] ^ (next(12) == 0))
                        .collect()
                } else {
                    (0..len).map(|_| next(2) == 1).collect()
                };
                let signal = Signal::from_chronological(&bits);
                let expect = find_bitwise(&seqs, ber, &signal);
                matched += usize::from(expect.is_some());
                assert_eq!(
                    m.find(&signal),
                    expect,
                    "{seqs:?} ber {ber} signal {bits:?}"
                );
            }
        }
        assert!(matched > 2000, "the cases must match often ({matched})");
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

// SPDX-License-Identifier: MIT OR Apache-2.0
//! A built-in blink-sequence set for the twin (`run --twin`, `demo`), made by a small search.
//!
//! The board flies with the sequence file of the configuration. The twin needs a set that both
//! the scene and the tracker use, and the repository carries no copy of upstream's files, so
//! the set is generated: 14-bit words (the FPGA launch file's accumulator length) with six to
//! eight ones, no run longer than three bits (cyclically, so any phase is as good as another), and a
//! Hamming distance of at least three between every cyclic shift of two different words, which
//! is what makes a retrieved signal of unknown phase identify one sequence.

/// Bits per sequence.
pub const LENGTH: u32 = 14;
/// Sequences in the set (what the greedy search finds under these constraints).
pub const COUNT: usize = 20;
const MIN_DISTANCE: u32 = 3;
const MAX_RUN: u32 = 3;
/// Ones per word: about half, so that on and off frames balance.
const ONES: std::ops::RangeInclusive<u32> = 6..=8;

fn rotate(w: u32, s: u32) -> u32 {
    let mask = (1 << LENGTH) - 1;
    ((w << s) | (w >> (LENGTH - s))) & mask
}

fn longest_cyclic_run(w: u32) -> u32 {
    // Two copies side by side see every run that wraps around.
    let doubled = u64::from(w) << LENGTH | u64::from(w);
    let (mut best, mut run, mut prev) = (0, 0, None);
    for i in 0..2 * LENGTH {
        let bit = doubled >> i & 1;
        run = if Some(bit) == prev { run + 1 } else { 1 };
        prev = Some(bit);
        best = best.max(run);
    }
    best.min(LENGTH)
}

fn distance_any_shift(a: u32, b: u32) -> u32 {
    (0..LENGTH)
        .map(|s| (rotate(a, s) ^ b).count_ones())
        .min()
        .unwrap_or(0)
}

/// The set, as words (bit `LENGTH-1-j` is bit `j` of the sequence, oldest first).
pub fn words() -> Vec<u32> {
    let mut chosen: Vec<u32> = Vec::new();
    for w in 0..1u32 << LENGTH {
        if chosen.len() == COUNT {
            break;
        }
        // One representative per rotation class: the smallest rotation.
        let canonical = (0..LENGTH).all(|s| rotate(w, s) >= w);
        if !canonical || !ONES.contains(&w.count_ones()) || longest_cyclic_run(w) > MAX_RUN {
            continue;
        }
        // A word equal to one of its own shifts would have an ambiguous phase.
        if (1..LENGTH).any(|s| rotate(w, s) == w) {
            continue;
        }
        if chosen
            .iter()
            .all(|&c| distance_any_shift(w, c) >= MIN_DISTANCE)
        {
            chosen.push(w);
        }
    }
    chosen
}

/// The set in the upstream file format (`1,0,1,…` per line).
pub fn text() -> String {
    let mut out = String::from(
        "# uvdar-hps built-in set: 14 bits, 6-8 ones, runs <= 3, HD >= 3 over shifts\n",
    );
    for w in words() {
        let bits: Vec<&str> = (0..LENGTH)
            .rev()
            .map(|i| if w >> i & 1 == 1 { "1" } else { "0" })
            .collect();
        out.push_str(&bits.join(","));
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_set_has_the_promised_properties() {
        let w = words();
        assert_eq!(w.len(), COUNT, "the search must find a full set");
        for (i, &a) in w.iter().enumerate() {
            assert!(ONES.contains(&a.count_ones()));
            assert!(longest_cyclic_run(a) <= MAX_RUN, "{a:014b}");
            for &b in &w[i + 1..] {
                assert!(
                    distance_any_shift(a, b) >= MIN_DISTANCE,
                    "{a:014b} {b:014b}"
                );
            }
        }
    }

    #[test]
    fn run_length_sees_wrapping_runs() {
        assert_eq!(longest_cyclic_run(0b11_0010_0110_0101), 3);
        assert_eq!(longest_cyclic_run(0b10_1010_1010_1010), 1);
    }

    #[test]
    fn text_parses_with_both_parsers() {
        let t = text();
        let ht = ht4d::parse_sequences(&t, ht4d::SequenceFormat::default()).unwrap();
        assert_eq!(ht.len(), COUNT);
        assert!(ht.iter().all(|s| s.len() == LENGTH as usize));
        #[cfg(feature = "twin")]
        assert_eq!(fpga_twin::Sequences::parse(&t, false).unwrap().len(), COUNT);
    }
}

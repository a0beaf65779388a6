// SPDX-License-Identifier: MIT OR Apache-2.0
//! The scene generator is a pure function of its configuration and the frame number: rendering
//! in any order, in two scene instances, gives the same bytes, and a fixed seed keeps giving
//! the bytes pinned here (so recorded expectations stay valid). If the generator is changed on
//! purpose, update the pinned hashes and say so in the commit.

mod common;

#[cfg(test)]
mod tests {
    use crate::common::scene;

    /// FNV-1a over the frame's pixels.
    fn fnv(bytes: &[u8]) -> u64 {
        bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
            (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
        })
    }

    #[test]
    fn frames_do_not_depend_on_render_order_or_instance() {
        let (a, b) = (scene(2024), scene(2024));
        let forward: Vec<u64> = (0..8).map(|k| fnv(a.render(k).0.pixels())).collect();
        let backward: Vec<u64> = (0..8).rev().map(|k| fnv(b.render(k).0.pixels())).collect();
        assert_eq!(forward, backward.into_iter().rev().collect::<Vec<_>>());
        assert_eq!(a.truth(5), b.truth(5));
    }

    #[test]
    fn a_fixed_seed_keeps_its_frames() {
        let s = scene(2024);
        let got: Vec<u64> = [0, 99]
            .iter()
            .map(|&k| fnv(s.render(k).0.pixels()))
            .collect();
        assert_eq!(got, PINNED, "scene(2024) frames changed");
    }

    // x86_64 glibc; another libm may round exp/sin differently in the last ulp (docs/twin.md).
    const PINNED: [u64; 2] = [0x9be9_162e_3056_67b5, 0x1612_f6e0_4029_3ff1];
}

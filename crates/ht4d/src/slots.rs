// SPDX-License-Identifier: MIT OR Apache-2.0
//! Indexing without bounds checks where a power of two makes it free.

/// Storage of the hot loops (the row engine's vote keys, the block bound's
/// counters, the touched bitmap). On a power-of-two array the index is masked instead of
/// bounds-checked (one `and` instead of a compare and branch per access, in the hot loop);
/// callers guarantee the index is in range, so the mask never changes it.
pub(crate) trait Slots {
    fn at(&mut self, i: usize) -> &mut u32;
}

impl Slots for [u32] {
    fn at(&mut self, i: usize) -> &mut u32 {
        &mut self[i]
    }
}

impl<const N: usize> Slots for [u32; N] {
    fn at(&mut self, i: usize) -> &mut u32 {
        const { assert!(N.is_power_of_two()) };
        &mut self[i & (N - 1)]
    }
}

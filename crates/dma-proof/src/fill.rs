// SPDX-License-Identifier: MIT OR Apache-2.0
//! Initial contents of a memory region: used by the proof's cases and by the self-test's
//! loopback (which is built without the proof).

/// Initial contents of a region.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fill {
    /// Pseudo-random bytes from this seed (xorshift32), so stale data never matches.
    Random(u32),
    /// One byte repeated (canaries around destinations).
    Byte(u8),
}

impl Fill {
    /// The `len` bytes of this fill.
    pub fn bytes(self, len: usize) -> Vec<u8> {
        match self {
            Fill::Byte(b) => vec![b; len],
            Fill::Random(seed) => {
                let mut x = seed | 1;
                (0..len)
                    .map(|_| {
                        x ^= x << 13;
                        x ^= x >> 17;
                        x ^= x << 5;
                        (x >> 24) as u8
                    })
                    .collect()
            }
        }
    }
}

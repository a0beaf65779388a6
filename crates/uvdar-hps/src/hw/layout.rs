// SPDX-License-Identifier: MIT OR Apache-2.0
//! How the daemon divides its u-dma-buf: frame ring, detection ring, DMA microcode.
//!
//! Frame slots are page aligned so that a slot's cache maintenance never touches a neighbour;
//! the detection slots hold the worst case of the post-processing limits (every sun word kept)
//! plus the terminator.

/// Bytes of one frame.
pub const FRAME_BYTES: usize = fpga_regs::map::FRAME_BYTES;
const PAGE: usize = 4096;

const fn page_up(n: usize) -> usize {
    n.div_ceil(PAGE) * PAGE
}

/// Offsets inside the u-dma-buf.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    slots: usize,
}

impl Layout {
    /// Words per detection slot, terminator included (6000 sun points + markers + margin).
    pub const DET_SLOT_WORDS: u16 = 8192;
    /// Detection slots (the FPGA writes them round-robin).
    pub const DET_SLOTS: u8 = 4;
    /// Bytes reserved for DMA-330 microcode.
    pub const CODE_BYTES: usize = PAGE;

    /// A layout with `slots` frame slots (at least 2).
    pub fn new(slots: usize) -> Self {
        Self {
            slots: slots.max(2),
        }
    }

    /// Frame slots.
    pub fn slots(&self) -> usize {
        self.slots
    }

    /// Distance between frame slots.
    pub const fn slot_stride() -> usize {
        page_up(FRAME_BYTES)
    }

    /// Offset of frame slot `i`.
    pub fn slot_offset(&self, i: usize) -> usize {
        i * Self::slot_stride()
    }

    /// Offset of detection slot 0.
    pub fn det_offset(&self) -> usize {
        self.slots * Self::slot_stride()
    }

    /// Offset of the microcode area.
    pub fn code_offset(&self) -> usize {
        self.det_offset() + page_up(Self::DET_SLOT_WORDS as usize * 4 * Self::DET_SLOTS as usize)
    }

    /// Bytes needed in all.
    pub fn total(&self) -> usize {
        self.code_offset() + Self::CODE_BYTES
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_are_page_aligned_and_disjoint() {
        let l = Layout::new(8);
        assert_eq!(Layout::slot_stride(), 364_544);
        assert_eq!(l.slot_offset(1) % PAGE, 0);
        assert!(l.slot_offset(7) + FRAME_BYTES <= l.det_offset());
        assert_eq!(l.det_offset() % PAGE, 0);
        assert_eq!(l.code_offset() - l.det_offset(), 8192 * 4 * 4);
        assert_eq!(l.total(), 8 * 364_544 + 131_072 + 4096);
        // The default 32 MiB u-dma-buf holds the default ring with room to spare.
        assert!(l.total() < 32 << 20);
        assert_eq!(Layout::new(0).slots(), 2);
    }
}

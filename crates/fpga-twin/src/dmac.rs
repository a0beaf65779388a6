// SPDX-License-Identifier: MIT OR Apache-2.0
//! The HPS DMA-330 as the twin runs it: `dma330::sim::Dmac` over the twin's physical memory,
//! synchronised with the secure register frame at 0xFFE0_1000 in `DEVROOT/mem`.
//!
//! The daemon drives the DMAC with plain stores into that frame. Each poll copies the frame,
//! lets [`Dmac::sync_window`] apply what changed (INTEN, INTCLR, and the `DBGCMD` doorbell,
//! which the twin keeps at `DBGCMD_IDLE` so the driver's write of 0 is visible) and run the
//! channels, then writes back only the words whose value the model changed — never
//! `DBGINST0/1` — so a store the daemon makes meanwhile to another word is not overwritten.
//! Event lines that rose become "dmaN" interrupt records.

use dma330::interp::Config;
use dma330::sim::Dmac;
use fpga_regs::{BusError, MmioRegion};

use crate::physmem::PhysMem;

/// Words in the 4 KiB register frame.
const FRAME_WORDS: usize = 1024;

/// The DMAC model and its register window.
#[derive(Debug)]
pub struct DmaModel {
    dmac: Dmac<PhysMem>,
    window: MmioRegion,
    before: Vec<u32>,
    after: Vec<u32>,
}

impl DmaModel {
    /// A DMAC in reset state mastering `mem`, publishing its registers into `window` (the
    /// mapped secure frame).
    pub fn new(mem: PhysMem, window: MmioRegion) -> Result<Self, BusError> {
        let mut m = Self {
            dmac: Dmac::new(mem, Config::cyclone_v()),
            window,
            before: vec![0; FRAME_WORDS],
            after: vec![0; FRAME_WORDS],
        };
        // First publication: reset register values, DBGCMD idle.
        m.dmac.sync_window(&mut m.after)?;
        m.window.write_words(0, &m.after)?;
        Ok(m)
    }

    /// Synchronise once; returns the DMA event lines (bit n = event n) that rose.
    pub fn poll(&mut self) -> Result<u32, BusError> {
        self.window.read_words(0, &mut self.before)?;
        self.after.copy_from_slice(&self.before);
        self.dmac.sync_window(&mut self.after)?;
        for (i, (&b, &a)) in self.before.iter().zip(&self.after).enumerate() {
            let off = i * 4;
            if a != b && off != dma330::regs::DBGINST0 && off != dma330::regs::DBGINST1 {
                self.window.write_words(off, &[a])?;
            }
        }
        Ok(self.dmac.take_raised())
    }

    /// Instructions executed by the channels so far.
    pub fn steps(&self) -> u64 {
        self.dmac.steps()
    }
}

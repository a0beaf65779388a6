// SPDX-License-Identifier: MIT OR Apache-2.0
//! The FPGA register block in passive shared memory, and how the twin keeps its semantics.
//!
//! The daemon's loads and stores reach the mapped `mem` file without the twin seeing them, so
//! the twin polls the block and reconciles:
//! - **read-only** registers (ID, VERSION, STATUS, counters, DET_LAST, ...) and unused offsets
//!   are owned by the twin: a value found changed (a stray daemon write) is put back, as the
//!   FPGA ignores such writes;
//! - **read-write** registers (CONTROL, THRESHOLDS, DET_BUF_*, IRQ_MASK, SCRATCH) are the
//!   daemon's; the twin reads them when it needs them (thresholds at frame start);
//! - **REPLAY_FRAME** is a doorbell: a changed value starts processing the replay frame
//!   (so consecutive submissions must use different numbers, as the daemon numbers frames);
//! - **IRQ_EDGE (W1C)** and the level lines: an enabled source's event *asserts* its line
//!   (IRQ_STATUS shows it) until the daemon clears it by writing its bit to IRQ_EDGE, as the
//!   FPGA's level interrupt stays high until acknowledged. The asserted bits of enabled sources
//!   are not published in IRQ_EDGE itself (a write of 1s must differ from what memory holds
//!   to be seen: the one concession to passive shared memory), so any daemon write of 1s is
//!   seen and applied. Events of disabled sources stay latched and are published; clearing
//!   one is seen only if the written value differs from the latched set;
//! - **DET_OVERFLOWS (read-to-clear)**: a read cannot be seen at all, so the twin's counter
//!   counts truncated frames since CONTROL.RUN rose and is never cleared by reads.

use fpga_regs::regmap::{self, Access, Register};
use fpga_regs::{BusError, MmioRegion, RegisterBus};

const WORDS: usize = regmap::REGS_SIZE / 4;

/// The register block, with the twin's view of who owns which word.
#[derive(Debug)]
pub struct RegFile {
    bus: MmioRegion,
    /// Values of twin-owned words (read-only, read-to-clear, W1C, unused); `None` = daemon's.
    owned: [Option<u32>; WORDS],
    /// Latched IRQ_EDGE bits (events of disabled sources).
    edge: u32,
    /// Asserted lines of enabled sources, not yet cleared by the daemon.
    asserted: u32,
    /// Last REPLAY_FRAME value acted on.
    replay_seen: u32,
}

/// What a poll found the daemon changed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PollResult {
    /// REPLAY_FRAME changed to this value.
    pub replay_doorbell: Option<u32>,
    /// Stray writes to read-only registers that were undone.
    pub restored: u32,
    /// IRQ_EDGE bits the daemon acknowledged.
    pub acked: u32,
}

impl RegFile {
    /// Take over the block mapped by `bus` (at `map::REGS_PHYS`) and put every register at its
    /// reset value.
    pub fn reset(bus: MmioRegion) -> Result<Self, BusError> {
        let mut owned = [Some(0); WORDS];
        for r in regmap::REGISTERS {
            owned[r.offset / 4] = match r.access {
                Access::ReadWrite => None,
                _ => Some(r.reset),
            };
        }
        for (i, o) in owned.iter().enumerate() {
            let reset = regmap::register_at(i * 4).map_or(0, |r| r.reset);
            bus.write32(i * 4, o.unwrap_or(reset))?;
        }
        Ok(Self {
            bus,
            owned,
            edge: 0,
            asserted: 0,
            replay_seen: 0,
        })
    }

    /// Read a register (the daemon's current value for read-write ones).
    pub fn get(&self, reg: Register) -> Result<u32, BusError> {
        match self.owned[reg.offset / 4] {
            Some(v) => Ok(v),
            None => self.bus.read32(reg.offset),
        }
    }

    /// Set a twin-owned register (read-only, read-to-clear); ignored for read-write ones.
    pub fn set(&mut self, reg: Register, value: u32) -> Result<(), BusError> {
        let slot = &mut self.owned[reg.offset / 4];
        if slot.is_some() && reg.access != Access::WriteOneToClear {
            *slot = Some(value);
            self.bus.write32(reg.offset, value)?;
        }
        Ok(())
    }

    /// Latch `bits` in IRQ_EDGE (for sources whose interrupt is disabled).
    pub fn latch(&mut self, bits: u32) -> Result<(), BusError> {
        self.edge |= bits;
        self.publish_edge()
    }

    /// Assert the lines of enabled sources `bits` (until the daemon clears them).
    pub fn assert_lines(&mut self, bits: u32) -> Result<(), BusError> {
        self.asserted |= bits;
        self.publish_edge()
    }

    /// The asserted lines (enabled sources not cleared yet, and latched ones now enabled),
    /// as IRQ_STATUS shows them.
    pub fn asserted(&self) -> Result<u32, BusError> {
        Ok((self.asserted | self.edge) & self.irq_mask()?)
    }

    /// Clear latched IRQ_EDGE bits (CONTROL.RUN rising, or an acknowledged event).
    pub fn clear_latched(&mut self, bits: u32) -> Result<(), BusError> {
        self.edge &= !bits;
        self.publish_edge()
    }

    fn publish_edge(&mut self) -> Result<(), BusError> {
        let mask = self.bus.read32(regmap::IRQ_MASK.offset)?;
        self.owned[regmap::IRQ_EDGE.offset / 4] = Some(self.edge);
        self.bus.write32(regmap::IRQ_EDGE.offset, self.edge)?;
        self.set(regmap::IRQ_STATUS, (self.edge | self.asserted) & mask)
    }

    /// Reconcile the block with what the daemon wrote since the last poll.
    pub fn poll(&mut self) -> Result<PollResult, BusError> {
        let mut res = PollResult::default();
        let edge_word = regmap::IRQ_EDGE.offset / 4;
        for i in 0..WORDS {
            let Some(want) = self.owned[i] else { continue };
            let found = self.bus.read32(i * 4)?;
            if found == want {
                continue;
            }
            if i == edge_word {
                // A W1C write: the value now in memory is the set of bits written as 1.
                res.acked |= found & (self.edge | self.asserted);
                self.edge &= !found;
                self.asserted &= !found;
                self.publish_edge()?;
            } else {
                res.restored += 1;
                self.bus.write32(i * 4, want)?;
            }
        }
        let replay = self.bus.read32(regmap::REPLAY_FRAME.offset)?;
        if replay != self.replay_seen {
            self.replay_seen = replay;
            res.replay_doorbell = Some(replay);
        }
        // IRQ_STATUS follows the mask the daemon may have changed.
        let mask = self.bus.read32(regmap::IRQ_MASK.offset)?;
        self.set(regmap::IRQ_STATUS, (self.edge | self.asserted) & mask)?;
        Ok(res)
    }

    /// The current interrupt mask.
    pub fn irq_mask(&self) -> Result<u32, BusError> {
        self.bus.read32(regmap::IRQ_MASK.offset)
    }
}

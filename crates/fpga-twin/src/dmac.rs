// SPDX-License-Identifier: MIT OR Apache-2.0
//! The HPS DMA-330 as the twin runs it: `dma330::sim::Dmac` over the twin's physical memory,
//! synchronised with the secure register frame at 0xFFE0_1000 in `DEVROOT/mem`.
//!
//! The daemon drives the DMAC with plain stores into that frame. Each poll takes a snapshot of
//! the frame, lets [`Dmac::sync_window`] apply what changed (INTEN, INTCLR, and the `DBGCMD`
//! doorbell, which the twin keeps at `DBGCMD_IDLE` so the driver's write of 0 is visible) and
//! run the channels, then writes back only the words whose value the model changed — never
//! `DBGINST0/1` or `DBGCMD` — so a store the daemon makes meanwhile to another word is not
//! overwritten. Event lines that rose become "dmaN" interrupt records.
//!
//! **Snapshot order** (the cause of issue 17's jammed DMA): the driver stores `INTCLR` (clear
//! this run's completion flag) before it rings `DBGCMD`. A snapshot read in offset order could
//! read `INTCLR` (0x02C) before that store and `DBGCMD` (0xD04) after the doorbell: the run then
//! executed, set its flag, and the stale `INTCLR` — applied by the *next* poll — cleared it, so
//! the channel stood stopped at the end of the frame without its completion flag and the
//! daemon waited for ever. The doorbell is therefore read first, then (after a fence) every
//! other word, so a doorbell seen implies that every store the driver made before it is seen.
//!
//! **DBGSTATUS**: the real PL330 reads busy while a debug instruction executes. The twin cannot
//! see the daemon's `DBGCMD` store when it happens (passive shared memory); it publishes
//! `DBGSTATUS` = busy from the moment it takes the doorbell until the instruction has run and
//! its results are published, and consumes the doorbell (`DBGCMD_IDLE`) at once, so a second
//! command stored after that is kept for the next poll rather than lost.

use std::sync::atomic::{fence, Ordering};

use dma330::interp::Config;
use dma330::regs;
use dma330::sim::{Dmac, DBGCMD_IDLE};
use fpga_regs::{BusError, MmioRegion, RegisterBus};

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
    /// Completions still to withhold (fault injection).
    withhold: u32,
    /// Completions withheld so far.
    withheld: u64,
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
            withhold: 0,
            withheld: 0,
        };
        // First publication: reset register values, DBGCMD idle.
        m.dmac.sync_window(&mut m.after)?;
        m.window.write_words(0, &m.after)?;
        Ok(m)
    }

    /// Withhold the next `n` completions: the channel runs its program to the end and stops,
    /// but its event flag is cleared and no interrupt is raised (a lost completion).
    pub fn withhold_completions(&mut self, n: u32) {
        self.withhold = self.withhold.saturating_add(n);
    }

    /// Completions withheld so far.
    pub fn withheld(&self) -> u64 {
        self.withheld
    }

    /// Synchronise once; returns the DMA event lines (bit n = event n) that rose.
    pub fn poll(&mut self) -> Result<u32, BusError> {
        self.poll_with(&mut |_| {})
    }

    /// [`Self::poll`] calling `between(i)` before the snapshot reads word `i` (tests: a daemon
    /// store at any point of the snapshot).
    fn poll_with(&mut self, between: &mut dyn FnMut(usize)) -> Result<u32, BusError> {
        let cmd = self.window.read32(regs::DBGCMD)?;
        let doorbell = cmd != DBGCMD_IDLE;
        if doorbell {
            self.window.write32(regs::DBGSTATUS, 1)?;
            self.window.write32(regs::DBGCMD, DBGCMD_IDLE)?;
        }
        fence(Ordering::SeqCst);
        for i in 0..FRAME_WORDS {
            between(i);
            self.before[i] = self.window.read32(i * 4)?;
        }
        // Act on the doorbell as read first; a later one waits for the next poll.
        self.before[regs::DBGCMD / 4] = cmd;
        self.after.copy_from_slice(&self.before);
        self.dmac.sync_window(&mut self.after)?;
        let mut raised = self.dmac.take_raised();
        if raised != 0 && self.withhold > 0 {
            self.withhold -= 1;
            self.withheld += 1;
            self.dmac.write32(regs::INTCLR, raised)?;
            for off in [regs::INT_EVENT_RIS, regs::INTMIS] {
                self.after[off / 4] = self.dmac.read32(off)?;
            }
            raised = 0;
        }
        for (i, (&b, &a)) in self.before.iter().zip(&self.after).enumerate() {
            let off = i * 4;
            let skip = matches!(
                off,
                regs::DBGINST0 | regs::DBGINST1 | regs::DBGCMD | regs::DBGSTATUS
            );
            if a != b && !skip {
                self.window.write32(off, a)?;
            }
        }
        if doorbell {
            fence(Ordering::SeqCst);
            self.window
                .write32(regs::DBGSTATUS, self.after[regs::DBGSTATUS / 4])?;
        }
        Ok(raised)
    }

    /// Level of the event interrupt lines (INTMIS): bit n = "dmaN" asserted.
    pub fn irq_lines(&self) -> u32 {
        self.dmac.irq_lines()
    }

    /// Instructions executed by the channels so far.
    pub fn steps(&self) -> u64 {
        self.dmac.steps()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Fixture {
        dir: std::path::PathBuf,
        model: DmaModel,
        daemon: MmioRegion,
    }

    const PROGRAM: u64 = 0x1000;

    fn fixture(tag: &str) -> Fixture {
        let (path, file) =
            crate::physmem::tests::temp_mem_file(&format!("dmac-{tag}"), crate::devroot::MEM_SIZE);
        let dir = path.parent().unwrap().to_path_buf();
        let mem = PhysMem::new(file, &path, &[]).unwrap();
        // DMASEV 0; DMAEND: the completion of a (trivial) copy.
        mem.write(PROGRAM, &[0x34, 0x00, 0x00, 0x00]).unwrap();
        let open = || {
            MmioRegion::open_with(
                &path,
                fpga_regs::map::DMA330_SECURE.base,
                4096,
                fpga_regs::Caching::Cached,
            )
            .unwrap()
        };
        let model = DmaModel::new(mem, open()).unwrap();
        Fixture {
            dir,
            model,
            daemon: open(),
        }
    }

    /// The driver's start sequence (dma330::driver::Driver::start) as plain stores.
    fn start(w: &MmioRegion) {
        w.write32(regs::INTEN, 1).unwrap();
        w.write32(regs::INTCLR, 1).unwrap();
        w.write32(regs::DBGINST0, regs::dbginst0_manager(0xa0, 0))
            .unwrap();
        w.write32(regs::DBGINST1, PROGRAM as u32).unwrap();
        w.write32(regs::DBGCMD, 0).unwrap();
    }

    fn flag(w: &MmioRegion) -> bool {
        w.read32(regs::INT_EVENT_RIS).unwrap() & 1 != 0
    }

    #[test]
    fn a_start_stored_at_any_point_of_the_snapshot_keeps_its_completion_flag() {
        let mut f = fixture("race");
        for at in (0..FRAME_WORDS)
            .step_by(7)
            .chain([10, 11, 12, 832, 833, 834])
        {
            // The previous run's completion was checked: its flag is cleared by the daemon.
            f.daemon.write32(regs::INTCLR, 1).unwrap();
            for _ in 0..2 {
                f.model.poll().unwrap();
            }
            assert!(!flag(&f.daemon));
            let d = &f.daemon;
            let mut raised = f
                .model
                .poll_with(&mut |i| {
                    if i == at {
                        start(d);
                    }
                })
                .unwrap();
            for _ in 0..3 {
                raised |= f.model.poll().unwrap();
            }
            assert_eq!(raised & 1, 1, "store at word {at}: no dma0 interrupt");
            assert!(
                flag(&f.daemon),
                "store at word {at}: the channel stopped without its completion flag"
            );
            assert_eq!(f.daemon.read32(regs::DBGSTATUS).unwrap() & 1, 0);
            assert_eq!(f.daemon.read32(regs::DBGCMD).unwrap(), DBGCMD_IDLE);
        }
        std::fs::remove_dir_all(&f.dir).unwrap();
    }

    #[test]
    fn a_withheld_completion_leaves_the_channel_stopped_without_its_flag() {
        let mut f = fixture("withhold");
        f.model.withhold_completions(1);
        start(&f.daemon);
        let mut raised = 0;
        for _ in 0..3 {
            raised |= f.model.poll().unwrap();
        }
        assert_eq!(raised, 0);
        assert!(!flag(&f.daemon));
        assert_eq!(f.model.withheld(), 1);
        // The channel ran and stopped (CSR 0 = stopped).
        assert_eq!(f.daemon.read32(regs::csr(0)).unwrap() & 0xf, 0);
        start(&f.daemon);
        for _ in 0..3 {
            raised |= f.model.poll().unwrap();
        }
        assert_eq!(raised, 1, "the next run completes normally");
        assert!(flag(&f.daemon));
        std::fs::remove_dir_all(&f.dir).unwrap();
    }
}

// SPDX-License-Identifier: MIT OR Apache-2.0
//! A register-level model of the whole DMA-330, built on [`crate::interp`].
//!
//! [`Dmac`] owns a [`Memory`] (the physical address space the DMAC masters) and the register
//! file of one 4 KiB frame. It implements [`RegisterBus`], so the [`crate::driver`] runs on it
//! unchanged, and it behaves like QEMU's model: writing `DBGCMD` executes the debug
//! instruction in `DBGINST0/1` and then runs every runnable channel to completion, fault or
//! wait, before the write returns. CSR/CPC/SAR/DAR/CCR/LC, FSRD/FSRC/FTRD/FTRn,
//! INT_EVENT_RIS/INTMIS (cleared through INTCLR) and DSR read back what the run left.
//!
//! Using it from the FPGA twin:
//! - in process: `let dmac = Dmac::new(mem, Config::cyclone_v());` then forward register
//!   accesses with [`RegisterBus::read32`] / [`RegisterBus::write32`] (offsets from the frame
//!   base 0xFFE0_1000);
//! - over the twin's physical-memory file, where the daemon's accesses are plain loads and
//!   stores the twin cannot trap: call [`Dmac::sync_window`] on the mapped 4 KiB frame
//!   periodically (see there for the doorbell protocol);
//! - interrupts: [`Dmac::take_raised`] returns the event lines that rose since the last call
//!   (emit one "dmaN" interrupt record per bit), [`Dmac::irq_lines`] the current INTMIS level,
//!   [`Dmac::abort_line`] the abort interrupt;
//! - peripheral request lines: [`Dmac::set_periph_busy`] holds `DMAWFP` on a line (QEMU's
//!   GPIO-in semantics: a set line stalls), clearing it resumes the waiting channels.

use std::sync::{Mutex, MutexGuard};

use fpga_regs::bus::{check_access, BusError, RegisterBus};

mod regfile;

use self::regfile::{Inner, Manager};
use crate::interp::{ChannelState, Config, Memory, Shared};
use crate::regs;

/// The modelled DMAC. See the module documentation.
#[derive(Debug)]
pub struct Dmac<M> {
    inner: Mutex<Inner<M>>,
}

/// The value [`Dmac::sync_window`] publishes at `DBGCMD` while no command is pending.
pub const DBGCMD_IDLE: u32 = 0xffff_ffff;

impl<M: Memory> Dmac<M> {
    /// A DMAC in its reset state mastering `mem`.
    pub fn new(mem: M, cfg: Config) -> Self {
        let chans = vec![ChannelState::default(); usize::from(cfg.channels.clamp(1, 8))];
        let inner = Inner {
            cfg,
            mem,
            manager: Manager::default(),
            chans,
            shared: Shared::default(),
            dbg: [0; 2],
            raised: 0,
            steps: 0,
        };
        Dmac {
            inner: Mutex::new(inner),
        }
    }

    fn lock(&self) -> MutexGuard<'_, Inner<M>> {
        // A panic while the lock was held cannot leave the register file half-written in a
        // way later reads would misreport worse than the panic itself; keep serving.
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Run `f` on the memory (to fill buffers or check results).
    pub fn with_memory<R>(&self, f: impl FnOnce(&mut M) -> R) -> R {
        f(&mut self.lock().mem)
    }

    /// Give the memory back.
    pub fn into_memory(self) -> M {
        self.inner
            .into_inner()
            .unwrap_or_else(|p| p.into_inner())
            .mem
    }

    /// Event lines (INTMIS bits) that rose since the last call.
    pub fn take_raised(&self) -> u32 {
        std::mem::take(&mut self.lock().raised)
    }

    /// Current level of the event interrupt lines (INTMIS).
    pub fn irq_lines(&self) -> u32 {
        self.lock().shared.mis
    }

    /// Level of the abort interrupt: any thread faulting.
    pub fn abort_line(&self) -> bool {
        let s = self.lock();
        s.manager.faulting || s.chans.iter().any(|c| c.state.is_fault())
    }

    /// Instructions executed by channel threads since reset (for the twin's statistics).
    pub fn steps(&self) -> u64 {
        self.lock().steps
    }

    /// Hold (`busy = true`) or release peripheral request line `line` (0..=31); releasing runs
    /// the channels waiting in `DMAWFP`.
    pub fn set_periph_busy(&self, line: u8, busy: bool) {
        let mut s = self.lock();
        let bit = 1u32 << (line & 31);
        if busy {
            s.shared.periph_busy |= bit;
        } else {
            s.shared.periph_busy &= !bit;
        }
        s.run_all();
    }

    /// Synchronise with a register frame that lives in shared memory (the twin's `mem` file at
    /// 0xFFE0_1000), where another process reads and writes plain words.
    ///
    /// Doorbell protocol: the twin publishes `DBGCMD` as [`DBGCMD_IDLE`] and `INTCLR` as 0. On
    /// each call, a changed INTEN is applied, a non-zero INTCLR is applied, and a `DBGCMD`
    /// that no longer reads [`DBGCMD_IDLE`] (the driver wrote 0) executes `DBGINST0/1` as
    /// found in the window. Then every readable register is published into `window` (the
    /// write-only `DBGINST0/1` are left alone). A driver that writes between two calls sees
    /// results on its next read after the following call, so it must wait for completion
    /// through events or status bits, as on hardware.
    pub fn sync_window(&self, window: &mut [u32]) -> Result<(), BusError> {
        if window.len() * 4 < regs::FRAME_LEN {
            let len = window.len() * 4;
            return Err(BusError::OutOfBounds {
                offset: regs::FRAME_LEN - 4,
                len,
            });
        }
        let word = |off: usize| off / 4;
        {
            let mut s = self.lock();
            if window[word(regs::INTEN)] != s.shared.inten {
                s.write(regs::INTEN, window[word(regs::INTEN)]);
            }
            if window[word(regs::INTCLR)] != 0 {
                s.write(regs::INTCLR, window[word(regs::INTCLR)]);
            }
            let cmd = window[word(regs::DBGCMD)];
            if cmd != DBGCMD_IDLE {
                s.write(regs::DBGINST0, window[word(regs::DBGINST0)]);
                s.write(regs::DBGINST1, window[word(regs::DBGINST1)]);
                s.write(regs::DBGCMD, cmd);
            }
        }
        let s = self.lock();
        for (i, slot) in window.iter_mut().enumerate().take(regs::FRAME_LEN / 4) {
            let off = i * 4;
            *slot = match off {
                regs::DBGINST0 | regs::DBGINST1 => *slot,
                regs::DBGCMD => DBGCMD_IDLE,
                _ => s.read(off),
            };
        }
        Ok(())
    }
}

impl<M: Memory> RegisterBus for Dmac<M> {
    fn len(&self) -> usize {
        regs::FRAME_LEN
    }
    fn read32(&self, offset: usize) -> Result<u32, BusError> {
        check_access(offset, regs::FRAME_LEN)?;
        Ok(self.lock().read(offset))
    }
    fn write32(&self, offset: usize, value: u32) -> Result<(), BusError> {
        check_access(offset, regs::FRAME_LEN)?;
        self.lock().write(offset, value);
        Ok(())
    }
}

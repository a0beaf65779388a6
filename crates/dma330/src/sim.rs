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

use crate::interp::{self, ChannelState, Config, Memory, Shared};
use crate::isa::{self, Insn};
use crate::regs::{self, fault, ThreadState};

/// The manager thread (only debug-interface instructions run on it).
#[derive(Debug, Clone, Default)]
struct Manager {
    faulting: bool,
    fault: u32,
    non_secure: bool,
}

#[derive(Debug)]
struct Inner<M> {
    cfg: Config,
    mem: M,
    manager: Manager,
    chans: Vec<ChannelState>,
    shared: Shared,
    dbg: [u32; 2],
    raised: u32,
    steps: u64,
}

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

impl<M: Memory> Inner<M> {
    fn chan_index(&self, off: usize, base: usize, stride: usize) -> Option<usize> {
        let n = (off - base) / stride;
        (n < self.chans.len()).then_some(n)
    }

    fn read(&self, off: usize) -> u32 {
        let sh = &self.shared;
        match off {
            regs::DSR => {
                let state = if self.manager.faulting {
                    ThreadState::Faulting
                } else {
                    ThreadState::Stopped
                };
                u32::from(self.manager.non_secure) << 9 | state.code()
            }
            regs::INTEN => sh.inten,
            regs::INT_EVENT_RIS => sh.ris,
            regs::INTMIS => sh.mis,
            regs::FSRD => u32::from(self.manager.faulting),
            regs::FSRC => self
                .chans
                .iter()
                .enumerate()
                .filter(|(_, c)| c.state.is_fault())
                .fold(0, |acc, (i, _)| acc | 1 << i),
            regs::FTRD => self.manager.fault,
            0x040..=0x05c => self
                .chan_index(off, 0x040, 4)
                .map_or(0, |n| self.chans[n].fault),
            0x100..=0x13c => self.chan_index(off, 0x100, 8).map_or(0, |n| {
                let c = &self.chans[n];
                if off % 8 == 4 {
                    c.pc
                } else {
                    u32::from(c.non_secure) << 21
                        | u32::from(c.wfp_bits) << 14
                        | u32::from(c.wakeup) << 4
                        | c.state.code()
                }
            }),
            0x400..=0x4ff => self.chan_index(off, 0x400, 0x20).map_or(0, |n| {
                let c = &self.chans[n];
                match off % 0x20 {
                    0x00 => c.sar,
                    0x04 => c.dar,
                    0x08 => c.ccr,
                    0x0c => c.lc[0],
                    0x10 => c.lc[1],
                    _ => 0,
                }
            }),
            regs::CR0 => {
                let c = &self.cfg;
                u32::from(c.periphs > 0)
                    | u32::from(c.channels.saturating_sub(1) & 7) << 4
                    | u32::from(c.periphs.saturating_sub(1) & 0x1f) << 12
                    | u32::from(c.events.saturating_sub(1) & 0x1f) << 17
            }
            // 16 lines of 32 bytes (Cyclone V TRM §17.3).
            regs::CR1 => 0xf5,
            regs::CR3 => self.cfg.ns_events,
            regs::CR4 => self.cfg.ns_periphs,
            // QEMU's zynq value: 64-bit, 8/16 write, 8/16 read, 256-byte MFIFO [verify on HW].
            regs::CRD => 0x0fff_7f73,
            0xfe0..=0xffc => [0x30, 0x13, 0x24, 0x00, 0x0d, 0xf0, 0x05, 0xb1][(off - 0xfe0) / 4],
            _ => 0,
        }
    }

    fn write(&mut self, off: usize, value: u32) {
        match off {
            regs::INTEN => self.shared.inten = value,
            regs::INTCLR => {
                let clear = value & self.shared.inten;
                self.shared.ris &= !clear;
                self.shared.mis &= !clear;
            }
            regs::DBGINST0 => self.dbg[0] = value,
            regs::DBGINST1 => self.dbg[1] = value,
            regs::DBGCMD if value & 3 == 0 => {
                self.debug_exec();
                self.run_all();
            }
            // Everything else is read-only (QEMU logs such writes as guest errors).
            _ => {}
        }
    }

    fn debug_exec(&mut self) {
        let [d0, d1] = self.dbg;
        let on_channel = d0 & 1 != 0;
        let chan = ((d0 >> 8) & 7) as usize;
        let b = d1.to_le_bytes();
        let bytes = [(d0 >> 16) as u8, (d0 >> 24) as u8, b[0], b[1], b[2], b[3]];
        let bits = match (on_channel, chan < self.chans.len()) {
            (true, false) => Err(fault::OPERAND_INVALID),
            _ => self.debug_insn(on_channel, chan, &bytes),
        };
        let thread_exists = !on_channel || chan < self.chans.len();
        match bits {
            Err(bits) if on_channel && thread_exists => {
                self.chans[chan].raise(bits | fault::DBG_INSTR)
            }
            Err(bits) => {
                self.manager.fault |= bits | fault::DBG_INSTR;
                self.manager.faulting = true;
            }
            // As QEMU does: any fault the thread holds after a debug instruction is marked.
            Ok(()) if on_channel && self.chans[chan].fault != 0 => {
                self.chans[chan].fault |= fault::DBG_INSTR;
            }
            Ok(()) => {}
        }
    }

    /// Execute one debug instruction on the manager or channel `chan`; Err = fault bits.
    fn debug_insn(&mut self, on_channel: bool, chan: usize, bytes: &[u8; 6]) -> Result<(), u32> {
        // Only DMAGO, DMAKILL and DMASEV may be issued through the debug interface.
        let insn = match bytes[0] {
            0xa0 | 0xa2 | 0x01 | 0x34 => isa::decode(bytes).map_err(|_| fault::OPERAND_INVALID)?,
            _ => return Err(fault::UNDEF_INSTR),
        };
        match insn {
            Insn::Go { .. } if on_channel => Err(fault::UNDEF_INSTR),
            Insn::Go {
                channel,
                pc,
                non_secure,
            } => {
                let target = self
                    .chans
                    .get_mut(channel.index())
                    .ok_or(fault::OPERAND_INVALID)?;
                if target.state != ThreadState::Stopped {
                    return Err(fault::OPERAND_INVALID);
                }
                if self.manager.non_secure && !non_secure {
                    return Err(fault::DMAGO_ERR);
                }
                target.go(pc, non_secure);
                Ok(())
            }
            Insn::Kill if on_channel => {
                self.chans[chan].kill();
                Ok(())
            }
            Insn::Kill => {
                self.manager = Manager {
                    non_secure: self.manager.non_secure,
                    ..Manager::default()
                };
                Ok(())
            }
            Insn::Sev { event } => {
                let ns = if on_channel {
                    self.chans[chan].non_secure
                } else {
                    self.manager.non_secure
                };
                if event.get() >= u16::from(self.cfg.events) {
                    return Err(fault::OPERAND_INVALID);
                }
                if ns && self.cfg.ns_events & event.mask() == 0 {
                    return Err(fault::EVENT_ERR);
                }
                interp::signal_event(&mut self.shared, event.mask());
                Ok(())
            }
            _ => Err(fault::UNDEF_INSTR),
        }
    }

    /// Run all runnable channels until none makes progress (QEMU's `pl330_exec` loop).
    fn run_all(&mut self) {
        let before = self.shared.mis;
        let mut total = 0u64;
        loop {
            if total >= self.cfg.step_limit {
                // Threads that keep waking each other (SEV/WFE ping-pong) would spin forever
                // in QEMU; here they lock up like a single runaway thread does.
                for c in self.chans.iter_mut().filter(|c| c.is_runnable()) {
                    c.raise(fault::LOCKUP_ERR);
                }
                break;
            }
            let mut progress = false;
            for i in 0..self.chans.len() {
                if !self.chans[i].is_runnable() {
                    continue;
                }
                self.shared.peers_waiting = self
                    .chans
                    .iter()
                    .enumerate()
                    .filter(|(j, c)| *j != i && c.state == ThreadState::WaitingEvent)
                    .fold(0, |acc, (_, c)| acc | 1 << (c.wakeup & 31));
                let snapshot = (self.chans[i].pc, self.chans[i].state, self.shared.ris);
                let (_, steps) = interp::run(
                    &mut self.chans[i],
                    &self.cfg,
                    &mut self.shared,
                    &mut self.mem,
                );
                self.steps += steps;
                total += steps;
                progress |= snapshot != (self.chans[i].pc, self.chans[i].state, self.shared.ris);
            }
            if !progress {
                break;
            }
        }
        self.raised |= self.shared.mis & !before;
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

// SPDX-License-Identifier: MIT OR Apache-2.0
//! The model's state and its register semantics: reads, writes, debug instructions, and the
//! run-until-quiet loop over the channels.

use crate::interp::{self, ChannelState, Config, Memory, Shared};
use crate::isa::{self, Insn};
use crate::regs::{self, fault, ThreadState};

/// The manager thread (only debug-interface instructions run on it).
#[derive(Debug, Clone, Default)]
pub(super) struct Manager {
    pub(super) faulting: bool,
    pub(super) fault: u32,
    pub(super) non_secure: bool,
}

#[derive(Debug)]
pub(super) struct Inner<M> {
    pub(super) cfg: Config,
    pub(super) mem: M,
    pub(super) manager: Manager,
    pub(super) chans: Vec<ChannelState>,
    pub(super) shared: Shared,
    pub(super) dbg: [u32; 2],
    pub(super) raised: u32,
    pub(super) steps: u64,
}

impl<M: Memory> Inner<M> {
    fn chan_index(&self, off: usize, base: usize, stride: usize) -> Option<usize> {
        let n = (off - base) / stride;
        (n < self.chans.len()).then_some(n)
    }

    pub(super) fn read(&self, off: usize) -> u32 {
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

    pub(super) fn write(&mut self, off: usize, value: u32) {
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
        let [_, _, i0, i1] = d0.to_le_bytes();
        let bytes = [i0, i1, b[0], b[1], b[2], b[3]];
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
    pub(super) fn run_all(&mut self) {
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

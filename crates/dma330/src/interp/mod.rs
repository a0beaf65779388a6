// SPDX-License-Identifier: MIT OR Apache-2.0
//! Executes DMA-330 channel programs against a [`Memory`], with the semantics of QEMU's PL330
//! model (`hw/dma/pl330.c`): a started thread runs until it stops, faults or waits, in one go.
//!
//! What is modelled, instruction by instruction, as QEMU does it:
//! - loads push bytes into the channel's MFIFO, stores pop them; an AXI beat at an unaligned
//!   address moves only up to the next beat boundary, and an incrementing address advances by
//!   `beat × len − misalignment`; `DMASTZ` advances by `beat × len` (QEMU's rule);
//! - `DMALDS`/`DMALDB`/`DMASTS`/`DMASTB`/`DMALPENDS|B` are no-ops unless the request flag
//!   (set by `DMAWFP`, initially "single") matches; `DMALDS` moves one beat, `DMASTS` a burst;
//! - `DMASEV` sets the event bit in INT_EVENT_RIS and, if INTEN routes it, INTMIS; `DMAWFE`
//!   consumes an event only when it is not routed to an interrupt;
//! - operand faults leave CPC after the faulting instruction, undefined opcodes at it;
//!   `DMAEND` with bytes still in the MFIFO is a lock-up, as QEMU's stalled `DMAEND` becomes.
//!
//! Differences, all deliberate: data moves at instruction granularity (QEMU moves one beat per
//! cycle per queue, so a store whose bursts outrun its loads can fault there and not here);
//! memory outside the [`Memory`] is an AXI error (QEMU ignores bus errors); a program that
//! runs [`Config::step_limit`] instructions without stopping faults with `lockup_err` (QEMU
//! would spin forever).

mod memory;
mod state;

pub use memory::{Memory, MemoryError, VecMemory};
pub use state::{ChannelState, Config, Shared};

use crate::isa::{self, AddrReg, Cond, Insn, MovReg, WfpMode};
use crate::regs::{fault, ThreadState};
use crate::DecodeError;

/// Why [`run`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// The thread stopped (`DMAEND`, `DMAKILL`), or was not runnable.
    Stopped,
    /// The thread faulted; `fault` holds the FTR bits, `pc` the CPC.
    Faulted {
        /// FTR bits.
        fault: u32,
        /// CPC at the fault.
        pc: u32,
    },
    /// Waiting for an event that has not been signalled.
    WaitingEvent(u8),
    /// Waiting for a peripheral whose request line is busy.
    WaitingPeriph(u8),
}

/// What an executed instruction does to CPC.
enum Flow {
    /// Continue with the next instruction.
    Next,
    /// Continue at this address (a taken loop end).
    Jump(u32),
    /// Stay at this instruction and end the run (waiting, or a stalled `DMAEND`).
    Stall,
}

/// Run a channel thread until it stops, faults or waits; returns why and the steps executed.
pub fn run(
    ch: &mut ChannelState,
    cfg: &Config,
    shared: &mut Shared,
    mem: &mut dyn Memory,
) -> (Stop, u64) {
    let mut steps = 0u64;
    while ch.is_runnable() {
        if steps >= cfg.step_limit {
            ch.raise(fault::LOCKUP_ERR);
            break;
        }
        steps += 1;
        if !step(ch, cfg, shared, mem) {
            break;
        }
    }
    let stop = match ch.state {
        s if s.is_fault() => Stop::Faulted {
            fault: ch.fault,
            pc: ch.pc,
        },
        ThreadState::WaitingEvent => Stop::WaitingEvent(ch.wakeup),
        ThreadState::WaitingPeriph => Stop::WaitingPeriph(ch.wakeup),
        _ => Stop::Stopped,
    };
    (stop, steps)
}

fn fetch(pc: u32, mem: &mut dyn Memory) -> Result<Insn, (u32, usize)> {
    let mut buf = [0u8; 6];
    mem.read(pc, &mut buf[..1])
        .map_err(|_| (fault::INSTR_FETCH_ERR, 0))?;
    let len = isa::insn_len(buf[0]).ok_or((fault::UNDEF_INSTR, 0))?;
    mem.read(pc.wrapping_add(1), &mut buf[1..len])
        .map_err(|_| (fault::INSTR_FETCH_ERR, 0))?;
    isa::decode(&buf[..len]).map_err(|e| match e {
        DecodeError::Undefined { .. } => (fault::UNDEF_INSTR, 0),
        // QEMU checks operands while executing, after which CPC has moved on.
        DecodeError::InvalidOperand { .. } => (fault::OPERAND_INVALID, len),
        DecodeError::Truncated { .. } => (fault::INSTR_FETCH_ERR, 0),
    })
}

/// Execute the instruction at CPC; false when the thread stalled.
fn step(ch: &mut ChannelState, cfg: &Config, shared: &mut Shared, mem: &mut dyn Memory) -> bool {
    let pc = ch.pc;
    let insn = match fetch(pc, mem) {
        Ok(i) => i,
        Err((bits, advance)) => {
            // An instruction is at most 6 bytes long.
            #[allow(clippy::cast_possible_truncation)]
            let advance = advance as u32;
            ch.pc = pc.wrapping_add(advance);
            ch.raise(bits);
            return true;
        }
    };
    match execute(ch, cfg, shared, mem, insn) {
        // An instruction is at most 6 bytes long.
        #[allow(clippy::cast_possible_truncation)]
        Flow::Next => ch.pc = pc.wrapping_add(insn.len() as u32),
        Flow::Jump(target) => ch.pc = target,
        Flow::Stall => return false,
    }
    true
}

fn check_periph(ch: &ChannelState, cfg: &Config, p: isa::Periph) -> Result<(), u32> {
    let n = p.get();
    if n >= u16::from(cfg.periphs) {
        return Err(fault::OPERAND_INVALID);
    }
    if ch.non_secure && cfg.ns_periphs & (1 << n) == 0 {
        return Err(fault::PERIPH_ERR);
    }
    Ok(())
}

fn check_event(ch: &ChannelState, cfg: &Config, e: isa::Event) -> Result<(), u32> {
    if e.get() >= u16::from(cfg.events) {
        return Err(fault::OPERAND_INVALID);
    }
    if ch.non_secure && cfg.ns_events & e.mask() == 0 {
        return Err(fault::EVENT_ERR);
    }
    Ok(())
}

/// Whether a conditional transfer or loop end runs under the current request flag.
fn cond_holds(ch: &ChannelState, cond: Cond) -> bool {
    match cond {
        Cond::Always => true,
        Cond::Single => !ch.request_burst,
        Cond::Burst => ch.request_burst,
    }
}

/// Burst geometry of one side of the CCR: (beat bytes, beats, increment).
fn side(ccr: u32, shift: u32) -> (u32, u32, bool) {
    let v = ccr >> shift;
    (1 << ((v >> 1) & 7), ((v >> 4) & 0xf) + 1, v & 1 != 0)
}

/// The AXI beats of a burst: (address, bytes) for each, and the address after the burst.
fn beats(addr: u32, size: u32, num: u32, inc: bool) -> (Vec<(u32, u32)>, u32) {
    let mut out = Vec::with_capacity(num as usize);
    let mut a = addr;
    for _ in 0..num {
        let len = size - (a & (size - 1));
        out.push((a, len));
        if inc {
            a = a.wrapping_add(len);
        }
    }
    (out, a)
}

fn execute(
    ch: &mut ChannelState,
    cfg: &Config,
    shared: &mut Shared,
    mem: &mut dyn Memory,
    insn: Insn,
) -> Flow {
    let fail = |ch: &mut ChannelState, bits: u32| {
        ch.raise(bits);
        Flow::Next
    };
    match insn {
        Insn::AddH { reg, imm } | Insn::AdNH { reg, imm } => {
            let add = if matches!(insn, Insn::AdNH { .. }) {
                0xffff_0000 | u32::from(imm)
            } else {
                u32::from(imm)
            };
            let r = if reg == AddrReg::Sar {
                &mut ch.sar
            } else {
                &mut ch.dar
            };
            *r = r.wrapping_add(add);
            Flow::Next
        }
        Insn::End => {
            if !ch.mfifo.is_empty() {
                // QEMU's DMAEND waits for the MFIFO to drain; nothing will drain it.
                ch.raise(fault::LOCKUP_ERR);
                return Flow::Stall;
            }
            ch.state = ThreadState::Stopped;
            Flow::Next
        }
        Insn::Kill => {
            ch.kill();
            Flow::Next
        }
        Insn::FlushP { periph } => match check_periph(ch, cfg, periph) {
            Ok(()) => Flow::Next,
            Err(bits) => fail(ch, bits),
        },
        // DMAGO is for the manager thread only.
        Insn::Go { .. } => fail(ch, fault::UNDEF_INSTR),
        Insn::Ld { cond } => load(ch, cfg, mem, cond),
        Insn::LdP { cond, periph } => match check_periph(ch, cfg, periph) {
            Ok(()) => load(ch, cfg, mem, cond.cond()),
            Err(bits) => fail(ch, bits),
        },
        Insn::St { cond } => store(ch, mem, cond),
        Insn::StP { cond, periph } => match check_periph(ch, cfg, periph) {
            Ok(()) => store(ch, mem, cond.cond()),
            Err(bits) => fail(ch, bits),
        },
        Insn::StZ => store_zeros(ch, mem),
        Insn::Lp { lc, count } => {
            ch.lc[lc.index()] = u32::from(count.get()) - 1;
            Flow::Next
        }
        Insn::LpEnd {
            lc,
            cond,
            forever,
            jump,
        } => {
            if !cond_holds(ch, cond) {
                return Flow::Next;
            }
            let i = lc.index();
            if forever || ch.lc[i] != 0 {
                if !forever {
                    ch.lc[i] -= 1;
                }
                return Flow::Jump(ch.pc.wrapping_sub(u32::from(jump)));
            }
            Flow::Next
        }
        Insn::Mov { reg, imm } => {
            match reg {
                MovReg::Sar => ch.sar = imm,
                MovReg::Ccr => ch.ccr = imm,
                MovReg::Dar => ch.dar = imm,
            }
            Flow::Next
        }
        Insn::Nop | Insn::Rmb | Insn::Wmb => Flow::Next,
        Insn::Sev { event } => match check_event(ch, cfg, event) {
            Ok(()) => {
                signal_event(shared, event.mask());
                Flow::Next
            }
            Err(bits) => fail(ch, bits),
        },
        Insn::Wfe { event, .. } => {
            if let Err(bits) = check_event(ch, cfg, event) {
                return fail(ch, bits);
            }
            let bit = event.mask();
            // Same narrowing as the field: events are < 32.
            ch.wakeup = event.byte();
            if !shared.inten & shared.ris & bit != 0 {
                ch.state = ThreadState::Executing;
                if shared.peers_waiting & bit == 0 {
                    shared.ris &= !bit;
                }
                Flow::Next
            } else {
                ch.state = ThreadState::WaitingEvent;
                Flow::Stall
            }
        }
        Insn::Wfp { periph, mode } => {
            if let Err(bits) = check_periph(ch, cfg, periph) {
                return fail(ch, bits);
            }
            (ch.request_burst, ch.wfp_bits) = match mode {
                WfpMode::Single => (false, 0),
                WfpMode::Burst => (true, 1),
                WfpMode::Periph => (true, 2),
            };
            if shared.periph_busy & (1 << periph.get()) != 0 {
                ch.wakeup = periph.byte();
                ch.state = ThreadState::WaitingPeriph;
                Flow::Stall
            } else {
                ch.state = ThreadState::Executing;
                Flow::Next
            }
        }
    }
}

/// `DMASEV` semantics: the raw bit always, the interrupt bit if INTEN routes the event.
pub fn signal_event(shared: &mut Shared, bit: u32) {
    if shared.inten & bit != 0 {
        shared.mis |= bit;
    }
    shared.ris |= bit;
}

fn load(ch: &mut ChannelState, cfg: &Config, mem: &mut dyn Memory, cond: Cond) -> Flow {
    if !cond_holds(ch, cond) {
        return Flow::Next;
    }
    let (size, len, inc) = side(ch.ccr, 0);
    let num = if cond == Cond::Single { 1 } else { len };
    let (list, _) = beats(ch.sar, size, num, inc);
    let bytes: u32 = list.iter().map(|&(_, n)| n).sum();
    if cfg
        .mfifo_limit
        .is_some_and(|limit| ch.mfifo.len() as u64 + u64::from(bytes) > u64::from(limit))
    {
        ch.raise(fault::MFIFO_ERR);
        return Flow::Next;
    }
    let mut buf = [0u8; 128];
    for (addr, n) in list {
        let b = &mut buf[..n as usize];
        if mem.read(addr, b).is_err() {
            ch.raise(fault::DATA_READ_ERR);
            return Flow::Next;
        }
        ch.mfifo.extend(b.iter().copied());
    }
    if inc {
        ch.sar = ch.sar.wrapping_add(size * num - (ch.sar & (size - 1)));
    }
    Flow::Next
}

fn store(ch: &mut ChannelState, mem: &mut dyn Memory, cond: Cond) -> Flow {
    if !cond_holds(ch, cond) {
        return Flow::Next;
    }
    // QEMU stores a whole burst even for DMASTS (unlike DMALDS's single beat).
    let (size, num, inc) = side(ch.ccr, 14);
    let (list, _) = beats(ch.dar, size, num, inc);
    let mut buf = [0u8; 128];
    for (addr, n) in list {
        let n = n as usize;
        if ch.mfifo.len() < n {
            ch.raise(fault::ST_DATA_UNAVAILABLE);
            return Flow::Next;
        }
        for (slot, byte) in buf[..n].iter_mut().zip(ch.mfifo.drain(..n)) {
            *slot = byte;
        }
        if mem.write(addr, &buf[..n]).is_err() {
            ch.raise(fault::DATA_WRITE_ERR);
            return Flow::Next;
        }
    }
    if inc {
        ch.dar = ch.dar.wrapping_add(size * num - (ch.dar & (size - 1)));
    }
    Flow::Next
}

fn store_zeros(ch: &mut ChannelState, mem: &mut dyn Memory) -> Flow {
    let (size, num, inc) = side(ch.ccr, 14);
    let (list, _) = beats(ch.dar, size, num, inc);
    let zeros = [0u8; 128];
    for (addr, n) in list {
        if mem.write(addr, &zeros[..n as usize]).is_err() {
            ch.raise(fault::DATA_WRITE_ERR);
            return Flow::Next;
        }
    }
    if inc {
        ch.dar = ch.dar.wrapping_add(size * num);
    }
    Flow::Next
}

/// Convenience for tests and tools: start a fresh secure channel at `pc` with all events
/// unrouted (INTEN = 0), run it, and return its final state, why it stopped and the events it
/// signalled (INT_EVENT_RIS).
pub fn run_program(pc: u32, cfg: &Config, mem: &mut dyn Memory) -> (ChannelState, Stop, u32) {
    let mut ch = ChannelState::default();
    ch.go(pc, false);
    let mut shared = Shared::default();
    let (stop, _) = run(&mut ch, cfg, &mut shared, mem);
    (ch, stop, shared.ris)
}

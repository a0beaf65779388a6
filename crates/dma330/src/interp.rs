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

use std::collections::VecDeque;

use crate::isa::{self, AddrReg, Cond, Insn, MovReg, WfpMode};
use crate::regs::{fault, ThreadState};
use crate::DecodeError;

/// An access outside the memory.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MemoryError {
    /// No memory at this address range.
    #[error("no memory at {addr:#010x} (+{len} bytes)")]
    Unmapped {
        /// Start of the access.
        addr: u32,
        /// Length of the access.
        len: usize,
    },
}

/// The physical address space the DMAC masters.
pub trait Memory {
    /// Read `buf.len()` bytes at `addr`.
    fn read(&mut self, addr: u32, buf: &mut [u8]) -> Result<(), MemoryError>;
    /// Write `data` at `addr`.
    fn write(&mut self, addr: u32, data: &[u8]) -> Result<(), MemoryError>;
}

impl<M: Memory + ?Sized> Memory for &mut M {
    fn read(&mut self, addr: u32, buf: &mut [u8]) -> Result<(), MemoryError> {
        (**self).read(addr, buf)
    }
    fn write(&mut self, addr: u32, data: &[u8]) -> Result<(), MemoryError> {
        (**self).write(addr, data)
    }
}

/// A byte vector standing for physical memory from `base` on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VecMemory {
    /// Physical address of `bytes[0]`.
    pub base: u32,
    /// The memory contents.
    pub bytes: Vec<u8>,
}

impl VecMemory {
    /// `len` zero bytes at `base`.
    pub fn new(base: u32, len: usize) -> Self {
        VecMemory {
            base,
            bytes: vec![0; len],
        }
    }
    fn range(&self, addr: u32, len: usize) -> Result<std::ops::Range<usize>, MemoryError> {
        let start = addr.checked_sub(self.base).map(|o| o as usize);
        match start.and_then(|s| Some(s..s.checked_add(len)?)) {
            Some(r) if r.end <= self.bytes.len() => Ok(r),
            _ => Err(MemoryError::Unmapped { addr, len }),
        }
    }
    /// The bytes at `addr..addr + len` (panics outside; for tests and the twin's inspection).
    pub fn slice(&self, addr: u32, len: usize) -> &[u8] {
        &self.bytes[self.range(addr, len).unwrap_or(0..0)]
    }
}

impl Memory for VecMemory {
    fn read(&mut self, addr: u32, buf: &mut [u8]) -> Result<(), MemoryError> {
        let r = self.range(addr, buf.len())?;
        buf.copy_from_slice(&self.bytes[r]);
        Ok(())
    }
    fn write(&mut self, addr: u32, data: &[u8]) -> Result<(), MemoryError> {
        let r = self.range(addr, data.len())?;
        self.bytes[r].copy_from_slice(data);
        Ok(())
    }
}

/// Build-time configuration of the modelled DMAC (what CR0/CR3/CR4 report).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Config {
    /// Channels (1..=8).
    pub channels: u8,
    /// Events / interrupt lines (1..=32).
    pub events: u8,
    /// Peripheral request interfaces (0..=32).
    pub periphs: u8,
    /// Events usable by non-secure threads (CR3).
    pub ns_events: u32,
    /// Peripherals usable by non-secure channels (CR4).
    pub ns_periphs: u32,
    /// Instructions one run may execute before it is declared locked up.
    pub step_limit: u64,
}

impl Config {
    /// The Cyclone V HPS DMAC: 8 channels, 8 events (dma_irq0..7), 32 peripheral requests,
    /// everything secure (the system-manager reset defaults).
    pub fn cyclone_v() -> Self {
        Config {
            channels: 8,
            events: 8,
            periphs: 32,
            ns_events: 0,
            ns_periphs: 0,
            step_limit: 50_000_000,
        }
    }
    /// QEMU's `xilinx-zynq-a9` instance: 8 channels, 16 events, 4 peripheral requests.
    pub fn zynq_qemu() -> Self {
        Config {
            events: 16,
            periphs: 4,
            ..Self::cyclone_v()
        }
    }
}

impl Default for Config {
    fn default() -> Self {
        Self::cyclone_v()
    }
}

/// Controller-wide state the threads share: interrupt/event registers and request lines.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Shared {
    /// INTEN.
    pub inten: u32,
    /// INT_EVENT_RIS (QEMU's event status).
    pub ris: u32,
    /// INTMIS (QEMU's interrupt status).
    pub mis: u32,
    /// Peripheral request lines holding `DMAWFP` ("busy" in QEMU: a set bit stalls).
    pub periph_busy: u32,
    /// Events other threads are waiting for (set by the caller; `DMAWFE` leaves them pending).
    pub peers_waiting: u32,
}

/// The state of one channel thread.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelState {
    /// SAR.
    pub sar: u32,
    /// DAR.
    pub dar: u32,
    /// CCR.
    pub ccr: u32,
    /// LC0, LC1.
    pub lc: [u32; 2],
    /// CPC.
    pub pc: u32,
    /// CSR state.
    pub state: ThreadState,
    /// FTR bits.
    pub fault: u32,
    /// Running non-secure (CSR bit 21).
    pub non_secure: bool,
    /// Event or peripheral waited for (CSR bits 8:4).
    pub wakeup: u8,
    /// Request flag is "burst" (false: "single", the reset value).
    pub request_burst: bool,
    /// CSR bits 15:14 (1: last `DMAWFP` was burst, 2: periph).
    pub wfp_bits: u8,
    /// Bytes loaded but not yet stored.
    pub mfifo: VecDeque<u8>,
}

impl Default for ChannelState {
    fn default() -> Self {
        ChannelState {
            sar: 0,
            dar: 0,
            ccr: 0,
            lc: [0; 2],
            pc: 0,
            state: ThreadState::Stopped,
            fault: 0,
            non_secure: false,
            wakeup: 0,
            request_burst: false,
            wfp_bits: 0,
            mfifo: VecDeque::new(),
        }
    }
}

impl ChannelState {
    /// What `DMAGO` does to a stopped channel.
    pub fn go(&mut self, pc: u32, non_secure: bool) {
        self.pc = pc;
        self.non_secure = non_secure;
        self.state = ThreadState::Executing;
    }
    /// What `DMAKILL` does: drop MFIFO data, clear the fault, stop.
    pub fn kill(&mut self) {
        self.fault = 0;
        self.mfifo.clear();
        self.state = ThreadState::Stopped;
    }
    fn raise(&mut self, bits: u32) {
        self.fault |= bits;
        self.state = ThreadState::Faulting;
    }
    /// Whether the thread takes part in a run (executing or waiting to resume).
    pub fn is_runnable(&self) -> bool {
        matches!(
            self.state,
            ThreadState::Executing
                | ThreadState::WaitingEvent
                | ThreadState::WaitingPeriph
                | ThreadState::AtBarrier
        )
    }
}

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
            ch.pc = pc.wrapping_add(advance as u32);
            ch.raise(bits);
            return true;
        }
    };
    match execute(ch, cfg, shared, mem, insn) {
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
        Insn::Ld { cond } => load(ch, mem, cond),
        Insn::LdP { cond, periph } => match check_periph(ch, cfg, periph) {
            Ok(()) => load(ch, mem, cond.cond()),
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
            ch.wakeup = event.get() as u8;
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
                ch.wakeup = periph.get() as u8;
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

fn load(ch: &mut ChannelState, mem: &mut dyn Memory, cond: Cond) -> Flow {
    if !cond_holds(ch, cond) {
        return Flow::Next;
    }
    let (size, len, inc) = side(ch.ccr, 0);
    let num = if cond == Cond::Single { 1 } else { len };
    let (list, _) = beats(ch.sar, size, num, inc);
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

// SPDX-License-Identifier: MIT OR Apache-2.0
//! Configuration of the modelled DMAC and the state of its threads.

use std::collections::VecDeque;

use crate::regs::ThreadState;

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
    /// MFIFO bytes a channel may hold; a load that would exceed it faults with `mfifo_err`, as
    /// real hardware does. `None` (the default) follows QEMU, which never runs out.
    pub mfifo_limit: Option<u32>,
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
            mfifo_limit: None,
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
    pub(crate) fn raise(&mut self, bits: u32) {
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

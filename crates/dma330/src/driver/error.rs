// SPDX-License-Identifier: MIT OR Apache-2.0
//! Errors of the DMAC driver, with the fault bits and PCs the controller reported.

use std::time::Duration;

use fpga_regs::BusError;

use crate::regs::{fault, ThreadState};

/// Errors of the DMAC driver.
#[derive(Debug, thiserror::Error)]
pub enum DmaError {
    /// A register access failed.
    #[error("dma330 register access failed")]
    Bus {
        /// The bus error.
        #[from]
        source: BusError,
    },
    /// The window does not hold a PL330.
    #[error("not a dma-330: periph id {periph_id:#010x}, component id {component_id:#010x}")]
    NotPl330 {
        /// periph_id_3..0.
        periph_id: u32,
        /// pcell_id_3..0.
        component_id: u32,
    },
    /// A channel number beyond what CR0 reports.
    #[error("channel {channel} does not exist (the dmac has {channels})")]
    NoSuchChannel {
        /// Requested channel.
        channel: u16,
        /// Channels present.
        channels: u8,
    },
    /// An event number beyond what CR0 reports.
    #[error("event {event} does not exist (the dmac has {events})")]
    NoSuchEvent {
        /// Requested event.
        event: u16,
        /// Events present.
        events: u8,
    },
    /// The debug interface stayed busy.
    #[error("dma330 debug interface still busy after {waited:?}")]
    DebugBusy {
        /// How long the driver waited.
        waited: Duration,
    },
    /// Starting a channel that is not stopped.
    #[error("channel {channel} is busy ({state:?})")]
    ChannelBusy {
        /// The channel.
        channel: u16,
        /// Its state.
        state: ThreadState,
    },
    /// The manager thread faulted (e.g. DMAGO rejected).
    #[error("dma330 manager fault at pc {pc:#010x}: {names}", names = fault::describe(*fault))]
    ManagerFault {
        /// FTRD bits.
        fault: u32,
        /// DPC.
        pc: u32,
    },
    /// A channel thread faulted.
    #[error("channel {channel} fault at pc {pc:#010x}: {names}", names = fault::describe(*fault))]
    ChannelFault {
        /// The channel.
        channel: u16,
        /// FTRn bits.
        fault: u32,
        /// CPCn at the fault.
        pc: u32,
    },
    /// The transfer did not complete in time.
    #[error("channel {channel} not done after {waited:?} (state {state:?}, pc {pc:#010x})")]
    Timeout {
        /// The channel.
        channel: u16,
        /// How long the driver waited.
        waited: Duration,
        /// Channel state at the deadline.
        state: ThreadState,
        /// CPC at the deadline.
        pc: u32,
    },
    /// The event source failed.
    #[error("waiting for dma event {event} failed")]
    Wait {
        /// The event.
        event: u16,
        /// What the waiter reported.
        source: std::io::Error,
    },
}

// SPDX-License-Identifier: MIT OR Apache-2.0
//! User-space driver for the DMA-330 over a register window ([`RegisterBus`]).
//!
//! A channel is started through the debug interface (`platform.md` §B.4): wait until
//! DBGSTATUS is idle, write DBGINST0 with a manager-thread `DMAGO Cn`, DBGINST1 with the
//! program's **physical** address, then DBGCMD = 0. Completion is the program's `DMASEV e`
//! (see [`crate::gen::finish_with_event`]): [`Driver::start`] routes event `e` to its
//! interrupt (INTEN) and clears it, so INT_EVENT_RIS bit `e` is a fresh "done" flag that
//! [`Driver::wait`] observes through an [`EventWaiter`] (the kernel module's or the twin's
//! interrupt records) or by bounded polling. Faults are read from FSRD/FTRD and FSRC/FTRn with
//! the faulting PC; [`Driver::recover`] kills a faulted channel (the only way out of the fault
//! state). Every wait has a deadline.

use std::time::{Duration, Instant};

use fpga_regs::{BusError, RegisterBus};

mod error;
pub mod footprint;
mod wait;

pub use error::DmaError;
pub use footprint::{verify_program, Footprint, PhysRange, ProgramError};
pub use wait::{EventWaiter, Polling};

use crate::isa::{Channel, Event};
use crate::regs::{self, fault, ThreadState};

/// A snapshot of one channel's registers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelStatus {
    /// CSR state.
    pub state: ThreadState,
    /// CPC.
    pub pc: u32,
    /// FTR bits.
    pub fault: u32,
    /// SAR.
    pub sar: u32,
    /// DAR.
    pub dar: u32,
    /// CCR.
    pub ccr: u32,
}

/// How long the driver waits for the debug interface and for a killed channel to stop.
const SHORT_WAIT: Duration = Duration::from_millis(5);

/// The DMAC behind a register window.
#[derive(Debug)]
pub struct Driver<B> {
    bus: B,
    channels: u8,
    events: u8,
    periphs: u8,
    revision: u8,
}

impl<B: RegisterBus> Driver<B> {
    /// Identify the controller by its peripheral and component IDs and read its configuration.
    pub fn probe(bus: B) -> Result<Self, DmaError> {
        let id = |base: usize| -> Result<u32, DmaError> {
            (0..4).try_fold(0u32, |acc, i| {
                Ok(acc | (bus.read32(base + 4 * i)? & 0xff) << (8 * i))
            })
        };
        let (periph_id, component_id) = (id(regs::PERIPH_ID)?, id(regs::PCELL_ID)?);
        if periph_id & 0xf_ffff != regs::PERIPH_ID_PART || component_id != regs::COMPONENT_ID {
            return Err(DmaError::NotPl330 {
                periph_id,
                component_id,
            });
        }
        let cr0 = bus.read32(regs::CR0)?;
        Ok(Driver {
            channels: ((cr0 >> 4) & 7) as u8 + 1,
            periphs: if cr0 & 1 != 0 {
                ((cr0 >> 12) & 0x1f) as u8 + 1
            } else {
                0
            },
            events: ((cr0 >> 17) & 0x1f) as u8 + 1,
            revision: ((periph_id >> 20) & 0xf) as u8,
            bus,
        })
    }

    /// Channels present (CR0).
    pub fn channels(&self) -> u8 {
        self.channels
    }
    /// Events / interrupt lines present (CR0).
    pub fn events(&self) -> u8 {
        self.events
    }
    /// Peripheral request interfaces present (CR0).
    pub fn periphs(&self) -> u8 {
        self.periphs
    }
    /// Revision from periph_id (0 = r0p0: use [`crate::gen::CopyOptions::barrier_per_burst`]).
    pub fn revision(&self) -> u8 {
        self.revision
    }
    /// The register window.
    pub fn bus(&self) -> &B {
        &self.bus
    }

    fn check_channel(&self, ch: Channel) -> Result<usize, DmaError> {
        if ch.get() >= u16::from(self.channels) {
            return Err(DmaError::NoSuchChannel {
                channel: ch.get(),
                channels: self.channels,
            });
        }
        Ok(ch.index())
    }

    fn check_event(&self, e: Event) -> Result<(), DmaError> {
        if e.get() >= u16::from(self.events) {
            return Err(DmaError::NoSuchEvent {
                event: e.get(),
                events: self.events,
            });
        }
        Ok(())
    }

    /// Read a channel's status registers.
    pub fn status(&self, ch: Channel) -> Result<ChannelStatus, DmaError> {
        let n = self.check_channel(ch)?;
        let b = &self.bus;
        Ok(ChannelStatus {
            state: ThreadState::from_code(b.read32(regs::csr(n))?),
            pc: b.read32(regs::cpc(n))?,
            fault: b.read32(regs::ftr(n))?,
            sar: b.read32(regs::sar(n))?,
            dar: b.read32(regs::dar(n))?,
            ccr: b.read32(regs::ccr(n))?,
        })
    }

    /// The manager's fault, if it is faulting.
    pub fn manager_fault(&self) -> Result<Option<DmaError>, DmaError> {
        if self.bus.read32(regs::FSRD)? & 1 == 0 {
            return Ok(None);
        }
        let (fault, pc) = (self.bus.read32(regs::FTRD)?, self.bus.read32(regs::DPC)?);
        Ok(Some(DmaError::ManagerFault { fault, pc }))
    }

    /// The channel's fault, if it is faulting.
    pub fn channel_fault(&self, ch: Channel) -> Result<Option<DmaError>, DmaError> {
        let n = self.check_channel(ch)?;
        if self.bus.read32(regs::FSRC)? & (1 << n) == 0 {
            return Ok(None);
        }
        let (fault, pc) = (
            self.bus.read32(regs::ftr(n))?,
            self.bus.read32(regs::cpc(n))?,
        );
        Ok(Some(DmaError::ChannelFault {
            channel: ch.get(),
            fault,
            pc,
        }))
    }

    fn wait_debug_idle(&self) -> Result<(), DmaError> {
        let start = Instant::now();
        while self.bus.read32(regs::DBGSTATUS)? & 1 != 0 {
            if start.elapsed() > SHORT_WAIT {
                return Err(DmaError::DebugBusy {
                    waited: start.elapsed(),
                });
            }
            std::hint::spin_loop();
        }
        Ok(())
    }

    /// Issue one instruction through the debug interface (DMAGO, DMAKILL or DMASEV only).
    fn debug(&self, inst0: u32, inst1: u32) -> Result<(), DmaError> {
        self.wait_debug_idle()?;
        self.bus.write32(regs::DBGINST0, inst0)?;
        self.bus.write32(regs::DBGINST1, inst1)?;
        // The microcode and data written before this call must reach memory first.
        crate::barrier::dma_write_barrier();
        self.bus.write32(regs::DBGCMD, 0)?;
        Ok(())
    }

    /// Start channel `ch` at the program at physical address `program`, first routing
    /// `event` to its interrupt and clearing it so that [`wait`](Self::wait) sees this run's
    /// `DMASEV`.
    ///
    /// # Safety
    ///
    /// The DMAC then reads and writes physical memory on its own, outside Rust's view:
    /// - the program at `program` is complete, ends (`DMAEND`), and stays unchanged and
    ///   DMA-visible until the channel stops;
    /// - every address the program reads or writes belongs to buffers the caller owns and
    ///   does not otherwise use until the channel stops (no Rust reference to them may be
    ///   alive for the destination ranges);
    /// - caches are coherent for those ranges: u-dma-buf mapped uncached/write-combined
    ///   (`sync_mode` 1/2, `O_SYNC`), or the caller syncs (`sync_for_device` before,
    ///   `sync_for_cpu` after), or the ranges are reached through the ACP.
    #[allow(unsafe_code)] // JUSTIFICATION: starting bus-master DMA is the unsafe operation.
    pub unsafe fn start(
        &self,
        ch: Channel,
        program: u32,
        event: Option<Event>,
    ) -> Result<(), DmaError> {
        let n = self.check_channel(ch)?;
        if let Some(e) = event {
            self.check_event(e)?;
            let inten = self.bus.read32(regs::INTEN)?;
            self.bus.write32(regs::INTEN, inten | e.mask())?;
            self.bus.write32(regs::INTCLR, e.mask())?;
        }
        let state = ThreadState::from_code(self.bus.read32(regs::csr(n))?);
        if state != ThreadState::Stopped {
            return Err(DmaError::ChannelBusy {
                channel: ch.get(),
                state,
            });
        }
        // DMAGO on the manager thread, secure (ns = 0): byte0 = 0xA0, byte1 = channel.
        self.debug(regs::dbginst0_manager(0xa0, ch.byte()), program)?;
        match self.manager_fault()? {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// One non-blocking completion check, for an event loop that calls it when a "dmaN"
    /// interrupt record arrives: `Err` if the channel faulted, `Some(status)` (event cleared)
    /// once it signalled `event` and stopped, `None` while it is still running.
    pub fn check(&self, ch: Channel, event: Event) -> Result<Option<ChannelStatus>, DmaError> {
        self.check_event(event)?;
        if let Some(e) = self.channel_fault(ch)? {
            return Err(e);
        }
        let signalled = self.bus.read32(regs::INT_EVENT_RIS)? & event.mask() != 0;
        let status = self.status(ch)?;
        if signalled && status.state == ThreadState::Stopped {
            self.bus.write32(regs::INTCLR, event.mask())?;
            return Ok(Some(status));
        }
        Ok(None)
    }

    /// Wait until `ch` has signalled `event` and stopped, or has faulted, or `timeout` passed.
    /// Returns the final status; clears the event. Blocks in `waiter` between checks.
    pub fn wait(
        &self,
        ch: Channel,
        event: Event,
        waiter: &mut dyn EventWaiter,
        timeout: Duration,
    ) -> Result<ChannelStatus, DmaError> {
        let start = Instant::now();
        loop {
            if let Some(status) = self.check(ch, event)? {
                return Ok(status);
            }
            let waited = start.elapsed();
            if waited >= timeout {
                let status = self.status(ch)?;
                let (state, pc) = (status.state, status.pc);
                return Err(DmaError::Timeout {
                    channel: ch.get(),
                    waited,
                    state,
                    pc,
                });
            }
            // Once signalled, only DMAEND is left: poll instead of waiting for another event.
            if self.bus.read32(regs::INT_EVENT_RIS)? & event.mask() == 0 {
                waiter
                    .wait_event(event, timeout - waited)
                    .map_err(|source| DmaError::Wait {
                        event: event.get(),
                        source,
                    })?;
            }
        }
    }

    /// Bounded polling: [`wait`](Self::wait) with a [`Polling`] waiter.
    pub fn wait_polling(
        &self,
        ch: Channel,
        event: Event,
        interval: Duration,
        timeout: Duration,
    ) -> Result<ChannelStatus, DmaError> {
        self.wait(ch, event, &mut Polling { interval }, timeout)
    }

    /// Kill channel `ch` (DMAKILL on its thread) and wait until it has stopped.
    pub fn kill(&self, ch: Channel) -> Result<(), DmaError> {
        self.check_channel(ch)?;
        self.debug(regs::dbginst0_channel(ch.byte(), 0x01, 0), 0)?;
        let start = Instant::now();
        loop {
            let status = self.status(ch)?;
            if status.state == ThreadState::Stopped {
                return Ok(());
            }
            let waited = start.elapsed();
            if waited > SHORT_WAIT {
                return Err(DmaError::Timeout {
                    channel: ch.get(),
                    waited,
                    state: status.state,
                    pc: status.pc,
                });
            }
            std::hint::spin_loop();
        }
    }

    /// Kill the manager thread, clearing a manager fault.
    pub fn kill_manager(&self) -> Result<(), DmaError> {
        self.debug(regs::dbginst0_manager(0x01, 0), 0)
    }

    /// Bring `ch` (and the manager) back to a startable state: if faulting, report the fault
    /// and kill; if still running (e.g. after a timeout), kill. Returns the faults cleared.
    pub fn recover(&self, ch: Channel) -> Result<Vec<DmaError>, DmaError> {
        let mut cleared = Vec::new();
        if let Some(e) = self.manager_fault()? {
            self.kill_manager()?;
            cleared.push(e);
        }
        if let Some(e) = self.channel_fault(ch)? {
            cleared.push(e);
        }
        if self.status(ch)?.state != ThreadState::Stopped {
            self.kill(ch)?;
        }
        Ok(cleared)
    }

    /// Signal `event` from the manager thread (DMASEV through the debug interface), e.g. to
    /// release a channel waiting in `DMAWFE` or to self-test the interrupt path.
    pub fn send_event(&self, event: Event) -> Result<(), DmaError> {
        self.check_event(event)?;
        self.debug(regs::dbginst0_manager(0x34, event.byte() << 3), 0)
    }
}

/// Write a program into DMA memory (e.g. the u-dma-buf window) at byte `offset` with aligned
/// 32-bit stores, padding the last word with zero bytes (`DMAEND`, never reached).
///
/// Word stores because uncached (`O_SYNC`) mappings are strongly ordered or device memory,
/// where byte-wise or unaligned copies are slow or fault (`qemu-lab.md` §5).
pub fn write_program(window: &dyn RegisterBus, offset: usize, code: &[u8]) -> Result<(), BusError> {
    for (i, chunk) in code.chunks(4).enumerate() {
        let mut word = [0u8; 4];
        word[..chunk.len()].copy_from_slice(chunk);
        window.write32(offset + 4 * i, u32::from_le_bytes(word))?;
    }
    Ok(())
}

/// True if a fault value names an AXI error (the buffers' physical addresses are wrong).
pub fn is_bus_error(fault_bits: u32) -> bool {
    fault_bits & (fault::DATA_READ_ERR | fault::DATA_WRITE_ERR | fault::INSTR_FETCH_ERR) != 0
}

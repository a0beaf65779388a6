// SPDX-License-Identifier: MIT OR Apache-2.0
//! Frame copies BRAM → u-dma-buf ring slot by the DMA-330 (channel 0, completion event 0).
//!
//! One program per ring slot is generated at start and written into the u-dma-buf's microcode
//! area, so starting a copy is one `DMAGO` through the debug interface. Completion arrives as
//! the `dma0` interrupt; [`FrameDma::complete`] then checks the channel without blocking. A
//! faulted channel is killed and the frame counted lost; the next frame starts afresh.
//!
//! One of the crate's few `unsafe` modules (with `udmabuf_ioctl` and `camera/i2cdev`): starting a bus master is unsafe by nature (the DMAC
//! writes memory outside Rust's view), and the invariants are kept by construction here.
#![allow(unsafe_code)]

use dma330::driver::{DmaError, Driver};
use dma330::gen::{frame_copy, CopyOptions};
use dma330::{Channel, Event};
use fpga_regs::{map, MmioRegion};

use super::layout::Layout;
use super::udmabuf::UdmaBuf;

/// Bytes reserved per slot program in the microcode area.
const PROGRAM_STRIDE: usize = 256;

/// A copy in flight.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InFlight {
    /// FPGA frame number.
    pub frame: u32,
    /// Destination slot.
    pub slot: usize,
}

/// The DMAC doing frame copies.
#[derive(Debug)]
pub struct FrameDma {
    driver: Driver<MmioRegion>,
    channel: Channel,
    event: Event,
    programs: Vec<u32>,
    busy: Option<InFlight>,
}

/// Result of a completion check.
#[derive(Debug)]
pub enum Completion {
    /// The copy is done: the slot holds the frame.
    Done(InFlight),
    /// Still running (a spurious or early interrupt).
    Running,
    /// Nothing was in flight.
    Idle,
    /// The channel faulted and was killed; the frame is lost.
    Fault(InFlight, String),
}

impl FrameDma {
    /// Probe the DMAC at its secure frame in `mem` and write the per-slot programs.
    pub fn open(mem: &std::path::Path, buf: &UdmaBuf, layout: &Layout) -> Result<Self, String> {
        let regs = MmioRegion::open(
            mem,
            map::DMA330_SECURE.base,
            map::DMA330_SECURE.size as usize,
        )
        .map_err(|e| e.to_string())?;
        let driver = Driver::probe(regs).map_err(|e| e.to_string())?;
        let channel = Channel::new(0).map_err(|e| e.to_string())?;
        let event = Event::new(0).map_err(|e| e.to_string())?;
        if layout.slots() * PROGRAM_STRIDE > Layout::CODE_BYTES {
            return Err(format!(
                "{} ring slots need more microcode space",
                layout.slots()
            ));
        }
        let opts = CopyOptions {
            event: Some(event),
            ..CopyOptions::default()
        };
        let phys = |off: usize| {
            u32::try_from(buf.phys() + off as u64).map_err(|_| "u-dma-buf above 4 GiB".to_owned())
        };
        let src = u32::try_from(map::FRAME_BRAM.base).map_err(|e| e.to_string())?;
        let mut programs = Vec::with_capacity(layout.slots());
        for slot in 0..layout.slots() {
            let code = frame_copy(src, phys(layout.slot_offset(slot))?, &opts)
                .map_err(|e| e.to_string())?;
            if code.len() > PROGRAM_STRIDE {
                return Err(format!("frame copy program of {} bytes", code.len()));
            }
            let off = layout.code_offset() + slot * PROGRAM_STRIDE;
            dma330::driver::write_program(buf.bus(), off, &code).map_err(|e| e.to_string())?;
            programs.push(phys(off)?);
        }
        // The programs went through the cached mapping: clean them to DDR for the DMAC.
        buf.give_to_device(
            layout.code_offset(),
            Layout::CODE_BYTES,
            super::udmabuf::Direction::ToDevice,
        )
        .map_err(|e| e.to_string())?;
        // A channel left running by a previous daemon would race with ours.
        driver.recover(channel).map_err(|e| e.to_string())?;
        Ok(Self {
            driver,
            channel,
            event,
            programs,
            busy: None,
        })
    }

    /// Start copying the BRAM (holding `frame`) into `slot` of `buf` (at byte `slot_offset`);
    /// false if a copy is still running. The slot is handed to the device first (platform.md
    /// §C step 1); [`super::HwBackend`] syncs it for the CPU when the copy is done.
    pub fn start(
        &mut self,
        buf: &UdmaBuf,
        frame: u32,
        slot: usize,
        slot_offset: usize,
    ) -> Result<bool, String> {
        if self.busy.is_some() {
            return Ok(false);
        }
        let program = self.programs[slot % self.programs.len()];
        let (driver, channel, event) = (&self.driver, self.channel, self.event);
        buf.device_write(slot_offset, fpga_regs::map::FRAME_BYTES, || {
            // SAFETY: the program at `program` was generated and written at open() into the
            // u-dma-buf's microcode area, which nothing else writes, and cleaned to DDR; it
            // ends with DMAEND. It reads the frame BRAM window and writes exactly one frame
            // slot of the u-dma-buf, which `device_write` has just handed to the device (cache
            // lines invalidated); the daemon does not read that slot until `complete` reports
            // the copy done and the slot is synced for the CPU (`busy` guards it), and no Rust
            // reference into the mapping exists (MmioRegion accesses are volatile).
            unsafe { driver.start(channel, program, Some(event)) }
        })
        .map_err(|e| e.to_string())?
        .map_err(|e: DmaError| e.to_string())?;
        self.busy = Some(InFlight { frame, slot });
        Ok(true)
    }

    /// Check the channel after a `dma0` interrupt (or periodically while busy).
    pub fn complete(&mut self) -> Completion {
        let Some(job) = self.busy else {
            return Completion::Idle;
        };
        match self.driver.check(self.channel, self.event) {
            Ok(Some(_)) => {
                self.busy = None;
                Completion::Done(job)
            }
            Ok(None) => Completion::Running,
            Err(e) => {
                self.busy = None;
                let msg = e.to_string();
                if let Err(e2) = self.driver.recover(self.channel) {
                    return Completion::Fault(job, format!("{msg}; recovery failed: {e2}"));
                }
                Completion::Fault(job, msg)
            }
        }
    }

    /// Whether a copy is in flight.
    pub fn busy(&self) -> bool {
        self.busy.is_some()
    }

    /// Kill the channel (shutdown).
    pub fn stop(&mut self) {
        let _ = self.driver.recover(self.channel);
        self.busy = None;
    }
}

// SPDX-License-Identifier: MIT OR Apache-2.0
//! Frame copies BRAM → u-dma-buf ring slot by the DMA-330 (channel 0, completion event 0).
//!
//! One program per ring slot is generated at start and written into the u-dma-buf's microcode
//! area, so starting a copy is one `DMAGO` through the debug interface. Completion arrives as
//! the `dma0` interrupt; [`FrameDma::complete`] then checks the channel without blocking. A
//! faulted channel is killed and the frame counted lost; the next frame starts afresh.
//!
//! **Deadline**: a copy not complete after `dma_timeout` (configurable, a few frame periods)
//! is a fault too: the channel is killed, the timeout counted ([`FrameDma::timeouts`]), and the
//! next frame starts afresh — a lost completion can no longer stop the copies for good.
//!
//! **Bus master**: whoever starts the DMAC can make it write anywhere in RAM. The daemon runs
//! only programs it generated and verified: at open every slot's program is run in the
//! dma330 interpreter ([`dma330::driver::verify_program`]), which checks that every data read
//! lies in the frame BRAM window and every write in that slot of the frame ring inside the
//! u-dma-buf, and that the program ends. Before **each** start, the microcode in the u-dma-buf
//! is compared word by word with the verified bytes, and the verified footprint is checked
//! against the BRAM window (and, with the module's windows, the declared `bram` window) and
//! against the u-dma-buf range. Any mismatch refuses the start ([`FrameDmaError`]).
//!
//! One of the crate's few `unsafe` modules (with `udmabuf_ioctl` and `camera/i2cdev`): starting
//! a bus master is unsafe by nature (the DMAC writes memory outside Rust's view), and the
//! invariants are kept by construction here.
#![allow(unsafe_code)]

use std::time::{Duration, Instant};

use dma330::driver::{verify_program, DmaError, Driver, Footprint, PhysRange, ProgramError};
use dma330::gen::{frame_copy, CopyOptions};
use dma330::interp::Config;
use dma330::{Channel, Event};
use fpga_regs::{map, MmioRegion};

use super::layout::Layout;
use super::udmabuf::UdmaBuf;
use super::windows::PhysMapper;
use crate::daemon::backend::BackendError;

/// Bytes reserved per slot program in the microcode area.
const PROGRAM_STRIDE: usize = 256;

/// Errors of the frame DMA.
#[derive(Debug, thiserror::Error)]
pub enum FrameDmaError {
    /// The DMAC window could not be mapped.
    #[error("cannot map the DMA-330")]
    Map(#[source] BackendError),
    /// The driver failed.
    #[error("dma-330")]
    Driver(#[from] DmaError),
    /// A program could not be generated or does not fit.
    #[error("frame copy program: {0}")]
    Program(String),
    /// A program reads or writes outside the BRAM and its ring slot (or does not end).
    #[error("program of ring slot {slot} refused")]
    Refused {
        /// The slot.
        slot: usize,
        /// What the interpreter found.
        #[source]
        source: ProgramError,
    },
    /// The microcode in the u-dma-buf is no longer the verified program.
    #[error("microcode of ring slot {slot} at {phys:#x} differs from the verified program (word {word})")]
    Modified {
        /// The slot.
        slot: usize,
        /// Physical address of the program.
        phys: u64,
        /// First differing word.
        word: usize,
    },
    /// The verified footprint is not inside the windows it must stay in.
    #[error("program of ring slot {slot} {kind} {base:#x}+{len:#x}, outside {allowed}")]
    OutsideBuffers {
        /// The slot.
        slot: usize,
        /// `reads` or `writes`.
        kind: &'static str,
        /// Start.
        base: u64,
        /// Length.
        len: u64,
        /// What it must stay in.
        allowed: String,
    },
    /// The cache sync before the start failed.
    #[error("u-dma-buf sync")]
    Sync(#[source] super::udmabuf::SyncError),
    /// The channel could not be killed after a fault or timeout.
    #[error("channel recovery failed")]
    Recover(#[source] DmaError),
}

/// A copy in flight.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InFlight {
    /// FPGA frame number.
    pub frame: u32,
    /// Destination slot.
    pub slot: usize,
    /// When it was started.
    pub since: Instant,
}

/// One slot's verified program.
#[derive(Debug, Clone)]
struct Program {
    phys: u32,
    offset: usize,
    code: Vec<u8>,
    footprint: Footprint,
}

/// The DMAC doing frame copies.
#[derive(Debug)]
pub struct FrameDma {
    driver: Driver<MmioRegion>,
    channel: Channel,
    event: Event,
    programs: Vec<Program>,
    busy: Option<InFlight>,
    timeout: Duration,
    timeouts: u64,
    /// A kill failed: recover before the next start.
    needs_recover: bool,
    /// The BRAM range the programs may read (the declared window when there is one).
    bram: PhysRange,
    /// The u-dma-buf range.
    udmabuf: PhysRange,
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
    /// The copy was not complete within the deadline; the channel was killed, the frame is lost.
    Timeout(InFlight, String),
}

fn range_of(base: u64, len: usize) -> PhysRange {
    PhysRange {
        base,
        len: len as u64,
    }
}

impl FrameDma {
    /// Map the DMAC's secure frame, generate and verify the per-slot programs and write them.
    pub fn open(
        mapper: &PhysMapper,
        buf: &UdmaBuf,
        layout: &Layout,
        timeout: Duration,
    ) -> Result<Self, FrameDmaError> {
        let regs = mapper
            .map(
                "the DMA-330 register frame",
                map::DMA330_SECURE.base,
                usize::try_from(map::DMA330_SECURE.size).map_err(|_| {
                    FrameDmaError::Program(
                        "the DMA-330 frame does not fit the address space".into(),
                    )
                })?,
            )
            .map_err(FrameDmaError::Map)?;
        let driver = Driver::probe(regs)?;
        let channel =
            Channel::new(0).map_err(|e| FrameDmaError::Program(crate::error::chain(&e)))?;
        let event = Event::new(0).map_err(|e| FrameDmaError::Program(crate::error::chain(&e)))?;
        if layout.slots() * PROGRAM_STRIDE > Layout::CODE_BYTES {
            return Err(FrameDmaError::Program(format!(
                "{} ring slots need more microcode space",
                layout.slots()
            )));
        }
        let opts = CopyOptions {
            event: Some(event),
            ..CopyOptions::default()
        };
        let phys = |off: usize| {
            u32::try_from(buf.phys() + off as u64)
                .map_err(|_| FrameDmaError::Program("u-dma-buf above 4 GiB".into()))
        };
        let bram = mapper
            .window_of(map::FRAME_BRAM.base, map::FRAME_BYTES)
            .map_or(range_of(map::FRAME_BRAM.base, map::FRAME_BYTES), |w| {
                range_of(w.phys, usize::try_from(w.size).unwrap_or(usize::MAX))
                    .intersect(range_of(map::FRAME_BRAM.base, map::FRAME_BYTES))
            });
        let udmabuf = range_of(buf.phys(), buf.bus().len());
        let src = u32::try_from(map::FRAME_BRAM.base)
            .map_err(|e| FrameDmaError::Program(crate::error::chain(&e)))?;
        let cfg = Config::cyclone_v();
        let mut programs = Vec::with_capacity(layout.slots());
        for slot in 0..layout.slots() {
            let dst = phys(layout.slot_offset(slot))?;
            let code = frame_copy(src, dst, &opts)
                .map_err(|e| FrameDmaError::Program(crate::error::chain(&e)))?;
            if code.len() > PROGRAM_STRIDE {
                return Err(FrameDmaError::Program(format!(
                    "frame copy program of {} bytes",
                    code.len()
                )));
            }
            let offset = layout.code_offset() + slot * PROGRAM_STRIDE;
            let pc = phys(offset)?;
            let slot_range = range_of(u64::from(dst), map::FRAME_BYTES);
            let footprint = verify_program(&code, pc, &cfg, bram, slot_range)
                .map_err(|source| FrameDmaError::Refused { slot, source })?;
            dma330::driver::write_program(buf.bus(), offset, &code)
                .map_err(|e| FrameDmaError::Driver(e.into()))?;
            programs.push(Program {
                phys: pc,
                offset,
                code,
                footprint,
            });
        }
        // The programs went through the cached mapping: clean them to DDR for the DMAC.
        buf.give_to_device(
            layout.code_offset(),
            Layout::CODE_BYTES,
            super::udmabuf::Direction::ToDevice,
        )
        .map_err(FrameDmaError::Sync)?;
        // A channel left running by a previous daemon would race with ours; a completion it
        // left signalled would hold the (level) dma0 line asserted.
        driver.recover(channel)?;
        driver.check(channel, event)?;
        Ok(Self {
            driver,
            channel,
            event,
            programs,
            busy: None,
            timeout,
            timeouts: 0,
            needs_recover: false,
            bram,
            udmabuf,
        })
    }

    /// The checks made before every start (see the module documentation).
    fn check_program(&self, buf: &UdmaBuf, slot: usize) -> Result<u32, FrameDmaError> {
        let p = &self.programs[slot];
        for (word, chunk) in p.code.chunks(4).enumerate() {
            let mut want = [0u8; 4];
            want[..chunk.len()].copy_from_slice(chunk);
            let found = buf
                .bus()
                .read32(p.offset + 4 * word)
                .map_err(|e| FrameDmaError::Driver(e.into()))?;
            if found != u32::from_le_bytes(want) {
                return Err(FrameDmaError::Modified {
                    slot,
                    phys: u64::from(p.phys),
                    word,
                });
            }
        }
        let outside = |kind, r: Option<PhysRange>, allowed: PhysRange, name: &str| match r {
            Some(r) if !allowed.contains(r.base, r.len) => Err(FrameDmaError::OutsideBuffers {
                slot,
                kind,
                base: r.base,
                len: r.len,
                allowed: format!("{name} {:#x}+{:#x}", allowed.base, allowed.len),
            }),
            _ => Ok(()),
        };
        outside("reads", p.footprint.reads, self.bram, "the frame BRAM")?;
        outside("writes", p.footprint.writes, self.udmabuf, "the u-dma-buf")?;
        Ok(p.phys)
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
    ) -> Result<bool, FrameDmaError> {
        if self.busy.is_some() {
            return Ok(false);
        }
        if self.needs_recover {
            self.driver
                .recover(self.channel)
                .map_err(FrameDmaError::Recover)?;
            self.needs_recover = false;
        }
        let slot = slot % self.programs.len();
        let program = self.check_program(buf, slot)?;
        let (driver, channel, event) = (&self.driver, self.channel, self.event);
        buf.device_write(slot_offset, fpga_regs::map::FRAME_BYTES, || {
            // SAFETY: the program at `program` was generated and written at open() into the
            // u-dma-buf's microcode area, which nothing else writes, and cleaned to DDR; it
            // was run in the interpreter at open (reads only the frame BRAM, writes only this
            // slot, ends with DMAEND) and `check_program` has just compared the microcode with
            // those verified bytes. It writes exactly one frame slot of the u-dma-buf, which
            // `device_write` has just handed to the device (cache lines invalidated); the
            // daemon does not read that slot until `complete` reports the copy done and the
            // slot is synced for the CPU (`busy` guards it), and no Rust reference into the
            // mapping exists (MmioRegion accesses are volatile).
            unsafe { driver.start(channel, program, Some(event)) }
        })
        .map_err(FrameDmaError::Sync)??;
        self.busy = Some(InFlight {
            frame,
            slot,
            since: Instant::now(),
        });
        Ok(true)
    }

    /// Check the channel after a `dma0` interrupt (or periodically while busy).
    pub fn complete(&mut self) -> Completion {
        let Some(job) = self.busy else {
            // A stale flag (a copy this daemon gave up on) would keep the level line asserted.
            let _ = self.driver.check(self.channel, self.event);
            return Completion::Idle;
        };
        match self.driver.check(self.channel, self.event) {
            Ok(Some(_)) => {
                self.busy = None;
                Completion::Done(job)
            }
            Ok(None) if job.since.elapsed() < self.timeout => Completion::Running,
            Ok(None) => {
                self.busy = None;
                self.timeouts += 1;
                let p = &self.programs[job.slot % self.programs.len()];
                let end = u64::from(p.phys) + p.code.len() as u64;
                let state = self.driver.status(self.channel).map_or_else(
                    |e| crate::error::chain(&e),
                    |st| {
                        // CPC at the program's end: it ran and its completion was lost; else
                        // it never started (the DMAGO was not executed).
                        let ran = (u64::from(p.phys)..=end).contains(&u64::from(st.pc));
                        format!(
                            "{:?} at pc {:#010x}, program {:#010x}: {}",
                            st.state,
                            st.pc,
                            p.phys,
                            if ran { "ran to its end" } else { "did not run" }
                        )
                    },
                );
                let msg = format!(
                    "frame copy not complete after {} ms (channel {state})",
                    job.since.elapsed().as_millis()
                );
                Completion::Timeout(job, self.recover_after(msg))
            }
            Err(e) => {
                self.busy = None;
                let msg = crate::error::chain(&e);
                Completion::Fault(job, self.recover_after(msg))
            }
        }
    }

    fn recover_after(&mut self, msg: String) -> String {
        match self.driver.recover(self.channel) {
            Ok(_) => msg,
            Err(e) => {
                // Try again before the next start.
                self.needs_recover = true;
                format!("{msg}; recovery failed: {e}", e = crate::error::chain(&e))
            }
        }
    }

    /// Whether a copy is in flight.
    pub fn busy(&self) -> bool {
        self.busy.is_some()
    }

    /// Copies that missed their deadline.
    pub fn timeouts(&self) -> u64 {
        self.timeouts
    }

    /// Kill the channel (shutdown).
    pub fn stop(&mut self) {
        let _ = self.driver.recover(self.channel);
        self.busy = None;
    }
}

/// Intersection helper for [`PhysRange`].
trait Intersect {
    fn intersect(self, other: Self) -> Self;
}

impl Intersect for PhysRange {
    fn intersect(self, other: Self) -> Self {
        let base = self.base.max(other.base);
        let end = (self.base + self.len).min(other.base + other.len);
        PhysRange {
            base,
            len: end.saturating_sub(base),
        }
    }
}

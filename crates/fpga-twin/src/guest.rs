// SPDX-License-Identifier: MIT OR Apache-2.0
//! Guest mode: the twin inside a QEMU guest, standing for the FPGA behind the real uvdar_irq
//! kernel module (tests/qemu/run-daemon).
//!
//! On the host the twin serves a devroot (`mem`, a socket playing the module). In a guest the
//! module is real, so the twin becomes the hardware the module's device tree describes:
//! - **memory**: the module's windows (`fpga`, `dmac`, `bram`, RAM stand-ins reserved `no-map`
//!   at the board's physical addresses) mapped through `/dev/uvdar-irq` like the daemon maps
//!   them, and a file standing in for the u-dma-buf (offset 0 = its `phys_addr`), the one the
//!   daemon maps as `/dev/udmabuf0`. A transfer outside them fails like an AXI decode error
//!   ([`crate::physmem::PhysMem::from_windows`]).
//! - **interrupts**: an asserted line is raised through the GIC distributor's set-pending
//!   register (`GICD_ISPENDRn`, mapped from `/dev/mem`: the twin runs as root because it stands
//!   for hardware; the daemon never opens `/dev/mem`). The module's handler then records and
//!   masks the line; the twin reads the mask back with `LINE_INFO` on its own open file and
//!   raises an asserted line again only once the daemon has re-armed it, which is what a level
//!   line held high by its source does on the board.
//!
//! The twin's own open file of the module receives every record too; its queue overflows and
//! is never read, which costs nothing but the module's drop counter of that opener. Because the
//! twin keeps the device open, a killed daemon is not the last opener: the module's
//! re-arm-on-release does not run, and the restarted daemon has to re-arm the masked lines
//! itself, as it does at start.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use fpga_regs::{MmioRegion, RegisterBus};
use uvdar_irq::{IrqDevice, IrqError};

use crate::irq::{IrqLine, IrqStats, LINE_NAMES};

/// Offset of `GICD_ISPENDR0` in the GIC distributor.
const GICD_ISPENDR: usize = 0x200;
/// Size of the distributor frame mapped.
const GICD_SIZE: usize = 0x1000;
/// How long a line raised through the GIC counts as pending before its handler masked it.
/// The handler runs within a millisecond even under TCG (qemu-lab.md §4: 0.06-2 ms); this
/// only stops the twin from pending a line twice before the module has seen it once.
const PENDING_GRACE: Duration = Duration::from_millis(20);

/// Where guest mode finds the module, the u-dma-buf stand-in and the GIC.
#[derive(Debug, Clone)]
pub struct GuestConfig {
    /// The module's character device (`/dev/uvdar-irq`): its windows are mapped and its lines
    /// looked up by name.
    pub device: PathBuf,
    /// The file standing in for the u-dma-buf: byte 0 is physical `TwinConfig::udmabuf_phys`,
    /// at least `TwinConfig::udmabuf_size` bytes long.
    pub udmabuf: PathBuf,
    /// Physical memory (`/dev/mem`), for the GIC distributor only.
    pub mem: PathBuf,
    /// Physical address of the GIC distributor (`-M virt`: 0x0800_0000).
    pub gicd: u64,
    /// GIC interrupt ID of the module's line 0; line `n` of the module's table is
    /// `intid_base + n` (the device tree gives the lines consecutive SPIs).
    pub intid_base: u32,
}

/// Interrupt sink of guest mode: pends the GIC line of an asserted, unmasked module line.
#[derive(Debug)]
pub struct GicSink {
    dev: IrqDevice,
    gicd: MmioRegion,
    /// Per twin line (index in [`LINE_NAMES`]): the module's line index and its INTID.
    lines: [Option<(u32, u32)>; LINE_NAMES.len()],
    /// When each line was last pended and not yet seen masked.
    pended: [Option<Instant>; LINE_NAMES.len()],
    stats: IrqStats,
}

impl GicSink {
    /// Open the module's device and map the distributor. Twin lines the module does not have
    /// are never raised.
    pub fn open(cfg: &GuestConfig) -> Result<Self, GuestError> {
        let dev = IrqDevice::open(&cfg.device).map_err(|source| GuestError::Device {
            path: cfg.device.clone(),
            source,
        })?;
        let gicd =
            MmioRegion::open(&cfg.mem, cfg.gicd, GICD_SIZE).map_err(|source| GuestError::Gic {
                path: cfg.mem.clone(),
                source,
            })?;
        let mut lines = [None; LINE_NAMES.len()];
        for (slot, name) in lines.iter_mut().zip(LINE_NAMES) {
            if let Ok(l) = dev.line(name) {
                let intid = cfg
                    .intid_base
                    .checked_add(l.index)
                    .ok_or(GuestError::BadIntid {
                        base: cfg.intid_base,
                    })?;
                if intid >= 1020 {
                    return Err(GuestError::BadIntid {
                        base: cfg.intid_base,
                    });
                }
                *slot = Some((l.index, intid));
            }
        }
        Ok(Self {
            dev,
            gicd,
            lines,
            pended: [None; LINE_NAMES.len()],
            stats: IrqStats::default(),
        })
    }

    /// Whether `line` must not be raised now: the module has it masked (or disabled, or does
    /// not have it), or it was pended a moment ago and its handler has not run yet.
    pub fn is_masked(&mut self, line: IrqLine) -> bool {
        let i = line.index() as usize;
        let Some((index, _)) = self.lines[i] else {
            return true;
        };
        match self.dev.line_info(index) {
            Ok(l) if l.masked || !l.enabled => {
                self.pended[i] = None;
                true
            }
            Ok(_) => self.pended[i].is_some_and(|t| t.elapsed() < PENDING_GRACE),
            // The device went away (unbind): nothing can be delivered.
            Err(_) => true,
        }
    }

    /// Pend `line`'s GIC interrupt (`GICD_ISPENDRn`, one bit per INTID).
    pub fn raise(&mut self, line: IrqLine) {
        let i = line.index() as usize;
        let Some((_, intid)) = self.lines[i] else {
            return;
        };
        let reg = GICD_ISPENDR + 4 * (intid / 32) as usize;
        if self.gicd.write32(reg, 1 << (intid % 32)).is_ok() {
            self.pended[i] = Some(Instant::now());
            self.stats.sent += 1;
            self.stats.masks += 1;
        }
    }

    /// Counters: `sent` = interrupts pended.
    pub fn stats(&self) -> IrqStats {
        IrqStats {
            readers: 1,
            ..self.stats
        }
    }
}

/// Errors of starting guest mode.
#[derive(Debug, thiserror::Error)]
pub enum GuestError {
    /// The module's device could not be opened.
    #[error("cannot open the uvdar_irq device {path}")]
    Device {
        /// The device path.
        path: PathBuf,
        /// Why.
        #[source]
        source: IrqError,
    },
    /// The GIC distributor could not be mapped (the twin needs root for `/dev/mem`).
    #[error("cannot map the GIC distributor through {path}")]
    Gic {
        /// `/dev/mem`.
        path: PathBuf,
        /// Why.
        #[source]
        source: fpga_regs::MapError,
    },
    /// A window of the module or the u-dma-buf stand-in could not be mapped.
    #[error("cannot map {what} through {path}")]
    Map {
        /// Which window.
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: fpga_regs::MapError,
    },
    /// `intid_base` plus a line index is not a GIC shared interrupt ID.
    #[error("interrupt ID base {base} puts a line beyond INTID 1019")]
    BadIntid {
        /// The base given.
        base: u32,
    },
}

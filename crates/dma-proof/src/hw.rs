// SPDX-License-Identifier: MIT OR Apache-2.0
//! The hardware target: the DMA-330 behind a mapped register window (the kernel module's
//! `dmac` window, or `/dev/mem`), the arena mapped the same way, and the completion and abort
//! interrupts read as records from the kernel module (`/dev/uvdar-irq`, lines `dma0`..`dma7`
//! and, when the device tree names it, `dma-abort`).

use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use dma330::driver::EventWaiter;
use dma330::{regs, Event};
use fpga_regs::MmioRegion;
use uvdar_irq::IrqDevice;

use crate::error::ProofError;
use crate::target::Target;

/// Name of the abort line in the test device tree (optional).
pub const ABORT_LINE: &str = "dma-abort";

/// A DMA-330 reached through mapped windows, with interrupts from the kernel module.
#[derive(Debug)]
pub struct HwTarget {
    label: &'static str,
    regs: MmioRegion,
    arena: MmioRegion,
    base: u32,
    irq: RefCell<IrqDevice>,
    irq_path: PathBuf,
    /// Line index of event n's interrupt.
    event_lines: Vec<Option<u32>>,
    abort_line: Option<u32>,
}

fn map(path: &Path, phys: u32, len: usize, what: &str) -> Result<MmioRegion, ProofError> {
    MmioRegion::open(path, u64::from(phys), len).map_err(|source| ProofError::Map {
        what: format!("{what} ({:#010x}+{len:#x} of {})", phys, path.display()),
        source,
    })
}

impl HwTarget {
    /// Map the register frame at `dmac_phys` and `arena_len` bytes at `arena_phys` from `mem`
    /// (the module's char device or `/dev/mem`), and open `irq` for the event lines.
    /// `label` is `qemu` or `board`.
    pub fn open(
        label: &'static str,
        mem: &Path,
        dmac_phys: u32,
        arena_phys: u32,
        arena_len: usize,
        irq: &Path,
    ) -> Result<Self, ProofError> {
        let regs = map(mem, dmac_phys, regs::FRAME_LEN, "dma-330 registers")?;
        let arena = map(mem, arena_phys, arena_len, "proof arena")?;
        let irq_err = |source| ProofError::Irq {
            path: irq.to_path_buf(),
            source,
        };
        let mut dev = IrqDevice::open(irq).map_err(irq_err)?;
        dev.rearm_masked().map_err(irq_err)?;
        let find = |name: &str| dev.lines().iter().find(|l| l.name == name).map(|l| l.index);
        let event_lines: Vec<Option<u32>> = (0..32).map(|e| find(&format!("dma{e}"))).collect();
        if event_lines[0].is_none() {
            let have: Vec<&str> = dev.lines().iter().map(|l| l.name.as_str()).collect();
            return Err(ProofError::MissingLine {
                name: "dma0".into(),
                path: irq.to_path_buf(),
                have: have.join(","),
            });
        }
        let abort_line = find(ABORT_LINE);
        Ok(HwTarget {
            label,
            regs,
            arena,
            base: arena_phys,
            irq: RefCell::new(dev),
            irq_path: irq.to_path_buf(),
            event_lines,
            abort_line,
        })
    }

    /// Whether the device tree gave the abort interrupt a line.
    pub fn has_abort_line(&self) -> bool {
        self.abort_line.is_some()
    }

    fn offset(&self, addr: u32, len: usize) -> Result<usize, ProofError> {
        let off = addr.checked_sub(self.base).map(|o| o as usize);
        match off {
            Some(o) if o + len <= self.arena.len_bytes() => Ok(o),
            _ => Err(ProofError::OutsideArena {
                what: "access".into(),
                addr,
                len,
                base: self.base,
                size: self.arena.len_bytes(),
            }),
        }
    }

    fn irq_err(&self, source: uvdar_irq::IrqError) -> ProofError {
        ProofError::Irq {
            path: self.irq_path.clone(),
            source,
        }
    }
}

/// Length of a mapped window (the bus trait's `len`, named apart from slices' `len`).
trait LenBytes {
    fn len_bytes(&self) -> usize;
}

impl LenBytes for MmioRegion {
    fn len_bytes(&self) -> usize {
        fpga_regs::RegisterBus::len(self)
    }
}

/// Blocks on the module's records (any line: the driver re-reads the registers anyway).
struct IrqWaiter<'a>(&'a RefCell<IrqDevice>);

impl EventWaiter for IrqWaiter<'_> {
    fn wait_event(&mut self, _event: Event, timeout: Duration) -> std::io::Result<bool> {
        // Only wait for readability: the records are collected by take_irqs afterwards.
        self.0
            .borrow()
            .wait(Some(timeout))
            .map_err(std::io::Error::other)
    }
}

impl Target for HwTarget {
    type Bus = MmioRegion;

    fn label(&self) -> &'static str {
        self.label
    }

    fn begin(&mut self) -> Result<(), ProofError> {
        Ok(())
    }

    fn bus(&self) -> &Self::Bus {
        &self.regs
    }

    fn write(&self, addr: u32, bytes: &[u8]) -> Result<(), ProofError> {
        let off = self.offset(addr, bytes.len())?;
        self.arena
            .write_bytes(off, bytes)
            .map_err(|e| ProofError::Memory {
                addr,
                len: bytes.len(),
                reason: error_report::chain(&e),
            })
    }

    fn read(&self, addr: u32, out: &mut [u8]) -> Result<(), ProofError> {
        let len = out.len();
        let off = self.offset(addr, len)?;
        self.arena
            .read_bytes(off, out)
            .map_err(|e| ProofError::Memory {
                addr,
                len,
                reason: error_report::chain(&e),
            })
    }

    fn waiter(&self) -> Box<dyn EventWaiter + '_> {
        Box::new(IrqWaiter(&self.irq))
    }

    fn take_irqs(
        &self,
        expect: u32,
        abort: bool,
        timeout: Duration,
    ) -> Result<(u32, bool), ProofError> {
        let deadline = Instant::now() + timeout;
        let (mut events, mut aborted) = (0u32, false);
        let mut dev = self.irq.borrow_mut();
        loop {
            let missing = expect & !events != 0 || (abort && !aborted && self.abort_line.is_some());
            let left = if missing {
                deadline.saturating_duration_since(Instant::now())
            } else {
                Duration::ZERO
            };
            let Some(ev) = dev.next_event(Some(left)).map_err(|e| self.irq_err(e))? else {
                break;
            };
            if Some(ev.line) == self.abort_line {
                aborted = true;
            } else if let Some(n) = self.event_lines.iter().position(|&l| l == Some(ev.line)) {
                events |= 1 << n;
            }
        }
        if self.abort_line.is_none() {
            // Without an abort line in the device tree, the level it would carry: any fault.
            use fpga_regs::RegisterBus;
            let rd = |off: usize| {
                self.regs.read32(off).map_err(|e| ProofError::Memory {
                    addr: u32::try_from(off).unwrap_or(u32::MAX),
                    len: 4,
                    reason: error_report::chain(&e),
                })
            };
            aborted = rd(regs::FSRD)? & 1 != 0 || rd(regs::FSRC)? != 0;
        }
        Ok((events, aborted))
    }

    fn rearm(&self) -> Result<(), ProofError> {
        self.irq
            .borrow_mut()
            .rearm_masked()
            .map(|_| ())
            .map_err(|e| self.irq_err(e))
    }
}

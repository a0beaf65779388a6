// SPDX-License-Identifier: MIT OR Apache-2.0
//! A target executes cases: the interpreter ([`crate::model`]) or a real/QEMU DMA-330
//! ([`crate::hw`]). Both are driven by the same [`crate::run`] code through this trait.

use std::time::Duration;

use dma330::driver::EventWaiter;
use fpga_regs::RegisterBus;

use crate::error::ProofError;

/// What runs a case.
pub trait Target {
    /// The DMAC's register window.
    type Bus: RegisterBus;
    /// `model`, `qemu` or `board` (printed, and selects QEMU divergences).
    fn label(&self) -> &'static str;
    /// Get ready for the next case (the model starts from a fresh DMAC).
    fn begin(&mut self) -> Result<(), ProofError>;
    /// The register window.
    fn bus(&self) -> &Self::Bus;
    /// Write `bytes` at physical `addr` (4-byte aligned, length a multiple of 4).
    fn write(&self, addr: u32, bytes: &[u8]) -> Result<(), ProofError>;
    /// Read `out.len()` bytes at physical `addr` (same alignment rules).
    fn read(&self, addr: u32, out: &mut [u8]) -> Result<(), ProofError>;
    /// What [`dma330::driver::Driver::wait`] blocks on.
    fn waiter(&self) -> Box<dyn EventWaiter + '_>;
    /// The event interrupts and whether the abort interrupt arrived since the last call.
    /// `expect` (events) and `abort` say what to wait for, up to `timeout`; whatever else is
    /// already there is collected too.
    fn take_irqs(
        &self,
        expect: u32,
        abort: bool,
        timeout: Duration,
    ) -> Result<(u32, bool), ProofError>;
    /// Re-arm interrupt lines masked by their handler (level lines after service).
    fn rearm(&self) -> Result<(), ProofError>;
}

// SPDX-License-Identifier: MIT OR Apache-2.0
//! Errors of the proof harness itself (not of the DMAC under test: those are reports).

use std::path::PathBuf;

/// Something kept a case from running at all.
#[derive(Debug, thiserror::Error)]
pub enum ProofError {
    /// Building a case's program failed (a bug in the case list).
    #[error("case {case}: cannot build its program")]
    Build {
        /// The case.
        case: String,
        /// What the builder said.
        source: dma330::AsmError,
    },
    /// A region or program does not fit the arena.
    #[error("{what} at {addr:#010x} (+{len} bytes) lies outside the arena {base:#010x}+{size:#x}")]
    OutsideArena {
        /// What was placed.
        what: String,
        /// Its address.
        addr: u32,
        /// Its length.
        len: usize,
        /// Arena base.
        base: u32,
        /// Arena size.
        size: usize,
    },
    /// A memory access of the harness failed.
    #[error("memory access at {addr:#010x} (+{len} bytes) failed: {reason}")]
    Memory {
        /// Address.
        addr: u32,
        /// Length.
        len: usize,
        /// Why.
        reason: String,
    },
    /// The register window holds no DMA-330, or a register access failed.
    #[error("dma-330 at {path}")]
    Dmac {
        /// Where the window was mapped from.
        path: String,
        /// The driver's error.
        source: dma330::driver::DmaError,
    },
    /// Mapping a window failed.
    #[error("cannot map {what}")]
    Map {
        /// Which window.
        what: String,
        /// The mapping error.
        source: fpga_regs::MapError,
    },
    /// The interrupt device failed.
    #[error("interrupt device {}", path.display())]
    Irq {
        /// The device.
        path: PathBuf,
        /// Its error.
        source: uvdar_irq::IrqError,
    },
    /// An interrupt line the harness needs is not in the device's line table.
    #[error("interrupt line {name} missing on {} (lines: {have})", path.display())]
    MissingLine {
        /// The line.
        name: String,
        /// The device.
        path: PathBuf,
        /// The lines present.
        have: String,
    },
}

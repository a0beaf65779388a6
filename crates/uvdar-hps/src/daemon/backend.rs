// SPDX-License-Identifier: MIT OR Apache-2.0
//! The narrow seam between the event loop and the FPGA: what the loop needs, nothing more.
//!
//! The production implementation is [`crate::hw::HwBackend`] (the board's devices, or the twin's
//! devroot, through the same code). Tests of the loop itself can use a fake.

use std::time::Duration;

use mio::{Registry, Token};

pub use super::frame::{DetectionFrame, HwFrame, SlotLease};
use fpga_regs::Thresholds;

/// Errors of the backend.
#[derive(Debug, thiserror::Error)]
pub enum BackendError {
    /// A device node or file could not be opened or mapped.
    #[error("cannot open {path}: {reason}")]
    Open {
        /// The device or file.
        path: String,
        /// Why.
        reason: String,
    },
    /// The FPGA is not the UVDAR design (or the bridge is down).
    #[error("fpga design id {found:#010x} is not the uvdar design {expected:#010x}")]
    WrongDesign {
        /// What the ID register reads.
        found: u32,
        /// What we need.
        expected: u32,
    },
    /// The register interface has an incompatible major version.
    #[error("fpga register interface version {found_major}.{found_minor} is incompatible (need {expected_major}.x)")]
    WrongVersion {
        /// Major version read.
        found_major: u16,
        /// Minor version read.
        found_minor: u16,
        /// Major version needed.
        expected_major: u16,
    },
    /// The u-dma-buf is smaller than the frame ring and detection slots need.
    #[error("u-dma-buf {name} holds {size} bytes, the pipeline needs {needed}")]
    BufferTooSmall {
        /// Buffer name.
        name: String,
        /// Its size.
        size: u64,
        /// Bytes needed.
        needed: u64,
    },
    /// A required interrupt line is not offered by the interrupt device.
    #[error("interrupt line {line} is missing (lines offered: {offered})")]
    MissingLine {
        /// The line name.
        line: String,
        /// The names that exist.
        offered: String,
    },
    /// A mapping lies outside every window the interrupt device declares (the kernel module
    /// refuses it; the twin's devroot is held to the same rule).
    #[error("{what} at {phys:#x}+{len:#x} lies outside the windows of {device} ({windows})")]
    OutsideWindows {
        /// What was to be mapped.
        what: &'static str,
        /// Physical address.
        phys: u64,
        /// Length.
        len: u64,
        /// The device whose windows were searched.
        device: String,
        /// The declared windows.
        windows: String,
    },
    /// A register access failed.
    #[error("fpga register access failed")]
    Bus(#[source] fpga_regs::FpgaError),
    /// A read or write of a mapped window (frame BRAM, u-dma-buf) failed.
    #[error("memory window access failed")]
    Window(#[source] fpga_regs::BusError),
    /// The thresholds the FPGA holds are not a valid set.
    #[error("the fpga holds invalid thresholds")]
    Thresholds(#[source] fpga_regs::ThresholdError),
    /// The interrupt device failed or closed.
    #[error("interrupt device")]
    Irq(#[source] uvdar_irq::IrqError),
    /// u-dma-buf cache maintenance failed.
    #[error("u-dma-buf cache maintenance")]
    Dma(#[source] crate::hw::SyncError),
    /// The request is not possible with this backend or in this state.
    #[error("{0}")]
    Unsupported(String),
}

/// Reads a stored image out of its ring slot.
pub trait ImageSource {
    /// Copy the pixels (752×480 mono8) of `lease` into `into`; false when the slot no longer
    /// holds that frame or cannot be read.
    fn read_image(&self, lease: SlotLease, into: &mut [u8]) -> bool;
}

/// What happened on the FPGA, in the order it happened.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum HwEvent {
    /// One interrupt on the named line (for the per-line counters).
    Interrupt {
        /// Line name.
        line: String,
    },
    /// Interrupts lost on a line (sequence gap or overflow flag).
    Missed {
        /// Line name.
        line: String,
        /// How many.
        count: u64,
    },
    /// A frame: its detections joined with its stored image (or why there is none).
    Frame(HwFrame),
    /// The replay frame in BRAM has been consumed; the next may be submitted.
    ReplayConsumed {
        /// Its number.
        frame: u32,
    },
    /// The DMA engine faulted; the backend has recovered (reset the channel).
    DmaFault {
        /// What the fault status said.
        message: String,
    },
}

/// The FPGA as the event loop sees it.
pub trait Backend: ImageSource {
    /// `hw` or `twin` (for the status report).
    fn kind(&self) -> &'static str;

    /// The design id register.
    fn design_id(&self) -> u32;

    /// Interrupt line names, in line order.
    fn line_names(&self) -> Vec<String>;

    /// Register the interrupt endpoint for readability.
    fn register(&mut self, registry: &Registry, token: Token) -> std::io::Result<()>;

    /// Handle readiness of the interrupt endpoint: read a bounded batch, push what happened.
    /// Returns true when more records may be waiting (the loop calls again without sleeping,
    /// after serving the tracker and the clients, so a flood cannot starve them).
    fn ready(&mut self, out: &mut Vec<HwEvent>) -> Result<bool, BackendError>;

    /// Write new thresholds (effective from the next frame).
    fn set_thresholds(&mut self, t: Thresholds) -> Result<(), BackendError>;

    /// The thresholds the FPGA holds.
    fn thresholds(&self) -> Result<Thresholds, BackendError>;

    /// Frames the FPGA itself dropped since start.
    fn fpga_dropped(&self) -> u64;

    /// Switch to HPS replay (`true`) or back to the camera (`false`).
    fn set_replay(&mut self, replay: bool) -> Result<(), BackendError>;

    /// Write one replay frame into the BRAM and ring its doorbell.
    fn submit_replay(&mut self, frame: u32, pixels: &[u8]) -> Result<(), BackendError>;

    /// How long the loop may sleep before [`Backend::poll`] must run (DMA completion polling, …).
    fn poll_interval(&self) -> Option<Duration> {
        None
    }

    /// Periodic work without an interrupt (see [`Backend::poll_interval`]).
    fn poll(&mut self, _out: &mut Vec<HwEvent>) -> Result<(), BackendError> {
        Ok(())
    }

    /// What the backend maps through `/dev/mem` (`windows`, `udmabuf`); empty when nothing is
    /// (the default: the module's windows and u-dma-buf's node). For `status`.
    fn dev_mem(&self) -> Vec<String> {
        Vec::new()
    }

    /// Frame copies that missed their deadline (each is also one of the DMA faults).
    fn dma_timeouts(&self) -> u64 {
        0
    }

    /// Stop the FPGA pipeline (called once on shutdown).
    fn stop(&mut self);
}

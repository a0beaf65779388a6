// SPDX-License-Identifier: MIT OR Apache-2.0
//! Register map and typed access to the UVDAR FPGA design as seen from the HPS.
//!
//! This crate is the one source of truth for the FPGA interface:
//!
//! * [`map`]: the physical memory map (bridge windows, frame BRAM, DMA-330, GIC, reset and
//!   system managers, interrupt numbers);
//! * [`regmap`]: the register block in the lightweight bridge, declared once as a table from
//!   which [`codegen`] emits `kmod/include/uvdar_fpga_regs.h` and `docs/register-map.md`;
//! * [`values`]: typed register values (thresholds, control, status, detection ring, IRQ sets);
//! * [`Fpga`]: typed access over the narrow [`RegisterBus`] seam;
//! * [`detection`]: the detection word format, and [`postprocess`]: what the daemon does with a
//!   slot of words (decode, marker merging, sun filtering);
//! * [`MmioRegion`]: the production bus, a volatile view of a mapped file (`/dev/mem`, the
//!   kmod's device, or the twin's `DEVROOT/mem`); the only `unsafe` code lives in [`mmio`];
//! * `testing` (feature `testing`): `FakeBus` and `ScriptedBus` test doubles.
//!
//! ```
//! use fpga_regs::{map, regmap, Fpga, Thresholds};
//! # fn demo<B: fpga_regs::RegisterBus>(bus: B) -> Result<(), fpga_regs::FpgaError> {
//! // `bus` maps `regmap::REGS_SIZE` bytes at `map::REGS_PHYS`.
//! let (fpga, version) = Fpga::probe(bus)?; // refuses an unknown bitstream
//! fpga.set_thresholds(Thresholds::DEFAULT)?;
//! # let _ = (version, map::REGS_PHYS, regmap::REGS_SIZE); Ok(()) }
//! ```

// The board is 32-bit: every narrowing or sign-changing cast is checked (issue 14); the few
// that remain say why they cannot lose bits. Test code is exempt.
#![cfg_attr(
    not(test),
    warn(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_possible_wrap
    )
)]
pub mod bridge;
pub mod bus;
pub mod codegen;
pub mod detection;
pub mod fpga;
pub mod map;
pub mod mmio;
pub mod postprocess;
mod regdef;
pub mod regmap;
mod sungrid;
#[cfg(any(test, feature = "testing"))]
pub mod testing;
pub mod thresholds;
pub mod values;

pub use bus::{BusError, RegisterBus};
pub use detection::{Detection, DetectionError, Kind};
pub use fpga::{Fpga, FpgaError};
pub use mmio::{Caching, MapError, MmioRegion};
pub use thresholds::{ThresholdError, Thresholds};
pub use values::{Control, DetBufConfig, DetLast, IrqSet, Status, Version, VideoSource};

// SPDX-License-Identifier: MIT OR Apache-2.0
//! Software twin of the UVDAR FPGA design (development and tests only).
//!
//! The twin stands in for the DE10-Nano's FPGA behind the same bytes the daemon touches on the
//! board: a sparse file whose offsets are physical addresses (like `/dev/mem`), u-dma-buf style
//! attribute files and a `SOCK_SEQPACKET` socket carrying the kernel module's interrupt records.
//!
//! Pieces, bottom up:
//! - [`scene`]: deterministic synthetic UV scenes (drones with blinking LEDs, reflections, sun,
//!   noise) with per-frame ground truth; [`source`] adds PNG-folder replay;
//! - [`detector`]: the streaming FAST-like architecture (line buffers, column LUTs, decisions,
//!   duplicate filtering) producing detection words;
//!
//! - [`devroot`], [`regfile`], [`physmem`], [`dmac`], [`irq`]: the device root, the register
//!   block in passive memory, bulk memory, the DMA-330 model and the interrupt endpoint;
//! - [`sensor`]: the MT9V034 camera's registers behind `DEVROOT/i2c-1.sock`;
//! - [`guest`]: guest mode, the twin as the FPGA behind the real kernel module in a QEMU
//!   guest ([`Twin::start_guest`]);
//! - [`engine`] and [`twin`]: the frame pipeline and the running twin ([`Twin::start`] →
//!   [`TwinHandle`]) with ground truth and [`faults`] hooks.
//!
//! ```no_run
//! use fpga_twin::{Clock, FrameSource, Twin, TwinConfig};
//! let mut cfg = TwinConfig::new("/tmp/devroot", FrameSource::Black);
//! cfg.clock = Clock::Stepped;
//! let twin = Twin::start(cfg)?;
//! // the daemon maps /tmp/devroot/mem and connects to /tmp/devroot/uvdar-irq.sock ...
//! twin.step(10)?;
//! # Ok::<(), fpga_twin::TwinError>(())
//! ```
//!
//! It is never a dependency of production code: `uvdar-hps` uses it only behind its `twin`
//! feature.

pub mod detector;
pub mod devroot;
pub mod dmac;
pub mod engine;
pub mod faults;
pub mod frame;
pub mod guest;
pub mod irq;
mod layout;
pub mod physmem;
pub mod regfile;
pub mod render;
pub mod rng;
mod runner;
pub mod scene;
pub mod sensor;
pub mod sequences;
pub mod source;
pub mod truth;
pub mod twin;

pub use faults::Faults;
pub use frame::{Frame, FrameError};
pub use irq::IrqLine;
pub use scene::{
    EmitterTruth, FrameTruth, ReflectionTruth, Scene, SceneConfig, SceneError, SunSpec,
};
pub use sequences::{SequenceError, Sequences};
pub use source::{FrameSource, SourceError, SourceFrame};
pub use twin::{Clock, Twin, TwinConfig, TwinError, TwinHandle, TwinStats};

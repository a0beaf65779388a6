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
//! It is never a dependency of production code: `uvdar-hps` uses it only behind its `twin`
//! feature.

pub mod detector;
pub mod frame;
pub mod render;
pub mod rng;
pub mod scene;
pub mod sequences;
pub mod words;

pub use frame::{Frame, FrameError};
pub use scene::{
    EmitterTruth, FrameTruth, ReflectionTruth, Scene, SceneConfig, SceneError, SunSpec,
};
pub use sequences::{SequenceError, Sequences};

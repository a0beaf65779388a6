// SPDX-License-Identifier: MIT OR Apache-2.0
//! One module per subcommand.

pub mod camera;
pub mod common;
pub mod config;
#[cfg(feature = "twin")]
pub mod demo;
pub mod detect;
pub mod dma;
pub mod grab;
pub mod ht4d;
pub mod play;
pub mod record;
pub mod review;
pub mod run;
pub mod selftest;
pub mod status;
pub mod threshold;
#[cfg(feature = "twin")]
pub mod twin;

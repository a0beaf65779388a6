// SPDX-License-Identifier: MIT OR Apache-2.0
//! The UVDAR daemon for the DE10-Nano HPS, and its command-line client.
//!
//! The binary is a thin layer over this library: [`cli`] parses the command line and dispatches
//! to one module per subcommand under [`commands`].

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
// `unsafe` is denied (workspace lints) except in `hw::dma`, which starts the DMA-330, and
// `camera::i2cdev`, which issues the I2C_RDWR ioctl.
#![deny(unsafe_code)]

pub mod camera;
pub mod cli;
pub mod commands;
pub mod config;
pub mod control;
pub mod daemon;
#[cfg(feature = "twin")]
pub mod demo_score;
pub mod error;
pub mod hw;
pub mod input;
pub mod logging;
pub mod runner;
#[cfg(feature = "twin")]
pub mod sequences;
pub mod stats;
pub mod status;
#[cfg(feature = "twin")]
pub mod twin_env;

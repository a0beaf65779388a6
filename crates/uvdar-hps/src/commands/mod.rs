// SPDX-License-Identifier: MIT OR Apache-2.0
//! One module per subcommand.

pub mod detect;
pub mod dma;
pub mod ht4d;
pub mod review;

// SPDX-License-Identifier: MIT OR Apache-2.0
//! Register map and typed access to the UVDAR FPGA design as seen from the HPS.

pub mod bus;

pub use bus::{BusError, RegisterBus};

// SPDX-License-Identifier: MIT OR Apache-2.0
//! Shared by the integration tests and examples/live_synth.rs.

pub mod synth;

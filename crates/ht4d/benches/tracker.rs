// SPDX-License-Identifier: MIT OR Apache-2.0
//! Placeholder, replaced by the divan benchmark.
fn main() {}

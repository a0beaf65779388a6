// SPDX-License-Identifier: MIT OR Apache-2.0
//! User-space client of the uvdar_irq kernel module's event ABI

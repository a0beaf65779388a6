// SPDX-License-Identifier: MIT OR Apache-2.0
//! The crate's unsafe operations, all here: letting the DMAC loose on memory, and the I²C
//! slave-address ioctl of the self-test.
#![allow(unsafe_code)]

use dma330::driver::{DmaError, Driver};
use dma330::{Channel, Event};
use fpga_regs::RegisterBus;

/// Start `ch` at `pc` with `event` routed to its interrupt.
///
/// [`crate::run`] calls this after it wrote the case's programs and regions into the arena
/// through the target; the self-test's loopback after writing its program and buffers.
pub(crate) fn start<B: RegisterBus>(
    drv: &Driver<B>,
    ch: Channel,
    pc: u32,
    event: Option<Event>,
) -> Result<(), DmaError> {
    // SAFETY: the programs and every address they touch lie in the proof arena (checked when
    // the case was placed) or at the deliberately unmapped "bad address" of the bus-error cases,
    // which holds no memory. The arena is memory nobody else uses: the model's own Vec, or a
    // `no-map` reserved-memory range of the test device tree that the harness maps uncached
    // through raw pointers only (fpga_regs::MmioRegion), so no Rust reference aliases what the
    // DMAC writes and no cache holds stale lines. The programs were written completely before
    // this call and are not changed until the runner has stopped or killed the channel.
    unsafe { drv.start(ch, pc, event) }
}

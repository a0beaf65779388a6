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

/// Select the I²C slave `addr` on the open i2c-dev `file` (ioctl `I2C_SLAVE`).
pub(crate) fn i2c_set_slave(file: &std::fs::File, addr: u16) -> std::io::Result<()> {
    use std::os::fd::AsRawFd;
    const I2C_SLAVE: libc::c_ulong = 0x0703;
    // SAFETY: I2C_SLAVE takes its argument by value (an unsigned long address), so no memory
    // is passed to the kernel; the descriptor is open for as long as `file` is borrowed.
    let rc = unsafe { libc::ioctl(file.as_raw_fd(), I2C_SLAVE as _, libc::c_ulong::from(addr)) };
    if rc < 0 {
        Err(std::io::Error::last_os_error())
    } else {
        Ok(())
    }
}

// SPDX-License-Identifier: MIT OR Apache-2.0
//! User-space client of the uvdar_irq kernel module's event ABI.
//!
//! [`IrqDevice`] opens either the module's character device (`/dev/uvdar-irq`) or the FPGA
//! twin's `DEVROOT/uvdar-irq.sock` (a SOCK_SEQPACKET socket whose first packet is the line
//! table and every further packet one 24-byte `struct uvdar_irq_event`). Both yield the same
//! typed [`Event`]s with per-line sequence-gap accounting; the descriptor is non-blocking and
//! implements [`AsRawFd`](std::os::fd::AsRawFd) for mio/epoll.
//!
//! ```no_run
//! use std::time::Duration;
//! let mut dev = uvdar_irq::IrqDevice::open("/dev/uvdar-irq")?;
//! let frame = dev.line("frame")?.index;
//! // A level line that fired while nobody listened is still masked: re-arm after opening.
//! dev.rearm_masked()?;
//! while let Some(ev) = dev.next_event(Some(Duration::from_secs(1)))? {
//!     if ev.line == frame && ev.masked {
//!         // service the FPGA source, then re-arm the level line
//!         dev.enable(frame)?;
//!     }
//! }
//! # Ok::<(), uvdar_irq::IrqError>(())
//! ```
//!
//! [`abi`] mirrors `kmod/include/uapi/uvdar_irq.h` with compile-time layout assertions;
//! [`endpoint`] is the serving side of the socket protocol, for the twin and for tests.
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
#![deny(unsafe_code)]

pub mod abi;
mod device;
pub mod endpoint;
mod error;
pub mod sys;
mod twin;
mod types;

pub use device::{IrqDevice, LINE_TABLE_TIMEOUT};
pub use error::IrqError;
pub use twin::parse_line_table;
pub use types::{Counters, Event, Line, ReaderStats, Trigger, Window};

// SPDX-License-Identifier: MIT OR Apache-2.0
//! Errors of the interrupt client.

use std::io;
use std::path::PathBuf;

/// Errors of opening and using an [`IrqDevice`](crate::IrqDevice).
#[derive(Debug, thiserror::Error)]
pub enum IrqError {
    /// The char device or socket could not be opened.
    ///
    /// `/dev/uvdar-irq` appears once `uvdar_irq.ko` is loaded and the device tree has a
    /// `uvdar,uvdar-irq` node; permission denied means the udev rule giving the daemon's group
    /// access (`KERNEL=="uvdar-irq", GROUP="uvdar", MODE="0660"`) is missing. With the twin,
    /// `DEVROOT/uvdar-irq.sock` exists only while the twin runs.
    #[error("cannot open {}", path.display())]
    Open {
        /// The path opened.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: io::Error,
    },
    /// The path is neither a character device nor a socket.
    #[error("{} is neither a character device nor a socket", path.display())]
    NotADevice {
        /// The path opened.
        path: PathBuf,
    },
    /// A system call on the open device failed.
    #[error("{op} failed")]
    Sys {
        /// What was attempted (`read`, `poll`, `ioctl LINE_INFO`, ...).
        op: &'static str,
        /// The OS error.
        #[source]
        source: io::Error,
    },
    /// A read returned a number of bytes that is not a whole number of records.
    ///
    /// The kernel never does this; from the twin's socket it means a sender that does not
    /// speak the uvdar_irq ABI (or a different version of it).
    #[error("short read: {got} bytes is not a whole number of {record}-byte records")]
    ShortRead {
        /// Bytes received.
        got: usize,
        /// Size of one record.
        record: usize,
    },
    /// The line table sent by the twin is malformed.
    #[error("bad line table: {reason}")]
    BadLineTable {
        /// What is wrong with it.
        reason: String,
    },
    /// An event named a line the device does not have.
    #[error("event for line {line}, but the device has {count} lines")]
    BadEventLine {
        /// The line in the record.
        line: u32,
        /// Number of lines of the device.
        count: usize,
    },
    /// No line has this name.
    #[error("no interrupt line named {name:?} (lines: {known})")]
    UnknownLine {
        /// The requested name.
        name: String,
        /// The names the device has, comma separated.
        known: String,
    },
    /// The line index is out of range.
    #[error("line {line} out of range, the device has {count} lines")]
    LineOutOfRange {
        /// The requested index.
        line: u32,
        /// Number of lines.
        count: usize,
    },
    /// The device went away (driver unbound or module unloaded; the twin stopped).
    #[error("the interrupt device has gone away")]
    DeviceGone,
    /// The operation exists only on the kernel's char device, not on the twin's socket.
    #[error("{op} is not supported on the twin's socket endpoint")]
    Unsupported {
        /// The operation.
        op: &'static str,
    },
    /// Waiting for the twin's line table timed out.
    #[error("no line table from {} within {timeout_ms} ms", path.display())]
    NoLineTable {
        /// The socket path.
        path: PathBuf,
        /// The timeout.
        timeout_ms: u64,
    },
}

impl IrqError {
    /// Wrap an errno from a system call on the open device.
    pub(crate) fn sys(op: &'static str, errno: nix::errno::Errno) -> Self {
        match errno {
            nix::errno::Errno::ENODEV => Self::DeviceGone,
            e => Self::Sys {
                op,
                source: io::Error::from(e),
            },
        }
    }
}

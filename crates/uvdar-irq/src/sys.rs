// SPDX-License-Identifier: MIT OR Apache-2.0
//! The ioctls of the char device: the crate's only `unsafe` code.
//!
//! `ioctl(2)` takes a raw pointer the kernel reads or writes, so it cannot be called safely;
//! each wrapper passes a pointer to a local of exactly the type the request number encodes
//! (the request numbers are built from those same types by nix's `_IOR`/`_IOW`/`_IOWR`
//! macros), and the kernel writes at most `size_of` of it.
#![allow(unsafe_code)]

use std::os::fd::{AsRawFd, BorrowedFd};

use crate::abi::{RawCounters, RawDeviceInfo, RawLineInfo, RawWindowInfo, IOC_MAGIC};

mod raw {
    use super::*;
    nix::ioctl_read!(device_info, IOC_MAGIC, 0x00, RawDeviceInfo);
    nix::ioctl_readwrite!(line_info, IOC_MAGIC, 0x01, RawLineInfo);
    nix::ioctl_write_ptr!(enable, IOC_MAGIC, 0x02, u32);
    nix::ioctl_write_ptr!(disable, IOC_MAGIC, 0x03, u32);
    nix::ioctl_readwrite!(counters, IOC_MAGIC, 0x04, RawCounters);
    nix::ioctl_readwrite!(window_info, IOC_MAGIC, 0x05, RawWindowInfo);
}

/// The ioctl request numbers by their C names, for comparison with the header.
pub fn request_codes() -> [(&'static str, u64); 6] {
    use core::mem::size_of;
    // Widening to u64 only (ioctl_num_type is u32 or c_ulong depending on the target).
    [
        (
            "UVDAR_IRQ_IOC_DEVICE_INFO",
            nix::request_code_read!(IOC_MAGIC, 0x00, size_of::<RawDeviceInfo>()) as u64,
        ),
        (
            "UVDAR_IRQ_IOC_LINE_INFO",
            nix::request_code_readwrite!(IOC_MAGIC, 0x01, size_of::<RawLineInfo>()) as u64,
        ),
        (
            "UVDAR_IRQ_IOC_ENABLE",
            nix::request_code_write!(IOC_MAGIC, 0x02, size_of::<u32>()) as u64,
        ),
        (
            "UVDAR_IRQ_IOC_DISABLE",
            nix::request_code_write!(IOC_MAGIC, 0x03, size_of::<u32>()) as u64,
        ),
        (
            "UVDAR_IRQ_IOC_COUNTERS",
            nix::request_code_readwrite!(IOC_MAGIC, 0x04, size_of::<RawCounters>()) as u64,
        ),
        (
            "UVDAR_IRQ_IOC_WINDOW_INFO",
            nix::request_code_readwrite!(IOC_MAGIC, 0x05, size_of::<RawWindowInfo>()) as u64,
        ),
    ]
}

/// `UVDAR_IRQ_IOC_DEVICE_INFO`.
pub fn device_info(fd: BorrowedFd<'_>) -> nix::Result<RawDeviceInfo> {
    let mut info = RawDeviceInfo::default();
    // SAFETY: `info` is a live, writable RawDeviceInfo, the type the request encodes; the
    // kernel writes at most its size and keeps no pointer after the call.
    unsafe { raw::device_info(fd.as_raw_fd(), &mut info) }?;
    Ok(info)
}

/// `UVDAR_IRQ_IOC_LINE_INFO` for line `line`.
pub fn line_info(fd: BorrowedFd<'_>, line: u32) -> nix::Result<RawLineInfo> {
    let mut info = RawLineInfo {
        line,
        ..RawLineInfo::default()
    };
    // SAFETY: as in `device_info`, with the RawLineInfo the request encodes.
    unsafe { raw::line_info(fd.as_raw_fd(), &mut info) }?;
    Ok(info)
}

/// `UVDAR_IRQ_IOC_ENABLE` (`enable == true`) or `UVDAR_IRQ_IOC_DISABLE`.
pub fn set_enabled(fd: BorrowedFd<'_>, line: u32, enable: bool) -> nix::Result<()> {
    if enable {
        // SAFETY: the kernel reads one u32 from `&line`, which lives across the call.
        unsafe { raw::enable(fd.as_raw_fd(), &line) }?;
    } else {
        // SAFETY: as above.
        unsafe { raw::disable(fd.as_raw_fd(), &line) }?;
    }
    Ok(())
}

/// `UVDAR_IRQ_IOC_COUNTERS` for line `line`.
pub fn counters(fd: BorrowedFd<'_>, line: u32) -> nix::Result<RawCounters> {
    let mut cnt = RawCounters {
        line,
        ..RawCounters::default()
    };
    // SAFETY: as in `device_info`, with the RawCounters the request encodes.
    unsafe { raw::counters(fd.as_raw_fd(), &mut cnt) }?;
    Ok(cnt)
}

/// `UVDAR_IRQ_IOC_WINDOW_INFO` for window `index`.
pub fn window_info(fd: BorrowedFd<'_>, index: u32) -> nix::Result<RawWindowInfo> {
    let mut info = RawWindowInfo {
        index,
        ..RawWindowInfo::default()
    };
    // SAFETY: as in `device_info`, with the RawWindowInfo the request encodes.
    unsafe { raw::window_info(fd.as_raw_fd(), &mut info) }?;
    Ok(info)
}

/// Accept one connection on a listening socket, as an owned descriptor.
pub fn accept(listener: BorrowedFd<'_>) -> nix::Result<std::os::fd::OwnedFd> {
    use std::os::fd::FromRawFd;
    let fd = nix::sys::socket::accept4(
        listener.as_raw_fd(),
        nix::sys::socket::SockFlag::SOCK_CLOEXEC,
    )?;
    // SAFETY: accept4 just returned `fd` as a new descriptor that nothing else owns.
    Ok(unsafe { std::os::fd::OwnedFd::from_raw_fd(fd) })
}

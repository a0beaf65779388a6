// SPDX-License-Identifier: MIT OR Apache-2.0
//! u-dma-buf's ioctls (platform.md §C, `u-dma-buf-ioctl.h`, magic `'U'`): the only `unsafe` of
//! the u-dma-buf path.
//!
//! The sync ioctls take a pointer to the inline 64-bit value
//! `offset << 32 | size & !0xF | direction << 2 | 1`; the kernel copies it in with
//! `copy_from_user`. They keep working when systemd's `ProtectKernelTunables=yes` makes `/sys`
//! read-only, and they avoid formatting a string per frame.
#![allow(unsafe_code)]

use std::os::fd::{AsRawFd, BorrowedFd};

nix::ioctl_read!(get_dma_addr_raw, b'U', 3, u64);
nix::ioctl_write_ptr!(set_sync_for_cpu_raw, b'U', 5, u64);
nix::ioctl_write_ptr!(set_sync_for_device_raw, b'U', 6, u64);

/// Whether an ioctl error means "this fd has no u-dma-buf ioctls": `ENOTTY` from the kernel
/// for a file that is not a u-dma-buf node, and `ENOSYS` from qemu-user, which answers every
/// ioctl it does not know so (the armv7 daemon under qemu-arm against the twin).
pub fn unsupported(errno: nix::errno::Errno) -> bool {
    matches!(errno, nix::errno::Errno::ENOTTY | nix::errno::Errno::ENOSYS)
}

/// `U_DMA_BUF_IOCTL_SET_SYNC_FOR_CPU` with the inline `value`.
pub fn sync_for_cpu(fd: BorrowedFd<'_>, value: u64) -> nix::Result<()> {
    // SAFETY: the fd is borrowed for the call, so it is open; the kernel reads exactly one u64
    // through the pointer, which points at a live local. On a file that is not a u-dma-buf
    // node the kernel rejects the unknown request (ENOTTY) without touching the pointer.
    unsafe { set_sync_for_cpu_raw(fd.as_raw_fd(), &value) }.map(drop)
}

/// `U_DMA_BUF_IOCTL_SET_SYNC_FOR_DEVICE` with the inline `value`.
pub fn sync_for_device(fd: BorrowedFd<'_>, value: u64) -> nix::Result<()> {
    // SAFETY: as in sync_for_cpu: open fd, pointer to a live u64 read once by the kernel.
    unsafe { set_sync_for_device_raw(fd.as_raw_fd(), &value) }.map(drop)
}

/// `U_DMA_BUF_IOCTL_GET_DMA_ADDR`: the buffer's bus address.
pub fn dma_addr(fd: BorrowedFd<'_>) -> nix::Result<u64> {
    let mut addr = 0u64;
    // SAFETY: open fd; the kernel writes one u64 into `addr`, a live, aligned local.
    unsafe { get_dma_addr_raw(fd.as_raw_fd(), &mut addr) }?;
    Ok(addr)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::fd::AsFd;

    #[test]
    fn request_numbers_match_the_u_dma_buf_header() {
        // _IOW('U', 5, u64) on Linux: dir write (1) << 30 | size 8 << 16 | 'U' << 8 | nr.
        let w = |nr: u32| (1u32 << 30) | (8 << 16) | (u32::from(b'U') << 8) | nr;
        assert_eq!(nix::request_code_write!(b'U', 5, 8) as u32, w(5));
        assert_eq!(nix::request_code_write!(b'U', 6, 8) as u32, w(6));
        // _IOR: dir read (2) << 30.
        assert_eq!(
            nix::request_code_read!(b'U', 3, 8) as u32,
            (2u32 << 30) | (8 << 16) | (u32::from(b'U') << 8) | 3
        );
    }

    #[test]
    fn a_regular_file_has_no_udmabuf_ioctls() {
        // The twin's stand-in (DEVROOT/mem) is a regular file: the fallback relies on ENOTTY
        // (ENOSYS when qemu-user runs the armv7 build).
        let expected = |e: nix::errno::Errno| {
            e == nix::errno::Errno::ENOTTY
                || (cfg!(target_arch = "arm") && e == nix::errno::Errno::ENOSYS)
        };
        let f = tempfile::tempfile().unwrap();
        assert!(sync_for_cpu(f.as_fd(), 1).is_err_and(expected));
        assert!(sync_for_device(f.as_fd(), 1).is_err_and(expected));
        assert!(dma_addr(f.as_fd()).is_err_and(expected));
        assert!(unsupported(nix::errno::Errno::ENOTTY));
        assert!(unsupported(nix::errno::Errno::ENOSYS));
        assert!(!unsupported(nix::errno::Errno::EINVAL));
    }
}

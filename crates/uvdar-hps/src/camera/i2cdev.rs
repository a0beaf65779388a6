// SPDX-License-Identifier: MIT OR Apache-2.0
//! Linux i2c-dev (`/dev/i2c-N`): combined transfers with the `I2C_RDWR` ioctl.
//!
//! `I2C_RDWR` runs all messages of a transfer with repeated starts and no STOP between them,
//! which the MT9V034's register read (address write, then read) needs; `I2C_SLAVE` + read/write
//! would put a STOP in between. The ioctl takes raw pointers into our buffers, hence `unsafe`
//! here and nowhere else in the camera code.
#![allow(unsafe_code)]

use std::fs::{File, OpenOptions};
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};

use super::{check_transfer, I2cBus, I2cError, I2cMsg};

/// `struct i2c_msg` of `<linux/i2c.h>`.
#[repr(C)]
#[derive(Debug)]
struct RawMsg {
    addr: u16,
    flags: u16,
    len: u16,
    buf: *mut u8,
}

/// `struct i2c_rdwr_ioctl_data` of `<linux/i2c-dev.h>`.
#[repr(C)]
#[derive(Debug)]
struct RdwrData {
    msgs: *mut RawMsg,
    nmsgs: u32,
}

/// `I2C_M_RD`: the message reads from the device.
const I2C_M_RD: u16 = 0x0001;
/// `I2C_RDWR` (i2c-dev's ioctls do not encode size or direction).
const I2C_RDWR: u16 = 0x0707;

nix::ioctl_write_ptr_bad!(
    /// `ioctl(fd, I2C_RDWR, &data)`.
    i2c_rdwr,
    I2C_RDWR,
    RdwrData
);

/// An open i2c-dev bus.
#[derive(Debug)]
pub struct I2cDev {
    file: File,
    path: PathBuf,
}

impl I2cDev {
    /// Open `/dev/i2c-N` read-write.
    pub fn open(path: &Path) -> Result<Self, I2cError> {
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .open(path)
            .map_err(|source| I2cError::Open {
                path: path.to_owned(),
                source,
            })?;
        Ok(Self {
            file,
            path: path.to_owned(),
        })
    }
}

impl I2cBus for I2cDev {
    // check_transfer bounds a transfer to 16 messages of at most 255 bytes, so the lengths
    // and the count fit the kernel's u16/u32 fields.
    #[allow(clippy::cast_possible_truncation)]
    fn transfer(&mut self, addr: u8, msgs: &mut [I2cMsg<'_>]) -> Result<(), I2cError> {
        check_transfer(addr, msgs)?;
        let mut raw: Vec<RawMsg> = msgs
            .iter_mut()
            .map(|m| match m {
                // The kernel only reads a message without I2C_M_RD, so the cast to *mut
                // does not allow a write through a shared borrow.
                I2cMsg::Write(d) => RawMsg {
                    addr: u16::from(addr),
                    flags: 0,
                    len: d.len() as u16,
                    buf: d.as_ptr().cast_mut(),
                },
                I2cMsg::Read(b) => RawMsg {
                    addr: u16::from(addr),
                    flags: I2C_M_RD,
                    len: b.len() as u16,
                    buf: b.as_mut_ptr(),
                },
            })
            .collect();
        let data = RdwrData {
            msgs: raw.as_mut_ptr(),
            nmsgs: raw.len() as u32,
        };
        // SAFETY: `data` points at `raw`, which holds `nmsgs` messages whose `buf`/`len` describe
        // live buffers borrowed from `msgs` for the whole call (lengths ≤ 255 checked above);
        // read buffers are exclusive borrows, write buffers are only read by the kernel. Nothing
        // is kept by the kernel after the ioctl returns.
        let r = unsafe { i2c_rdwr(self.file.as_raw_fd(), &data) };
        match r {
            Ok(_) => Ok(()),
            // i2c-dev reports a missing acknowledge as ENXIO or EREMOTEIO, by bus driver.
            Err(nix::errno::Errno::ENXIO | nix::errno::Errno::EREMOTEIO) => Err(I2cError::Nack {
                path: self.path.clone(),
                addr,
            }),
            Err(e) => Err(I2cError::Transfer {
                path: self.path.clone(),
                addr,
                source: e.into(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn struct_layouts_match_the_kernel_abi() {
        // struct i2c_msg: u16 addr, flags, len, then a pointer (aligned).
        let ptr = std::mem::size_of::<usize>();
        assert_eq!(
            std::mem::size_of::<RawMsg>(),
            if ptr == 8 { 16 } else { 12 }
        );
        assert_eq!(
            std::mem::size_of::<RdwrData>(),
            if ptr == 8 { 16 } else { 8 }
        );
    }

    #[test]
    fn a_file_that_is_not_an_i2c_adapter_fails_the_transfer_not_the_process() {
        // /dev/null accepts the open but not the ioctl (ENOTTY): a clear error, no panic.
        let mut bus = I2cDev::open(Path::new("/dev/null")).unwrap();
        let mut b = [0u8; 2];
        let e = bus
            .transfer(0x48, &mut [I2cMsg::Write(&[0]), I2cMsg::Read(&mut b)])
            .unwrap_err();
        assert!(
            matches!(e, I2cError::Transfer { addr: 0x48, .. }),
            "{e}",
            e = crate::error::chain(&e)
        );
    }
}

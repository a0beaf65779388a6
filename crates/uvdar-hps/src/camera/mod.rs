// SPDX-License-Identifier: MIT OR Apache-2.0
//! The MT9V034 camera's control interface: a small [`I2cBus`] seam, the sensor's registers
//! ([`mt9v034`]) and two buses: Linux i2c-dev ([`i2cdev`], the board's `/dev/i2c-N`) and the
//! twin's socket ([`twinbus`], `DEVROOT/i2c-1.sock`). [`open_bus`] picks by the file type, so
//! the daemon opens both with the same call.

pub mod i2cdev;
pub mod mt9v034;
pub mod twinbus;

use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};

pub use mt9v034::{Flip, Mt9v034};

/// One message of a combined I²C transfer (one START … STOP with repeated starts).
#[derive(Debug)]
pub enum I2cMsg<'a> {
    /// Bytes sent to the device.
    Write(&'a [u8]),
    /// Bytes read from the device into the buffer.
    Read(&'a mut [u8]),
}

/// An I²C bus master.
pub trait I2cBus: Send + std::fmt::Debug {
    /// Run `msgs` as one combined transfer to the 7-bit address `addr`.
    fn transfer(&mut self, addr: u8, msgs: &mut [I2cMsg<'_>]) -> Result<(), I2cError>;
}

/// Errors of an I²C bus.
#[derive(Debug, thiserror::Error)]
pub enum I2cError {
    /// The bus device could not be opened.
    #[error("cannot open i2c bus {path}")]
    Open {
        /// The device or socket.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The transfer failed (no acknowledge, bus error, timeout).
    #[error("i2c transfer to address {addr:#04x} on {path} failed")]
    Transfer {
        /// The bus.
        path: PathBuf,
        /// 7-bit address.
        addr: u8,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// No device acknowledged the address.
    #[error("no device acknowledged address {addr:#04x} on {path}")]
    Nack {
        /// The bus.
        path: PathBuf,
        /// 7-bit address.
        addr: u8,
    },
    /// A transfer the bus cannot carry (too many or too long messages, bad address).
    #[error("i2c transfer not supported: {reason}")]
    Unsupported {
        /// What is wrong.
        reason: String,
    },
}

/// Open the bus at `path`: a Unix socket is the twin's endpoint, anything else an i2c-dev node.
pub fn open_bus(path: &Path) -> Result<Box<dyn I2cBus>, I2cError> {
    let meta = std::fs::metadata(path).map_err(|source| I2cError::Open {
        path: path.to_owned(),
        source,
    })?;
    if meta.file_type().is_socket() {
        Ok(Box::new(twinbus::TwinBus::connect(path)?))
    } else {
        Ok(Box::new(i2cdev::I2cDev::open(path)?))
    }
}

/// Check a transfer against the limits both buses share (7-bit address, ≤ 16 messages of
/// ≤ 255 bytes), so that a bad request fails the same way on the board and on the twin.
pub(crate) fn check_transfer(addr: u8, msgs: &[I2cMsg<'_>]) -> Result<(), I2cError> {
    let len = |m: &I2cMsg<'_>| match m {
        I2cMsg::Write(d) => d.len(),
        I2cMsg::Read(b) => b.len(),
    };
    let reason = if addr > 0x7F {
        format!("address {addr:#x} is not a 7-bit address")
    } else if msgs.is_empty() || msgs.len() > 16 {
        format!("{} messages (1 to 16 allowed)", msgs.len())
    } else if let Some(m) = msgs.iter().find(|m| len(m) > 255) {
        format!("a message of {} bytes (at most 255)", len(m))
    } else {
        return Ok(());
    };
    Err(I2cError::Unsupported { reason })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transfer_limits_are_checked() {
        let data = [0u8; 300];
        assert!(check_transfer(0x48, &[I2cMsg::Write(&data[..2])]).is_ok());
        assert!(check_transfer(0x80, &[I2cMsg::Write(&data[..2])]).is_err());
        assert!(check_transfer(0x48, &[]).is_err());
        assert!(check_transfer(0x48, &[I2cMsg::Write(&data)]).is_err());
    }

    #[test]
    fn missing_bus_is_an_open_error() {
        let e = open_bus(Path::new("/nonexistent/i2c-9")).unwrap_err();
        assert!(
            matches!(e, I2cError::Open { .. }),
            "{e}",
            e = crate::error::chain(&e)
        );
        assert!(crate::error::chain(&e).contains("/nonexistent/i2c-9"));
    }
}

// SPDX-License-Identifier: MIT OR Apache-2.0
//! The twin's I²C endpoint (`DEVROOT/i2c-1.sock`, a Unix stream socket).
//!
//! One request is one combined transfer: `count`, then per message `addr, flags (bit 0 =
//! read), len` and a write message's bytes; the reply is a status byte (0 ok, 1 no
//! acknowledge, 2 malformed) and, when ok, the bytes of the read messages in order. The twin's
//! side is `fpga_twin::sensor`; docs/twin.md describes the protocol.

use std::io::{Read, Write};
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::time::Duration;

use super::{check_transfer, I2cBus, I2cError, I2cMsg};

/// How long a transfer may take before it counts as a bus timeout.
const TIMEOUT: Duration = Duration::from_secs(1);

/// A connection to the twin's I²C endpoint.
#[derive(Debug)]
pub struct TwinBus {
    stream: UnixStream,
    path: PathBuf,
}

impl TwinBus {
    /// Connect to the endpoint.
    pub fn connect(path: &Path) -> Result<Self, I2cError> {
        let open = |source| I2cError::Open {
            path: path.to_owned(),
            source,
        };
        let stream = UnixStream::connect(path).map_err(open)?;
        stream.set_read_timeout(Some(TIMEOUT)).map_err(open)?;
        stream.set_write_timeout(Some(TIMEOUT)).map_err(open)?;
        Ok(Self {
            stream,
            path: path.to_owned(),
        })
    }
}

/// Encode a request (limits already checked: at most 16 messages of at most 255 bytes each,
/// see `check_transfer`, so every count fits its byte).
#[allow(clippy::cast_possible_truncation)]
fn encode(addr: u8, msgs: &[I2cMsg<'_>]) -> Vec<u8> {
    let mut req = vec![msgs.len() as u8];
    for m in msgs {
        match m {
            I2cMsg::Write(d) => {
                req.extend_from_slice(&[addr, 0, d.len() as u8]);
                req.extend_from_slice(d);
            }
            I2cMsg::Read(b) => req.extend_from_slice(&[addr, 1, b.len() as u8]),
        }
    }
    req
}

impl I2cBus for TwinBus {
    fn transfer(&mut self, addr: u8, msgs: &mut [I2cMsg<'_>]) -> Result<(), I2cError> {
        check_transfer(addr, msgs)?;
        let io = |source| I2cError::Transfer {
            path: self.path.clone(),
            addr,
            source,
        };
        self.stream.write_all(&encode(addr, msgs)).map_err(io)?;
        let mut status = [0u8; 1];
        self.stream.read_exact(&mut status).map_err(io)?;
        match status[0] {
            0 => {}
            1 => {
                return Err(I2cError::Nack {
                    path: self.path.clone(),
                    addr,
                })
            }
            s => {
                return Err(io(std::io::Error::other(format!(
                    "the twin refused the request (status {s})"
                ))))
            }
        }
        for m in msgs.iter_mut() {
            if let I2cMsg::Read(b) = m {
                self.stream.read_exact(b).map_err(io)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_are_encoded_as_documented() {
        let mut b = [0u8; 2];
        let msgs = [I2cMsg::Write(&[0x0B]), I2cMsg::Read(&mut b)];
        assert_eq!(encode(0x48, &msgs), [2, 0x48, 0, 1, 0x0B, 0x48, 1, 2]);
    }
}

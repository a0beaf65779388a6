// SPDX-License-Identifier: MIT OR Apache-2.0
//! The serving side of the twin's socket protocol (`DEVROOT/uvdar-irq.sock`).
//!
//! The twin binds a SOCK_SEQPACKET socket; on each connection it first sends one packet with
//! the line table (N × `struct uvdar_irq_line_info`), then one packet per interrupt holding
//! exactly one `struct uvdar_irq_event`. SOCK_SEQPACKET keeps record boundaries, so a reader
//! sees whole records as it does from the char device.

use std::os::fd::{AsFd, AsRawFd, BorrowedFd, OwnedFd};
use std::path::{Path, PathBuf};

use nix::sys::socket::{self, AddressFamily, Backlog, MsgFlags, SockFlag, SockType, UnixAddr};

use crate::abi::{self, RawEvent, RawLineInfo, TRIGGER_EDGE, TRIGGER_LEVEL};
use crate::error::IrqError;
use crate::types::Trigger;

/// A listening endpoint.
#[derive(Debug)]
pub struct EndpointListener {
    fd: OwnedFd,
    path: PathBuf,
}

/// One connected reader.
#[derive(Debug)]
pub struct EndpointConn {
    fd: OwnedFd,
}

impl EndpointListener {
    /// Bind and listen at `path` (which must not exist).
    pub fn bind(path: impl AsRef<Path>) -> Result<Self, IrqError> {
        let path = path.as_ref();
        let err = |e: nix::errno::Errno| IrqError::Open {
            path: path.to_owned(),
            source: e.into(),
        };
        let fd = socket::socket(
            AddressFamily::Unix,
            SockType::SeqPacket,
            SockFlag::SOCK_CLOEXEC,
            None,
        )
        .map_err(err)?;
        socket::bind(fd.as_raw_fd(), &UnixAddr::new(path).map_err(err)?).map_err(err)?;
        socket::listen(&fd, Backlog::new(8).map_err(err)?).map_err(err)?;
        Ok(Self {
            fd,
            path: path.to_owned(),
        })
    }

    /// The bound path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Accept one reader (blocks).
    pub fn accept(&self) -> Result<EndpointConn, IrqError> {
        let fd = crate::sys::accept(self.fd.as_fd()).map_err(|e| IrqError::sys("accept", e))?;
        Ok(EndpointConn { fd })
    }
}

impl AsFd for EndpointListener {
    fn as_fd(&self) -> BorrowedFd<'_> {
        self.fd.as_fd()
    }
}

/// Encode a line table: line i gets index i. Names must fit 15 bytes.
pub fn encode_line_table(lines: &[(&str, Trigger)]) -> Result<Vec<u8>, IrqError> {
    if lines.is_empty() || lines.len() > abi::MAX_LINES {
        return Err(IrqError::BadLineTable {
            reason: format!("{} lines, 1 to {} allowed", lines.len(), abi::MAX_LINES),
        });
    }
    let mut out = Vec::with_capacity(lines.len() * abi::LINE_INFO_SIZE);
    for (i, (name, trigger)) in lines.iter().enumerate() {
        let name = abi::encode_name(name).ok_or_else(|| IrqError::BadLineTable {
            reason: format!("line name {name:?} longer than 15 bytes or has a NUL"),
        })?;
        let info = RawLineInfo {
            line: u32::try_from(i).unwrap_or(u32::MAX),
            trigger: match trigger {
                Trigger::Edge => TRIGGER_EDGE,
                Trigger::Level => TRIGGER_LEVEL,
            },
            enabled: 1,
            masked: 0,
            name,
        };
        out.extend_from_slice(&info.to_bytes());
    }
    Ok(out)
}

impl EndpointConn {
    /// Wrap a connected socket (for example one end of a `socketpair`).
    pub fn from_fd(fd: OwnedFd) -> Self {
        Self { fd }
    }

    /// Send the line table (must be the first packet).
    pub fn send_line_table(&self, lines: &[(&str, Trigger)]) -> Result<(), IrqError> {
        self.send_packet(&encode_line_table(lines)?)
    }

    /// Send one event record.
    pub fn send_event(&self, ev: &RawEvent) -> Result<(), IrqError> {
        self.send_packet(&ev.to_bytes())
    }

    /// Send one packet as is (tests use it for malformed records).
    pub fn send_packet(&self, bytes: &[u8]) -> Result<(), IrqError> {
        let n = socket::send(self.fd.as_raw_fd(), bytes, MsgFlags::MSG_NOSIGNAL)
            .map_err(|e| IrqError::sys("send", e))?;
        if n == bytes.len() {
            Ok(())
        } else {
            Err(IrqError::ShortRead {
                got: n,
                record: bytes.len(),
            })
        }
    }
}

impl AsFd for EndpointConn {
    fn as_fd(&self) -> BorrowedFd<'_> {
        self.fd.as_fd()
    }
}

// SPDX-License-Identifier: MIT OR Apache-2.0
//! The serving side of the twin's socket protocol (`DEVROOT/uvdar-irq.sock`).
//!
//! The twin binds a SOCK_SEQPACKET socket; on each connection it first sends one packet with
//! the line table (N × `struct uvdar_irq_line_info`), then one packet with the
//! window table (M × `struct uvdar_irq_window_info`, 48 bytes each: the windows of the devroot's
//! `mem` a reader may map, as `UVDAR_IRQ_IOC_WINDOW_INFO` reports them), then one packet per
//! interrupt holding exactly one `struct uvdar_irq_event`. SOCK_SEQPACKET keeps record
//! boundaries, so a reader sees whole records as it does from the char device.
//!
//! A reader may send control packets ([`abi::RawControl`], 8 bytes): `CONTROL_ENABLE` re-arms a
//! masked level line, like `UVDAR_IRQ_IOC_ENABLE`.

use std::os::fd::{AsFd, AsRawFd, BorrowedFd, OwnedFd};
use std::path::{Path, PathBuf};

use nix::sys::socket::{self, AddressFamily, Backlog, MsgFlags, SockFlag, SockType, UnixAddr};

use crate::abi::{
    self, RawControl, RawEvent, RawLineInfo, RawWindowInfo, CONTROL_SIZE, TRIGGER_EDGE,
    TRIGGER_LEVEL,
};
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
    let states: Vec<(&str, Trigger, bool)> = lines.iter().map(|&(n, t)| (n, t, false)).collect();
    encode_line_states(&states)
}

/// Encode a line table with each line's masked state (a level line delivered and not re-armed).
pub fn encode_line_states(lines: &[(&str, Trigger, bool)]) -> Result<Vec<u8>, IrqError> {
    if lines.is_empty() || lines.len() > abi::MAX_LINES {
        return Err(IrqError::BadLineTable {
            reason: format!("{} lines, 1 to {} allowed", lines.len(), abi::MAX_LINES),
        });
    }
    let mut out = Vec::with_capacity(lines.len() * abi::LINE_INFO_SIZE);
    for (i, &(name, trigger, masked)) in lines.iter().enumerate() {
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
            masked: u32::from(masked),
            name,
        };
        out.extend_from_slice(&info.to_bytes());
    }
    Ok(out)
}

/// Encode a window table: `(name, phys, size)`, window i gets index i, `mmap_offset = phys`.
pub fn encode_window_table(windows: &[(&str, u64, u64)]) -> Result<Vec<u8>, IrqError> {
    if windows.is_empty() || windows.len() > abi::MAX_WINDOWS {
        return Err(IrqError::BadLineTable {
            reason: format!(
                "{} windows, 1 to {} allowed",
                windows.len(),
                abi::MAX_WINDOWS
            ),
        });
    }
    let mut out = Vec::with_capacity(windows.len() * abi::WINDOW_INFO_SIZE);
    for (i, &(name, phys, size)) in windows.iter().enumerate() {
        let name = abi::encode_name(name).ok_or_else(|| IrqError::BadLineTable {
            reason: format!("window name {name:?} longer than 15 bytes or has a NUL"),
        })?;
        let info = RawWindowInfo {
            index: u32::try_from(i).unwrap_or(u32::MAX),
            padding: 0,
            phys,
            size,
            mmap_offset: phys,
            name,
        };
        out.extend_from_slice(&info.to_bytes());
    }
    Ok(out)
}

impl EndpointConn {
    /// Send the line table with masked states (must be the first packet).
    pub fn send_line_states(&self, lines: &[(&str, Trigger, bool)]) -> Result<(), IrqError> {
        self.send_packet(&encode_line_states(lines)?)
    }

    /// Send the window table (right after the line table).
    pub fn send_window_table(&self, windows: &[(&str, u64, u64)]) -> Result<(), IrqError> {
        self.send_packet(&encode_window_table(windows)?)
    }

    /// A control packet the reader sent, without blocking: `Ok(None)` when none is queued,
    /// [`IrqError::DeviceGone`] when the reader closed its end. A packet that is not exactly
    /// one control record is refused ([`IrqError::ShortRead`]).
    pub fn recv_control(&self) -> Result<Option<RawControl>, IrqError> {
        let mut b = [0u8; CONTROL_SIZE + 1];
        match socket::recv(self.fd.as_raw_fd(), &mut b, MsgFlags::MSG_DONTWAIT) {
            Ok(0) => Err(IrqError::DeviceGone),
            Ok(CONTROL_SIZE) => {
                let mut rec = [0u8; CONTROL_SIZE];
                rec.copy_from_slice(&b[..CONTROL_SIZE]);
                Ok(Some(RawControl::from_bytes(&rec)))
            }
            Ok(n) => Err(IrqError::ShortRead {
                got: n,
                record: CONTROL_SIZE,
            }),
            Err(nix::errno::Errno::EAGAIN) => Ok(None),
            Err(e) => Err(IrqError::sys("recv", e)),
        }
    }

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

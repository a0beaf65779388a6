// SPDX-License-Identifier: MIT OR Apache-2.0
//! The twin's side of [`IrqDevice`]: connecting to `DEVROOT/uvdar-irq.sock`, its line table,
//! and reading one record per SOCK_SEQPACKET packet.

use std::os::fd::{AsFd, AsRawFd, OwnedFd};
use std::path::Path;
use std::time::Duration;

use nix::errno::Errno;
use nix::sys::socket::{self, AddressFamily, MsgFlags, SockFlag, SockType, UnixAddr};

use crate::abi::{self, RawEvent, RawLineInfo, EVENT_SIZE, LINE_INFO_SIZE, WINDOW_INFO_SIZE};
use crate::device::{decode, poll_readable, Backend, IrqDevice, BATCH};
use crate::error::IrqError;
use crate::types::{Line, Window};

impl IrqDevice {
    /// Connect to the twin's SOCK_SEQPACKET endpoint and take its line table (the first packet).
    pub fn connect(path: impl AsRef<Path>, timeout: Duration) -> Result<Self, IrqError> {
        let path = path.as_ref();
        let open_err = |e: Errno| IrqError::Open {
            path: path.to_owned(),
            source: e.into(),
        };
        let fd = socket::socket(
            AddressFamily::Unix,
            SockType::SeqPacket,
            SockFlag::SOCK_CLOEXEC | SockFlag::SOCK_NONBLOCK,
            None,
        )
        .map_err(open_err)?;
        let addr = UnixAddr::new(path).map_err(open_err)?;
        socket::connect(fd.as_raw_fd(), &addr).map_err(open_err)?;
        Self::from_socket(fd, path, timeout)
    }

    /// Use an already connected SOCK_SEQPACKET socket (the twin's protocol): wait up to
    /// `timeout` for the line table. `path` is only used in messages.
    pub fn from_socket(
        fd: OwnedFd,
        path: impl AsRef<Path>,
        timeout: Duration,
    ) -> Result<Self, IrqError> {
        let path = path.as_ref();
        let flags = nix::fcntl::fcntl(fd.as_raw_fd(), nix::fcntl::F_GETFL)
            .map_err(|e| IrqError::sys("fcntl", e))?;
        let flags = nix::fcntl::OFlag::from_bits_retain(flags) | nix::fcntl::OFlag::O_NONBLOCK;
        nix::fcntl::fcntl(fd.as_raw_fd(), nix::fcntl::F_SETFL(flags))
            .map_err(|e| IrqError::sys("fcntl", e))?;
        if !poll_readable(fd.as_fd(), Some(timeout))? {
            return Err(IrqError::NoLineTable {
                path: path.to_owned(),
                timeout_ms: u64::try_from(timeout.as_millis()).unwrap_or(u64::MAX),
            });
        }
        let mut buf = vec![0u8; abi::MAX_LINES * LINE_INFO_SIZE + 1];
        let n = socket::recv(fd.as_raw_fd(), &mut buf, MsgFlags::MSG_DONTWAIT)
            .map_err(|e| IrqError::sys("recv", e))?;
        if n == 0 {
            // The twin closed the connection before sending anything.
            return Err(IrqError::DeviceGone);
        }
        let lines = parse_line_table(&buf[..n])?;
        // The window table follows at once (the twin sends both before any record).
        if !poll_readable(fd.as_fd(), Some(timeout))? {
            return Err(IrqError::NoLineTable {
                path: path.to_owned(),
                timeout_ms: u64::try_from(timeout.as_millis()).unwrap_or(u64::MAX),
            });
        }
        let mut wbuf = vec![0u8; abi::MAX_WINDOWS * WINDOW_INFO_SIZE + 1];
        let n = socket::recv(fd.as_raw_fd(), &mut wbuf, MsgFlags::MSG_DONTWAIT)
            .map_err(|e| IrqError::sys("recv", e))?;
        if n == 0 {
            return Err(IrqError::DeviceGone);
        }
        let windows = parse_window_table(&wbuf[..n])?;
        Ok(Self::new(fd, Backend::Socket, path, lines, windows, 0))
    }

    /// Send one control packet to the twin.
    pub(crate) fn send_control(&self, op: u32, line: u32) -> Result<(), IrqError> {
        let rec = abi::RawControl { op, line }.to_bytes();
        socket::send(
            self.fd.as_raw_fd(),
            &rec,
            MsgFlags::MSG_DONTWAIT | MsgFlags::MSG_NOSIGNAL,
        )
        .map_err(|e| IrqError::sys("send", e))?;
        Ok(())
    }

    pub(crate) fn read_socket(&mut self, have_some: bool) -> Result<Vec<RawEvent>, IrqError> {
        let mut raws = Vec::new();
        // A packet longer than a record must show up as such, not be cut to 24 bytes.
        let mut packet = [0u8; EVENT_SIZE + 1];
        while raws.len() < BATCH {
            match socket::recv(self.fd.as_raw_fd(), &mut packet, MsgFlags::MSG_DONTWAIT) {
                Ok(0) if raws.is_empty() && !have_some => return Err(IrqError::DeviceGone),
                Ok(0) | Err(Errno::EAGAIN) => break,
                Ok(EVENT_SIZE) => raws.push(decode(&packet[..EVENT_SIZE])),
                Ok(n) => {
                    self.stats.short_reads += 1;
                    return Err(IrqError::ShortRead {
                        got: n,
                        record: EVENT_SIZE,
                    });
                }
                Err(e) => return Err(IrqError::sys("recv", e)),
            }
        }
        Ok(raws)
    }
}

/// Parse the twin's window table (its second packet): 1 to 4 whole
/// `struct uvdar_irq_window_info`, window i at index i, page aligned, without overflow.
pub fn parse_window_table(packet: &[u8]) -> Result<Vec<Window>, IrqError> {
    let bad = |reason: String| IrqError::BadLineTable { reason };
    if packet.is_empty()
        || packet.len() % WINDOW_INFO_SIZE != 0
        || packet.len() > abi::MAX_WINDOWS * WINDOW_INFO_SIZE
    {
        return Err(bad(format!(
            "a window table of {} bytes is not 1 to {} entries of {WINDOW_INFO_SIZE}",
            packet.len(),
            abi::MAX_WINDOWS
        )));
    }
    let mut out = Vec::new();
    for (i, chunk) in packet.chunks_exact(WINDOW_INFO_SIZE).enumerate() {
        let mut rec = [0u8; WINDOW_INFO_SIZE];
        rec.copy_from_slice(chunk);
        let raw = abi::RawWindowInfo::from_bytes(&rec);
        let ok = raw.index as usize == i
            && raw.size > 0
            && raw.phys % 4096 == 0
            && raw.size % 4096 == 0
            && raw.phys.checked_add(raw.size).is_some()
            && raw.mmap_offset.checked_add(raw.size).is_some()
            && abi::decode_name(&raw.name).is_some();
        if !ok {
            return Err(bad(format!("window entry {i} is malformed: {raw:?}")));
        }
        out.push(Window::from_raw(&raw));
    }
    Ok(out)
}

/// Parse the twin's first packet: N whole `struct uvdar_irq_line_info`, line i at index i.
pub fn parse_line_table(packet: &[u8]) -> Result<Vec<Line>, IrqError> {
    let bad = |reason: String| IrqError::BadLineTable { reason };
    if packet.is_empty() || packet.len() % LINE_INFO_SIZE != 0 {
        return Err(bad(format!(
            "{} bytes is not a non-zero multiple of {LINE_INFO_SIZE}",
            packet.len()
        )));
    }
    let n = packet.len() / LINE_INFO_SIZE;
    if n > abi::MAX_LINES {
        return Err(bad(format!(
            "{n} lines, at most {} allowed",
            abi::MAX_LINES
        )));
    }
    let mut lines = Vec::with_capacity(n);
    for (i, chunk) in packet.chunks_exact(LINE_INFO_SIZE).enumerate() {
        let mut rec = [0u8; LINE_INFO_SIZE];
        rec.copy_from_slice(chunk);
        let index = u32::try_from(i).unwrap_or(u32::MAX);
        lines.push(Line::from_raw(&RawLineInfo::from_bytes(&rec), index)?);
    }
    Ok(lines)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::endpoint::encode_line_table;
    use crate::types::Trigger;

    fn entry(line: u32, trigger: u32, name: &str) -> Vec<u8> {
        RawLineInfo {
            line,
            trigger,
            enabled: 1,
            masked: 0,
            name: abi::encode_name(name).unwrap(),
        }
        .to_bytes()
        .to_vec()
    }

    #[test]
    fn a_line_table_round_trips() {
        let bytes =
            encode_line_table(&[("frame", Trigger::Level), ("dma0", Trigger::Edge)]).unwrap();
        let lines = parse_line_table(&bytes).unwrap();
        assert_eq!(lines.len(), 2);
        assert_eq!(
            (lines[0].name.as_str(), lines[0].trigger),
            ("frame", Trigger::Level)
        );
        assert_eq!(
            (lines[1].index, lines[1].enabled, lines[1].masked),
            (1, true, false)
        );
    }

    #[test]
    fn malformed_line_tables_are_refused_with_the_reason() {
        let reason = |bytes: &[u8]| match parse_line_table(bytes) {
            Err(IrqError::BadLineTable { reason }) => reason,
            other => panic!("expected BadLineTable, got {other:?}"),
        };
        assert!(reason(&[]).contains("0 bytes"));
        assert!(reason(&[0; 33]).contains("33 bytes"));
        assert!(reason(&entry(1, abi::TRIGGER_EDGE, "frame")).contains("entry 0 describes line 1"));
        assert!(reason(&entry(0, 7, "frame")).contains("unknown trigger type 7"));
        let mut no_nul = entry(0, abi::TRIGGER_EDGE, "x");
        no_nul[16..32].fill(b'a');
        assert!(reason(&no_nul).contains("no NUL-terminated"));
        let many: Vec<u8> = (0..33)
            .flat_map(|i| entry(i, abi::TRIGGER_EDGE, "l"))
            .collect();
        assert!(reason(&many).contains("33 lines"));
    }
}

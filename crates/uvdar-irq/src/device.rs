// SPDX-License-Identifier: MIT OR Apache-2.0
//! [`IrqDevice`]: one open interrupt source, the kernel's char device or the twin's socket.

use std::collections::VecDeque;
use std::fs::OpenOptions;
use std::os::fd::{AsFd, AsRawFd, BorrowedFd, OwnedFd, RawFd};
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use nix::errno::Errno;
use nix::poll::{PollFd, PollFlags, PollTimeout};

use crate::abi::{RawEvent, EVENT_SIZE};
use crate::error::IrqError;
use crate::sys;
use crate::types::{Counters, Event, Line, ReaderStats, Window};

/// Records fetched per read(2) from the char device.
pub(crate) const BATCH: usize = 64;
/// How long [`IrqDevice::open`] waits for the twin's line table.
pub const LINE_TABLE_TIMEOUT: Duration = Duration::from_secs(5);

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Backend {
    CharDevice,
    Socket,
}

/// An open interrupt source yielding typed [`Event`]s.
///
/// The descriptor is non-blocking: register it with mio or epoll through [`AsRawFd`]/[`AsFd`]
/// and call [`IrqDevice::read_events`] when it is readable, or block with
/// [`IrqDevice::next_event`]. Sequence gaps are counted per line ([`Event::lost`]).
#[derive(Debug)]
pub struct IrqDevice {
    pub(crate) fd: OwnedFd,
    backend: Backend,
    path: PathBuf,
    lines: Vec<Line>,
    windows: Vec<Window>,
    queue_len: u32,
    last_seq: Vec<Option<u32>>,
    lost: Vec<u64>,
    pub(crate) stats: ReaderStats,
    pending: VecDeque<Event>,
    buf: Vec<u8>,
}

impl IrqDevice {
    /// Open `path`: a character device (`/dev/uvdar-irq`) or the twin's `uvdar-irq.sock`.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, IrqError> {
        let path = path.as_ref();
        let meta = std::fs::metadata(path).map_err(|source| IrqError::Open {
            path: path.to_owned(),
            source,
        })?;
        let ft = meta.file_type();
        if ft.is_char_device() {
            Self::open_char_device(path)
        } else if ft.is_socket() {
            Self::connect(path, LINE_TABLE_TIMEOUT)
        } else {
            Err(IrqError::NotADevice {
                path: path.to_owned(),
            })
        }
    }

    /// Open the kernel module's character device.
    pub fn open_char_device(path: impl AsRef<Path>) -> Result<Self, IrqError> {
        let path = path.as_ref();
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .custom_flags(libc::O_NONBLOCK | libc::O_CLOEXEC)
            .open(path)
            .map_err(|source| IrqError::Open {
                path: path.to_owned(),
                source,
            })?;
        let fd = OwnedFd::from(file);
        let info =
            sys::device_info(fd.as_fd()).map_err(|e| IrqError::sys("ioctl DEVICE_INFO", e))?;
        let mut lines = Vec::with_capacity(info.num_lines as usize);
        for i in 0..info.num_lines {
            let raw =
                sys::line_info(fd.as_fd(), i).map_err(|e| IrqError::sys("ioctl LINE_INFO", e))?;
            lines.push(Line::from_raw(&raw, i)?);
        }
        let mut windows = Vec::with_capacity(info.num_windows as usize);
        for i in 0..info.num_windows {
            let raw = sys::window_info(fd.as_fd(), i)
                .map_err(|e| IrqError::sys("ioctl WINDOW_INFO", e))?;
            windows.push(Window::from_raw(&raw));
        }
        Ok(Self::new(
            fd,
            Backend::CharDevice,
            path,
            lines,
            windows,
            info.queue_len,
        ))
    }

    pub(crate) fn new(
        fd: OwnedFd,
        backend: Backend,
        path: &Path,
        lines: Vec<Line>,
        windows: Vec<Window>,
        queue_len: u32,
    ) -> Self {
        let n = lines.len();
        Self {
            fd,
            backend,
            path: path.to_owned(),
            lines,
            windows,
            queue_len,
            last_seq: vec![None; n],
            lost: vec![0; n],
            stats: ReaderStats::default(),
            pending: VecDeque::new(),
            buf: vec![0u8; BATCH * EVENT_SIZE],
        }
    }

    /// The path this device was opened from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether this is the twin's socket rather than the kernel's char device.
    pub fn is_twin(&self) -> bool {
        self.backend == Backend::Socket
    }

    /// The line table, indexed by line number (as the kernel reported it at open).
    pub fn lines(&self) -> &[Line] {
        &self.lines
    }

    /// The line called `name` (from the node's interrupt-names).
    pub fn line(&self, name: &str) -> Result<&Line, IrqError> {
        self.lines
            .iter()
            .find(|l| l.name == name)
            .ok_or_else(|| IrqError::UnknownLine {
                name: name.to_owned(),
                known: self
                    .lines
                    .iter()
                    .map(|l| l.name.as_str())
                    .collect::<Vec<_>>()
                    .join(","),
            })
    }

    /// The register windows the device can mmap: from `UVDAR_IRQ_IOC_WINDOW_INFO`, or the
    /// twin's window table (windows of the devroot's `mem` file; empty if it sent none).
    pub fn windows(&self) -> &[Window] {
        &self.windows
    }

    /// Capacity of this opener's kernel queue in records (0 for the socket).
    pub fn queue_len(&self) -> u32 {
        self.queue_len
    }

    /// What this reader has seen so far.
    pub fn stats(&self) -> ReaderStats {
        self.stats
    }

    fn check_line(&self, line: u32) -> Result<(), IrqError> {
        if (line as usize) < self.lines.len() {
            Ok(())
        } else {
            Err(IrqError::LineOutOfRange {
                line,
                count: self.lines.len(),
            })
        }
    }

    /// Enable line `line`; for a masked level line this is the re-arm.
    pub fn enable(&self, line: u32) -> Result<(), IrqError> {
        self.set_enabled(line, true)
    }

    /// Disable line `line` (waits for a running handler to finish).
    pub fn disable(&self, line: u32) -> Result<(), IrqError> {
        self.set_enabled(line, false)
    }

    fn set_enabled(&self, line: u32, enable: bool) -> Result<(), IrqError> {
        self.check_line(line)?;
        match self.backend {
            Backend::CharDevice => sys::set_enabled(self.fd.as_fd(), line, enable).map_err(|e| {
                IrqError::sys(
                    if enable {
                        "ioctl ENABLE"
                    } else {
                        "ioctl DISABLE"
                    },
                    e,
                )
            }),
            Backend::Socket if enable => self.send_control(crate::abi::CONTROL_ENABLE, line),
            Backend::Socket => Err(IrqError::Unsupported { op: "disable" }),
        }
    }

    /// Re-arm every level line that is masked, returning how many were.
    ///
    /// A level line that fired while nobody had the device open stays masked (no reader saw its
    /// record, so nobody re-armed it); call this once after opening and after servicing the
    /// FPGA sources. Lines another opener disabled stay disabled. The twin's socket cannot be
    /// asked for the current state: every level line is sent a re-arm (a no-op for a line that
    /// is not masked, as for the module), and the count is of the lines the table from connect
    /// showed masked.
    pub fn rearm_masked(&mut self) -> Result<usize, IrqError> {
        if self.backend == Backend::Socket {
            let mut n = 0;
            for index in 0..self.lines.len() {
                if self.lines[index].trigger != crate::types::Trigger::Level {
                    continue;
                }
                let line = u32::try_from(index).unwrap_or(u32::MAX);
                self.enable(line)?;
                n += usize::from(std::mem::take(&mut self.lines[index].masked));
            }
            return Ok(n);
        }
        let mut n = 0;
        for index in 0..self.lines.len() {
            let line = u32::try_from(index).unwrap_or(u32::MAX);
            let info = self.line_info(line)?;
            if info.masked {
                self.enable(line)?;
                n += 1;
            }
            self.lines[index] = Line {
                masked: false,
                ..info
            };
        }
        Ok(n)
    }

    /// The current state of line `line`, asked afresh (the socket returns the table from open).
    pub fn line_info(&self, line: u32) -> Result<Line, IrqError> {
        self.check_line(line)?;
        match self.backend {
            Backend::CharDevice => {
                let raw = sys::line_info(self.fd.as_fd(), line)
                    .map_err(|e| IrqError::sys("ioctl LINE_INFO", e))?;
                Line::from_raw(&raw, line)
            }
            Backend::Socket => Ok(self.lines[line as usize].clone()),
        }
    }

    /// Counters of line `line`. From the kernel: its counters and this opener's drops. From the
    /// twin's socket: derived from the records seen (last seqno, gaps), with `masks` 0.
    pub fn counters(&self, line: u32) -> Result<Counters, IrqError> {
        self.check_line(line)?;
        match self.backend {
            Backend::CharDevice => {
                let raw = sys::counters(self.fd.as_fd(), line)
                    .map_err(|e| IrqError::sys("ioctl COUNTERS", e))?;
                Ok(Counters {
                    interrupts: raw.interrupts,
                    masks: raw.masks,
                    dropped: raw.dropped,
                })
            }
            Backend::Socket => Ok(Counters {
                interrupts: self.last_seq[line as usize].map_or(0, u64::from),
                masks: 0,
                dropped: self.lost[line as usize],
            }),
        }
    }

    /// Append the records available now to `out`, without blocking; returns how many.
    ///
    /// `Ok(0)` means nothing is queued. [`IrqError::DeviceGone`] comes once the device went
    /// away and everything queued before has been returned.
    pub fn read_events(&mut self, out: &mut Vec<Event>) -> Result<usize, IrqError> {
        let before = out.len();
        while let Some(ev) = self.pending.pop_front() {
            out.push(ev);
        }
        let raws = match self.backend {
            Backend::CharDevice => self.read_char_device()?,
            Backend::Socket => self.read_socket(out.len() > before)?,
        };
        for raw in raws {
            out.push(self.accept(raw)?);
        }
        Ok(out.len() - before)
    }

    fn read_char_device(&mut self) -> Result<Vec<RawEvent>, IrqError> {
        let n = match nix::unistd::read(self.fd.as_raw_fd(), &mut self.buf) {
            Ok(n) => n,
            Err(Errno::EAGAIN) => return Ok(Vec::new()),
            Err(e) => return Err(IrqError::sys("read", e)),
        };
        if n % EVENT_SIZE != 0 {
            self.stats.short_reads += 1;
            return Err(IrqError::ShortRead {
                got: n,
                record: EVENT_SIZE,
            });
        }
        Ok(self.buf[..n].chunks_exact(EVENT_SIZE).map(decode).collect())
    }

    fn accept(&mut self, raw: RawEvent) -> Result<Event, IrqError> {
        let idx = raw.line as usize;
        if idx >= self.lines.len() {
            return Err(IrqError::BadEventLine {
                line: raw.line,
                count: self.lines.len(),
            });
        }
        let lost = match self.last_seq[idx] {
            // Seqnos count from probe, so the first one this opener sees may be any number.
            None => 0,
            Some(last) => {
                let gap = raw.seqno.wrapping_sub(last.wrapping_add(1));
                // A "gap" of more than 2^31 is a repeat or reordering, not loss.
                if gap > u32::MAX / 2 {
                    0
                } else {
                    gap
                }
            }
        };
        self.last_seq[idx] = Some(raw.seqno);
        self.lost[idx] += u64::from(lost);
        let ev = Event::from_raw(&raw, lost);
        self.stats.events += 1;
        self.stats.lost += u64::from(lost);
        self.stats.overflow_flags += u64::from(ev.overflow);
        Ok(ev)
    }

    /// Wait until records are queued or the device went away; `false` on timeout.
    pub fn wait(&self, timeout: Option<Duration>) -> Result<bool, IrqError> {
        if !self.pending.is_empty() {
            return Ok(true);
        }
        poll_readable(self.fd.as_fd(), timeout)
    }

    /// The next event, waiting up to `timeout` (`None`: forever); `Ok(None)` on timeout.
    pub fn next_event(&mut self, timeout: Option<Duration>) -> Result<Option<Event>, IrqError> {
        let deadline = timeout.map(|t| Instant::now() + t);
        loop {
            if let Some(ev) = self.pending.pop_front() {
                return Ok(Some(ev));
            }
            let mut got = Vec::new();
            self.read_events(&mut got)?;
            self.pending.extend(got);
            if !self.pending.is_empty() {
                continue;
            }
            let left = match deadline {
                Some(d) => match d.checked_duration_since(Instant::now()) {
                    Some(left) => Some(left),
                    None => return Ok(None),
                },
                None => None,
            };
            if !self.wait(left)? {
                return Ok(None);
            }
        }
    }
}

impl AsFd for IrqDevice {
    fn as_fd(&self) -> BorrowedFd<'_> {
        self.fd.as_fd()
    }
}

impl AsRawFd for IrqDevice {
    fn as_raw_fd(&self) -> RawFd {
        self.fd.as_raw_fd()
    }
}

pub(crate) fn decode(chunk: &[u8]) -> RawEvent {
    let mut rec = [0u8; EVENT_SIZE];
    rec.copy_from_slice(chunk);
    RawEvent::from_bytes(&rec)
}

/// poll(2) for input; readable, hang-up and error all count as "ready" so that the next read
/// reports what happened.
pub(crate) fn poll_readable(
    fd: BorrowedFd<'_>,
    timeout: Option<Duration>,
) -> Result<bool, IrqError> {
    let timeout = match timeout {
        None => PollTimeout::NONE,
        // Round up so a short positive timeout does not become a busy poll(0).
        Some(t) => PollTimeout::try_from(
            t.as_millis()
                .saturating_add(u128::from(t.subsec_nanos() % 1_000_000 != 0)),
        )
        .unwrap_or(PollTimeout::MAX),
    };
    let mut fds = [PollFd::new(fd, PollFlags::POLLIN)];
    loop {
        match nix::poll::poll(&mut fds, timeout) {
            Ok(0) => return Ok(false),
            Ok(_) => return Ok(true),
            Err(Errno::EINTR) => continue,
            Err(e) => return Err(IrqError::sys("poll", e)),
        }
    }
}
